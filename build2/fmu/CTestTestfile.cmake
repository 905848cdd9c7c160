# CMake generated Testfile for 
# Source directory: /work/wt/mpc/fmu
# Build directory: /work/wt/mpc/build2/fmu
# 
# This file includes the relevant testing commands required for 
# testing this directory and lists subdirectories to be tested as well.
add_test(test_fmu2_misuse "/work/wt/mpc/build2/fmu/test_fmu2_misuse")
set_tests_properties(test_fmu2_misuse PROPERTIES  _CMAKE_TEST_BUILD_DEPENDS "/work/wt/mpc/build2/fmu/test_fmu2_misuse" _BACKTRACE_TRIPLES "/work/wt/mpc/fmu/CMakeLists.txt;82;add_test;/work/wt/mpc/fmu/CMakeLists.txt;0;")
add_test(test_fmu3_misuse "/work/wt/mpc/build2/fmu/test_fmu3_misuse")
set_tests_properties(test_fmu3_misuse PROPERTIES  _CMAKE_TEST_BUILD_DEPENDS "/work/wt/mpc/build2/fmu/test_fmu3_misuse" _BACKTRACE_TRIPLES "/work/wt/mpc/fmu/CMakeLists.txt;82;add_test;/work/wt/mpc/fmu/CMakeLists.txt;0;")
