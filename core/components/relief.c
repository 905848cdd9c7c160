/* relief.c - pressure relief valve from port in to port out, opening over a
 * transition band above its setting (docs/model.md, "relief valve"). In the
 * paper's circuit each line reaches it through a springless check valve,
 * which this component includes: below the setting only the leak conductance
 * passes, in either direction. */
#include "eha/eha_component.h"

enum { SET, TR, G, GLEAK, NP }; /* the check valve's order */

static const eha_param_desc params[NP] = {
    {".pressure", "Pa", 50e5, 1e4, 1e9, "relief valve setting (cracking pressure), gauge"},
    {".transition_pressure", "Pa", 2e5, 1.0, 1e8, "pressure rise above the setting at which the relief valve is fully open"},
    {".conductance", "m**3/(s*Pa)", 2.7e-9, 1e-15, 1e-5, "fully open relief conductance"},
    {".leak_conductance", "m**3/(s*Pa)", 1e-15, 0.0, 1e-7, "closed relief leakage conductance (regularisation)"},
};
/* ports, outputs and the flow law are the check valve's (check_valve.c): a relief
 * valve is a check valve that cracks at its setting */
extern const eha_port_desc eha_check_valve_ports[];
extern const eha_var_desc eha_check_valve_quads[], eha_check_valve_outputs[];
int eha_check_valve_flows(const eha_inst *c, eha_eval *e, const double *y, double *dy);
void eha_check_valve_jacobian(const eha_inst *c, const eha_eval *e, const double *y, eha_jac *J);

static const eha_energy_desc energy[] = {{"relief", EHA_EN_LOSS, 0, "Q dp across the relief valve"}};

const eha_comp_class eha_comp_relief = {
    .name = "relief",
    .doc = "pressure relief valve (behind a springless check valve)",
    .params = params, .n_params = NP,
    .ports = eha_check_valve_ports, .n_ports = 2,
    .quads = eha_check_valve_quads, .n_quads = 1,
    .outputs = eha_check_valve_outputs, .n_outputs = 2,
    .flows = eha_check_valve_flows, .output = eha_flow_output, .jacobian = eha_check_valve_jacobian,
    .energy = energy, .n_energy = 1, .power = eha_pass_power,
};
