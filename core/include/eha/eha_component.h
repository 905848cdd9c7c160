/* eha_component.h - what a component of the circuit library provides
 * (core/components/, one file per component; docs/circuits.md, "adding a
 * component").
 *
 * A component class is a table: its parameters (key, unit, default, range,
 * doc), its ports (hydraulic, mechanical or signal), its dynamic states and
 * quadratures, its outputs, and the callbacks that the compiled circuit
 * (eha_model.c) calls in this order on every right-hand side:
 *
 *   potential  nodes it defines from its states or parameters (a volume's
 *              pressure, a mass's position and velocity, a servo's speed)
 *   flows      flows into hydraulic nodes, volumes added to them, forces on
 *              mechanical nodes, its own state and quadrature derivatives
 *   rates      derivatives of the states that integrate what the flows phase
 *              summed (a node pressure, a mass's velocity)
 *
 * plus setup (parameter cross-checks and derived constants, once per
 * parameter set), init (initial state, two passes), check (physical range
 * of an accepted state), output, and optionally jacobian (its analytic
 * Jacobian block; docs/circuits.md, "the analytic Jacobian"). Callbacks
 * never allocate, never print, and return an eha_status where they can
 * fail. Gauge pressures throughout. */
#ifndef EHA_COMPONENT_H
#define EHA_COMPONENT_H

#include <math.h>
#include <stddef.h>

#include "eha_ctrl.h" /* eha_param_desc */
#include "eha_status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define EHA_MAXCOMP 40    /* components in one circuit */
#define EHA_MAXNODE 40    /* nodes in one circuit (inputs included) */
#define EHA_MAXSTATE 128  /* states (dynamic + quadratures + energy ledger) */
#define EHA_MAXOUT 96     /* outputs */
#define EHA_MAXPARAM 192  /* distinct parameter keys */
#define EHA_MAXCPARAM 24  /* parameters of one component class */
#define EHA_MAXPORT 6     /* ports of one component */
#define EHA_MAXSCR 8      /* scratch values of one component (flows kept for its outputs) */
#define EHA_NDERIVED 8    /* derived constants of one component */
#define EHA_NAMELEN 48    /* instance / node / key / column names, with the terminating 0 */
#define EHA_MAXENERGY 10  /* energy-ledger entries of one component class */

/* a rotational port (a shaft) uses the mechanical node arrays of eha_eval: v
 * its speed [rad/s], f the net torque on it [N m] (fl the load at rest, init),
 * x unused; its Jacobian column is its speed's state */
typedef enum eha_port_type { EHA_PORT_HYD = 0, EHA_PORT_MECH = 1, EHA_PORT_SIG = 2, EHA_PORT_ROT = 3 } eha_port_type;

typedef struct eha_port_desc {
    const char *name;
    int type;          /* eha_port_type */
    const char *doc;
} eha_port_desc;

/* a state, quadrature or output: name, unit, nominal scale (the solvers'
 * absolute error floor is rtol x nominal), description */
typedef struct eha_var_desc {
    const char *name, *unit;
    double nominal;
    const char *doc;
} eha_var_desc;

/* what the right-hand side works on (on the stack of eha_model_rhs) */
typedef struct eha_eval {
    double t;
    double p[EHA_MAXNODE];     /* hydraulic node pressure, gauge [Pa] (potential phase) */
    double q[EHA_MAXNODE];     /* net inflow through ports (valves, pumps) [m^3/s] (flows phase) */
    double qd[EHA_MAXNODE];    /* inflow from moving boundaries (-A v of a chamber) [m^3/s] */
    double vol[EHA_MAXNODE];   /* volume added by chambers [m^3] */
    double x[EHA_MAXNODE];     /* mechanical node position [m] */
    double v[EHA_MAXNODE];     /* mechanical node velocity [m/s] */
    double f[EHA_MAXNODE];     /* net force on a mechanical node, + along + x [N] */
    double fl[EHA_MAXNODE];    /* external load on a mechanical node, opposing + x [N] (init: pass 0) */
    double s[EHA_MAXNODE];     /* signal node value (inputs, servo speed ...) */
    double scr[EHA_MAXCOMP][EHA_MAXSCR];
    double p_ref;              /* low-pressure reference of the circuit (tank / accumulator) [Pa] */
    /* the oil's temperature as the components see it (eha_model.h, "heat"):
     * viscosity and bulk modulus relative to their values at the reference
     * temperature; exactly 1 for an isothermal run */
    double visc_ratio, beta_ratio;
    const int *node_state;     /* state index holding a node's pressure / position (-1 none) */
} eha_eval;

/* What the analytic Jacobian (eha_model_jacobian) works on: the derivatives
 * of the node sums of eha_eval with respect to the active dynamic states
 * (columns 0..nd-1), filled by the flows components' jacobian callbacks, and
 * the model Jacobian jac (row-major, row length ld), into whose own state rows
 * each component adds. A node potential's column: eha_jac_col. */
#define EHA_JACMAX 16     /* active states of a circuit with an analytic Jacobian */
typedef struct eha_jac {
    int nd, ld;
    const int *node_state;
    double *jac;
    double dq[EHA_MAXNODE][EHA_JACMAX];    /* d(q + qd) / dy */
    double dvol[EHA_MAXNODE][EHA_JACMAX];  /* d vol / dy */
    double df[EHA_MAXNODE][EHA_JACMAX];    /* d f / dy */
} eha_jac;

/* one component of a compiled circuit */
typedef struct eha_inst {
    int cls;                      /* index in the registry (eha_components.c) */
    int idx;                      /* position in the circuit (scratch row) */
    int node[EHA_MAXPORT];        /* node of each port */
    int pidx[EHA_MAXCPARAM];      /* circuit parameter of each class parameter */
    int s0, q0, o0;               /* first dynamic state, quadrature, output */
    int e0;                       /* first energy-ledger slot (a state after the quadratures) */
    int pslot[EHA_MAXPORT];       /* the ledger's slot of each port's energy (-1: a signal port) */
    int active;                   /* dynamic states in use with these parameters */
    double p[EHA_MAXCPARAM];      /* its parameter values (class table order) */
    double d[EHA_NDERIVED];       /* derived constants (setup) */
    char name[EHA_NAMELEN], group[EHA_NAMELEN];
} eha_inst;

/* An energy-ledger entry of a component class (docs/energy.md): what kind of
 * energy it is and whether it is a power integrated by the solver (a
 * quadrature, exact between samples) or a stored energy that is a function of
 * the state (state = 1: kinetic, spring; its change is E(end) - E(start)).
 * With every component's entries, energy in = delivered + change in stored +
 * losses at every instant, so the ledger closes to the solver's accuracy. */
typedef enum eha_energy_kind {
    EHA_EN_INPUT = 0,      /* energy into the circuit: shaft, supply, tank, electrical */
    EHA_EN_DELIVERED = 1,  /* work done on the load */
    EHA_EN_STORED = 2,     /* into storage: oil compression, kinetic, gas, spring, inductance */
    EHA_EN_LOSS = 3,       /* dissipated (heat): throttling, leakage, friction, ... */
    EHA_EN_PORT = 4        /* not a class entry: the energy into a component at one of its
                            * ports (the model's port slots, eha_model.c), outside the balance */
} eha_energy_kind;

typedef struct eha_energy_desc {
    const char *name;      /* the mechanism: "throttling", "leakage", "kinetic" ... */
    int kind;              /* eha_energy_kind */
    int state;             /* 1: a state function (stored), 0: the integral of a power */
    const char *doc;
} eha_energy_desc;

typedef struct eha_comp_class {
    const char *name, *doc;
    const eha_param_desc *params; int n_params;   /* key ".x": below the instance's group */
    const eha_port_desc *ports; int n_ports;
    const eha_var_desc *states; int n_states;     /* dynamic states */
    const eha_var_desc *quads; int n_quads;       /* quadratures (never feed back) */
    const eha_var_desc *outputs; int n_outputs;
    int defines;      /* bit k: port k's node potential is defined here (pressure / motion) */
    int states_last;  /* 1: its dynamic states go last (they may be inactive) */
    int is_reference; /* 1: its port 0 pressure is the circuit's low-pressure reference */
    /* validate cross-parameter constraints (*bad = class parameter index),
     * fill c->d and c->active */
    int (*setup)(eha_inst *c, int *bad);
    void (*potential)(const eha_inst *c, eha_eval *e, const double *y);
    int (*flows)(const eha_inst *c, eha_eval *e, const double *y, double *dy);
    int (*rates)(const eha_inst *c, eha_eval *e, const double *y, double *dy);
    /* pass 0: own states from parameters; pass 1 (potentials known): states
     * that depend on others (pressures from a force balance); pass 2: loads
     * at rest on a shaft (e->fl); pass 3: the drives that hold them */
    int (*init)(const eha_inst *c, eha_eval *e, double *y, int pass);
    int (*check)(const eha_inst *c, const eha_eval *e, const double *y);
    /* outputs from the evaluated circuit (e after the rates phase, dy) */
    void (*output)(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *out);
    /* analytic Jacobian block (optional; e is the evaluated circuit): a flows
     * component adds the derivatives of its node contributions to J->dq /
     * dvol / df and of its own state derivatives to J->jac; a rates component
     * (called after every flows component) turns the node sums' derivatives
     * into its rows. A circuit whose components with flows or rates all have
     * one gets the analytic Jacobian, any other finite differences. Only the
     * dynamic rows and the active columns are asked for. */
    void (*jacobian)(const eha_inst *c, const eha_eval *e, const double *y, eha_jac *J);
    /* the energy ledger (optional): its entries; power fills pw[k] [W] of
     * every entry that is not a state function from the evaluated circuit (e
     * after the rates phase, dy; called only while the ledger is on); stored
     * fills en[k] [J] of the state-function entries */
    const eha_energy_desc *energy; int n_energy;
    /* bit k: energy entry k (an input or delivered one) is the power at one
     * of the component's own ports (a shaft), which its port slot counts too */
    unsigned at_port;
    void (*power)(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *pw);
    void (*stored)(const eha_inst *c, const eha_eval *e, const double *y, double *en);
} eha_comp_class;

/* the registry: every component class (eha_components.c) */
int eha_comp_count(void);
const eha_comp_class *eha_comp_get(int i);
int eha_comp_find(const char *name);
/* registry queries for front ends (EHA_ERR_PARAM when out of range) */
int eha_comp_info(int cls, const char **name, const char **doc, int *n_params, int *n_ports,
                  int *n_outputs);
int eha_comp_port(int cls, int k, const char **name, int *type, const char **doc);
int eha_comp_param(int cls, int k, const char **key, const char **unit, double *def, double *lo,
                   double *hi, const char **doc);
int eha_comp_output(int cls, int k, const char **name, const char **unit, const char **doc);

/* shared helpers of the component files */
/* an option's code path kept out of line, so that the default path (the paper
 * circuit's) compiles as it did before the option */
#if defined(__GNUC__)
#define EHA_NOINLINE __attribute__((noinline))
#else
#define EHA_NOINLINE
#endif
/* C2 smooth step (quintic): 0 for z <= 0, 1 for z >= 1, first and second
 * derivatives continuous, so the higher-order integrators keep their order
 * across valve openings */
static inline double eha_smoothstep(double z)
{
    if (z <= 0.0) return 0.0;
    if (z >= 1.0) return 1.0;
    return z * z * z * (z * (6.0 * z - 15.0) + 10.0);
}
/* the (positive) piston area of a bore of diameter d [m^2] */
double eha_area(double d);

/* Potential callbacks that the compiled circuit runs as plain copies, without
 * a call, when a class names them as its potential: port 0's potential is
 * the first state (a hydraulic port's pressure; a mechanical port's position,
 * and its velocity the second state), or port 0's pressure is the first
 * parameter (a fixed pressure). */
void eha_potential_state(const eha_inst *c, eha_eval *e, const double *y);
void eha_potential_param(const eha_inst *c, eha_eval *e, const double *y);

/* a two-port element passing flow [m^3/s] from its port 0 to its port 1: the
 * node sums and its volume quadrature (its first), whose derivative is also
 * its flow output */
static inline void eha_pass_flow(const eha_inst *c, eha_eval *e, double flow, double *dy)
{
    e->q[c->node[0]] -= flow;
    e->q[c->node[1]] += flow;
    dy[c->q0] = flow;
}

/* the flow-law parameters of the check valve, relief and POCV (in this order,
 * after their others: eha_valve_law in check_valve.c) */
#define EHA_VALVE_LAW_PARAMS \
    {".flow_law", "", 0.0, 0.0, 1.0, "0: laminar, flow = G dp (the paper's); 1: turbulent, the same flow at the rated pressure drop and sqrt(dp) above the laminar transition"}, \
    {".rated_pressure_drop", "Pa", 1.5e5, 1.0, 1e9, "pressure drop at which the turbulent law passes the laminar conductance's flow G dp_r (24 L/min at 1.5 bar)"}, \
    {".laminar_transition", "Pa", 3e4, 1.0, 1e8, "pressure drop below which the turbulent law turns laminar (regularisation; 0.3 bar keeps rk4 at 1e-5 s stable)"}
double eha_orifice_flow(double k, double dp, double tr);
double eha_orifice_flow_d(double k, double dp, double tr);
/* the flow law of the check valve, the relief and the POCV (docs/model.md [M5c]):
 * laminar G(lambda) dp (law 0: eha_valve_flow's operations), or
 * G_leak dp + (G - G_leak) lambda sqrt(dp_r) dp / (dp^2 + dp_t^2)^(1/4) (law 1),
 * and its derivatives by dp (*ddp) and by lambda (*dlam); law = the three
 * EHA_VALVE_LAW_PARAMS values */
static inline double eha_valve_law(const double *law, double g, double gl, double lam, double dp,
                                   double *ddp, double *dlam)
{
    double f, k;
    if (law[0] < 0.5) {
        if (ddp) { *ddp = gl + (g - gl) * lam; *dlam = (g - gl) * dp; }
        return (gl + (g - gl) * lam) * dp;
    }
    if (!ddp) {
        /* the flow alone (the rhs): shut (lambda = 0 outside its band) the
         * turbulent term is (G - G_leak) 0 f, so f is skipped (most calls meet a
         * valve shut); open, the same law with one root fewer */
        if (lam == 0.0) return gl * dp;
        return gl * dp + (g - gl) * lam * (dp * sqrt(law[1] / sqrt(dp * dp + law[2] * law[2])));
    }
    k = sqrt(law[1]);
    f = eha_orifice_flow(k, dp, law[2]);
    *ddp = gl + (g - gl) * lam * eha_orifice_flow_d(k, dp, law[2]);
    *dlam = (g - gl) * f;
    return gl * dp + (g - gl) * lam * f;
}

/* laminar valve flow G(lambda) dp with G = G_leak + (G_max - G_leak) lambda (docs/model.md [M5]) */
static inline double eha_valve_flow(double g_max, double g_leak, double lambda, double dp)
{
    return (g_leak + (g_max - g_leak) * lambda) * dp;
}

/* the Jacobian column of the potential defined by state node_state[n] (a
 * node's pressure, a mechanical node's position, a signal's value), -1 when it
 * depends on no active state; a mechanical node's velocity is column
 * eha_jac_col(J, n) + 1 */
static inline int eha_jac_col(const eha_jac *J, int n)
{
    int k = J->node_state[n];
    return k < J->nd ? k : -1;
}

/* J(row, col) += v where col is an active column */
static inline void eha_jac_add(eha_jac *J, int row, int col, double v)
{
    if (col >= 0 && col < J->nd) J->jac[row * J->ld + col] += v;
}

/* d/d(p at node n) of a flow passed from node a to node b (eha_pass_flow) */
static inline void eha_jac_pass(eha_jac *J, int a, int b, int n, double dflow)
{
    int k = eha_jac_col(J, n);
    if (k < 0) return;
    J->dq[a][k] -= dflow;
    J->dq[b][k] += dflow;
}

/* tanh(x) through one exp: libm's tanh goes through expm1 at about twice the
 * cost. Its absolute error is below 3e-16 (the relative error grows as |x| ->
 * 0, where 1 - e^-2|x| cancels): made for the smooth signs of Coulomb laws and
 * direction blends (the motor's and the shaft pump's), whose values matter
 * absolutely, not for a small argument's relative digits */
static inline double eha_tanh(double x)
{
    double a = fabs(x), e, t;
    if (!(a <= 22.0)) return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : x); /* |tanh| = 1 in double; NaN stays */
    e = exp(-2.0 * a);
    t = (1.0 - e) / (1.0 + e);
    return x < 0.0 ? -t : t;
}

/* derivative of eha_smoothstep */
static inline double eha_smoothstep_d(double z)
{
    if (z <= 0.0 || z >= 1.0) return 0.0;
    return 30.0 * z * z * (z - 1.0) * (z - 1.0);
}

/* a pump's fill ratio (docs/model.md [P1]): the suction port's (b for w > 0, a
 * for w < 0) S((p + off) k), off = p_atm - p_vap, k = 1 / (p_fill - p_vap),
 * blended by (1 + th) / 2, th = tanh(w / ws) (given: a caller that needs th
 * too computes it once); its derivatives by p_a, p_b and w when dpa is not
 * NULL */
static inline double eha_pump_fill_th(double pa, double pb, double th, double off, double k,
                                      double ws, double *dpa, double *dpb, double *dw)
{
    double sg = 0.5 * (1.0 + th), za = (pa + off) * k, zb = (pb + off) * k;
    double fa = eha_smoothstep(za), fb = eha_smoothstep(zb);
    if (dpa) {
        *dpa = (1.0 - sg) * eha_smoothstep_d(za) * k;
        *dpb = sg * eha_smoothstep_d(zb) * k;
        *dw = (fb - fa) * 0.5 * (1.0 - th * th) / ws;
    }
    return sg * fb + (1.0 - sg) * fa;
}

/* the same at speed w */
static inline double eha_pump_fill(double pa, double pb, double w, double off, double k, double ws,
                                   double *dpa, double *dpb, double *dw)
{
    return eha_pump_fill_th(pa, pb, tanh(w / ws), off, k, ws, dpa, dpb, dw);
}

/* Jacobian of a two-port element whose flow from port 0 to port 1 depends on
 * dp = p0 - p1 with slope dflow_ddp */
static inline void eha_jac_pass_dp(eha_jac *J, const eha_inst *c, double dflow_ddp)
{
    eha_jac_pass(J, c->node[0], c->node[1], c->node[0], dflow_ddp);
    eha_jac_pass(J, c->node[0], c->node[1], c->node[1], -dflow_ddp);
}

/* the energy ledger of a two-port valve passing its first quadrature's
 * derivative from port 0 to port 1: pw[0] = Q (p_0 - p_1) (throttling);
 * _rev: from port 1 to port 0 (a pilot-operated check valve's low side ->
 * line); the node power p (Q_in + Q_boundary) of port 0's node (a volume's
 * compression, an accumulator's gas) and its negative (a tank or supply:
 * what the boundary gives the circuit) */
void eha_pass_power(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *pw);
void eha_pass_power_rev(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *pw);
void eha_node_power(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *pw);
void eha_boundary_power(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *pw);
extern const eha_energy_desc eha_throttling_energy[1];

/* outputs "q" (its first quadrature's derivative) and "vol" (that quadrature) of a valve */
void eha_flow_output(const eha_inst *c, const eha_eval *e, const double *y, const double *dy, double *out);

#ifdef __cplusplus
}
#endif
#endif
