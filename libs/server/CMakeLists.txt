# The server stage: the HTTP/WebSocket server (Boost.Beast), the frame clock, the stage that
# turns incoming audio into pose frames, and the wire format of those frames.
file(GLOB SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
file(GLOB SERVER_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cpp)
dancecraft_library(server
  SOURCES ${SERVER_SOURCES}
  DEPS dancecraft::synth dancecraft::analysis dancecraft::inbetween dancecraft::motion dancecraft::core
  PRIVATE_DEPS Boost::headers Threads::Threads nlohmann_json::nlohmann_json PkgConfig::CURL PkgConfig::NATS
               OpenSSL::SSL OpenSSL::Crypto)

dancecraft_tests(server SOURCES ${SERVER_TESTS} DEPS dancecraft::server Boost::headers Threads::Threads nlohmann_json::nlohmann_json)
if(TARGET server_test)
  # The static-file rules are private; their test reaches into src/.
  target_include_directories(server_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
endif()
