/* relief.c - pressure relief valve from port in to port out, opening over a
 * transition band above its setting (docs/model.md, "relief valve"). In the
 * paper's circuit each line reaches it through a springless check valve,
 * which this component includes: below the setting only the leak conductance
 * passes, in either direction. */
#include "eha/eha_component.h"

enum { SET, TR, G, GLEAK, LAW, DPR, DPT, REF, NP }; /* the check valve's order, then its own */

static const eha_param_desc params[NP] = {
    {".pressure", "Pa", 50e5, 1e4, 1e9, "relief valve setting (cracking pressure), gauge"},
    {".transition_pressure", "Pa", 2e5, 1.0, 1e8, "pressure rise above the setting at which the relief valve is fully open"},
    {".conductance", "m**3/(s*Pa)", 2.7e-9, 1e-15, 1e-5, "fully open relief conductance"},
    {".leak_conductance", "m**3/(s*Pa)", 1e-15, 0.0, 1e-7, "closed relief leakage conductance (regularisation)"},
    EHA_VALVE_LAW_PARAMS,
    {".reference", "", 0.0, 0.0, 1.0, "0: spring chamber drained to the outlet (opens on p_in - p_out > setting: a pressure at the outlet adds to the setting); 1: vented to atmosphere (opens on p_in > setting, gauge)"},
};
/* ports, outputs and the flow law are the check valve's (check_valve.c): a relief
 * valve is a check valve that cracks at its setting */
extern const eha_port_desc eha_check_valve_ports[];
extern const eha_var_desc eha_check_valve_quads[], eha_check_valve_outputs[];
int eha_check_valve_flows(const eha_inst *c, eha_eval *e, const double *y, double *dy);
void eha_check_valve_jacobian(const eha_inst *c, const eha_eval *e, const double *y, eha_jac *J);
int eha_check_flow(const eha_inst *c, eha_eval *e, double *dy, double dpo);
void eha_check_jacobian(const eha_inst *c, const eha_eval *e, eha_jac *J, double dpo, double din,
                        double dout);

static int setup(eha_inst *c, int *bad)
{
    if (c->p[LAW] != 0.0 && c->p[LAW] != 1.0) { *bad = LAW; return EHA_ERR_PARAM; }
    if (c->p[REF] != 0.0 && c->p[REF] != 1.0) { *bad = REF; return EHA_ERR_PARAM; }
    c->d[0] = (c->p[LAW] > 0.5 || c->p[REF] > 0.5) ? 1.0 : 0.0; /* an option on */
    return EHA_OK;
}

/* the paper circuit's (drained to the outlet, laminar) in line, as before issue 19 */
static int flows(const eha_inst *c, eha_eval *e, const double *y, double *dy)
{
    const double *q = c->p;
    int a = c->node[0], b = c->node[1];
    double dp = e->p[a] - e->p[b];
    (void)y;
    if (c->d[0] != 0.0) return eha_check_flow(c, e, dy, q[REF] > 0.5 ? e->p[a] : dp);
    eha_pass_flow(c, e, eha_valve_flow(q[G], q[GLEAK], eha_smoothstep((dp - q[SET]) / q[TR]), dp), dy);
    return EHA_OK;
}

static void jacobian(const eha_inst *c, const eha_eval *e, const double *y, eha_jac *J)
{
    const double *q = c->p;
    double dp = e->p[c->node[0]] - e->p[c->node[1]], z = (dp - q[SET]) / q[TR];
    double gd = q[G] - q[GLEAK];
    (void)y;
    if (c->d[0] != 0.0) {
        eha_check_jacobian(c, e, J, q[REF] > 0.5 ? e->p[c->node[0]] : dp, 1.0, q[REF] > 0.5 ? 0.0 : -1.0);
        return;
    }
    eha_jac_pass_dp(J, c, q[GLEAK] + gd * eha_smoothstep(z) + gd * eha_smoothstep_d(z) / q[TR] * dp);
}

static const eha_energy_desc energy[] = {{"relief", EHA_EN_LOSS, 0, "Q dp across the relief valve"}};

const eha_comp_class eha_comp_relief = {
    .name = "relief",
    .doc = "pressure relief valve (behind a springless check valve)",
    .params = params, .n_params = NP,
    .ports = eha_check_valve_ports, .n_ports = 2,
    .quads = eha_check_valve_quads, .n_quads = 1,
    .outputs = eha_check_valve_outputs, .n_outputs = 2,
    .setup = setup, .flows = flows, .output = eha_flow_output, .jacobian = jacobian,
    .energy = energy, .n_energy = 1, .power = eha_pass_power,
};
