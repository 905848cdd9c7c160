/* check_valve.c - check valve from port in to port out with a cracking
 * pressure, opening over a transition band, a leak conductance when closed
 * (docs/model.md, "check valve"). */
#include "eha/eha_component.h"

enum { CRACK, TR, G, GLEAK, NP };

static const eha_param_desc params[NP] = {
    {".cracking_pressure", "Pa", 0.2e5, 0.0, 1e7, "cracking pressure (in -> out)"},
    {".transition_pressure", "Pa", 0.5e5, 1.0, 1e7, "pressure band over which it goes from closed to fully open"},
    {".conductance", "m**3/(s*Pa)", 2.7e-9, 1e-15, 1e-5, "fully open conductance (24 L/min at 1.5 bar)"},
    {".leak_conductance", "m**3/(s*Pa)", 1e-15, 0.0, 1e-7, "closed leakage conductance (regularisation)"},
};
const eha_port_desc eha_check_valve_ports[] = {
    {"in", EHA_PORT_HYD, "inlet"},
    {"out", EHA_PORT_HYD, "outlet"}};
const eha_var_desc eha_check_valve_quads[] = {{"vol", "m**3", 1e-6, "int Q dt: in -> out"}};
const eha_var_desc eha_check_valve_outputs[] = {
    {"q", "m**3/s", 1e-5, "flow in -> out"},
    {"vol", "m**3", 1e-6, "volume in -> out"}};

/* also the relief valve's (relief.c) */
int eha_check_valve_flows(const eha_inst *c, eha_eval *e, const double *y, double *dy)
{
    const double *q = c->p;
    int a = c->node[0], b = c->node[1];
    double dp = e->p[a] - e->p[b];
    double lam = eha_smoothstep((dp - q[CRACK]) / q[TR]);
    (void)y;
    eha_pass_flow(c, e, eha_valve_flow(q[G], q[GLEAK], lam, dp), dy);
    return EHA_OK;
}

/* d flow / d dp = G(lambda) + (G_max - G_leak) lambda'(dp) dp */
void eha_check_valve_jacobian(const eha_inst *c, const eha_eval *e, const double *y, eha_jac *J)
{
    const double *q = c->p;
    double dp = e->p[c->node[0]] - e->p[c->node[1]], z = (dp - q[CRACK]) / q[TR];
    double gd = q[G] - q[GLEAK];
    (void)y;
    eha_jac_pass_dp(J, c, q[GLEAK] + gd * eha_smoothstep(z) + gd * eha_smoothstep_d(z) / q[TR] * dp);
}

const eha_comp_class eha_comp_check_valve = {
    .name = "check_valve",
    .doc = "check valve with cracking pressure",
    .params = params, .n_params = NP,
    .ports = eha_check_valve_ports, .n_ports = 2,
    .quads = eha_check_valve_quads, .n_quads = 1,
    .outputs = eha_check_valve_outputs, .n_outputs = 2,
    .flows = eha_check_valve_flows, .output = eha_flow_output, .jacobian = eha_check_valve_jacobian,
    .energy = eha_throttling_energy, .n_energy = 1, .power = eha_pass_power,
};
