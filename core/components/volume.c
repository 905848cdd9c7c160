/* volume.c - hydraulic volume node: the pressure of a node, from the mass
 * balance of the oil in its volume (its own plus the chambers connected),
 * with entrained air and the cavitation floor (docs/model.md, "volume"). */
#include <math.h>

#include "eha/eha_component.h"

enum { VOL, P0, BETA, DENSITY, AIR, POLY_N, P_ATM, P_VAP, P_CAV_TR, NP };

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
};
static const eha_port_desc ports[] = {{"n", EHA_PORT_HYD, "the node"}};
static const eha_var_desc states[] = {{"p", "Pa", 1e5, "pressure, gauge"}};
static const eha_var_desc quads[] = {
    {"vol_ref", "m**3", 1e-6, "int exp(p/beta) Q_in dt: oil delivered through the ports at reference density (constant-beta mass balance)"}};
static const eha_var_desc outputs[] = {
    {"p", "Pa", 1e5, "pressure, gauge"},
    {"vol_ref", "m**3", 1e-6, "oil delivered through the ports at reference density"}};

static inline double bulk_modulus(double p, double beta, double air, double n, double p_atm,
                                   double p_vap, double cav_tr)
{
    double pa = p + p_atm; /* absolute pressure */
    if (air > 0.0) {
        double pc = pa > p_vap ? pa : p_vap;
        /* gas-to-liquid volume ratio alpha / (1 - alpha) at atmospheric
         * pressure, compressed polytropically */
        double r = air / (1.0 - air) * pow(p_atm / pc, 1.0 / n);
        beta = beta * (1.0 + r) / (1.0 + r * beta / (n * pc));
    }
    /* cavitation: the stiffness falls to zero at the vapour pressure */
    return beta * eha_smoothstep((pa - p_vap) / cav_tr);
}

double eha_bulk_modulus(double p, double beta, double air, double n, double p_atm, double p_vap,
                        double cav_tr)
{
    return bulk_modulus(p, beta, air, n, p_atm, p_vap, cav_tr);
}

/* dp/dt = beta_eff / V (Q_in + Q_boundary). In the cavitating band a vapour
 * cavity forms while oil is drawn out (dp/dt -> 0 at the vapour pressure) and
 * collapses while it is refilled: refilling uses at least 1e-3 of the liquid
 * stiffness. A pressure below the vapour pressure (a numerical overshoot) is
 * pulled back with a 0.1 ms time constant. */

/* exp(x) for the mass-balance quadrature, x = p / beta: |x| is below 1/64 for
 * any pressure under ~200 bar, where a degree-7 Taylor polynomial is exact to
 * a few ulp (remainder x^8 / 8! < 1e-19) at a fifth of the cost of exp(); one
 * call per volume node and rhs was a few % of a run */
static double exp_small(double x)
{
    if (!(fabs(x) < 0.015625)) return exp(x);
    return 1.0 + x * (1.0 + x * (1.0 / 2 + x * (1.0 / 6 + x * (1.0 / 24 + x * (1.0 / 120
           + x * (1.0 / 720 + x * (1.0 / 5040)))))));
}

static int rates(const eha_inst *c, eha_eval *e, const double *y, double *dy)
{
    const double *q = c->p;
    int n = c->node[0];
    double p = y[c->s0], vol = q[VOL] + e->vol[n], qnet = e->q[n] + e->qd[n];
    double beta = q[BETA] * e->beta_ratio; /* the oil's temperature (1: isothermal) */
    double b = bulk_modulus(p, beta, q[AIR], q[POLY_N], q[P_ATM], q[P_VAP], q[P_CAV_TR]);
    double below = q[P_VAP] - (p + q[P_ATM]);
    if (!(vol > 0.0)) return EHA_ERR_STATE;
    if (qnet > 0.0 && b < 1e-3 * beta) b = 1e-3 * beta;
    dy[c->s0] = b / vol * qnet + (below > 0.0 ? below / 1e-4 : 0.0);
    dy[c->q0] = exp_small(p / q[BETA]) * e->q[n];
    return EHA_OK;
}

/* d/dy of dp/dt = b(p) / V Q + relax(p), V = V_node + chamber volumes, Q the
 * net inflow (both through the node sums' derivatives): b / V dQ - b Q / V^2
 * dV, and on its own column b'(p) Q / V (b clamped: 0) and the relaxation's
 * -1 / 0.1 ms below the vapour pressure */
static void jacobian(const eha_inst *c, const eha_eval *e, const double *y, eha_jac *J)
{
    const double *q = c->p;
    int n = c->node[0], r = c->s0, k;
    double p = y[r], vol = q[VOL] + e->vol[n], qnet = e->q[n] + e->qd[n];
    double beta = q[BETA] * e->beta_ratio;
    double b = bulk_modulus(p, beta, q[AIR], q[POLY_N], q[P_ATM], q[P_VAP], q[P_CAV_TR]), db;
    double *row = J->jac + r * J->ld;
    if (qnet > 0.0 && b < 1e-3 * beta) {
        b = 1e-3 * beta;
        db = 0.0;
    } else if (q[AIR] > 0.0) {
        /* the entrained-air law by a forward difference of the scalar law */
        double h = 1.4901161193847656e-08 * (fabs(p) + 1e5);
        db = (bulk_modulus(p + h, beta, q[AIR], q[POLY_N], q[P_ATM], q[P_VAP], q[P_CAV_TR]) - b) / h;
    } else {
        double z = (p + q[P_ATM] - q[P_VAP]) / q[P_CAV_TR];
        db = beta * eha_smoothstep_d(z) / q[P_CAV_TR];
    }
    for (k = 0; k < J->nd; ++k) row[k] += b / vol * J->dq[n][k] - b * qnet / (vol * vol) * J->dvol[n][k];
    row[r] += db / vol * qnet + (q[P_VAP] - (p + q[P_ATM]) > 0.0 ? -1.0 / 1e-4 : 0.0);
}

static int init(const eha_inst *c, eha_eval *e, double *y, int pass)
{
    (void)e;
    if (pass == 0) y[c->s0] = c->p[P0];
    return EHA_OK;
}

static int check(const eha_inst *c, const eha_eval *e, const double *y)
{
    double p = y[c->s0], pmin = c->p[P_VAP] - c->p[P_ATM] - 1e5;
    (void)e;
    if (p < pmin || fabs(p) > 1e10) return EHA_ERR_STATE;
    return EHA_OK;
}

static void output(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *out)
{
    (void)e; (void)dy;
    out[0] = y[c->s0];
    out[1] = y[c->q0];
}

static const eha_energy_desc energy[] = {
    {"compression", EHA_EN_STORED, 0, "int p (Q_in - dV/dt) dt: work compressing the oil (V p^2 / (2 beta) at a fixed volume and constant beta)"}};

const eha_comp_class eha_comp_volume = {
    .name = "volume",
    .doc = "hydraulic volume node: pressure state of a line or chamber node",
    .params = params, .n_params = NP,
    .ports = ports, .n_ports = 1,
    .states = states, .n_states = 1,
    .quads = quads, .n_quads = 1,
    .outputs = outputs, .n_outputs = 2,
    .defines = 1,
    .potential = eha_potential_state, .rates = rates, .init = init, .check = check,
    .output = output, .jacobian = jacobian,
    .energy = energy, .n_energy = 1, .power = eha_node_power,
};

/* the mixture's bulk modulus without the cavitation fade (cavity_volume.c) */
double eha_mixture_modulus(double p, double beta, double air, double n, double p_atm, double p_vap)
{
    double pa = p + p_atm;
    if (air > 0.0) {
        double pc = pa > p_vap ? pa : p_vap;
        double r = air / (1.0 - air) * pow(p_atm / pc, 1.0 / n);
        beta = beta * (1.0 + r) / (1.0 + r * beta / (n * pc));
    }
    return beta;
}
