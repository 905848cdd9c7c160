cmake_minimum_required(VERSION 3.18)
project(ehalab LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_C_VISIBILITY_PRESET default)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(EHA_WERROR "Treat warnings as errors" ON)
option(EHA_SANITIZE "Build with -fsanitize=address,undefined" OFF)
option(EHA_TESTS "Build the C tests" OFF)

# -ffp-contract=off: no FMA fusion, so the controllers give bitwise the same
# doubles here, in the FMUs and in examples/embedded
add_compile_options(-Wall -Wextra -pedantic -ffp-contract=off)
# every function on a 64-byte boundary: the solver's and the components' hot
# loops then time the same wherever the linker places them (measured: the
# paper's PID runs moved by +-4 % with edits to unrelated component files;
# benchmarks/README.md, issue 19). Layout only: the same doubles.
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  add_compile_options(-falign-functions=64)
endif()
if(EHA_WERROR)
  add_compile_options(-Werror)
endif()
if(EHA_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(core)

# static library for embedding, shared library loaded by the Python package
add_library(ehacore_static STATIC ${EHA_CORE_SOURCES})
target_include_directories(ehacore_static PUBLIC core/include)
target_link_libraries(ehacore_static PUBLIC m)
if(SKBUILD AND NOT EHA_TESTS)
  # the wheel installs the shared library only: `pip install .` need not compile the core
  # a third time for a static one it leaves behind (a third of the install's compile time)
  set_target_properties(ehacore_static PROPERTIES EXCLUDE_FROM_ALL ON)
endif()

add_library(ehacore SHARED ${EHA_CORE_SOURCES})
target_include_directories(ehacore PUBLIC core/include)
target_link_libraries(ehacore PRIVATE m)

if(EHA_TESTS)
  enable_testing()
endif()

# FMI 2.0 / 3.0 co-simulation wrappers over the same core (fmu/)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fmu/CMakeLists.txt)
  add_subdirectory(fmu)
endif()

if(EHA_TESTS)
  file(GLOB EHA_C_TESTS ${CMAKE_CURRENT_SOURCE_DIR}/core/tests/test_*.c)
  foreach(src ${EHA_C_TESTS})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE ehacore_static)
    add_test(NAME ${name} COMMAND ${name})
  endforeach()
  # the controllers alone in single precision, as on a small target
  set(EHA_CTRL_ONLY core/src/eha_ctrl.c core/src/eha_ctrl_smc.c core/src/eha_ctrl_adrc.c
      core/src/eha_ctrl_arc.c core/src/eha_ctrl_vffpi.c core/src/eha_ctrl_mpc.c core/src/eha_status.c)
  add_executable(test_ctrl_smc_float core/tests/test_ctrl_smc.c ${EHA_CTRL_ONLY})
  target_compile_definitions(test_ctrl_smc_float PRIVATE EHA_REAL_FLOAT)
  target_include_directories(test_ctrl_smc_float PRIVATE core/include)
  target_link_libraries(test_ctrl_smc_float PRIVATE m)
  add_test(NAME test_ctrl_smc_float COMMAND test_ctrl_smc_float)
  add_executable(test_ctrl_modern_float core/tests/test_ctrl_modern.c ${EHA_CTRL_ONLY})
  target_compile_definitions(test_ctrl_modern_float PRIVATE EHA_REAL_FLOAT)
  target_include_directories(test_ctrl_modern_float PRIVATE core/include)
  target_link_libraries(test_ctrl_modern_float PRIVATE m)
  add_test(NAME test_ctrl_modern_float COMMAND test_ctrl_modern_float)
  add_executable(test_ctrl_mpc_float core/tests/test_ctrl_mpc.c ${EHA_CTRL_ONLY})
  target_compile_definitions(test_ctrl_mpc_float PRIVATE EHA_REAL_FLOAT)
  target_include_directories(test_ctrl_mpc_float PRIVATE core/include)
  target_link_libraries(test_ctrl_mpc_float PRIVATE m)
  add_test(NAME test_ctrl_mpc_float COMMAND test_ctrl_mpc_float)
endif()

if(SKBUILD)
  install(TARGETS ehacore LIBRARY DESTINATION ehalab)
  install(DIRECTORY core/include core/src core/components DESTINATION ehalab/csrc)
endif()
