/* accumulator.c - gas-charged accumulator with no port restriction: the oil
 * pressure p of its node is the gas pressure, p_abs V_g^n = p0_abs V0^n
 * (polytropic, pre-charge p0 at gas volume V0). Its oil volume V0 - V_g gives
 * the node a capacitance; the oil held V_oil = S((p - p0)/band) (V0 - V_g)
 * fades in over a small band above the pre-charge (below it the accumulator
 * is empty) and the capacitance is its exact derivative, so the oil is
 * conserved through the band; its port's own oil volume keeps the node stiff
 * when empty (docs/model.md, "accumulator" [A1]). */
#include <math.h>

#include "eha/eha_component.h"

enum { V0, P0, N, PINIT, VPORT, BAND, RMAX, BETA, P_ATM, NP };

static const eha_param_desc params[NP] = {
    {".volume", "m**3", 1e-4, 1e-7, 1.0, "gas volume at the pre-charge pressure (the accumulator's size)"},
    {".precharge_pressure", "Pa", 5e5, 0.0, 1e8, "gas pre-charge pressure, gauge"},
    {".polytropic_index", "", 1.4, 1.0, 1.4, "polytropic index n of the gas (1 isothermal, 1.4 adiabatic)"},
    {".initial_pressure", "Pa", 10e5, -9e4, 1e8, "oil pressure at t0, gauge (the cylinder lines start from it plus what the load needs)"},
    {".port_volume", "m**3", 1e-5, 1e-9, 1.0, "oil volume of its port and line (stiff once the accumulator is empty)"},
    {".transition_pressure", "Pa", 0.2e5, 1.0, 1e7, "band above the pre-charge over which the gas capacitance fades in"},
    {".max_pressure_ratio", "", 4.0, 1.01, 100.0, "largest gas pressure over pre-charge (absolute) it is rated for: above it the run warns it is full (bladder accumulators: 4)"},
    {"fluid.bulk_modulus", "Pa", 1.5e9, 1e6, 1e11, "liquid bulk modulus beta"},
    {"fluid.atmospheric_pressure", "Pa", 101325.0, 1e3, 1e6, "atmospheric pressure (absolute)"},
};
static const eha_port_desc ports[] = {{"n", EHA_PORT_HYD, "its oil port"}};
static const eha_var_desc states[] = {{"p", "Pa", 1e5, "oil (and gas) pressure, gauge"}};
static const eha_var_desc quads[] = {{"vol_in", "m**3", 1e-6, "int Q dt: oil that entered through the port"}};
static const eha_var_desc outputs[] = {
    {"p", "Pa", 1e5, "oil pressure, gauge"},
    {"v_oil", "m**3", 1e-6, "oil volume held by the gas, S((p - p0)/band) (V0 - V_g) (0 below the pre-charge)"},
    {"vol_in", "m**3", 1e-6, "oil that entered through the port"},
    {"empty", "", 1.0, "1 while it holds no oil (pressure at or below the pre-charge), else 0"},
    {"full", "", 1.0, "1 while its gas is compressed beyond its rated pressure ratio, else 0"}};

static double gas_volume(const eha_inst *c, double p)
{
    double pa = p + c->p[P_ATM], p0 = c->p[P0] + c->p[P_ATM];
    return pa > p0 ? c->p[V0] * pow(p0 / pa, 1.0 / c->p[N]) : c->p[V0];
}

static int setup(eha_inst *c, int *bad)
{
    if (!(c->p[PINIT] + c->p[P_ATM] > 0.0)) { *bad = PINIT; return EHA_ERR_PARAM; }
    return EHA_OK;
}


/* the oil it holds, S(z) (V0 - V_g(p)), z = (p - p0) / band [m^3] */
static double oil_held(const eha_inst *c, double p)
{
    return eha_smoothstep((p - c->p[P0]) / c->p[BAND]) * (c->p[V0] - gas_volume(c, p));
}

/* the node's capacitance dV/dp [m^3/Pa] at pressure p with chamber volume vol on it:
 * the port's and the chambers' compressibility and d(oil held)/dp */
static double capacitance(const eha_inst *c, double p, double vol)
{
    double pa = p + c->p[P_ATM], z = (p - c->p[P0]) / c->p[BAND], vg = gas_volume(c, p);
    double cap = c->p[VPORT] / c->p[BETA];
    if (pa > 0.0)
        cap += eha_smoothstep(z) * vg / (c->p[N] * pa) + eha_smoothstep_d(z) / c->p[BAND] * (c->p[V0] - vg);
    if (vol > 0.0) cap += vol / c->p[BETA]; /* chambers on the same node */
    return cap;
}

static int rates(const eha_inst *c, eha_eval *e, const double *y, double *dy)
{
    int n = c->node[0];
    dy[c->s0] = (e->q[n] + e->qd[n]) / capacitance(c, y[c->s0], e->vol[n]);
    dy[c->q0] = e->q[n];
    return EHA_OK;
}

/* d/dy of Q / C(p, V): dQ / C - Q / C^2 dC, dC = dV / beta (chambers) and, on
 * its own column, dC/dp by a forward difference of the scalar law */
static void jacobian(const eha_inst *c, const eha_eval *e, const double *y, eha_jac *J)
{
    int n = c->node[0], r = c->s0, k;
    double p = y[r], qn = e->q[n] + e->qd[n], cap = capacitance(c, p, e->vol[n]);
    double h = 1.4901161193847656e-08 * (fabs(p) + 1e5);
    double dcap = (capacitance(c, p + h, e->vol[n]) - cap) / h;
    double *row = J->jac + r * J->ld;
    for (k = 0; k < J->nd; ++k)
        row[k] += J->dq[n][k] / cap - (e->vol[n] > 0.0 ? qn / (cap * cap) * J->dvol[n][k] / c->p[BETA] : 0.0);
    row[r] -= qn / (cap * cap) * dcap;
}

static int init(const eha_inst *c, eha_eval *e, double *y, int pass)
{
    if (pass == 0) {
        y[c->s0] = c->p[PINIT];
        e->p_ref = c->p[PINIT];
    }
    return EHA_OK;
}

static int check(const eha_inst *c, const eha_eval *e, const double *y)
{
    (void)e;
    return (y[c->s0] + c->p[P_ATM] <= 0.0 || fabs(y[c->s0]) > 1e10) ? EHA_ERR_STATE : EHA_OK;
}

static void output(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *out)
{
    (void)e; (void)dy;
    out[0] = y[c->s0];
    out[1] = oil_held(c, y[c->s0]);
    out[2] = y[c->q0];
    out[3] = y[c->s0] <= c->p[P0] ? 1.0 : 0.0;
    out[4] = y[c->s0] + c->p[P_ATM] > c->p[RMAX] * (c->p[P0] + c->p[P_ATM]) ? 1.0 : 0.0;
}

static const eha_energy_desc energy[] = {
    {"gas", EHA_EN_STORED, 0, "int p Q_in dt: oil pushed into it against its pressure (gas compression and its port's oil)"}};

const eha_comp_class eha_comp_accumulator = {
    .name = "accumulator",
    .doc = "gas-charged accumulator (polytropic gas, pre-charge), the circuit's low-pressure reference",
    .params = params, .n_params = NP,
    .ports = ports, .n_ports = 1,
    .states = states, .n_states = 1,
    .quads = quads, .n_quads = 1,
    .outputs = outputs, .n_outputs = 5,
    .defines = 1, .is_reference = 1,
    .setup = setup, .potential = eha_potential_state, .rates = rates, .init = init, .check = check,
    .output = output, .jacobian = jacobian,
    .energy = energy, .n_energy = 1, .power = eha_node_power,
};
