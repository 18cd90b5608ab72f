# dancecraft_warnings(target): the project's warning set; zero warnings is the rule.
function(dancecraft_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow
                                           )
  if(DANCECRAFT_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# dancecraft_library(name SOURCES ...): one static library per stage, with
# include/ public, src/ private, and test/ holding one GoogleTest file per public header.
function(dancecraft_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(dancecraft_${name} STATIC ${ARG_SOURCES})
  add_library(dancecraft::${name} ALIAS dancecraft_${name})
  target_include_directories(dancecraft_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                                PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(dancecraft_${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  dancecraft_warnings(dancecraft_${name})
endfunction()

# dancecraft_tests(name SOURCES ... DEPS ... [LABEL label]): one test binary per stage,
# registered with ctest. Every test the binary holds gets the ctest label `label`, so that
# `ctest -L label` runs them alone, and the target `<label>_tests` builds them alone
# (`concurrency`: what the ThreadSanitizer build runs, scripts/tsan.sh). One label per binary:
# gtest_discover_tests takes PROPERTIES as plain key/value pairs, and a list there would split.
function(dancecraft_tests name)
  if(NOT DANCECRAFT_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "LABEL" "SOURCES;DEPS" ${ARGN})
  add_executable(${name}_test ${ARG_SOURCES})
  target_link_libraries(${name}_test PRIVATE ${ARG_DEPS} GTest::gtest_main)
  # Helpers every stage's tests share (dancecraft/testing/*.hpp).
  target_include_directories(${name}_test PRIVATE ${PROJECT_SOURCE_DIR}/libs/core/test_support)
  target_compile_definitions(${name}_test PRIVATE
      DANCECRAFT_TEST_DATA="${DANCECRAFT_DEFAULT_DATA}")
  dancecraft_warnings(${name}_test)
  set(labels)
  if(ARG_LABEL)
    set(labels LABELS ${ARG_LABEL})
    # `<label>_tests` builds every test binary of the label and nothing else (the tsan build
    # preset builds concurrency_tests).
    if(NOT TARGET ${ARG_LABEL}_tests)
      add_custom_target(${ARG_LABEL}_tests)
    endif()
    add_dependencies(${ARG_LABEL}_tests ${name}_test)
  endif()
  gtest_discover_tests(${name}_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 ${labels})
endfunction()
