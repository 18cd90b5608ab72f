# Stick-figure previews of motion (contact sheets), drawn with cairo. A side branch of the
# stage chain: it reads motion and the analyzer's descriptors, and nothing on the live path depends on it.
file(GLOB PREVIEW_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
file(GLOB PREVIEW_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cpp)
dancecraft_library(preview
  SOURCES ${PREVIEW_SOURCES}
  DEPS dancecraft::motion dancecraft::analysis
  PRIVATE_DEPS PkgConfig::CAIRO)

dancecraft_tests(preview SOURCES ${PREVIEW_TESTS} DEPS dancecraft::preview)
