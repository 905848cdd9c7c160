/* servo.c - servo motor speed loop: ideal, first or second order, with a
 * speed limit on the command (docs/model.md, "servo"). */
#include "eha/eha_component.h"

enum { UMAX, TAU, WN, ZETA, NP };

static const eha_param_desc params[NP] = {
    {".max_speed", "rad/s", 104.71975511965977, 1e-3, 1e5, "servo speed limit (1000 rpm)"},
    {".time_constant", "s", 0.0, 0.0, 10.0, "first-order speed lag; 0 = ideal servo (omega = u)"},
    {".natural_frequency", "rad/s", 0.0, 0.0, 1e6, "second-order speed loop natural frequency; 0 = off"},
    {".damping_ratio", "", 0.7, 0.01, 10.0, "second-order speed loop damping ratio"},
};
static const eha_port_desc ports[] = {
    {"in", EHA_PORT_SIG, "speed command [rad/s]"},
    {"out", EHA_PORT_SIG, "shaft speed [rad/s]"}};
static const eha_var_desc states[] = {
    {"omega", "rad/s", 1.0, "shaft speed (first/second-order servo)"},
    {"omega_dot", "rad/s**2", 100.0, "shaft acceleration (second-order servo)"}};
static const eha_var_desc outputs[] = {{"omega", "rad/s", 1.0, "shaft speed"}};

static int setup(eha_inst *c, int *bad)
{
    (void)bad;
    c->active = c->p[WN] > 0.0 ? 2 : (c->p[TAU] > 0.0 ? 1 : 0);
    return EHA_OK;
}

static double sat(const eha_inst *c, double u)
{
    double m = c->p[UMAX];
    return u > m ? m : (u < -m ? -m : u);
}

static void potential(const eha_inst *c, eha_eval *e, const double *y)
{
    e->s[c->node[1]] = c->active ? y[c->s0] : sat(c, e->s[c->node[0]]);
}

static int flows(const eha_inst *c, eha_eval *e, const double *y, double *dy)
{
    double uc = sat(c, e->s[c->node[0]]), w = y[c->s0];
    if (c->active == 2) {
        double wn = c->p[WN], wd = y[c->s0 + 1];
        dy[c->s0] = wd;
        dy[c->s0 + 1] = wn * wn * (uc - w) - 2.0 * c->p[ZETA] * wn * wd;
    } else {
        dy[c->s0] = c->active ? (uc - w) / c->p[TAU] : 0.0;
        dy[c->s0 + 1] = 0.0;
    }
    return EHA_OK;
}

/* its own rows: the speed loop is linear in (omega, omega_dot) */
static void jacobian(const eha_inst *c, const eha_eval *e, const double *y, eha_jac *J)
{
    int r = c->s0;
    (void)e; (void)y;
    if (c->active == 2) {
        double wn = c->p[WN];
        eha_jac_add(J, r, r + 1, 1.0);
        eha_jac_add(J, r + 1, r, -wn * wn);
        eha_jac_add(J, r + 1, r + 1, -2.0 * c->p[ZETA] * wn);
    } else if (c->active == 1) {
        eha_jac_add(J, r, r, -1.0 / c->p[TAU]);
    }
}

static int init(const eha_inst *c, eha_eval *e, double *y, int pass)
{
    (void)e;
    if (pass == 0) y[c->s0] = y[c->s0 + 1] = 0.0; /* at rest */
    return EHA_OK;
}

static void output(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *out)
{
    (void)y; (void)dy;
    out[0] = e->s[c->node[1]];
}

const eha_comp_class eha_comp_servo = {
    .name = "servo",
    .doc = "servo motor speed loop (ideal / first / second order) with speed limit",
    .params = params, .n_params = NP,
    .ports = ports, .n_ports = 2,
    .states = states, .n_states = 2,
    .outputs = outputs, .n_outputs = 1,
    .defines = 2, .states_last = 1,
    .setup = setup, .potential = potential, .flows = flows, .init = init, .output = output,
    .jacobian = jacobian,
};
