/* motor.c - electric servo drive on a rotational shaft: a PMSM / BLDC motor in
 * its DC-equivalent form (torque constant k_t = back-EMF constant k_e in SI,
 * winding resistance R, optional inductance L) with the drive's own PI speed
 * loop (anti-windup by back-calculation), a current limit and a DC-bus voltage
 * that bounds the current through the back-EMF (docs/model.md, "motor").
 *
 *   J dw/dt = k_t i - b w - tau_c tanh(w / w_s) + T_shaft
 *   i_ref   = K_p (w_c - w) + K_i z,   dz/dt = (w_c - w) + (i - i_ref) / K_p
 *   L = 0:  i = clamp(clamp(i_ref, +-I_max), (-V - k_e w) / R, (V - k_e w) / R)
 *   L > 0:  L di/dt = v - R i - k_e w,  v = clamp(k_e w + R i + L w_i (i_r - i), +-V)
 *
 * T_shaft is the sum of the torques the other components on the shaft node
 * put on it (a pump's is minus its load torque). Gains from the speed-loop
 * bandwidth: K_p = 2 J_t w_p / k_t, K_i = J_t w_p^2 / k_t, a double closed-loop
 * pole at w_p = w_bw / sqrt(3 + sqrt(10)), which puts the -3 dB bandwidth of
 * w / w_c at w_bw when the inertia it turns is the tuning inertia J_t. */
#include <math.h>

#include "eha/eha_component.h"

enum { KT, RES, IND, INERTIA, BV, BC, WS, IMAX, VBUS, WBW, JTUNE, WCUR, UMAX, NP };

static const eha_param_desc params[NP] = {
    {".torque_constant", "N*m/A", 1.07, 1e-4, 1e3, "torque constant k_t (= back-EMF constant k_e in V s/rad), DC-equivalent"},
    {".resistance", "ohm", 0.739, 1e-4, 1e3, "winding resistance R, DC-equivalent (copper loss R i^2)"},
    {".inductance", "H", 0.0, 0.0, 10.0, "winding inductance L; 0 = current follows its reference at once (within the limits)"},
    {".inertia", "kg*m**2", 1.26e-3, 1e-7, 1e3, "shaft inertia J: rotor, coupling and pump together"},
    {".viscous_friction", "N*m*s/rad", 2e-4, 0.0, 1e3, "viscous shaft friction coefficient b (motor bearings)"},
    {".coulomb_friction", "N*m", 0.05, 0.0, 1e4, "Coulomb shaft friction torque tau_c (bearings, seal)"},
    {".friction_smoothing_speed", "rad/s", 0.5, 1e-4, 1e3, "speed of the tanh regularisation of the Coulomb friction"},
    {".current_limit", "A", 35.3, 1e-3, 1e5, "the drive's current limit I_max (peak)"},
    {".bus_voltage", "V", 560.0, 1.0, 1e5, "DC-bus voltage V: |R i + k_e w| <= V bounds the speed"},
    {".speed_bandwidth", "rad/s", 314.15926535897933, 1e-2, 1e5, "-3 dB bandwidth of the drive's speed loop (omega / command, unloaded, within the limits)"},
    {".tuning_inertia", "kg*m**2", 0.0, 0.0, 1e3, "inertia the speed loop's gains are tuned for (the shaft's plus the load's as the drive sees it); 0 = the shaft inertia"},
    {".current_bandwidth", "rad/s", 6283.185307179586, 1.0, 1e7, "current-loop bandwidth (only with an inductance)"},
    {".max_speed", "rad/s", 104.71975511965977, 1e-3, 1e5, "speed command limit (1000 rpm, the paper's pump)"},
};
static const eha_port_desc ports[] = {
    {"in", EHA_PORT_SIG, "speed command [rad/s]"},
    {"shaft", EHA_PORT_ROT, "the shaft it drives (speed, torque)"}};
static const eha_var_desc states[] = {
    {"omega", "rad/s", 10.0, "shaft speed"},
    {"z", "rad", 1.0, "speed-loop integral of the speed error"},
    {"i", "A", 1.0, "winding current (with an inductance)"}};
static const eha_var_desc quads[] = {
    {"e_el", "J", 10.0, "int p_el dt: electrical energy taken from the bus"},
    {"e_regen", "J", 10.0, "int max(-p_el, 0) dt: energy returned to the bus"}};
static const eha_var_desc outputs[] = {
    {"omega", "rad/s", 10.0, "shaft speed"},
    {"tau", "N*m", 1.0, "motor torque k_t i"},
    {"i", "A", 1.0, "winding current"},
    {"p_el", "W", 100.0, "electrical power from the bus, k_e w i + R i^2 (+ L i di/dt); negative when regenerating"},
    {"e_el", "J", 10.0, "electrical energy taken from the bus"},
    {"e_regen", "J", 10.0, "energy returned to the bus"},
    {"i_lim", "", 1.0, "1 while the current limit holds the current, else 0"},
    {"v_lim", "", 1.0, "1 while the bus voltage holds the current, else 0"}};

/* derived: d[0] K_p, d[1] K_i; the reciprocals the rates multiply by: d[2]
 * 1 / J, d[3] 1 / w_s, d[4] 1 / R, d[5] 1 / K_p */
static int setup(eha_inst *c, int *bad)
{
    double wp = c->p[WBW] / sqrt(3.0 + sqrt(10.0));
    double jt = c->p[JTUNE] > 0.0 ? c->p[JTUNE] : c->p[INERTIA];
    (void)bad;
    c->d[0] = 2.0 * jt * wp / c->p[KT];
    c->d[1] = jt * wp * wp / c->p[KT];
    c->d[2] = 1.0 / c->p[INERTIA];
    c->d[3] = 1.0 / c->p[WS];
    c->d[4] = 1.0 / c->p[RES];
    c->d[5] = 1.0 / c->d[0];
    c->active = c->p[IND] > 0.0 ? 3 : 2;
    return EHA_OK;
}

static double clamp(double x, double lo, double hi) { return x > hi ? hi : (x < lo ? lo : x); }

/* the drive at (w, z, i, command): what rates and the Jacobian share */
typedef struct drive {
    double wc, e, iref, isat, i, v, vcmd;
    int ilim, vlim; /* 1: upper, -1: lower, 0: free */
} drive;

static void evaluate(const eha_inst *c, double u, const double *y, drive *d)
{
    const double *p = c->p;
    double w = y[c->s0];
    d->wc = clamp(u, -p[UMAX], p[UMAX]);
    d->e = d->wc - w;
    d->iref = c->d[0] * d->e + c->d[1] * y[c->s0 + 1];
    d->ilim = d->iref > p[IMAX] ? 1 : (d->iref < -p[IMAX] ? -1 : 0);
    d->isat = clamp(d->iref, -p[IMAX], p[IMAX]);
    if (c->active == 3) {
        double i = y[c->s0 + 2];
        d->i = i;
        d->vcmd = p[KT] * w + p[RES] * i + p[IND] * p[WCUR] * (d->isat - i);
        d->vlim = d->vcmd > p[VBUS] ? 1 : (d->vcmd < -p[VBUS] ? -1 : 0);
        d->v = clamp(d->vcmd, -p[VBUS], p[VBUS]);
    } else {
        double hi = (p[VBUS] - p[KT] * w) * c->d[4], lo = (-p[VBUS] - p[KT] * w) * c->d[4];
        d->vlim = d->isat > hi ? 1 : (d->isat < lo ? -1 : 0);
        d->i = d->vlim > 0 ? hi : (d->vlim < 0 ? lo : d->isat);
        d->v = p[RES] * d->i + p[KT] * w;
        d->vcmd = d->v;
    }
}

static void potential(const eha_inst *c, eha_eval *e, const double *y)
{
    e->x[c->node[1]] = 0.0;
    e->v[c->node[1]] = y[c->s0];
}

static int rates(const eha_inst *c, eha_eval *e, const double *y, double *dy)
{
    const double *p = c->p;
    double w = y[c->s0], pel, *scr = e->scr[c->idx];
    drive d;
    evaluate(c, e->s[c->node[0]], y, &d);
    dy[c->s0] = (p[KT] * d.i - p[BV] * w - p[BC] * eha_tanh(w * c->d[3]) + e->f[c->node[1]]) * c->d[2];
    if (c->active == 3) {
        double di = (d.v - p[RES] * d.i - p[KT] * w) / p[IND];
        dy[c->s0 + 1] = d.e + (d.isat - d.iref) / c->d[0] + (d.v - d.vcmd) / (p[IND] * p[WCUR] * c->d[0]);
        dy[c->s0 + 2] = di;
        pel = d.v * d.i;
    } else {
        dy[c->s0 + 1] = d.e + (d.i - d.iref) * c->d[5];
        dy[c->s0 + 2] = 0.0;
        pel = d.v * d.i;
    }
    dy[c->q0] = pel;
    dy[c->q0 + 1] = pel < 0.0 ? -pel : 0.0;
    scr[0] = d.i;
    scr[1] = pel;
    scr[2] = d.ilim != 0 ? 1.0 : 0.0;
    scr[3] = d.vlim != 0 ? 1.0 : 0.0;
    return EHA_OK;
}

/* its rows: d(dw/dt), d(dz/dt) (and d(di/dt)) over the active columns; the
 * shaft torque's derivatives come from the components on the shaft (J->df) */
static void jacobian(const eha_inst *c, const eha_eval *e, const double *y, eha_jac *J)
{
    const double *p = c->p;
    int r = c->s0, n = c->node[1], k;
    double w = y[r], th = eha_tanh(w / p[WS]), kp = c->d[0], ki = c->d[1];
    /* d iref / d(w, z); d isat likewise when inside the current limit */
    double drw = -kp, drz = ki, dsw, dsz;
    drive d;
    evaluate(c, e->s[c->node[0]], y, &d);
    dsw = d.ilim ? 0.0 : drw;
    dsz = d.ilim ? 0.0 : drz;
    for (k = 0; k < J->nd; ++k) J->jac[r * J->ld + k] += J->df[n][k] / p[INERTIA];
    eha_jac_add(J, r, r, (-p[BV] - p[BC] * (1.0 - th * th) / p[WS]) / p[INERTIA]);
    if (c->active == 3) {
        double g = p[IND] * p[WCUR], a = p[IND] * p[WCUR] * kp;
        /* v = vcmd inside the bus voltage, else constant */
        double dvw = d.vlim ? 0.0 : p[KT] + g * dsw, dvz = d.vlim ? 0.0 : g * dsz;
        double dvi = d.vlim ? 0.0 : p[RES] - g;
        double dcw = p[KT] + g * dsw, dcz = g * dsz, dci = p[RES] - g; /* d vcmd */
        eha_jac_add(J, r, r + 2, p[KT] / p[INERTIA]);
        eha_jac_add(J, r + 1, r, -1.0 + (dsw - drw) / kp + (dvw - dcw) / a);
        eha_jac_add(J, r + 1, r + 1, (dsz - drz) / kp + (dvz - dcz) / a);
        eha_jac_add(J, r + 1, r + 2, (dvi - dci) / a);
        eha_jac_add(J, r + 2, r, (dvw - p[KT]) / p[IND]);
        eha_jac_add(J, r + 2, r + 1, dvz / p[IND]);
        eha_jac_add(J, r + 2, r + 2, (dvi - p[RES]) / p[IND]);
    } else {
        double diw = d.vlim ? -p[KT] / p[RES] : dsw, diz = d.vlim ? 0.0 : dsz;
        eha_jac_add(J, r, r, p[KT] * diw / p[INERTIA]);
        eha_jac_add(J, r, r + 1, p[KT] * diz / p[INERTIA]);
        eha_jac_add(J, r + 1, r, -1.0 + (diw - drw) / kp);
        eha_jac_add(J, r + 1, r + 1, (diz - drz) / kp);
    }
}

/* at rest; pass 3 (the shaft's load at rest known, eha_model_initial_state):
 * the current and the integral that hold it */
static int init(const eha_inst *c, eha_eval *e, double *y, int pass)
{
    if (pass == 0) {
        y[c->s0] = y[c->s0 + 1] = y[c->s0 + 2] = 0.0;
    } else if (pass == 3) {
        double i0 = clamp((e->fl[c->node[1]] + 0.0) / c->p[KT], -c->p[IMAX], c->p[IMAX]);
        y[c->s0 + 1] = i0 / c->d[1];
        if (c->active == 3) y[c->s0 + 2] = i0;
    }
    return EHA_OK;
}

static int check(const eha_inst *c, const eha_eval *e, const double *y)
{
    (void)e;
    return fabs(y[c->s0]) > 1e5 ? EHA_ERR_STATE : EHA_OK;
}

static void output(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *out)
{
    const double *scr = e->scr[c->idx];
    (void)dy;
    out[0] = y[c->s0];
    out[1] = c->p[KT] * scr[0];
    out[2] = scr[0];
    out[3] = scr[1];
    out[4] = y[c->q0];
    out[5] = y[c->q0 + 1];
    out[6] = scr[2];
    out[7] = scr[3];
}

/* the energy ledger (docs/energy.md): v i from the bus = R i^2 + d(L i^2 / 2)
 * + d(J w^2 / 2) + b w^2 + tau_c tanh(w / w_s) w + the power into the shaft's
 * other components, which they count as their input (so the motor's shaft
 * entry is its negative: the bus is the circuit's one input) */
static const eha_energy_desc energy[] = {
    {"electrical", EHA_EN_INPUT, 0, "v i: power from the DC bus (negative while regenerating)"},
    {"shaft", EHA_EN_INPUT, 0, "T_shaft w: minus the power the shaft's other components take (they count it)"},
    {"joule", EHA_EN_LOSS, 0, "R i^2: copper loss"},
    {"viscous_friction", EHA_EN_LOSS, 0, "b w^2: bearings"},
    {"coulomb_friction", EHA_EN_LOSS, 0, "tau_c tanh(w / w_s) w"},
    {"kinetic", EHA_EN_STORED, 1, "J w^2 / 2"},
    {"inductance", EHA_EN_STORED, 1, "L i^2 / 2"}};

static void power(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *pw)
{
    const double *p = c->p;
    double w = y[c->s0];
    drive d;
    (void)dy;
    evaluate(c, e->s[c->node[0]], y, &d);
    pw[0] = d.v * d.i;
    pw[1] = e->f[c->node[1]] * w;
    pw[2] = p[RES] * d.i * d.i;
    pw[3] = p[BV] * w * w;
    pw[4] = p[BC] * eha_tanh(w / p[WS]) * w;
}

static void stored(const eha_inst *c, const eha_eval *e, const double *y, double *en)
{
    double w = y[c->s0], i = c->active == 3 ? y[c->s0 + 2] : 0.0;
    (void)e;
    en[5] = 0.5 * c->p[INERTIA] * w * w;
    en[6] = 0.5 * c->p[IND] * i * i;
}

const eha_comp_class eha_comp_motor = {
    .name = "motor",
    .doc = "servo motor and drive (DC-equivalent PMSM, PI speed loop, current and voltage limits) on a shaft",
    .params = params, .n_params = NP,
    .ports = ports, .n_ports = 2,
    .states = states, .n_states = 3,
    .quads = quads, .n_quads = 2,
    .outputs = outputs, .n_outputs = 8,
    .defines = 2, .states_last = 1,
    .setup = setup, .potential = potential, .rates = rates, .init = init, .check = check,
    .output = output, .jacobian = jacobian,
    .energy = energy, .n_energy = 7, .at_port = 1u << 1 /* shaft */, .power = power, .stored = stored,
};
