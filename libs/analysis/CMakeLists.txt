# The analyzer ("ears"): YAMNet and BeatNet ports, beat/tempo tracking, energy, music type,
# and the streaming analyzer that emits a descriptor every 0.3 s hop.
file(GLOB ANALYSIS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
file(GLOB ANALYSIS_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cpp)
dancecraft_library(analysis
  SOURCES ${ANALYSIS_SOURCES}
  DEPS dancecraft::audio dancecraft::core
  PRIVATE_DEPS PkgConfig::FFTW3F PkgConfig::FFTW3 PkgConfig::EBUR128 PkgConfig::CHROMAPRINT nlohmann_json::nlohmann_json)
# Weights trained by this project (the music-type head) ship in the repository.
target_compile_definitions(dancecraft_analysis PRIVATE
  DANCECRAFT_REPO_MODELS="${CMAKE_SOURCE_DIR}/models")

# The heads' tests train small heads too (analysis_train).
dancecraft_tests(analysis SOURCES ${ANALYSIS_TESTS} DEPS dancecraft::analysis dancecraft::analysis_train)
