/* shaft_pump.c - fixed-displacement bidirectional pump on a rotational shaft
 * (docs/model.md, "shaft pump"): the flow of the pump component with
 * pressure-driven internal slip, an optional case drain and inlet filling, and
 * the torque it takes from the shaft (Wilson's pump model: a viscous torque
 * and a Coulomb torque proportional to the pressure difference).
 *
 *   Q    = phi(p_in) eta_v D w / 2 pi - C_s (p_a - p_b)   from port b into a
 *   Q_e  = C_e (p_a - p_d) + C_e (p_b - p_d)               into the drain
 *   tau  = D / 2 pi [dp + (1 / eta_hm - 1) |dp| tanh(w / w_s)]
 *          + b w + tau_c tanh(w / w_s)                      taken from the shaft
 *   phi  = sigma phi_b + (1 - sigma) phi_a, sigma = (1 + tanh(w / w_s)) / 2,
 *   phi_n = smoothstep((p_n,abs - p_vap) / (p_fill - p_vap)): the suction port's
 *          (b for w > 0, a for w < 0), blended over the smoothing speed */
#include <math.h>

#include "eha/eha_component.h"

enum { DISP, ETA_V, CS, CE, ETA_HM, BV, BC, WS, PFILL, P_VAP, P_ATM, NP };

static const eha_param_desc params[NP] = {
    {".displacement", "m**3/rev", 24e-6, 1e-9, 1e-2, "pump displacement D per revolution"},
    {".volumetric_efficiency", "", 1.0, 0.01, 1.0, "speed factor eta_v on the geometric flow (1: the slip is all pressure-driven)"},
    {".leakage_coefficient", "m**3/(s*Pa)", 4e-12, 0.0, 1e-6, "internal (cross-port) laminar slip C_s: Q = eta_v D n - C_s (p_a - p_b)"},
    {".external_leakage_coefficient", "m**3/(s*Pa)", 0.0, 0.0, 1e-6, "laminar leakage C_e from each port into the case drain"},
    {".hydromechanical_efficiency", "", 0.9, 0.1, 1.0, "hydromechanical efficiency eta_hm: tau = D dp / (2 pi eta_hm) pumping"},
    {".viscous_friction", "N*m*s/rad", 2e-3, 0.0, 1e3, "viscous friction torque coefficient b"},
    {".coulomb_friction", "N*m", 0.2, 0.0, 1e4, "Coulomb friction torque tau_c (seals, bearings)"},
    {".friction_smoothing_speed", "rad/s", 0.5, 1e-4, 1e3, "speed of the tanh regularisation of the Coulomb torques"},
    {".fill_pressure", "Pa", 0.8e5, 1.0, 1e7, "inlet pressure (absolute) above which the displacement chambers fill completely"},
    {"fluid.vapour_pressure", "Pa", 2000.0, 1.0, 9e4, "vapour pressure (absolute); no chamber pressure falls below it"},
    {"fluid.atmospheric_pressure", "Pa", 101325.0, 1e3, 1e6, "atmospheric pressure (absolute)"},
};
static const eha_port_desc ports[] = {
    {"a", EHA_PORT_HYD, "delivery port for positive speed"},
    {"b", EHA_PORT_HYD, "suction port for positive speed"},
    {"shaft", EHA_PORT_ROT, "the shaft that drives it"},
    {"drain", EHA_PORT_HYD, "case drain (connect to the tank; inert with no external leakage)"}};
static const eha_var_desc quads[] = {
    {"vol", "m**3", 1e-6, "int Q dt: volume pumped from b into a"},
    {"vol_abs", "m**3", 1e-6, "int |Q| dt"},
    {"energy", "J", 1.0, "int Q (p_a - p_b) dt: hydraulic energy delivered"},
    {"vol_drain", "m**3", 1e-6, "int Q_e dt: volume leaked into the case drain"}};
static const eha_var_desc outputs[] = {
    {"q", "m**3/s", 1e-5, "pump flow from b into a"},
    {"vol", "m**3", 1e-6, "volume pumped from b into a"},
    {"vol_abs", "m**3", 1e-6, "int |Q| dt"},
    {"energy", "J", 1.0, "hydraulic energy delivered, int Q (p_a - p_b) dt"},
    {"tau", "N*m", 1.0, "torque taken from the shaft"},
    {"fill", "", 1.0, "fill ratio of the displacement chambers (1: full, 0: the inlet at vapour pressure)"},
    {"q_drain", "m**3/s", 1e-6, "case-drain flow"},
    {"vol_drain", "m**3", 1e-6, "volume leaked into the case drain"}};

/* derived: d[0] eta_v D / 2 pi, d[1] D / 2 pi, d[2] 1 / (p_fill - p_vap) */
static int setup(eha_inst *c, int *bad)
{
    if (!(c->p[PFILL] > c->p[P_VAP])) { *bad = PFILL; return EHA_ERR_PARAM; }
    c->d[0] = c->p[ETA_V] * c->p[DISP] / (2.0 * 3.14159265358979323846);
    c->d[1] = c->p[DISP] / (2.0 * 3.14159265358979323846);
    c->d[2] = 1.0 / (c->p[PFILL] - c->p[P_VAP]);
    return EHA_OK;
}

/* the torque it takes from the shaft at th = tanh(w / w_s); its viscous part
 * with the oil's viscosity */
static double torque(const eha_inst *c, const eha_eval *e, double dp, double w, double th)
{
    return c->d[1] * (dp + (1.0 / c->p[ETA_HM] - 1.0) * fabs(dp) * th) + c->p[BV] * e->visc_ratio * w
           + c->p[BC] * th;
}

/* the fill ratio at th = tanh(w / w_s) and its derivatives by p_a, p_b and w
 * (th computed once per call of flows or jacobian: the torque's too) */
static double fill_ratio(const eha_inst *c, const eha_eval *e, double th, double *dpa, double *dpb,
                         double *dw)
{
    return eha_pump_fill_th(e->p[c->node[0]], e->p[c->node[1]], th, c->p[P_ATM] - c->p[P_VAP],
                            c->d[2], c->p[WS], dpa, dpb, dw);
}

static int flows(const eha_inst *c, eha_eval *e, const double *y, double *dy)
{
    int a = c->node[0], b = c->node[1], s = c->node[2], dr = c->node[3];
    double w = e->v[s], pa = e->p[a], pb = e->p[b], pd = e->p[dr], dp = pa - pb;
    double th = eha_tanh(w / c->p[WS]), fill = fill_ratio(c, e, th, NULL, NULL, NULL);
    double cs = c->p[CS] / e->visc_ratio, ce = c->p[CE] / e->visc_ratio; /* laminar: 1 / viscosity */
    double q = fill * c->d[0] * w - cs * dp;
    double qea = ce * (pa - pd), qeb = ce * (pb - pd), *scr = e->scr[c->idx];
    (void)y;
    e->q[a] += q - qea;
    e->q[b] -= q + qeb;
    e->q[dr] += qea + qeb;
    e->f[s] -= torque(c, e, dp, w, th);
    dy[c->q0] = q;
    dy[c->q0 + 1] = fabs(q);
    dy[c->q0 + 2] = q * dp;
    dy[c->q0 + 3] = qea + qeb;
    scr[0] = fill;
    return EHA_OK;
}

static void jacobian(const eha_inst *c, const eha_eval *e, const double *y, eha_jac *J)
{
    int a = c->node[0], b = c->node[1], s = c->node[2], dr = c->node[3];
    int ks = eha_jac_col(J, s), ka = eha_jac_col(J, a), kb = eha_jac_col(J, b);
    double w = e->v[s], dp = e->p[a] - e->p[b], th = eha_tanh(w / c->p[WS]);
    double fpa, fpb, fw, fill = fill_ratio(c, e, th, &fpa, &fpb, &fw);
    double g = 1.0 / c->p[ETA_HM] - 1.0, sdp = dp > 0.0 ? 1.0 : (dp < 0.0 ? -1.0 : 0.0);
    double tdp = c->d[1] * (1.0 + g * sdp * th);
    double cs = c->p[CS] / e->visc_ratio, ce = c->p[CE] / e->visc_ratio;
    (void)y;
    /* Q from b into a */
    eha_jac_pass(J, b, a, a, -cs + fpa * c->d[0] * w);
    eha_jac_pass(J, b, a, b, cs + fpb * c->d[0] * w);
    /* the case drain */
    eha_jac_pass(J, a, dr, a, ce);
    eha_jac_pass(J, a, dr, dr, -ce);
    eha_jac_pass(J, b, dr, b, ce);
    eha_jac_pass(J, b, dr, dr, -ce);
    /* the torque on the shaft */
    if (ka >= 0) J->df[s][ka] -= tdp;
    if (kb >= 0) J->df[s][kb] += tdp;
    if (ks >= 0) {
        double sech2 = (1.0 - th * th) / c->p[WS];
        J->dq[a][ks] += (fill + fw * w) * c->d[0];
        J->dq[b][ks] -= (fill + fw * w) * c->d[0];
        J->df[s][ks] -= c->d[1] * g * fabs(dp) * sech2 + c->p[BV] * e->visc_ratio + c->p[BC] * sech2;
    }
}

/* pass 2 (the pressures known): its torque at rest loads the shaft */
static int init(const eha_inst *c, eha_eval *e, double *y, int pass)
{
    (void)y;
    if (pass == 2) e->fl[c->node[2]] += torque(c, e, e->p[c->node[0]] - e->p[c->node[1]], 0.0, 0.0);
    return EHA_OK;
}

static void output(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *out)
{
    int a = c->node[0], b = c->node[1];
    double w = e->v[c->node[2]];
    out[0] = dy[c->q0];
    out[1] = y[c->q0];
    out[2] = y[c->q0 + 1];
    out[3] = y[c->q0 + 2];
    out[4] = torque(c, e, e->p[a] - e->p[b], w, eha_tanh(w / c->p[WS]));
    out[5] = e->scr[c->idx][0];
    out[6] = dy[c->q0 + 3];
    out[7] = y[c->q0 + 3];
}

/* the energy ledger: the shaft's power split into what reaches the lines and
 * the losses by mechanism (docs/energy.md) */
static const eha_energy_desc energy[] = {
    {"shaft", EHA_EN_INPUT, 0, "tau w: power taken from the shaft (from a motor on it: that motor's shaft entry is its negative)"},
    {"volumetric", EHA_EN_LOSS, 0, "((D / 2 pi) w - Q) (p_a - p_b): pressure-driven slip and incomplete filling"},
    {"external_leakage", EHA_EN_LOSS, 0, "Q_e,a (p_a - p_d) + Q_e,b (p_b - p_d): case-drain leakage"},
    {"hydromechanical", EHA_EN_LOSS, 0, "(D / 2 pi) (1 / eta_hm - 1) |dp| tanh(w / w_s) w"},
    {"viscous_friction", EHA_EN_LOSS, 0, "b w^2"},
    {"coulomb_friction", EHA_EN_LOSS, 0, "tau_c tanh(w / w_s) w"}};

static void power(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *pw)
{
    int a = c->node[0], b = c->node[1], dr = c->node[3];
    double w = e->v[c->node[2]], pa = e->p[a], pb = e->p[b], pd = e->p[dr], dp = pa - pb;
    double th = eha_tanh(w / c->p[WS]), ce = c->p[CE] / e->visc_ratio;
    (void)y;
    pw[0] = torque(c, e, dp, w, th) * w;
    pw[1] = (c->d[1] * w - dy[c->q0]) * dp;
    pw[2] = ce * (pa - pd) * (pa - pd) + ce * (pb - pd) * (pb - pd);
    pw[3] = c->d[1] * (1.0 / c->p[ETA_HM] - 1.0) * fabs(dp) * th * w;
    pw[4] = c->p[BV] * e->visc_ratio * w * w;
    pw[5] = c->p[BC] * th * w;
}

const eha_comp_class eha_comp_shaft_pump = {
    .name = "shaft_pump",
    .doc = "fixed-displacement bidirectional pump on a shaft: pressure-driven slip, case drain, inlet filling, torque",
    .params = params, .n_params = NP,
    .ports = ports, .n_ports = 4,
    .quads = quads, .n_quads = 4,
    .outputs = outputs, .n_outputs = 8,
    .setup = setup, .flows = flows, .init = init, .output = output, .jacobian = jacobian,
    .energy = energy, .n_energy = 6, .at_port = 1u << 0 /* shaft */, .power = power,
};
