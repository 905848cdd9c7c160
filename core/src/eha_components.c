/* eha_components.c - the component registry: one line per class
 * (docs/circuits.md, "adding a component"), and helpers the component
 * files share. */
#include <string.h>

#include "eha/eha_component.h"

extern const eha_comp_class eha_comp_volume, eha_comp_tank, eha_comp_accumulator, eha_comp_supply,
    eha_comp_pump, eha_comp_servo, eha_comp_mass, eha_comp_cylinder, eha_comp_double_rod,
    eha_comp_pocv, eha_comp_check_valve, eha_comp_relief, eha_comp_orifice, eha_comp_valve43,
    eha_comp_motor, eha_comp_shaft_pump, eha_comp_speed_source,
    eha_comp_cavity_volume;

static const eha_comp_class *const registry[] = {
    &eha_comp_volume,
    &eha_comp_tank,
    &eha_comp_accumulator,
    &eha_comp_supply,
    &eha_comp_pump,
    &eha_comp_servo,
    &eha_comp_mass,
    &eha_comp_cylinder,
    &eha_comp_double_rod,
    &eha_comp_pocv,
    &eha_comp_check_valve,
    &eha_comp_relief,
    &eha_comp_orifice,
    &eha_comp_valve43,
    &eha_comp_motor,
    &eha_comp_shaft_pump,
    &eha_comp_speed_source,
    &eha_comp_cavity_volume,
};

#define NREG ((int)(sizeof registry / sizeof registry[0]))

int eha_comp_count(void) { return NREG; }

const eha_comp_class *eha_comp_get(int i) { return (i >= 0 && i < NREG) ? registry[i] : NULL; }

int eha_comp_find(const char *name)
{
    int i;
    if (!name) return -1;
    for (i = 0; i < NREG; ++i)
        if (!strcmp(registry[i]->name, name)) return i;
    return -1;
}

double eha_area(double d) { return 0.25 * 3.14159265358979323846 * d * d; }

void eha_potential_state(const eha_inst *c, eha_eval *e, const double *y)
{
    int n = c->node[0];
    if (eha_comp_get(c->cls)->ports[0].type == EHA_PORT_MECH) {
        e->x[n] = y[c->s0];
        e->v[n] = y[c->s0 + 1];
    } else {
        e->p[n] = y[c->s0];
    }
}

void eha_potential_param(const eha_inst *c, eha_eval *e, const double *y)
{
    (void)y;
    e->p[c->node[0]] = c->p[0];
}

const eha_energy_desc eha_throttling_energy[1] = {
    {"throttling", EHA_EN_LOSS, 0, "Q dp across the valve"}};

void eha_pass_power(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *pw)
{
    (void)y;
    pw[0] = dy[c->q0] * (e->p[c->node[0]] - e->p[c->node[1]]);
}

void eha_pass_power_rev(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *pw)
{
    (void)y;
    pw[0] = dy[c->q0] * (e->p[c->node[1]] - e->p[c->node[0]]);
}

void eha_node_power(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *pw)
{
    int n = c->node[0];
    (void)y; (void)dy;
    pw[0] = e->p[n] * (e->q[n] + e->qd[n]);
}

void eha_boundary_power(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *pw)
{
    int n = c->node[0];
    (void)y; (void)dy;
    pw[0] = -e->p[n] * (e->q[n] + e->qd[n]);
}

void eha_flow_output(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *out)
{
    (void)e;
    out[0] = dy[c->q0];
    out[1] = y[c->q0];
}

/* ---- registry queries for front ends (ctypes: flat values, no structs) ---- */
int eha_comp_info(int cls, const char **name, const char **doc, int *n_params, int *n_ports,
                  int *n_outputs)
{
    const eha_comp_class *c = eha_comp_get(cls);
    if (!c) return EHA_ERR_PARAM;
    if (name) *name = c->name;
    if (doc) *doc = c->doc;
    if (n_params) *n_params = c->n_params;
    if (n_ports) *n_ports = c->n_ports;
    if (n_outputs) *n_outputs = c->n_outputs;
    return EHA_OK;
}

int eha_comp_port(int cls, int k, const char **name, int *type, const char **doc)
{
    const eha_comp_class *c = eha_comp_get(cls);
    if (!c || k < 0 || k >= c->n_ports) return EHA_ERR_PARAM;
    if (name) *name = c->ports[k].name;
    if (type) *type = c->ports[k].type;
    if (doc) *doc = c->ports[k].doc;
    return EHA_OK;
}

int eha_comp_param(int cls, int k, const char **key, const char **unit, double *def, double *lo,
                   double *hi, const char **doc)
{
    const eha_comp_class *c = eha_comp_get(cls);
    if (!c || k < 0 || k >= c->n_params) return EHA_ERR_PARAM;
    if (key) *key = c->params[k].key;
    if (unit) *unit = c->params[k].unit;
    if (def) *def = c->params[k].def;
    if (lo) *lo = c->params[k].lo;
    if (hi) *hi = c->params[k].hi;
    if (doc) *doc = c->params[k].doc;
    return EHA_OK;
}

int eha_comp_output(int cls, int k, const char **name, const char **unit, const char **doc)
{
    const eha_comp_class *c = eha_comp_get(cls);
    if (!c || k < 0 || k >= c->n_outputs) return EHA_ERR_PARAM;
    if (name) *name = c->outputs[k].name;
    if (unit) *unit = c->outputs[k].unit;
    if (doc) *doc = c->outputs[k].doc;
    return EHA_OK;
}
