# bench_tempo: the analyzer's tempo against aubio, QM-DSP, the Vamp SDK's fixedtempo, bpm-tools,
# soundstretch and essentia.js on the audio corpus (docs/audio-corpus.md). The peers come from
# `scripts/setup.sh --bench`; without them the target is skipped, it is never needed by tests.
find_package(Threads REQUIRED)
pkg_check_modules(AUBIO IMPORTED_TARGET aubio)
pkg_check_modules(VAMP_HOSTSDK IMPORTED_TARGET vamp-hostsdk)
# libqm-dsp-dev ships no .pc file
find_library(QM_DSP_LIBRARY NAMES qm-dsp)
find_path(QM_DSP_INCLUDE_DIR NAMES qm-dsp/dsp/tempotracking/TempoTrackV2.h)
if(NOT AUBIO_FOUND OR NOT VAMP_HOSTSDK_FOUND OR NOT QM_DSP_LIBRARY OR NOT QM_DSP_INCLUDE_DIR)
  message(STATUS "bench_tempo skipped: needs libaubio-dev, vamp-plugin-sdk, libqm-dsp-dev (scripts/setup.sh --bench)")
  return()
endif()
# The analyzer column needs the analysis stage; -DDANCECRAFT_BENCH_TEMPO_OURS=OFF builds the peers alone.
option(DANCECRAFT_BENCH_TEMPO_OURS "bench_tempo: evaluate the analyzer too" ON)
dancecraft_bench(bench_tempo SOURCES tempo_bench.cpp)
# Where the pages have always run it from.
set_target_properties(bench_tempo PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench/tempo)
# qm-dsp headers include each other relative to /usr/include/qm-dsp
target_include_directories(bench_tempo SYSTEM PRIVATE ${QM_DSP_INCLUDE_DIR} ${QM_DSP_INCLUDE_DIR}/qm-dsp)
target_link_libraries(bench_tempo PRIVATE dancecraft::audio dancecraft::core
                      PkgConfig::AUBIO PkgConfig::VAMP_HOSTSDK ${QM_DSP_LIBRARY} Threads::Threads)
if(DANCECRAFT_BENCH_TEMPO_OURS)
  target_link_libraries(bench_tempo PRIVATE dancecraft::analysis dancecraft::analysis_train)
else()
  target_compile_definitions(bench_tempo PRIVATE DANCECRAFT_BENCH_NO_OURS=1)
endif()
target_compile_definitions(bench_tempo PRIVATE
  DANCECRAFT_BENCH_CORPUS="${CMAKE_BINARY_DIR}/cache/audio-corpus"
  DANCECRAFT_BENCH_NODE_MODULES="${CMAKE_BINARY_DIR}/cache/node/node_modules"
  DANCECRAFT_BENCH_ESSENTIA_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/essentia_tempo.js")
