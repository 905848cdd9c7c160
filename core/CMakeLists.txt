# core/ : the C11 library (model interface, component library, solvers,
# controllers, closed-loop runner, batch runner)
file(GLOB EHA_COMPONENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/components/*.c)
list(SORT EHA_COMPONENT_SOURCES)
set(EHA_CORE_SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/src/eha_status.c
    ${CMAKE_CURRENT_SOURCE_DIR}/src/eha_model.c
    ${CMAKE_CURRENT_SOURCE_DIR}/src/eha_components.c
    ${EHA_COMPONENT_SOURCES}
    ${CMAKE_CURRENT_SOURCE_DIR}/src/eha_signal.c
    ${CMAKE_CURRENT_SOURCE_DIR}/src/eha_solver.c
    ${CMAKE_CURRENT_SOURCE_DIR}/src/eha_ctrl.c
    ${CMAKE_CURRENT_SOURCE_DIR}/src/eha_ctrl_smc.c
    ${CMAKE_CURRENT_SOURCE_DIR}/src/eha_ctrl_adrc.c
    ${CMAKE_CURRENT_SOURCE_DIR}/src/eha_ctrl_arc.c
    ${CMAKE_CURRENT_SOURCE_DIR}/src/eha_ctrl_vffpi.c
    ${CMAKE_CURRENT_SOURCE_DIR}/src/eha_ctrl_mpc.c
    ${CMAKE_CURRENT_SOURCE_DIR}/src/eha_sim.c
    ${CMAKE_CURRENT_SOURCE_DIR}/src/eha_batch.c
    PARENT_SCOPE)
