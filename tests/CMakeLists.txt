# Test binaries are registered whole with CTest (not gtest_discover_tests):
# every process that links libtorch pays ~0.6 s at start.
#
# motionprior_add_test(NAME SOURCES a_test.cc b_test.cc LIBS motionprior_body)
function(motionprior_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  motionprior_target_defaults(${name})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} motionprior_test_support GTest::gtest GTest::gtest_main)
  add_test(NAME ${name} COMMAND ${name})
  # Tests find the read-only shared data beside the checkout, or skip.
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "MOTIONPRIOR_SHARED_DIR=${PROJECT_SOURCE_DIR}/../shared")
endfunction()

add_subdirectory(support)
add_subdirectory(core)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(tools)
add_subdirectory(build)
