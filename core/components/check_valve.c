/* check_valve.c - check valve from port in to port out with a cracking
 * pressure, opening over a transition band, a leak conductance when closed
 * (docs/model.md, "check valve"); laminar (G dp) or turbulent (the same flow
 * at the rated pressure drop, the square-root law above it, [M5c]). */
#include <math.h>

#include "eha/eha_component.h"


enum { CRACK, TR, G, GLEAK, LAW, DPR, DPT, NP };

static const eha_param_desc params[NP] = {
    {".cracking_pressure", "Pa", 0.2e5, 0.0, 1e7, "cracking pressure (in -> out)"},
    {".transition_pressure", "Pa", 0.5e5, 1.0, 1e7, "pressure band over which it goes from closed to fully open"},
    {".conductance", "m**3/(s*Pa)", 2.7e-9, 1e-15, 1e-5, "fully open conductance (24 L/min at 1.5 bar)"},
    {".leak_conductance", "m**3/(s*Pa)", 1e-15, 0.0, 1e-7, "closed leakage conductance (regularisation)"},
    EHA_VALVE_LAW_PARAMS,
};
const eha_port_desc eha_check_valve_ports[] = {
    {"in", EHA_PORT_HYD, "inlet"},
    {"out", EHA_PORT_HYD, "outlet"}};
const eha_var_desc eha_check_valve_quads[] = {{"vol", "m**3", 1e-6, "int Q dt: in -> out"}};
const eha_var_desc eha_check_valve_outputs[] = {
    {"q", "m**3/s", 1e-5, "flow in -> out"},
    {"vol", "m**3", 1e-6, "volume in -> out"}};

/* a check valve (or relief) passing from in to out, opening on dpo (its
 * derivatives by p_in, p_out: dpi, dpo_out) with the flow law on dp */
int eha_check_flow(const eha_inst *c, eha_eval *e, double *dy, double dpo)
{
    const double *q = c->p;
    double dp = e->p[c->node[0]] - e->p[c->node[1]];
    double lam = eha_smoothstep((dpo - q[CRACK]) / q[TR]);
    eha_pass_flow(c, e, eha_valve_law(q + LAW, q[G], q[GLEAK], lam, dp, NULL, NULL), dy);
    return EHA_OK;
}

void eha_check_jacobian(const eha_inst *c, const eha_eval *e, eha_jac *J, double dpo, double din,
                        double dout)
{
    const double *q = c->p;
    int a = c->node[0], b = c->node[1];
    double dp = e->p[a] - e->p[b], z = (dpo - q[CRACK]) / q[TR], fd, fl;
    eha_valve_law(q + LAW, q[G], q[GLEAK], eha_smoothstep(z), dp, &fd, &fl);
    fl *= eha_smoothstep_d(z) / q[TR];
    eha_jac_pass(J, a, b, a, fd + fl * din);
    eha_jac_pass(J, a, b, b, -fd + fl * dout);
}

/* also the relief valve's with its spring chamber drained to the outlet; the
 * laminar law (the paper circuit's) as before issue 19, in line */
int eha_check_valve_flows(const eha_inst *c, eha_eval *e, const double *y, double *dy)
{
    const double *q = c->p;
    int a = c->node[0], b = c->node[1];
    double dp = e->p[a] - e->p[b];
    (void)y;
    if (q[LAW] > 0.5) return eha_check_flow(c, e, dy, dp);
    eha_pass_flow(c, e, eha_valve_flow(q[G], q[GLEAK], eha_smoothstep((dp - q[CRACK]) / q[TR]), dp), dy);
    return EHA_OK;
}

/* d flow / d dp = G(lambda) + (G_max - G_leak) lambda'(dp) dp (laminar, in line) */
void eha_check_valve_jacobian(const eha_inst *c, const eha_eval *e, const double *y, eha_jac *J)
{
    const double *q = c->p;
    double dp = e->p[c->node[0]] - e->p[c->node[1]], z = (dp - q[CRACK]) / q[TR];
    double gd = q[G] - q[GLEAK];
    (void)y;
    if (q[LAW] > 0.5) { eha_check_jacobian(c, e, J, dp, 1.0, -1.0); return; }
    eha_jac_pass_dp(J, c, q[GLEAK] + gd * eha_smoothstep(z) + gd * eha_smoothstep_d(z) / q[TR] * dp);
}

static int setup(eha_inst *c, int *bad)
{
    if (c->p[LAW] != 0.0 && c->p[LAW] != 1.0) { *bad = LAW; return EHA_ERR_PARAM; }
    return EHA_OK;
}

const eha_comp_class eha_comp_check_valve = {
    .name = "check_valve",
    .doc = "check valve with cracking pressure",
    .params = params, .n_params = NP,
    .ports = eha_check_valve_ports, .n_ports = 2,
    .quads = eha_check_valve_quads, .n_quads = 1,
    .outputs = eha_check_valve_outputs, .n_outputs = 2,
    .setup = setup, .flows = eha_check_valve_flows, .output = eha_flow_output,
    .jacobian = eha_check_valve_jacobian,
    .energy = eha_throttling_energy, .n_energy = 1, .power = eha_pass_power,
};
