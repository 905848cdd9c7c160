/* mass.c - moving mass with an external force: m a = sum of the forces on
 * its node - F_ext (F_ext opposes extension, eq. 1; docs/model.md, "mass"). */
#include <math.h>

#include "eha/eha_component.h"

enum { MASS, X0, V0, NP };

static const eha_param_desc params[NP] = {
    {".mass", "kg", 100.0, 1e-3, 1e6, "moving mass (piston, rod and load)"},
    {"initial.position", "m", 0.0, -1.0, 100.0, "initial piston position"},
    {"initial.velocity", "m/s", 0.0, -100., 100.0, "initial piston velocity"},
};
static const eha_port_desc ports[] = {
    {"rod", EHA_PORT_MECH, "the mechanical node it moves with"},
    {"force", EHA_PORT_SIG, "external force opposing extension [N]"}};
static const eha_var_desc states[] = {
    {"x", "m", 1e-2, "position"},
    {"v", "m/s", 1e-2, "velocity"}};
static const eha_var_desc outputs[] = {
    {"x", "m", 1e-2, "position"},
    {"v", "m/s", 1e-2, "velocity"},
    {"a", "m/s**2", 1.0, "acceleration"}};

/* its potential: position and velocity are its states (eha_potential_state) */

static int rates(const eha_inst *c, eha_eval *e, const double *y, double *dy)
{
    int n = c->node[0];
    dy[c->s0] = y[c->s0 + 1];
    dy[c->s0 + 1] = (e->f[n] - e->s[c->node[1]]) / c->p[MASS];
    return EHA_OK;
}

/* dx/dt = v, dv/dt = (f - F_ext) / m: F_ext is an input */
static void jacobian(const eha_inst *c, const eha_eval *e, const double *y, eha_jac *J)
{
    int n = c->node[0], r = c->s0, k;
    (void)e; (void)y;
    eha_jac_add(J, r, r + 1, 1.0);
    for (k = 0; k < J->nd; ++k) J->jac[(r + 1) * J->ld + k] += J->df[n][k] / c->p[MASS];
}

/* pass 0 also gives the cylinders' force balance (their pass 1) the load */
static int init(const eha_inst *c, eha_eval *e, double *y, int pass)
{
    if (pass == 0) {
        y[c->s0] = c->p[X0];
        y[c->s0 + 1] = c->p[V0];
        e->fl[c->node[0]] = e->s[c->node[1]];
    }
    return EHA_OK;
}

static int check(const eha_inst *c, const eha_eval *e, const double *y)
{
    (void)e;
    return fabs(y[c->s0 + 1]) > 1e3 ? EHA_ERR_STATE : EHA_OK;
}

static void output(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *out)
{
    (void)e;
    out[0] = y[c->s0];
    out[1] = y[c->s0 + 1];
    out[2] = dy[c->s0 + 1];
}

static const eha_energy_desc energy[] = {
    {"load", EHA_EN_DELIVERED, 0, "F_ext v: work done on the external load"},
    {"kinetic", EHA_EN_STORED, 1, "m v^2 / 2"}};

static void power(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *pw)
{
    (void)dy;
    pw[0] = e->s[c->node[1]] * y[c->s0 + 1];
}

static void stored(const eha_inst *c, const eha_eval *e, const double *y, double *en)
{
    (void)e;
    en[1] = 0.5 * c->p[MASS] * y[c->s0 + 1] * y[c->s0 + 1];
}

const eha_comp_class eha_comp_mass = {
    .name = "mass",
    .doc = "moving mass with an external force opposing extension",
    .params = params, .n_params = NP,
    .ports = ports, .n_ports = 2,
    .states = states, .n_states = 2,
    .outputs = outputs, .n_outputs = 3,
    .defines = 1,
    .potential = eha_potential_state, .rates = rates, .init = init, .check = check,
    .output = output, .jacobian = jacobian,
    .energy = energy, .n_energy = 2, .power = power, .stored = stored,
};
