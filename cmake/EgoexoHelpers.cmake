# egoexo_test(NAME SOURCES... LIBS ...): a GoogleTest executable registered with ctest.
function(egoexo_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  if(NOT EGOEXO_BUILD_TESTS)
    return()
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "EGOEXO_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endfunction()
