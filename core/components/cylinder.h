/* cylinder.h - what the two cylinder files share (private to core/components) */
#ifndef EHA_COMP_CYLINDER_H
#define EHA_COMP_CYLINDER_H

#include "eha/eha_component.h"

enum {
    EHA_CYL_PISTON_D, EHA_CYL_ROD_D, EHA_CYL_STROKE, EHA_CYL_DEAD_A, EHA_CYL_DEAD_B, EHA_CYL_LEAK_R,
    EHA_CYL_VISC, EHA_CYL_COULOMB, EHA_CYL_STATIC, EHA_CYL_STRIBECK_V, EHA_CYL_FR_VTH,
    EHA_CYL_STOP_K, EHA_CYL_STOP_D, EHA_CYL_X0, EHA_CYL_EQUIL, EHA_CYL_NP
};
/* derived constants: effective areas of chambers a and b, positions where a chamber volume vanishes */
enum { EHA_CYL_AP, EHA_CYL_AR, EHA_CYL_XMIN, EHA_CYL_XMAX };

/* the energy ledger both cylinders declare (cylinder.c) */
#define EHA_CYL_NEN 5
extern const eha_energy_desc eha_cylinder_energy[EHA_CYL_NEN];
void eha_cylinder_power(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *pw);
void eha_cylinder_stored(const eha_inst *c, const eha_eval *e, const double *y, double *en);
/* the parameter table both cylinders use */
extern const eha_param_desc eha_cylinder_param_table[EHA_CYL_NP];
int eha_cylinder_setup(eha_inst *c, int *bad, int double_rod);
int eha_cylinder_flows(const eha_inst *c, eha_eval *e, double *dy);
int eha_cylinder_init(const eha_inst *c, eha_eval *e, double *y, int pass);
int eha_cylinder_check(const eha_inst *c, const eha_eval *e, const double *y);
void eha_cylinder_jacobian(const eha_inst *c, const eha_eval *e, const double *y, eha_jac *J);
void eha_cylinder_output(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *out);

#endif
