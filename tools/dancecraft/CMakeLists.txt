add_executable(dancecraft main.cpp)
target_link_libraries(dancecraft PRIVATE dancecraft::motion CLI11::CLI11)
dancecraft_warnings(dancecraft)
