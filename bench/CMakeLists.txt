# Benchmarks print a table, or JSON with --json. They are not tests: run them by hand
# (bench/README.md lists them; the stages' pages in docs/ hold the figures they produced).
# Every bench links the harness (bench/common/): CLI11 options, the run header, JSON and tables.
add_library(dancecraft_bench_harness STATIC common/harness.cpp)
target_include_directories(dancecraft_bench_harness PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dancecraft_bench_harness PUBLIC CLI11::CLI11 nlohmann_json::nlohmann_json)
# The header's commit: read at run time from this checkout (a build outlives many commits).
target_compile_definitions(dancecraft_bench_harness PRIVATE DANCECRAFT_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
dancecraft_warnings(dancecraft_bench_harness)

# dancecraft_bench(name SOURCES ... DEPS ...): one bench executable, in build/bench/ whichever
# stage folder holds its sources, so that the documented commands stay build/bench/<name>.
function(dancecraft_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE dancecraft_bench_harness ${ARG_DEPS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
  dancecraft_warnings(${name})
endfunction()

add_subdirectory(motion)
add_subdirectory(analysis)
add_subdirectory(inbetween)
add_subdirectory(synth)
add_subdirectory(server)
