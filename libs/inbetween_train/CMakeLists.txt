# In-betweening offline: training the transition network (libtorch), the LAFAN1-protocol
# benchmark (windows, L2P/L2Q/NPSS metrics, baselines) and the train/held-out split. Only the
# CLI's train-transition and bench commands and the benches link it; the server does not.
file(GLOB INBETWEEN_TRAIN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
file(GLOB INBETWEEN_TRAIN_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cpp)
dancecraft_library(inbetween_train
  SOURCES ${INBETWEEN_TRAIN_SOURCES}
  DEPS dancecraft::inbetween dancecraft::motion dancecraft::core
  PRIVATE_DEPS dancecraft::inbetween_internal PkgConfig::FFTW3F ZLIB::ZLIB nlohmann_json::nlohmann_json)

dancecraft_tests(inbetween_train SOURCES ${INBETWEEN_TRAIN_TESTS}
                 DEPS dancecraft::inbetween_train dancecraft::inbetween_internal)
if(TARGET inbetween_train_test)
  # The small clips the runtime stage's tests build (libs/inbetween/test/test_clips.hpp).
  target_include_directories(inbetween_train_test PRIVATE ${PROJECT_SOURCE_DIR}/libs/inbetween/test)
endif()
