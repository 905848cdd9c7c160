/* tank.c - reservoir at a fixed (gauge) pressure: the circuit's
 * low-pressure reference (docs/model.md, "tank"). */
#include "eha/eha_component.h"

enum { PT, P_ATM, P_VAP, NP };

static const eha_param_desc params[NP] = {
    {".pressure", "Pa", 0.0, -9e4, 1e7, "tank (reservoir) pressure, gauge"},
    {"fluid.atmospheric_pressure", "Pa", 101325.0, 1e3, 1e6, "atmospheric pressure (absolute)"},
    {"fluid.vapour_pressure", "Pa", 2000.0, 1.0, 9e4, "vapour pressure (absolute); no chamber pressure falls below it"},
};
static const eha_port_desc ports[] = {{"n", EHA_PORT_HYD, "the tank connection"}};

static int setup(eha_inst *c, int *bad)
{
    if (!(c->p[P_VAP] < c->p[P_ATM] + c->p[PT])) { *bad = P_VAP; return EHA_ERR_PARAM; }
    return EHA_OK;
}

/* its pressure: eha_potential_param (PT is its first parameter) */
static int init(const eha_inst *c, eha_eval *e, double *y, int pass)
{
    (void)y;
    if (pass == 0) e->p_ref = c->p[PT];
    return EHA_OK;
}

static const eha_energy_desc energy[] = {
    {"reservoir", EHA_EN_INPUT, 0, "-p_t Q_in: what the reservoir gives the circuit (0 at gauge 0)"}};

const eha_comp_class eha_comp_tank = {
    .name = "tank",
    .doc = "reservoir at a fixed pressure",
    .params = params, .n_params = NP,
    .ports = ports, .n_ports = 1,
    .defines = 1, .is_reference = 1,
    .setup = setup, .potential = eha_potential_param, .init = init,
    .energy = energy, .n_energy = 1, .power = eha_boundary_power,
};
