/* cavity_volume.c - hydraulic volume node that conserves the oil through
 * cavitation (docs/model.md, "cavity volume" [K1]): the pressure of the node
 * as in volume.c, and a vapour cavity V_c that takes the oil drawn out once
 * the pressure reaches the vapour pressure and is refilled first when oil
 * flows back in. With Q the net inflow (ports and moving boundaries), S the
 * cavitation fade of volume.c, beta the mixture's modulus, V_l = V - V_c:
 *
 *   dp/dt   = lambda beta Q / V_l,     dV_c/dt = -(1 - lambda) Q,
 *   lambda  = 1 - (1 - S((p_abs - p_vap) / dp_cav)) g,
 *   g       = sigma + (1 - sigma) S(V_c / V_band),  sigma = S(1/2 - Q / Q_band):
 *             1 drawing (Q < -Q_band/2), S(V_c / V_band) refilling (Q > Q_band/2),
 *
 * so V_l / beta dp/dt - dV_c/dt = Q exactly: the oil mass balance holds
 * whatever the split (tested: exp(p/beta) V_l - int exp(p/beta) Q_ports dt is
 * constant). */
#include <math.h>

#include "eha/eha_component.h"

double eha_mixture_modulus(double p, double beta, double air, double n, double p_atm, double p_vap);

#define Q_BAND 1e-6 /* m^3/s: the flow over which g passes from drawing to refilling */

enum { VOL, P0, BETA, DENSITY, AIR, POLY_N, P_ATM, P_VAP, P_CAV_TR, VBAND, NP };

static const eha_param_desc params[NP] = {
    {".volume", "m**3", 0.0, 0.0, 10.0, "volume of the node itself (lines, hoses), added to the chamber volumes connected"},
    {".initial_pressure", "Pa", 0.0, -1e5, 1e9, "initial pressure (gauge), unless a cylinder sets it from the force balance"},
    {"fluid.bulk_modulus", "Pa", 1.5e9, 1e6, 1e11, "liquid bulk modulus beta"},
    {"fluid.density", "kg/m**3", 870.0, 100.0, 2e4, "liquid density (specific gravity 0.87)"},
    {"fluid.air_fraction", "", 0.0, 0.0, 0.5, "entrained-air volume fraction of the mixture at atmospheric pressure; 0 = constant bulk modulus"},
    {"fluid.polytropic_index", "", 1.0, 1.0, 1.4, "polytropic index of the entrained air"},
    {"fluid.atmospheric_pressure", "Pa", 101325.0, 1e3, 1e6, "atmospheric pressure (absolute)"},
    {"fluid.vapour_pressure", "Pa", 2000.0, 1.0, 9e4, "vapour pressure (absolute); no chamber pressure falls below it"},
    {"fluid.cavitation_transition", "Pa", 5000.0, 10.0, 1e5, "pressure band above vapour pressure over which the fluid stiffness falls to zero"},
    {"fluid.cavity_band", "m**3", 1e-9, 1e-15, 1e-3, "cavity volume over which refilling oil passes from collapsing the cavity to compressing the liquid"},
};
static const eha_port_desc ports[] = {{"n", EHA_PORT_HYD, "the node"}};
static const eha_var_desc states[] = {
    {"p", "Pa", 1e5, "pressure, gauge"},
    {"cav", "m**3", 1e-6, "vapour cavity volume"}};
static const eha_var_desc quads[] = {
    {"vol_ref", "m**3", 1e-6, "int exp(p/beta) Q_in dt: oil delivered through the ports at reference density (constant-beta mass balance)"}};
static const eha_var_desc outputs[] = {
    {"p", "Pa", 1e5, "pressure, gauge"},
    {"vol_ref", "m**3", 1e-6, "oil delivered through the ports at reference density"},
    {"cav", "m**3", 1e-6, "vapour cavity volume"}};

typedef struct split { double s, ds, g, dg, dgq, lam, mu, bm, vl; } split;

/* lambda, its parts and derivatives (by p: ds; by V_c: dg; by Q: dgq) at (p, V_c, Q, V) */
static void share(const eha_inst *c, double p, double vc, double qnet, double vol, split *o)
{
    const double *q = c->p;
    double z = (p + q[P_ATM] - q[P_VAP]) * c->d[1], zc, zq, sg, h;
    o->bm = eha_mixture_modulus(p, q[BETA], q[AIR], q[POLY_N], q[P_ATM], q[P_VAP]);
    o->vl = vol - vc; /* V_c >= 0 but for rounding: no kink at 0 */
    if (z >= 1.0) { /* above the band: all liquid (S = 1, and 1 - S = 0 zeroes g's terms) */
        o->s = 1.0;
        o->mu = o->ds = o->dg = o->dgq = 0.0;
        o->g = 1.0;
        o->lam = 1.0;
        return;
    }
    zc = vc / q[VBAND];
    zq = 0.5 - qnet / Q_BAND;
    sg = eha_smoothstep(zq);
    h = eha_smoothstep(zc);
    o->s = eha_smoothstep(z);
    o->mu = eha_smoothstep(1.0 - z); /* 1 - S(z) without the cancellation near 1 */
    o->ds = eha_smoothstep_d(z) / q[P_CAV_TR];
    o->g = sg + (1.0 - sg) * h;
    o->dg = (1.0 - sg) * eha_smoothstep_d(zc) / q[VBAND];
    o->dgq = -eha_smoothstep_d(zq) / Q_BAND * (1.0 - h);
    o->dg *= eha_smoothstep(1.0 - z);  /* d lambda / dV_c = -(1 - S) dg */
    o->dgq *= eha_smoothstep(1.0 - z); /* d lambda / dQ = -(1 - S) dgq */
    o->mu *= o->g;                   /* 1 - lambda */
    o->lam = 1.0 - o->mu;
}

/* exp(x) for |x| < 1/64: volume.c's degree-7 Taylor polynomial (remainder x^8 /
 * 8! < 1e-19) evaluated by Estrin's scheme, whose three independent parts
 * halve the serial chain of Horner's (the same sum to an ulp) */
static double exp_small(double x)
{
    double x2, a, b, g;
    if (!(fabs(x) < 0.015625)) return exp(x);
    x2 = x * x;
    a = 1.0 / 2 + x * (1.0 / 6);
    b = 1.0 / 24 + x * (1.0 / 120);
    g = 1.0 / 720 + x * (1.0 / 5040);
    return (1.0 + x) + x2 * (a + x2 * (b + x2 * g));
}

/* derived: d[0] = 1 / beta, d[1] = 1 / the cavitation transition */
static int setup(eha_inst *c, int *bad)
{
    (void)bad;
    c->d[0] = 1.0 / c->p[BETA];
    c->d[1] = 1.0 / c->p[P_CAV_TR];
    return EHA_OK;
}

static int rates(const eha_inst *c, eha_eval *e, const double *y, double *dy)
{
    const double *q = c->p;
    int n = c->node[0];
    double p = y[c->s0], qnet = e->q[n] + e->qd[n], below = q[P_VAP] - (p + q[P_ATM]);
    split o;
    share(c, p, y[c->s0 + 1], qnet, q[VOL] + e->vol[n], &o);
    if (!(o.vl > 0.0)) return EHA_ERR_STATE;
    dy[c->s0] = o.lam * o.bm / o.vl * qnet + (below > 0.0 ? below / 1e-4 : 0.0);
    dy[c->s0 + 1] = -o.mu * qnet;
    dy[c->q0] = exp_small(p * c->d[0]) * e->q[n];
    return EHA_OK;
}

static void jacobian(const eha_inst *c, const eha_eval *e, const double *y, eha_jac *J)
{
    const double *q = c->p;
    int n = c->node[0], r = c->s0, k;
    double p = y[r], vc = y[r + 1], qnet = e->q[n] + e->qd[n], dbm = 0.0;
    double *rp = J->jac + r * J->ld, *rc = J->jac + (r + 1) * J->ld;
    double dlp, dlc, dlq, ap, ac;
    split o;
    share(c, p, vc, qnet, q[VOL] + e->vol[n], &o);
    if (q[AIR] > 0.0) { /* the entrained-air law by a forward difference of the scalar law */
        double h = 1.4901161193847656e-08 * (fabs(p) + 1e5);
        dbm = (eha_mixture_modulus(p + h, q[BETA], q[AIR], q[POLY_N], q[P_ATM], q[P_VAP]) - o.bm) / h;
    }
    dlp = o.ds * o.g;           /* d lambda / dp */
    dlc = -o.dg;                /* d lambda / dV_c */
    dlq = -o.dgq;               /* d lambda / dQ */
    ap = (o.lam + dlq * qnet) * o.bm / o.vl; /* d(dp/dt) / dQ */
    ac = -o.mu + dlq * qnet;                /* d(dV_c/dt) / dQ */
    for (k = 0; k < J->nd; ++k) {
        rp[k] += ap * J->dq[n][k] - o.lam * o.bm * qnet / (o.vl * o.vl) * J->dvol[n][k];
        rc[k] += ac * J->dq[n][k];
    }
    rp[r] += (dlp * o.bm + o.lam * dbm) * qnet / o.vl
           + (q[P_VAP] - (p + q[P_ATM]) > 0.0 ? -1.0 / 1e-4 : 0.0);
    rp[r + 1] += dlc * o.bm * qnet / o.vl + o.lam * o.bm * qnet / (o.vl * o.vl);
    rc[r] += dlp * qnet;
    rc[r + 1] += dlc * qnet;
}

static int init(const eha_inst *c, eha_eval *e, double *y, int pass)
{
    (void)e;
    if (pass == 0) {
        y[c->s0] = c->p[P0];
        y[c->s0 + 1] = 0.0;
    }
    return EHA_OK;
}

static int check(const eha_inst *c, const eha_eval *e, const double *y)
{
    double p = y[c->s0], pmin = c->p[P_VAP] - c->p[P_ATM] - 1e5;
    (void)e;
    if (p < pmin || fabs(p) > 1e10 || !(y[c->s0 + 1] < 10.0)) return EHA_ERR_STATE;
    return EHA_OK;
}

static void output(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *out)
{
    (void)e; (void)dy;
    out[0] = y[c->s0];
    out[1] = y[c->q0];
    out[2] = y[c->s0 + 1] > 0.0 ? y[c->s0 + 1] : 0.0;
}

static const eha_energy_desc energy[] = {
    {"compression", EHA_EN_STORED, 0, "int p (Q_in - dV/dt) dt: work compressing the oil and opening the vapour cavity"}};

const eha_comp_class eha_comp_cavity_volume = {
    .name = "cavity_volume",
    .doc = "hydraulic volume node with a vapour cavity: conserves the oil through cavitation",
    .params = params, .n_params = NP,
    .ports = ports, .n_ports = 1,
    .states = states, .n_states = 2,
    .quads = quads, .n_quads = 1,
    .outputs = outputs, .n_outputs = 3,
    .defines = 1,
    .potential = eha_potential_state, .setup = setup, .rates = rates, .init = init, .check = check,
    .output = output, .jacobian = jacobian,
    .energy = energy, .n_energy = 1, .power = eha_node_power,
};
