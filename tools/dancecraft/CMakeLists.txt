file(GLOB DANCECRAFT_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(dancecraft ${DANCECRAFT_CLI_SOURCES})
target_link_libraries(dancecraft PRIVATE dancecraft::motion CLI11::CLI11 nlohmann_json::nlohmann_json)
dancecraft_warnings(dancecraft)
