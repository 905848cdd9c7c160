/* supply.c - constant-pressure supply (an ideal pressure-compensated pump
 * with its relief, or a large accumulator): its node is held at the supply
 * pressure; it delivers whatever the circuit draws (docs/model.md, "supply"). */
#include "eha/eha_component.h"

enum { PS, NP };

static const eha_param_desc params[NP] = {
    {".pressure", "Pa", 100e5, 0.0, 1e9, "supply pressure, gauge"},
};
static const eha_port_desc ports[] = {{"n", EHA_PORT_HYD, "the pressure line"}};
static const eha_var_desc quads[] = {
    {"vol", "m**3", 1e-6, "int Q dt: oil delivered"},
    {"energy", "J", 1.0, "int Q p_s dt: hydraulic energy delivered (gauge)"}};
static const eha_var_desc outputs[] = {
    {"q", "m**3/s", 1e-5, "flow delivered"},
    {"vol", "m**3", 1e-6, "oil delivered"},
    {"energy", "J", 1.0, "hydraulic energy delivered"}};

/* its pressure: eha_potential_param (PS is its first parameter) */
static int rates(const eha_inst *c, eha_eval *e, const double *y, double *dy)
{
    double q = -e->q[c->node[0]];
    (void)y;
    dy[c->q0] = q;
    dy[c->q0 + 1] = q * c->p[PS];
    return EHA_OK;
}

/* its rates are quadratures only: no dynamic row, no Jacobian entry */
static void jacobian(const eha_inst *c, const eha_eval *e, const double *y, eha_jac *J)
{
    (void)c; (void)e; (void)y; (void)J;
}

static void output(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *out)
{
    (void)e;
    out[0] = dy[c->q0];
    out[1] = y[c->q0];
    out[2] = y[c->q0 + 1];
}

static const eha_energy_desc energy[] = {
    {"supply", EHA_EN_INPUT, 0, "p_s Q_s: hydraulic power the supply delivers (gauge)"}};

const eha_comp_class eha_comp_supply = {
    .name = "supply",
    .doc = "constant-pressure supply",
    .params = params, .n_params = NP,
    .ports = ports, .n_ports = 1,
    .quads = quads, .n_quads = 2,
    .outputs = outputs, .n_outputs = 3,
    .defines = 1,
    .potential = eha_potential_param, .rates = rates, .output = output, .jacobian = jacobian,
    .energy = energy, .n_energy = 1, .power = eha_boundary_power,
};
