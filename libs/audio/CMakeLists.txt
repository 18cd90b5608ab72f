# Sound in: decoding (libsndfile), resampling (libsoxr), streaming blocks, device capture.
file(GLOB AUDIO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
file(GLOB AUDIO_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cpp)
set(AUDIO_PRIVATE PkgConfig::SNDFILE PkgConfig::SOXR)
if(PULSE_SIMPLE_FOUND)
  list(APPEND AUDIO_PRIVATE PkgConfig::PULSE_SIMPLE)
endif()
dancecraft_library(audio
  SOURCES ${AUDIO_SOURCES}
  DEPS dancecraft::core
  PRIVATE_DEPS ${AUDIO_PRIVATE})
if(PULSE_SIMPLE_FOUND)
  target_compile_definitions(dancecraft_audio PRIVATE DANCECRAFT_HAVE_PULSE=1)
endif()

dancecraft_tests(audio SOURCES ${AUDIO_TESTS} DEPS dancecraft::audio PkgConfig::SNDFILE)
