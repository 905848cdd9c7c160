/* double_rod.c - double-rod (symmetric) cylinder: the single-rod cylinder's
 * chambers, leakage, friction and end stops (cylinder.c) with the rod on both
 * sides, so both effective areas are A_p - A_rod (docs/model.md, "cylinder"). */
#include "eha/eha_component.h"
#include "cylinder.h"

static const eha_port_desc ports[] = {
    {"a", EHA_PORT_HYD, "chamber a (pressure extends)"},
    {"b", EHA_PORT_HYD, "chamber b (pressure retracts)"},
    {"rod", EHA_PORT_MECH, "piston and rods"}};
static const eha_var_desc quads[] = {{"vol_leak", "m**3", 1e-6, "int Q_li dt: internal leakage a -> b"}};
static const eha_var_desc outputs[] = {
    {"v_a", "m**3", 1e-5, "chamber a volume"},
    {"v_b", "m**3", 1e-5, "chamber b volume"},
    {"q_leak", "m**3/s", 1e-6, "internal leakage a -> b"},
    {"vol_leak", "m**3", 1e-6, "int Q_li dt"}};

static int setup(eha_inst *c, int *bad) { return eha_cylinder_setup(c, bad, 1); }

static int flows(const eha_inst *c, eha_eval *e, const double *y, double *dy)
{
    (void)y;
    return eha_cylinder_flows(c, e, dy);
}

const eha_comp_class eha_comp_double_rod = {
    .name = "double_rod_cylinder",
    .doc = "double-rod (symmetric) cylinder: chambers with dead volumes, leakage, friction, end stops",
    .params = eha_cylinder_param_table, .n_params = EHA_CYL_NP,
    .ports = ports, .n_ports = 3,
    .quads = quads, .n_quads = 1,
    .outputs = outputs, .n_outputs = 4,
    .setup = setup, .flows = flows, .init = eha_cylinder_init, .check = eha_cylinder_check,
    .output = eha_cylinder_output, .jacobian = eha_cylinder_jacobian,
    .energy = eha_cylinder_energy, .n_energy = EHA_CYL_NEN,
    .power = eha_cylinder_power, .stored = eha_cylinder_stored,
};
