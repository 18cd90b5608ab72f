cmake_minimum_required(VERSION 3.25)
project(dancecraft VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(DANCECRAFT_WERROR "Treat warnings as errors" OFF)
option(DANCECRAFT_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(DANCECRAFT_TESTS "Build tests" ON)

include(cmake/Warnings.cmake)
include(cmake/Dependencies.cmake)

# Where the shared data lives when neither --data nor DANCECRAFT_DATA says otherwise.
set(DANCECRAFT_DEFAULT_DATA "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Default data folder")

if(DANCECRAFT_TESTS)
  enable_testing()
  include(GoogleTest)
endif()

add_subdirectory(libs/core)
add_subdirectory(libs/motion)
add_subdirectory(libs/preview)
add_subdirectory(tools/dancecraft)
add_subdirectory(bench)
if(DANCECRAFT_FUZZ)
  add_subdirectory(fuzz)
endif()
