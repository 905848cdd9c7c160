/* ctrl_mpc.c - selects the mpc controller for model_ctrl.c */
#include "eha_fmu.h"

const int eha_fmu_ctrl_type = EHA_CTRL_MPC;
