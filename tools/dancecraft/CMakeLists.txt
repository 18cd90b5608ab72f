file(GLOB DANCECRAFT_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(dancecraft ${DANCECRAFT_CLI_SOURCES})
target_link_libraries(dancecraft PRIVATE dancecraft::motion dancecraft::audio dancecraft::analysis dancecraft::analysis_train dancecraft::inbetween dancecraft::inbetween_train dancecraft::synth dancecraft::server dancecraft::preview CLI11::CLI11 nlohmann_json::nlohmann_json)
dancecraft_warnings(dancecraft)
# The operator's link as a QR code in the terminal (serve): Debian's libqrencode-dev.
pkg_check_modules(QRENCODE REQUIRED IMPORTED_TARGET libqrencode)
target_link_libraries(dancecraft PRIVATE PkgConfig::QRENCODE)
target_compile_definitions(dancecraft PRIVATE DANCECRAFT_REPO_WEB="${CMAKE_SOURCE_DIR}/web")

dancecraft_tests(cli SOURCES test/cli_test.cpp DEPS nlohmann_json::nlohmann_json)
if(DANCECRAFT_TESTS)
  target_compile_definitions(cli_test PRIVATE DANCECRAFT_CLI="$<TARGET_FILE:dancecraft>"
                                              DANCECRAFT_REPO_ROUTINES="${CMAKE_SOURCE_DIR}/routines")
  add_dependencies(cli_test dancecraft)
endif()
