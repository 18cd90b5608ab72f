# Sources and tests are globbed so that adding a header's .cpp and _test.cpp is all it takes.
file(GLOB MOTION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
file(GLOB MOTION_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cpp)
dancecraft_library(motion
  SOURCES ${MOTION_SOURCES}
  DEPS dancecraft::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json TinyGLTF::TinyGLTF meshoptimizer::meshoptimizer
               tinyxml2::tinyxml2 PkgConfig::ZSTD)

dancecraft_tests(motion SOURCES ${MOTION_TESTS} DEPS dancecraft::motion)
