# The dance synthesizer: segments of the library with their motion descriptors, the lookup from
# music descriptors to segments, and (next) the real-time player that blends between them.
file(GLOB SYNTH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
file(GLOB SYNTH_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cpp)
dancecraft_library(synth
  SOURCES ${SYNTH_SOURCES}
  DEPS dancecraft::inbetween dancecraft::analysis dancecraft::motion dancecraft::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)

dancecraft_tests(synth SOURCES ${SYNTH_TESTS} DEPS dancecraft::synth)
if(DANCECRAFT_TESTS)
  # The committed example routines (routines/ at the repository root).
  target_compile_definitions(synth_test PRIVATE DANCECRAFT_REPO_ROUTINES="${CMAKE_SOURCE_DIR}/routines")
endif()
