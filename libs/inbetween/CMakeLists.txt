# In-betweening at run time: the learned transition network G_T on libtorch (Debian's
# libtorch-dev 1.13), inference only, its SLERP fallback, the seam blend, and the canonical
# windows both the network and the benchmark cut. Training and the LAFAN1-protocol benchmark
# are offline: libs/inbetween_train, which only the CLI's train and bench commands link.
file(GLOB INBETWEEN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
file(GLOB INBETWEEN_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cpp)
# The concurrency tests are a binary of their own (label `concurrency`): the ThreadSanitizer
# build compiles and runs only them.
list(FILTER INBETWEEN_TESTS EXCLUDE REGEX "/concurrency_test\\.cpp$")
dancecraft_library(inbetween
  SOURCES ${INBETWEEN_SOURCES}
  DEPS dancecraft::motion dancecraft::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json ${TORCH_LIBRARIES})
# Torch's headers are not -Wall -Wextra clean: include them as system headers, privately.
target_include_directories(dancecraft_inbetween SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
target_include_directories(dancecraft_inbetween PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/internal)
target_compile_definitions(dancecraft_inbetween PRIVATE
  DANCECRAFT_REPO_MODELS="${CMAKE_SOURCE_DIR}/models")

# The network's torch module (internal/), which training, the tests and the cost bench share
# with inference. It is not a public header, so that nothing else compiles against torch.
add_library(dancecraft_inbetween_internal INTERFACE)
add_library(dancecraft::inbetween_internal ALIAS dancecraft_inbetween_internal)
target_include_directories(dancecraft_inbetween_internal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/internal)
target_include_directories(dancecraft_inbetween_internal SYSTEM INTERFACE ${TORCH_INCLUDE_DIRS})
target_link_libraries(dancecraft_inbetween_internal INTERFACE dancecraft::inbetween ${TORCH_LIBRARIES})

dancecraft_tests(inbetween SOURCES ${INBETWEEN_TESTS} DEPS dancecraft::inbetween dancecraft::inbetween_internal)
# The concurrency tests run the benchmark's protocol from several threads, so they link it.
dancecraft_tests(inbetween_concurrency SOURCES test/concurrency_test.cpp
                 DEPS dancecraft::inbetween dancecraft::inbetween_train LABEL concurrency)
