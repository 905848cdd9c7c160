/* orifice.c - turbulent orifice Q = Cd A sqrt(2 |dp| / rho) sign(dp), written
 * Q = Cd A sqrt(2 / rho) dp / (dp^2 + dp_t^2)^(1/4): smooth through dp = 0
 * (laminar-like below the transition pressure dp_t), the square root law
 * above it (docs/model.md, "orifice"). */
#include <math.h>

#include "eha/eha_component.h"

enum { AREA, CD, TR, RHO, NP };

static const eha_param_desc params[NP] = {
    {".area", "m**2", 1e-6, 1e-12, 1.0, "flow area A"},
    {".discharge_coefficient", "", 0.7, 0.01, 1.0, "discharge coefficient Cd"},
    {".transition_pressure", "Pa", 1e4, 1.0, 1e7, "pressure drop below which the flow is regularised (laminar-like)"},
    {"fluid.density", "kg/m**3", 870.0, 100.0, 2e4, "liquid density (specific gravity 0.87)"},
};
static const eha_port_desc ports[] = {
    {"a", EHA_PORT_HYD, "one side"},
    {"b", EHA_PORT_HYD, "the other side"}};
static const eha_var_desc quads[] = {{"vol", "m**3", 1e-6, "int Q dt: a -> b"}};
static const eha_var_desc outputs[] = {
    {"q", "m**3/s", 1e-5, "flow a -> b"},
    {"vol", "m**3", 1e-6, "volume a -> b"}};

/* the regularised square-root law shared with the 4/3 valve */
double eha_orifice_flow(double k, double dp, double tr)
{
    return k * dp / sqrt(sqrt(dp * dp + tr * tr));
}

static int setup(eha_inst *c, int *bad)
{
    (void)bad;
    c->d[0] = c->p[CD] * c->p[AREA] * sqrt(2.0 / c->p[RHO]);
    return EHA_OK;
}

static int flows(const eha_inst *c, eha_eval *e, const double *y, double *dy)
{
    (void)y;
    eha_pass_flow(c, e, eha_orifice_flow(c->d[0], e->p[c->node[0]] - e->p[c->node[1]], c->p[TR]), dy);
    return EHA_OK;
}

/* d/d dp of k dp (dp^2 + dp_t^2)^(-1/4) = k (dp^2 / 2 + dp_t^2) (dp^2 + dp_t^2)^(-5/4) */
double eha_orifice_flow_d(double k, double dp, double tr)
{
    double s = dp * dp + tr * tr;
    return k * (0.5 * dp * dp + tr * tr) / (s * sqrt(sqrt(s)));
}

static void jacobian(const eha_inst *c, const eha_eval *e, const double *y, eha_jac *J)
{
    (void)y;
    eha_jac_pass_dp(J, c, eha_orifice_flow_d(c->d[0], e->p[c->node[0]] - e->p[c->node[1]], c->p[TR]));
}

const eha_comp_class eha_comp_orifice = {
    .name = "orifice",
    .doc = "turbulent orifice, regularised near zero pressure drop",
    .params = params, .n_params = NP,
    .ports = ports, .n_ports = 2,
    .quads = quads, .n_quads = 1,
    .outputs = outputs, .n_outputs = 2,
    .setup = setup, .flows = flows, .output = eha_flow_output, .jacobian = jacobian,
    .energy = eha_throttling_energy, .n_energy = 1, .power = eha_pass_power,
};
