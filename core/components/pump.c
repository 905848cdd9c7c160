/* pump.c - fixed-displacement bidirectional pump: Q = eta_v D omega / 2 pi
 * - C_pl (p_a - p_b), from port b into port a (docs/model.md, "pump"); with
 * a fill pressure, the geometric flow times the inlet's fill ratio (the
 * shaft pump's [P1], blended over 0.5 rad/s). */
#include <math.h>

#include "eha/eha_component.h"

enum { DISP, ETA, CL, PFILL, P_VAP, P_ATM, NP };

#define FILL_WS 0.5 /* rad/s: the fill ratio's blend between the ports (shaft_pump's default) */

static const eha_param_desc params[NP] = {
    {".displacement", "m**3/rev", 24e-6, 1e-9, 1e-2, "pump displacement D per revolution"},
    {".volumetric_efficiency", "", 0.95, 0.01, 1.0, "volumetric efficiency eta_v (flow = eta_v D n)"},
    {".leakage_coefficient", "m**3/(s*Pa)", 0.0, 0.0, 1e-6, "pump cross-port laminar leakage: Q_p = eta_v D n - C_pl (p1 - p2)"},
    {".fill_pressure", "Pa", 0.0, 0.0, 1e7, "inlet pressure (absolute) above which the chambers fill completely; 0 = full flow whatever the inlet (the paper's)"},
    {"fluid.vapour_pressure", "Pa", 2000.0, 1.0, 9e4, "vapour pressure (absolute); no chamber pressure falls below it"},
    {"fluid.atmospheric_pressure", "Pa", 101325.0, 1e3, 1e6, "atmospheric pressure (absolute)"},
};
static const eha_port_desc ports[] = {
    {"a", EHA_PORT_HYD, "delivery port for positive speed"},
    {"b", EHA_PORT_HYD, "suction port for positive speed"},
    {"shaft", EHA_PORT_SIG, "shaft speed [rad/s]"}};
static const eha_var_desc quads[] = {
    {"vol", "m**3", 1e-6, "int Q dt: volume pumped from b into a"},
    {"vol_abs", "m**3", 1e-6, "int |Q| dt"},
    {"energy", "J", 1.0, "int Q (p_a - p_b) dt: hydraulic energy delivered"}};
static const eha_var_desc outputs[] = {
    {"q", "m**3/s", 1e-5, "pump flow from b into a"},
    {"vol", "m**3", 1e-6, "volume pumped from b into a"},
    {"vol_abs", "m**3", 1e-6, "int |Q| dt"},
    {"energy", "J", 1.0, "hydraulic energy delivered, int Q (p_a - p_b) dt"}};

static int setup(eha_inst *c, int *bad)
{
    c->d[0] = c->p[ETA] * c->p[DISP] / (2.0 * 3.14159265358979323846);
    c->d[1] = 0.0;
    if (c->p[PFILL] > 0.0) {
        if (!(c->p[PFILL] > c->p[P_VAP])) { *bad = PFILL; return EHA_ERR_PARAM; }
        c->d[1] = 1.0 / (c->p[PFILL] - c->p[P_VAP]);
    }
    return EHA_OK;
}

static double fill(const eha_inst *c, const eha_eval *e, double w, double *dpa, double *dpb,
                   double *dw)
{
    return eha_pump_fill(e->p[c->node[0]], e->p[c->node[1]], w, c->p[P_ATM] - c->p[P_VAP], c->d[1],
                         FILL_WS, dpa, dpb, dw);
}

/* with the fill ratio */
EHA_NOINLINE static int flows_fill(const eha_inst *c, eha_eval *e, double *dy)
{
    int a = c->node[0], b = c->node[1];
    double dp = e->p[a] - e->p[b], w = e->s[c->node[2]];
    double q = fill(c, e, w, NULL, NULL, NULL) * c->d[0] * w - c->p[CL] / e->visc_ratio * dp; /* laminar: 1 / viscosity */
    e->q[a] += q;
    e->q[b] -= q;
    dy[c->q0] = q;
    dy[c->q0 + 1] = fabs(q);
    dy[c->q0 + 2] = q * dp;
    return EHA_OK;
}

static int flows(const eha_inst *c, eha_eval *e, const double *y, double *dy)
{
    int a = c->node[0], b = c->node[1];
    double dp, q;
    (void)y;
    if (c->d[1] > 0.0) return flows_fill(c, e, dy);
    dp = e->p[a] - e->p[b];
    q = c->d[0] * e->s[c->node[2]] - c->p[CL] / e->visc_ratio * dp; /* laminar: 1 / viscosity */
    e->q[a] += q;
    e->q[b] -= q;
    dy[c->q0] = q;
    dy[c->q0 + 1] = fabs(q);
    dy[c->q0 + 2] = q * dp;
    return EHA_OK;
}

EHA_NOINLINE static void jacobian_fill(const eha_inst *c, const eha_eval *e, eha_jac *J);

/* Q = k omega - C_pl (p_a - p_b) from b into a */
static void jacobian(const eha_inst *c, const eha_eval *e, const double *y, eha_jac *J)
{
    int a = c->node[0], b = c->node[1], ks = eha_jac_col(J, c->node[2]);
    (void)y;
    if (c->d[1] > 0.0) { jacobian_fill(c, e, J); return; }
    eha_jac_pass(J, b, a, a, -c->p[CL] / e->visc_ratio);
    eha_jac_pass(J, b, a, b, c->p[CL] / e->visc_ratio);
    if (ks >= 0) {
        J->dq[a][ks] += c->d[0];
        J->dq[b][ks] -= c->d[0];
    }
}

/* the fill ratio's terms */
EHA_NOINLINE static void jacobian_fill(const eha_inst *c, const eha_eval *e, eha_jac *J)
{
    int a = c->node[0], b = c->node[1], ks = eha_jac_col(J, c->node[2]);
    double fl, fpa, fpb, fw, w = e->s[c->node[2]];
    fl = fill(c, e, w, &fpa, &fpb, &fw);
    eha_jac_pass(J, b, a, a, -c->p[CL] / e->visc_ratio + fpa * c->d[0] * w);
    eha_jac_pass(J, b, a, b, c->p[CL] / e->visc_ratio + fpb * c->d[0] * w);
    if (ks >= 0) {
        J->dq[a][ks] += (fl + fw * w) * c->d[0];
        J->dq[b][ks] -= (fl + fw * w) * c->d[0];
    }
}

static void output(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *out)
{
    (void)e;
    out[0] = dy[c->q0];
    out[1] = y[c->q0];
    out[2] = y[c->q0 + 1];
    out[3] = y[c->q0 + 2];
}

static const eha_energy_desc energy[] = {
    {"shaft", EHA_EN_INPUT, 0, "(D / 2 pi) omega (p_a - p_b): the shaft power at the ideal torque D dp / 2 pi"},
    {"volumetric", EHA_EN_LOSS, 0, "((D / 2 pi) omega - Q) (p_a - p_b): slip and leakage (negative while motoring: the constant eta_v law)"}};

static void power(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *pw)
{
    double dp = e->p[c->node[0]] - e->p[c->node[1]];
    double qi = c->p[DISP] / (2.0 * 3.14159265358979323846) * e->s[c->node[2]];
    (void)y;
    pw[0] = qi * dp;
    pw[1] = (qi - dy[c->q0]) * dp;
}

const eha_comp_class eha_comp_pump = {
    .name = "pump",
    .doc = "fixed-displacement bidirectional pump with volumetric efficiency and laminar leakage",
    .params = params, .n_params = NP,
    .ports = ports, .n_ports = 3,
    .quads = quads, .n_quads = 3,
    .outputs = outputs, .n_outputs = 4,
    .setup = setup, .flows = flows, .output = output, .jacobian = jacobian,
    .energy = energy, .n_energy = 2, .power = power,
};
