# libFuzzer targets. Configure a separate build tree with clang, for example
#   cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DDANCECRAFT_FUZZ=ON \
#         -DDANCECRAFT_TESTS=OFF
# (scripts/fuzz.sh does this). The fuzz binaries link libFuzzer's main; the libraries
# under test are rebuilt with sanitizers and coverage so the fuzzer sees inside them.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "DANCECRAFT_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++); "
                      "this build uses ${CMAKE_CXX_COMPILER_ID}")
endif()

set(DANCECRAFT_FUZZ_SANITIZERS "address,undefined" CACHE STRING
    "Sanitizers for the fuzz build (libraries and fuzz targets)")
# Every code path under test is instrumented; UBSan aborts so the fuzzer records a crash
# instead of printing a warning and carrying on.
set(_fuzz_sanitize -fsanitize=${DANCECRAFT_FUZZ_SANITIZERS}
                   -fno-sanitize-recover=all -fno-omit-frame-pointer)

# The libraries are defined in other folders; they get coverage (fuzzer-no-link) and
# sanitizers here, so the fuzz build needs no changes anywhere else. The link options are
# INTERFACE so everything else in this tree that links them (the CLI tool) still links.
set(DANCECRAFT_FUZZ_LIBRARIES dancecraft_core dancecraft_motion dancecraft_audio dancecraft_analysis)
foreach(lib IN LISTS DANCECRAFT_FUZZ_LIBRARIES)
  target_compile_options(${lib} PRIVATE ${_fuzz_sanitize} -fsanitize=fuzzer-no-link)
  target_link_options(${lib} INTERFACE -fsanitize=${DANCECRAFT_FUZZ_SANITIZERS})
endforeach()

# dancecraft_fuzzer(name SOURCE file DEPS ...): one libFuzzer binary.
function(dancecraft_fuzzer name)
  cmake_parse_arguments(ARG "" "SOURCE" "DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCE})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  target_compile_options(${name} PRIVATE ${_fuzz_sanitize} -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,${DANCECRAFT_FUZZ_SANITIZERS})
  dancecraft_warnings(${name})
endfunction()

dancecraft_fuzzer(bvh_fuzz SOURCE bvh_fuzz.cpp DEPS dancecraft::motion)
dancecraft_fuzzer(gltf_fuzz SOURCE gltf_fuzz.cpp DEPS dancecraft::motion)
dancecraft_fuzzer(library_fuzz SOURCE library_fuzz.cpp DEPS dancecraft::motion ZLIB::ZLIB)
dancecraft_fuzzer(audio_decode_fuzz SOURCE audio_decode_fuzz.cpp DEPS dancecraft::audio)
dancecraft_fuzzer(safetensors_fuzz SOURCE safetensors_fuzz.cpp DEPS dancecraft::core)
dancecraft_fuzzer(model_files_fuzz SOURCE model_files_fuzz.cpp DEPS dancecraft::analysis)
# The server's input parsers, compiled in directly so the fuzz build need not link libtorch.
dancecraft_fuzzer(server_input_fuzz SOURCE server_input_fuzz.cpp DEPS dancecraft::core)
target_sources(server_input_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/libs/server/src/pose_frame.cpp
                                         ${PROJECT_SOURCE_DIR}/libs/server/src/static_files.cpp)
target_include_directories(server_input_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/libs/server/include
    ${PROJECT_SOURCE_DIR}/libs/synth/include ${PROJECT_SOURCE_DIR}/libs/analysis/include
    ${PROJECT_SOURCE_DIR}/libs/inbetween/include ${PROJECT_SOURCE_DIR}/libs/motion/include
    ${PROJECT_SOURCE_DIR}/libs/audio/include)
target_link_libraries(server_input_fuzz PRIVATE Eigen3::Eigen)

# What comes over the network (issue 25), each compiled from the server's own sources.
set(_server_src ${PROJECT_SOURCE_DIR}/libs/server/src)
set(_server_includes ${PROJECT_SOURCE_DIR}/libs/server/include ${PROJECT_SOURCE_DIR}/libs/synth/include
    ${PROJECT_SOURCE_DIR}/libs/analysis/include ${PROJECT_SOURCE_DIR}/libs/inbetween/include
    ${PROJECT_SOURCE_DIR}/libs/motion/include ${PROJECT_SOURCE_DIR}/libs/audio/include)
dancecraft_fuzzer(http_request_fuzz SOURCE http_request_fuzz.cpp DEPS dancecraft::core Boost::headers OpenSSL::Crypto)
target_sources(http_request_fuzz PRIVATE ${_server_src}/access.cpp ${_server_src}/query.cpp ${_server_src}/static_files.cpp)
dancecraft_fuzzer(audio_socket_fuzz SOURCE audio_socket_fuzz.cpp DEPS dancecraft::core nlohmann_json::nlohmann_json)
target_sources(audio_socket_fuzz PRIVATE ${_server_src}/json_input.cpp ${_server_src}/pcm.cpp)
dancecraft_fuzzer(edge_message_fuzz SOURCE edge_message_fuzz.cpp DEPS dancecraft::core nlohmann_json::nlohmann_json PkgConfig::NATS)
target_sources(edge_message_fuzz PRIVATE ${_server_src}/edge_directory.cpp ${_server_src}/json_input.cpp
               ${_server_src}/nats_link.cpp ${_server_src}/pose_frame.cpp ${_server_src}/query.cpp)
foreach(t http_request_fuzz audio_socket_fuzz edge_message_fuzz)
  target_include_directories(${t} PRIVATE ${_server_includes})
  target_link_libraries(${t} PRIVATE Eigen3::Eigen)
endforeach()
