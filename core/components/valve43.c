/* valve43.c - 4/3 proportional valve, critically centred, symmetric lands,
 * from its datasheet: rated flow Q_r per land at full opening and the rated
 * pressure drop dp_r per land, so each land passes
 *   Q = Q_r o(s) dp / (dp^2 + dp_t^2)^(1/4) / sqrt(dp_r)   (-> Q_r o sqrt(dp / dp_r))
 * with the opening o(s) = (s + sqrt(s^2 + e^2)) / 2 of the spool s in [-1, 1]
 * (s > 0: P -> A and B -> T; s < 0: P -> B and A -> T; e a small lap leakage
 * that keeps the valve smooth at centre). With a lap l (overlap > 0, underlap
 * < 0) a land opens at |s| = l: o = o(s - l) / (1 - l), full at |s| = 1. The
 * metering saturates at the stroke limit (the spool's stop; default 1, full
 * opening), smoothly over 0.02. The spool follows the command
 * through a second-order lag (natural frequency, damping ratio).
 * docs/model.md, "4/3 proportional valve". */
#include <math.h>

#include "eha/eha_component.h"


enum { QR, DPR, WN, ZETA, TR, LEAK, LAP, STROKE, NP };

#define SAT_BAND 0.02 /* normalised spool travel over which the stroke limit sets in */

static const eha_param_desc params[NP] = {
    {".rated_flow", "m**3/s", 1.6667e-4, 1e-9, 1.0, "rated flow per land at full opening (10 L/min)"},
    {".rated_pressure_drop", "Pa", 35e5, 1e3, 1e9, "pressure drop per land at which the rated flow is given (35 bar: 70 bar over two lands)"},
    {".natural_frequency", "rad/s", 188.49555921538757, 1.0, 1e6, "spool natural frequency (30 Hz)"},
    {".damping_ratio", "", 0.7, 0.05, 10.0, "spool damping ratio"},
    {".transition_pressure", "Pa", 1e4, 1.0, 1e7, "pressure drop below which a land's flow is regularised"},
    {".lap_leakage", "", 1e-4, 1e-9, 0.1, "opening e of the centred spool (critically centred: small; regularises the centre)"},
    {".lap", "", 0.0, -0.5, 0.5, "lap l, normalised spool travel: overlap > 0 (a dead band |s| < l), underlap < 0 (open at centre); 0 critically centred"},
    {".stroke_limit", "", 1.0, 1.0, 10.0, "spool travel (normalised) beyond which the metering no longer opens (the spool's stop; 1: at full opening)"},
};
static const eha_port_desc ports[] = {
    {"p", EHA_PORT_HYD, "supply port P"},
    {"t", EHA_PORT_HYD, "tank port T"},
    {"a", EHA_PORT_HYD, "work port A"},
    {"b", EHA_PORT_HYD, "work port B"},
    {"cmd", EHA_PORT_SIG, "spool command, normalised to [-1, 1] (saturated)"},
};
static const eha_var_desc states[] = {
    {"spool", "", 0.1, "spool position, normalised to [-1, 1]"},
    {"spool_rate", "1/s", 10.0, "spool velocity"}};
static const eha_var_desc outputs[] = {
    {"spool", "", 0.1, "spool position, normalised"},
    {"q_a", "m**3/s", 1e-5, "flow into port A"},
    {"q_b", "m**3/s", 1e-5, "flow into port B"},
    {"q_p", "m**3/s", 1e-5, "flow in at port P"}};

static int setup(eha_inst *c, int *bad)
{
    (void)bad;
    c->d[0] = c->p[QR] / sqrt(c->p[DPR]);
    return EHA_OK;
}

static double opening(double s, double e) { return 0.5 * (s + sqrt(s * s + e * e)); }

/* int_0^z of the smooth step: 0 (z <= 0), z^4 (z^2 - 3 z + 5/2), z - 1/2 (z >= 1) */
static double ramp(double z)
{
    if (z <= 0.0) return 0.0;
    if (z >= 1.0) return z - 0.5;
    return z * z * z * z * (z * (z - 3.0) + 2.5);
}

/* the spool travel that meters, saturated at +-L (C2, over SAT_BAND), and its slope */
static double metering(double s, double lim, double *d)
{
    double zp = (s - lim) / SAT_BAND + 0.5, zn = (-s - lim) / SAT_BAND + 0.5;
    if (d) *d = 1.0 - eha_smoothstep(zp) - eha_smoothstep(zn);
    return s - SAT_BAND * ramp(zp) + SAT_BAND * ramp(zn);
}

static int flows(const eha_inst *c, eha_eval *e, const double *y, double *dy)
{
    const double *q = c->p;
    int np = c->node[0], nt = c->node[1], na = c->node[2], nb = c->node[3];
    double s = y[c->s0], sd = y[c->s0 + 1], k = c->d[0], tr = q[TR];
    double sm = metering(s, q[STROKE], NULL), sc = 1.0 / (1.0 - q[LAP]);
    double u = e->s[c->node[4]], op = opening(sm - q[LAP], q[LEAK]) * sc, on = opening(-sm - q[LAP], q[LEAK]) * sc;
    double pp = e->p[np], pt = e->p[nt], pa = e->p[na], pb = e->p[nb];
    double q_pa = eha_orifice_flow(k * op, pp - pa, tr), q_bt = eha_orifice_flow(k * op, pb - pt, tr);
    double q_pb = eha_orifice_flow(k * on, pp - pb, tr), q_at = eha_orifice_flow(k * on, pa - pt, tr);
    if (u > 1.0) u = 1.0;
    if (u < -1.0) u = -1.0;
    e->q[na] += q_pa - q_at;
    e->q[nb] += q_pb - q_bt;
    e->q[np] -= q_pa + q_pb;
    e->q[nt] += q_bt + q_at;
    dy[c->s0] = sd;
    dy[c->s0 + 1] = q[WN] * q[WN] * (u - s) - 2.0 * q[ZETA] * q[WN] * sd;
    e->scr[c->idx][0] = q_pa - q_at;
    e->scr[c->idx][1] = q_pb - q_bt;
    e->scr[c->idx][2] = q_pa + q_pb;
    return EHA_OK;
}

/* d opening / d s */
static double opening_d(double s, double e) { return 0.5 * (1.0 + s / sqrt(s * s + e * e)); }

/* one land passing Q(k o, p_a - p_b) from node a to node b: its pressure
 * derivatives and, through the opening o(s), its spool derivative (column ks) */
static void land(eha_jac *J, int a, int b, double ko, double dko_ds, double dp, double tr, int ks)
{
    double d = eha_orifice_flow_d(ko, dp, tr);
    eha_jac_pass(J, a, b, a, d);
    eha_jac_pass(J, a, b, b, -d);
    if (ks >= 0) {
        double ds = eha_orifice_flow(dko_ds, dp, tr);
        J->dq[a][ks] -= ds;
        J->dq[b][ks] += ds;
    }
}

/* the four lands (P->A, B->T open for s > 0; P->B, A->T for s < 0) and the
 * spool's linear second-order lag */
static void jacobian(const eha_inst *c, const eha_eval *e, const double *y, eha_jac *J)
{
    const double *q = c->p;
    int np = c->node[0], nt = c->node[1], na = c->node[2], nb = c->node[3], r = c->s0;
    int ks = r < J->nd ? r : -1;
    double s = y[r], k = c->d[0], tr = q[TR];
    double dsm, sm = metering(s, q[STROKE], &dsm), sc = 1.0 / (1.0 - q[LAP]);
    double op = opening(sm - q[LAP], q[LEAK]) * sc, on = opening(-sm - q[LAP], q[LEAK]) * sc;
    double dop = opening_d(sm - q[LAP], q[LEAK]) * sc * dsm, don = -opening_d(-sm - q[LAP], q[LEAK]) * sc * dsm;
    double pp = e->p[np], pt = e->p[nt], pa = e->p[na], pb = e->p[nb];
    land(J, np, na, k * op, k * dop, pp - pa, tr, ks);
    land(J, nb, nt, k * op, k * dop, pb - pt, tr, ks);
    land(J, np, nb, k * on, k * don, pp - pb, tr, ks);
    land(J, na, nt, k * on, k * don, pa - pt, tr, ks);
    eha_jac_add(J, r, r + 1, 1.0);
    eha_jac_add(J, r + 1, r, -q[WN] * q[WN]);
    eha_jac_add(J, r + 1, r + 1, -2.0 * q[ZETA] * q[WN]);
}

static void output(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *out)
{
    (void)dy;
    out[0] = y[c->s0];
    out[1] = e->scr[c->idx][0];
    out[2] = e->scr[c->idx][1];
    out[3] = e->scr[c->idx][2];
}

static int init(const eha_inst *c, eha_eval *e, double *y, int pass)
{
    (void)e;
    if (pass == 0) y[c->s0] = y[c->s0 + 1] = 0.0; /* centred, at rest */
    return EHA_OK;
}

static const eha_energy_desc energy[] = {
    {"throttling", EHA_EN_LOSS, 0, "sum over the lands of Q dp: p_P Q_P - p_A Q_A - p_B Q_B - p_T Q_T"}};

/* the flows into A and B and in at P (flows' scratch), out at T by the mass balance */
static void power(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *pw)
{
    const double *r = e->scr[c->idx];
    (void)y; (void)dy;
    pw[0] = e->p[c->node[0]] * r[2] - e->p[c->node[2]] * r[0] - e->p[c->node[3]] * r[1]
            - e->p[c->node[1]] * (r[2] - r[0] - r[1]);
}

const eha_comp_class eha_comp_valve43 = {
    .name = "valve43",
    .doc = "4/3 proportional valve (datasheet parameters, lap, stroke limit, 2nd-order spool)",
    .params = params, .n_params = NP,
    .ports = ports, .n_ports = 5,
    .states = states, .n_states = 2,
    .outputs = outputs, .n_outputs = 4,
    .setup = setup, .flows = flows, .init = init, .output = output, .jacobian = jacobian,
    .energy = energy, .n_energy = 1, .power = power,
};
