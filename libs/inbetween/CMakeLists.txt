# In-betweening: the LAFAN1-protocol benchmark (windows, metrics, baselines, split) and the
# learned transition network G_T on libtorch (Debian's libtorch-dev 1.13).
file(GLOB INBETWEEN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
file(GLOB INBETWEEN_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cpp)
# The concurrency tests are a binary of their own (label `concurrency`): the ThreadSanitizer
# build compiles and runs only them.
list(FILTER INBETWEEN_TESTS EXCLUDE REGEX "/concurrency_test\\.cpp$")
dancecraft_library(inbetween
  SOURCES ${INBETWEEN_SOURCES}
  DEPS dancecraft::motion dancecraft::core
  PRIVATE_DEPS PkgConfig::FFTW3F ZLIB::ZLIB nlohmann_json::nlohmann_json ${TORCH_LIBRARIES})
# Torch's headers are not -Wall -Wextra clean: include them as system headers, privately.
target_include_directories(dancecraft_inbetween SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
target_compile_definitions(dancecraft_inbetween PRIVATE
  DANCECRAFT_REPO_MODELS="${CMAKE_SOURCE_DIR}/models")

dancecraft_tests(inbetween SOURCES ${INBETWEEN_TESTS} DEPS dancecraft::inbetween)
if(TARGET inbetween_test)
  # The network's tests reach into its private torch header.
  target_include_directories(inbetween_test SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
  target_link_libraries(inbetween_test PRIVATE ${TORCH_LIBRARIES})
endif()
dancecraft_tests(inbetween_concurrency SOURCES test/concurrency_test.cpp DEPS dancecraft::inbetween
                 LABEL concurrency)
