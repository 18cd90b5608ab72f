# The analyzer offline: the audio corpus' reader (items, labels, splits; docs/audio-corpus.md)
# and the training of its two small heads (music type, tempo octave). The CLI's train and
# bench commands and the benches link it; the server and the analyzer do not.
file(GLOB ANALYSIS_TRAIN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
file(GLOB ANALYSIS_TRAIN_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cpp)
dancecraft_library(analysis_train
  SOURCES ${ANALYSIS_TRAIN_SOURCES}
  DEPS dancecraft::analysis dancecraft::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)

dancecraft_tests(analysis_train SOURCES ${ANALYSIS_TRAIN_TESTS} DEPS dancecraft::analysis_train)
