/* cylinder.c - single-rod cylinder: two chambers with dead volumes, internal
 * laminar leakage, viscous + Coulomb/Stribeck friction, end stops
 * (docs/model.md, "cylinder"). Port a is the cap side (chamber 1), b the rod
 * side (chamber 2); + x extends. The double-rod cylinder (double_rod.c)
 * shares the friction, end-stop and equilibrium code below. */
#include <math.h>

#include "eha/eha_component.h"
#include "cylinder.h"

const eha_param_desc eha_cylinder_param_table[EHA_CYL_NP] = {
    {".piston_diameter", "m", 0.020, 1e-4, 10.0, "piston (bore) diameter"},
    {".rod_diameter", "m", 0.010, 0.0, 10.0, "rod diameter (must be < piston diameter)"},
    {".stroke", "m", 0.100, 1e-4, 100.0, "stroke length L; position x in [0, L]"},
    {".dead_volume_cap", "m**3", 50e-6, 1e-9, 1.0, "cap-side (chamber 1) dead volume incl. line, at x = 0"},
    {".dead_volume_rod", "m**3", 50e-6, 1e-9, 1.0, "rod-side (chamber 2) dead volume incl. line, at x = L"},
    {".leakage_resistance", "Pa*s/m**3", 1e14, 1e6, 1e30, "internal (cross-piston) laminar leakage resistance R_i"},
    {".viscous_damping", "N*s/m", 1000.0, 0.0, 1e9, "viscous friction coefficient c"},
    {".coulomb_friction", "N", 0.0, 0.0, 1e7, "Coulomb friction force F_c"},
    {".static_friction", "N", 0.0, 0.0, 1e7, "static (breakaway) friction F_s; 0 = equal to F_c (no Stribeck peak)"},
    {".stribeck_velocity", "m/s", 0.01, 1e-6, 10.0, "Stribeck velocity v_s"},
    {".friction_smoothing_velocity", "m/s", 1e-3, 1e-7, 1.0, "velocity of the tanh regularisation of Coulomb friction"},
    {".end_stop_stiffness", "N/m", 1e8, 1.0, 1e12, "end-stop contact stiffness"},
    {".end_stop_damping", "N*s/m", 1e5, 0.0, 1e9, "end-stop contact damping (acts only while penetrating)"},
    {"initial.position", "m", 0.0, -1.0, 100.0, "initial piston position"},
    {"initial.equilibrium", "", 1.0, 0.0, 1.0, "1: initial pressures from static force balance with the load at t0; 0: use initial.p1/p2"},
};
static const eha_port_desc ports[] = {
    {"a", EHA_PORT_HYD, "cap-side chamber (1)"},
    {"b", EHA_PORT_HYD, "rod-side chamber (2)"},
    {"rod", EHA_PORT_MECH, "piston and rod"}};
static const eha_var_desc quads[] = {{"vol_leak", "m**3", 1e-6, "int Q_li dt: internal leakage a -> b"}};
static const eha_var_desc outputs[] = {
    {"v_a", "m**3", 1e-5, "cap-side chamber volume"},
    {"v_b", "m**3", 1e-5, "rod-side chamber volume"},
    {"q_leak", "m**3/s", 1e-6, "internal leakage a -> b"},
    {"vol_leak", "m**3", 1e-6, "int Q_li dt"}};

int eha_cylinder_setup(eha_inst *c, int *bad, int double_rod)
{
    const double *p = c->p;
    if (!(p[EHA_CYL_ROD_D] < p[EHA_CYL_PISTON_D])) { *bad = EHA_CYL_ROD_D; return EHA_ERR_PARAM; }
    if (!(p[EHA_CYL_X0] >= 0.0 && p[EHA_CYL_X0] <= p[EHA_CYL_STROKE])) { *bad = EHA_CYL_X0; return EHA_ERR_PARAM; }
    c->d[EHA_CYL_AP] = eha_area(p[EHA_CYL_PISTON_D]);
    c->d[EHA_CYL_AR] = c->d[EHA_CYL_AP] - eha_area(p[EHA_CYL_ROD_D]);
    if (double_rod) c->d[EHA_CYL_AP] = c->d[EHA_CYL_AR];
    /* positions at which a chamber volume would vanish */
    c->d[EHA_CYL_XMIN] = -p[EHA_CYL_DEAD_A] / c->d[EHA_CYL_AP];
    c->d[EHA_CYL_XMAX] = p[EHA_CYL_STROKE] + p[EHA_CYL_DEAD_B] / c->d[EHA_CYL_AR];
    return EHA_OK;
}

static int setup(eha_inst *c, int *bad) { return eha_cylinder_setup(c, bad, 0); }

/* regularised Coulomb/Stribeck friction force [N] at velocity v */
static inline double coulomb(const double *q, double v)
{
    double fc = q[EHA_CYL_COULOMB], fs = q[EHA_CYL_STATIC] > 0.0 ? q[EHA_CYL_STATIC] : fc;
    if (fc > 0.0 || fs > 0.0) {
        double vr = v / q[EHA_CYL_STRIBECK_V];
        return (fc + (fs - fc) * exp(-vr * vr)) * tanh(v / q[EHA_CYL_FR_VTH]);
    }
    return 0.0;
}

/* end stops: spring-damper force [N] (+ along + x) while penetrating, never pulling */
static inline double end_stop(const double *q, double x, double v)
{
    double fst = 0.0;
    if (x < 0.0) {
        fst = -q[EHA_CYL_STOP_K] * x - q[EHA_CYL_STOP_D] * v;
        if (fst < 0.0) fst = 0.0;
    } else if (x > q[EHA_CYL_STROKE]) {
        fst = -q[EHA_CYL_STOP_K] * (x - q[EHA_CYL_STROKE]) - q[EHA_CYL_STOP_D] * v;
        if (fst > 0.0) fst = 0.0;
    }
    return fst;
}

/* the end stops' penetration [m] (>= 0) */
static inline double penetration(const double *q, double x)
{
    return x < 0.0 ? -x : (x > q[EHA_CYL_STROKE] ? x - q[EHA_CYL_STROKE] : 0.0);
}

/* the energy ledger of both cylinders (docs/energy.md): leakage, friction by
 * mechanism, the end stops' damping and their spring */
const eha_energy_desc eha_cylinder_energy[EHA_CYL_NEN] = {
    {"leakage", EHA_EN_LOSS, 0, "internal leakage Q_li (p_a - p_b)"},
    {"viscous_friction", EHA_EN_LOSS, 0, "c v^2"},
    {"coulomb_friction", EHA_EN_LOSS, 0, "F_coulomb/Stribeck(v) v"},
    {"end_stop", EHA_EN_LOSS, 0, "end-stop damping: -F_stop v - d/dt (k delta^2 / 2)"},
    {"end_stop_spring", EHA_EN_STORED, 1, "k delta^2 / 2, delta the penetration"},
};

void eha_cylinder_power(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *pw)
{
    const double *q = c->p;
    int r = c->node[2];
    double x = e->x[r], v = e->v[r], d = penetration(q, x);
    (void)y;
    pw[0] = dy[c->q0] * (e->p[c->node[0]] - e->p[c->node[1]]);
    pw[1] = q[EHA_CYL_VISC] * e->visc_ratio * v * v;
    pw[2] = coulomb(q, v) * v;
    /* d/dt (k d^2 / 2) = k d dd/dt, dd/dt = -v below 0, v above the stroke */
    pw[3] = -end_stop(q, x, v) * v - q[EHA_CYL_STOP_K] * d * (x < 0.0 ? -v : v);
}

void eha_cylinder_stored(const eha_inst *c, const eha_eval *e, const double *y, double *en)
{
    double d = penetration(c->p, e->x[c->node[2]]);
    (void)y;
    en[4] = 0.5 * c->p[EHA_CYL_STOP_K] * d * d;
}

/* chambers, leakage, friction and end stops; a_a, a_b the effective areas */
int eha_cylinder_flows(const eha_inst *c, eha_eval *e, double *dy)
{
    const double *q = c->p;
    int a = c->node[0], b = c->node[1], r = c->node[2];
    double ap = c->d[EHA_CYL_AP], ar = c->d[EHA_CYL_AR];
    double x = e->x[r], v = e->v[r], pa = e->p[a], pb = e->p[b];
    double va = q[EHA_CYL_DEAD_A] + ap * x, vb = q[EHA_CYL_DEAD_B] + ar * (q[EHA_CYL_STROKE] - x);
    double qli, ffr, fst;
    if (!(va > 0.0) || !(vb > 0.0)) return EHA_ERR_STATE;
    e->vol[a] += va;
    e->vol[b] += vb;
    e->qd[a] -= ap * v;
    e->qd[b] += ar * v;
    qli = (pa - pb) / (q[EHA_CYL_LEAK_R] * e->visc_ratio); /* laminar: 1 / viscosity */
    e->q[a] -= qli;
    e->q[b] += qli;
    /* friction: viscous (with the oil's viscosity) + regularised Coulomb/Stribeck */
    ffr = q[EHA_CYL_VISC] * e->visc_ratio * v;
    if (q[EHA_CYL_COULOMB] > 0.0 || q[EHA_CYL_STATIC] > 0.0) ffr += coulomb(q, v);
    fst = end_stop(q, x, v);
    e->f[r] += ap * pa - ar * pb - ffr + fst;
    dy[c->q0] = qli;
    return EHA_OK;
}

static int flows(const eha_inst *c, eha_eval *e, const double *y, double *dy)
{
    (void)y;
    return eha_cylinder_flows(c, e, dy);
}

/* derivatives of the chamber volumes (x), the boundary flows (v), the
 * leakage (p_a, p_b) and the rod force (pressures, friction, end stops) */
void eha_cylinder_jacobian(const eha_inst *c, const eha_eval *e, const double *y, eha_jac *J)
{
    const double *q = c->p;
    int a = c->node[0], b = c->node[1], r = c->node[2];
    int ka = eha_jac_col(J, a), kb = eha_jac_col(J, b), kx = eha_jac_col(J, r);
    int kv = kx >= 0 && kx + 1 < J->nd ? kx + 1 : -1;
    double ap = c->d[EHA_CYL_AP], ar = c->d[EHA_CYL_AR], x = e->x[r], v = e->v[r];
    double gl = 1.0 / (q[EHA_CYL_LEAK_R] * e->visc_ratio), fc = q[EHA_CYL_COULOMB];
    double fs = q[EHA_CYL_STATIC] > 0.0 ? q[EHA_CYL_STATIC] : fc;
    double dfdx = 0.0, dfdv = -q[EHA_CYL_VISC] * e->visc_ratio;
    (void)y;
    if (fc > 0.0 || fs > 0.0) {
        double vs = q[EHA_CYL_STRIBECK_V], vth = q[EHA_CYL_FR_VTH], vr = v / vs;
        double ex = exp(-vr * vr), th = tanh(v / vth);
        dfdv -= (fs - fc) * ex * (-2.0 * vr / vs) * th + (fc + (fs - fc) * ex) * (1.0 - th * th) / vth;
    }
    if (x < 0.0) {
        if (-q[EHA_CYL_STOP_K] * x - q[EHA_CYL_STOP_D] * v > 0.0) {
            dfdx -= q[EHA_CYL_STOP_K];
            dfdv -= q[EHA_CYL_STOP_D];
        }
    } else if (x > q[EHA_CYL_STROKE]) {
        if (-q[EHA_CYL_STOP_K] * (x - q[EHA_CYL_STROKE]) - q[EHA_CYL_STOP_D] * v < 0.0) {
            dfdx -= q[EHA_CYL_STOP_K];
            dfdv -= q[EHA_CYL_STOP_D];
        }
    }
    if (kx >= 0) {
        J->dvol[a][kx] += ap;
        J->dvol[b][kx] -= ar;
        J->df[r][kx] += dfdx;
    }
    if (kv >= 0) {
        J->dq[a][kv] -= ap;
        J->dq[b][kv] += ar;
        J->df[r][kv] += dfdv;
    }
    if (ka >= 0) {
        J->dq[a][ka] -= gl;
        J->dq[b][ka] += gl;
        J->df[r][ka] += ap;
    }
    if (kb >= 0) {
        J->dq[a][kb] += gl;
        J->dq[b][kb] -= gl;
        J->df[r][kb] -= ar;
    }
}

/* static force balance A_a p_a - A_b p_b = F + c v: the loaded side carries
 * the force, the other sits at the circuit's low-pressure reference */
int eha_cylinder_init(const eha_inst *c, eha_eval *e, double *y, int pass)
{
    int a = c->node[0], b = c->node[1], r = c->node[2];
    double ap = c->d[EHA_CYL_AP], ar = c->d[EHA_CYL_AR], f, pt = e->p_ref, pa, pb;
    if (pass != 1 || c->p[EHA_CYL_EQUIL] <= 0.5) return EHA_OK;
    f = e->fl[r] + c->p[EHA_CYL_VISC] * e->v[r];
    pa = (f + ar * pt) / ap;
    if (pa >= pt) pb = pt;
    else { pa = pt; pb = (ap * pt - f) / ar; }
    if (e->node_state[a] >= 0) y[e->node_state[a]] = pa;
    if (e->node_state[b] >= 0) y[e->node_state[b]] = pb;
    return EHA_OK;
}

int eha_cylinder_check(const eha_inst *c, const eha_eval *e, const double *y)
{
    double x = e->x[c->node[2]];
    (void)y;
    return (x <= c->d[EHA_CYL_XMIN] || x >= c->d[EHA_CYL_XMAX]) ? EHA_ERR_STATE : EHA_OK;
}

void eha_cylinder_output(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *out)
{
    const double *q = c->p;
    double x = e->x[c->node[2]];
    out[0] = q[EHA_CYL_DEAD_A] + c->d[EHA_CYL_AP] * x;
    out[1] = q[EHA_CYL_DEAD_B] + c->d[EHA_CYL_AR] * (q[EHA_CYL_STROKE] - x);
    out[2] = dy[c->q0];
    out[3] = y[c->q0];
}

const eha_comp_class eha_comp_cylinder = {
    .name = "cylinder",
    .doc = "single-rod cylinder: chambers with dead volumes, leakage, friction, end stops",
    .params = eha_cylinder_param_table, .n_params = EHA_CYL_NP,
    .ports = ports, .n_ports = 3,
    .quads = quads, .n_quads = 1,
    .outputs = outputs, .n_outputs = 4,
    .setup = setup, .flows = flows, .init = eha_cylinder_init, .check = eha_cylinder_check,
    .output = eha_cylinder_output, .jacobian = eha_cylinder_jacobian,
    .energy = eha_cylinder_energy, .n_energy = EHA_CYL_NEN,
    .power = eha_cylinder_power, .stored = eha_cylinder_stored,
};
