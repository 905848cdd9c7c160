# CMake generated Testfile for 
# Source directory: /work/wt/mpc
# Build directory: /work/wt/mpc/build2
# 
# This file includes the relevant testing commands required for 
# testing this directory and lists subdirectories to be tested as well.
add_test(test_batch "/work/wt/mpc/build2/test_batch")
set_tests_properties(test_batch PROPERTIES  _CMAKE_TEST_BUILD_DEPENDS "/work/wt/mpc/build2/test_batch" _BACKTRACE_TRIPLES "/work/wt/mpc/CMakeLists.txt;54;add_test;/work/wt/mpc/CMakeLists.txt;0;")
add_test(test_ctrl_modern "/work/wt/mpc/build2/test_ctrl_modern")
set_tests_properties(test_ctrl_modern PROPERTIES  _CMAKE_TEST_BUILD_DEPENDS "/work/wt/mpc/build2/test_ctrl_modern" _BACKTRACE_TRIPLES "/work/wt/mpc/CMakeLists.txt;54;add_test;/work/wt/mpc/CMakeLists.txt;0;")
add_test(test_ctrl_mpc "/work/wt/mpc/build2/test_ctrl_mpc")
set_tests_properties(test_ctrl_mpc PROPERTIES  _CMAKE_TEST_BUILD_DEPENDS "/work/wt/mpc/build2/test_ctrl_mpc" _BACKTRACE_TRIPLES "/work/wt/mpc/CMakeLists.txt;54;add_test;/work/wt/mpc/CMakeLists.txt;0;")
add_test(test_ctrl_smc "/work/wt/mpc/build2/test_ctrl_smc")
set_tests_properties(test_ctrl_smc PROPERTIES  _CMAKE_TEST_BUILD_DEPENDS "/work/wt/mpc/build2/test_ctrl_smc" _BACKTRACE_TRIPLES "/work/wt/mpc/CMakeLists.txt;54;add_test;/work/wt/mpc/CMakeLists.txt;0;")
add_test(test_model "/work/wt/mpc/build2/test_model")
set_tests_properties(test_model PROPERTIES  _CMAKE_TEST_BUILD_DEPENDS "/work/wt/mpc/build2/test_model" _BACKTRACE_TRIPLES "/work/wt/mpc/CMakeLists.txt;54;add_test;/work/wt/mpc/CMakeLists.txt;0;")
add_test(test_ctrl_smc_float "/work/wt/mpc/build2/test_ctrl_smc_float")
set_tests_properties(test_ctrl_smc_float PROPERTIES  _CMAKE_TEST_BUILD_DEPENDS "/work/wt/mpc/build2/test_ctrl_smc_float" _BACKTRACE_TRIPLES "/work/wt/mpc/CMakeLists.txt;63;add_test;/work/wt/mpc/CMakeLists.txt;0;")
add_test(test_ctrl_modern_float "/work/wt/mpc/build2/test_ctrl_modern_float")
set_tests_properties(test_ctrl_modern_float PROPERTIES  _CMAKE_TEST_BUILD_DEPENDS "/work/wt/mpc/build2/test_ctrl_modern_float" _BACKTRACE_TRIPLES "/work/wt/mpc/CMakeLists.txt;68;add_test;/work/wt/mpc/CMakeLists.txt;0;")
add_test(test_ctrl_mpc_float "/work/wt/mpc/build2/test_ctrl_mpc_float")
set_tests_properties(test_ctrl_mpc_float PROPERTIES  _CMAKE_TEST_BUILD_DEPENDS "/work/wt/mpc/build2/test_ctrl_mpc_float" _BACKTRACE_TRIPLES "/work/wt/mpc/CMakeLists.txt;73;add_test;/work/wt/mpc/CMakeLists.txt;0;")
subdirs("core")
subdirs("fmu")
