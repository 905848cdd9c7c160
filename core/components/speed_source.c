/* speed_source.c - a shaft turning at a fixed speed: the electric motor of a
 * fixed pump run at constant speed (the supply of a valve-controlled
 * actuator, docs/energy.md "EHA against valve control"). It drives a signal
 * node (a pump's shaft) with its speed parameter; the pump counts the shaft
 * power (docs/model.md, "speed source"). */
#include "eha/eha_component.h"

enum { SPEED, NP };

static const eha_param_desc params[NP] = {
    {".speed", "rad/s", 157.07963267948966, -1e5, 1e5, "shaft speed (1500 rpm: a 4-pole motor at 50 Hz)"},
};
static const eha_port_desc ports[] = {{"out", EHA_PORT_SIG, "shaft speed [rad/s]"}};
static const eha_var_desc outputs[] = {{"omega", "rad/s", 1.0, "shaft speed"}};

static void potential(const eha_inst *c, eha_eval *e, const double *y)
{
    (void)y;
    e->s[c->node[0]] = c->p[SPEED];
}

static void output(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *out)
{
    (void)y; (void)dy;
    out[0] = e->s[c->node[0]];
}

const eha_comp_class eha_comp_speed_source = {
    .name = "speed_source",
    .doc = "a shaft at a fixed speed (a fixed pump's constant-speed motor)",
    .params = params, .n_params = NP,
    .ports = ports, .n_ports = 1,
    .outputs = outputs, .n_outputs = 1,
    .defines = 1,
    .potential = potential, .output = output,
};
