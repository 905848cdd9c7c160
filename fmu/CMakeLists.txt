# fmu/ : FMI 2.0 and 3.0 Co-Simulation binaries over the core (one shared
# wrapper, per-model callbacks). Each FMU binary holds the core compiled with
# hidden visibility, so only the fmi2* / fmi3* functions are exported.
#
#   build/fmu_bin/fmi2/ehalab_<model>.so   (binaries/linux64 of an FMI 2 FMU)
#   build/fmu_bin/fmi3/ehalab_<model>.so   (binaries/x86_64-linux of an FMI 3 FMU)
#
# models: plant, pid, smc, asmc, afsmc. src/ehalab/fmi/export.py assembles the .fmu
# archives (modelDescription.xml, binary, sources/) from these.

set(EHA_FMU_DIR ${CMAKE_CURRENT_SOURCE_DIR})
set(EHA_FMU_BIN_DIR ${CMAKE_BINARY_DIR}/fmu_bin)
set(EHA_FMU_MODELS plant pid smc asmc afsmc adrc arc vffpi mpc)

set(EHA_FMU_HEADERS
    ${EHA_FMU_DIR}/include/fmi2_api.h
    ${EHA_FMU_DIR}/include/fmi3_api.h
    ${EHA_FMU_DIR}/src/eha_fmu.h)
set(EHA_FMU_COMMON ${EHA_FMU_DIR}/src/eha_fmu_common.c)

# the core once, position independent and hidden
add_library(eha_fmu_core OBJECT ${EHA_CORE_SOURCES})
target_include_directories(eha_fmu_core PRIVATE ${PROJECT_SOURCE_DIR}/core/include)
set_target_properties(eha_fmu_core PROPERTIES C_VISIBILITY_PRESET hidden POSITION_INDEPENDENT_CODE ON)

function(eha_model_sources model out)
  if(model STREQUAL "plant")
    set(${out} ${EHA_FMU_DIR}/src/model_plant.c PARENT_SCOPE)
  else()
    set(${out} ${EHA_FMU_DIR}/src/model_ctrl.c ${EHA_FMU_DIR}/src/ctrl_${model}.c PARENT_SCOPE)
  endif()
endfunction()

set(EHA_FMU_TARGETS "")
foreach(ver 2 3)
  foreach(model ${EHA_FMU_MODELS})
    eha_model_sources(${model} msrc)
    set(tgt ehalab_fmu${ver}_${model})
    add_library(${tgt} SHARED ${EHA_FMU_COMMON} ${EHA_FMU_DIR}/src/fmi${ver}_wrapper.c ${msrc}
                $<TARGET_OBJECTS:eha_fmu_core>)
    target_include_directories(${tgt} PRIVATE ${PROJECT_SOURCE_DIR}/core/include ${EHA_FMU_DIR}/include
                               ${EHA_FMU_DIR}/src)
    target_link_libraries(${tgt} PRIVATE m)
    set_target_properties(${tgt} PROPERTIES
        OUTPUT_NAME ehalab_${model}
        PREFIX ""
        C_VISIBILITY_PRESET hidden
        LIBRARY_OUTPUT_DIRECTORY ${EHA_FMU_BIN_DIR}/fmi${ver})
    list(APPEND EHA_FMU_TARGETS ${tgt})
    if(SKBUILD)
      install(TARGETS ${tgt} LIBRARY DESTINATION ehalab/fmu_bin/fmi${ver})
    endif()
  endforeach()
endforeach()
add_custom_target(ehalab_fmus DEPENDS ${EHA_FMU_TARGETS})

if(SKBUILD)
  # the wrapper sources go into every FMU's sources/ folder (fmpy compile)
  install(FILES ${EHA_FMU_HEADERS} ${EHA_FMU_COMMON}
          ${EHA_FMU_DIR}/src/fmi2_wrapper.c ${EHA_FMU_DIR}/src/fmi3_wrapper.c
          ${EHA_FMU_DIR}/src/model_plant.c ${EHA_FMU_DIR}/src/model_ctrl.c
          ${EHA_FMU_DIR}/src/ctrl_pid.c ${EHA_FMU_DIR}/src/ctrl_smc.c
          ${EHA_FMU_DIR}/src/ctrl_asmc.c ${EHA_FMU_DIR}/src/ctrl_afsmc.c
          ${EHA_FMU_DIR}/src/ctrl_adrc.c ${EHA_FMU_DIR}/src/ctrl_arc.c ${EHA_FMU_DIR}/src/ctrl_vffpi.c
          ${EHA_FMU_DIR}/src/ctrl_mpc.c
          DESTINATION ehalab/fmu_src)
endif()

# C-level misuse test of the wrapper (runs under EHA_SANITIZE too)
if(EHA_TESTS)
  enable_testing() # the top level enables testing only after add_subdirectory(fmu)
  foreach(ver 2 3)
    add_executable(test_fmu${ver}_misuse ${EHA_FMU_DIR}/tests/test_fmu_misuse.c ${EHA_FMU_COMMON}
                   ${EHA_FMU_DIR}/src/fmi${ver}_wrapper.c ${EHA_FMU_DIR}/src/model_plant.c
                   $<TARGET_OBJECTS:eha_fmu_core>)
    file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/test_res_fmi${ver})
    target_compile_definitions(test_fmu${ver}_misuse PRIVATE EHA_TEST_FMI=${ver}
                               EHA_TEST_RES="${CMAKE_CURRENT_BINARY_DIR}/test_res_fmi${ver}/")
    target_include_directories(test_fmu${ver}_misuse PRIVATE ${PROJECT_SOURCE_DIR}/core/include
                               ${EHA_FMU_DIR}/include ${EHA_FMU_DIR}/src)
    target_link_libraries(test_fmu${ver}_misuse PRIVATE m)
    add_test(NAME test_fmu${ver}_misuse COMMAND test_fmu${ver}_misuse)
  endforeach()
endif()
