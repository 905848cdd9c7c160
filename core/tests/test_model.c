/* test_model.c - C-level checks of the model interface (the eha-paper
 * circuit and netlist errors), signals, solvers and runner. */
#include "eha/eha_sim.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define M_PI 3.14159265358979323846

#include "eha_check.h"
#include "eha_paper.h"

static eha_model *M;
static double p0[EHA_MAXPARAM];

static void defaults(double *p) { eha_model_defaults(M, p, M->n_param); }

static void test_validation(void)
{
    double p[EHA_MAXPARAM];
    eha_model m = *M;
    int bad = 0, rc, n = M->n_param;
    defaults(p);
    CHECKF(eha_model_set_params(&m, p, n, &bad) == EHA_OK, "defaults accepted");
    p[P(M, "load.mass")] = -1.0;
    rc = eha_model_set_params(&m, p, n, &bad);
    CHECKF(rc == EHA_ERR_PARAM && bad == P(M, "load.mass"), "negative mass rejected (rc %d bad %d)", rc, bad);
    defaults(p);
    p[P(M, "cylinder.rod_diameter")] = p[P(M, "cylinder.piston_diameter")];
    rc = eha_model_set_params(&m, p, n, &bad);
    CHECKF(rc == EHA_ERR_PARAM && bad == P(M, "cylinder.rod_diameter"), "rod >= piston rejected");
    defaults(p);
    p[P(M, "fluid.bulk_modulus")] = NAN;
    rc = eha_model_set_params(&m, p, n, &bad);
    CHECKF(rc == EHA_ERR_NONFINITE && bad == P(M, "fluid.bulk_modulus"), "NaN rejected");
    defaults(p);
    p[P(M, "cylinder.dead_volume_cap")] = 0.0;
    rc = eha_model_set_params(&m, p, n, &bad);
    CHECKF(rc == EHA_ERR_PARAM && bad == P(M, "cylinder.dead_volume_cap"), "zero dead volume rejected");
    defaults(p);
    p[P(M, "fluid.vapour_pressure")] = 9e4;
    p[P(M, "tank.pressure")] = -2e4;
    rc = eha_model_set_params(&m, p, n, &bad);
    CHECKF(rc == EHA_ERR_PARAM && bad == P(M, "fluid.vapour_pressure"), "vapour above the tank rejected");
    CHECKF(eha_model_set_params(NULL, p, n, &bad) == EHA_ERR_NULL, "NULL model");
    CHECKF(eha_model_set_params(&m, p, 3, &bad) == EHA_ERR_USAGE, "wrong count");
    CHECKF(!m.ready, "a rejected parameter set leaves the model unusable");
    CHECKF(eha_model_rhs(&m, 0.0, p, p, p) == EHA_ERR_USAGE, "rhs of an unusable model refused");
}

static void test_tables(void)
{
    const char *name, *unit;
    double nom;
    /* the paper's keys keep their names; states in the paper's order */
    CHECK(P(M, "plant.load.mass") < 0 && P(M, "load.mass") >= 0);
    CHECK(P(M, "pump.displacement") >= 0 && P(M, "cylinder.leakage_resistance") >= 0);
    CHECK(P(M, "pocv.pilot_ratio") >= 0 && P(M, "initial.p1") >= 0 && P(M, "initial.equilibrium") >= 0);
    CHECK(M->n_dyn == 6 && M->n_state == 16 && M->n_active == 4);
    CHECK(S(M, "x") == 0 && S(M, "v") == 1 && S(M, "p1") == 2 && S(M, "p2") == 3 && S(M, "omega") == 4);
    CHECK(eha_model_state_info(M, 2, &name, &unit, &nom, NULL) == EHA_OK && !strcmp(unit, "Pa") && nom == 1e5);
    CHECK(eha_model_state_info(M, 99, &name, &unit, &nom, NULL) == EHA_ERR_PARAM);
    CHECK(COL(M, "t") == 0 && COL(M, "x") == EHA_OUT_XPOS && COL(M, "q_pump") == EHA_NSIMCOL);
    CHECK(COL(M, "vol_ref2") == eha_sim_column_count(M) - 1 && COL(M, "nothing") == -1);
}

/* each kind of netlist mistake: a message naming the culprit */
static void expect_error(const char *net, const char *needle)
{
    static eha_model m;
    char err[256];
    int rc = eha_model_compile(&m, net, err, sizeof err);
    CHECKF(rc != EHA_OK && strstr(err, needle) != NULL, "error for [%s]: '%s' should mention '%s'", net, err, needle);
}

static void test_netlist_errors(void)
{
    expect_error("comp pumpp pump pump A B s\n", "unknown type");
    expect_error("comp mass mass load piston\n", "ports given");
    expect_error("comp mass m load r @f\ncomp mass m load r @f\n", "duplicate name");
    expect_error("comp mass m load r @f\ncomp pump p pump r B @u\ncomp volume v v B\n", "port type mismatch");
    expect_error("comp pump p pump A B @u\ncomp relief r relief A B\n", "no volume");
    expect_error("comp volume v v A\ncomp volume w w A\ncomp relief r relief A B\ncomp tank t tank B\n", "both v and w");
    expect_error("comp tank t tank T\ncomp relief r relief A T\ncomp volume v v A\ncomp volume w w B\n", "only port w.n");
    expect_error("comp tank t tank T\nkey t nope x.y\n", "no parameter nope");
    expect_error("comp tank t tank T\nalias p t nope\n", "no output nope");
    expect_error("comp tank t tank T\nbogus\n", "unknown item");
    expect_error("comp tank t tank T\ncomp volume v v A\ncomp relief r relief A T\ndefault tank.pressure 1e30\n",
                 "default tank.pressure");
}

static void test_equilibrium(void)
{
    double p[EHA_MAXPARAM], y[EHA_MAXSTATE], dy[EHA_MAXSTATE], out[EHA_MAXOUT], in[2] = {0.0, 1000.0};
    eha_model m = *M;
    double ap = 0.25 * M_PI * 0.02 * 0.02, ar = ap - 0.25 * M_PI * 0.01 * 0.01;
    defaults(p);
    p[P(M, "initial.position")] = 0.05;
    CHECK(eha_model_set_params(&m, p, M->n_param, NULL) == EHA_OK);
    eha_model_initial_state(&m, 0.0, in, y);
    CHECKF(fabs(y[2] - 1000.0 / ap) < 1e-6, "p1 = F/A_p at rest (%g)", y[2]);
    CHECKF(eha_model_rhs(&m, 0.0, y, in, dy) == EHA_OK, "rhs ok");
    CHECKF(fabs(dy[1]) < 1e-9, "no acceleration at the static balance (%g)", dy[1]);
    CHECK(eha_model_outputs(&m, 0.0, y, in, out) == EHA_OK);
    CHECKF(fabs(out[eha_model_output_index(&m, "v1")] - (50e-6 + ap * 0.05)) < 1e-18, "V1 = V01 + A_p x");
    CHECKF(fabs(out[eha_model_output_index(&m, "v2")] - (50e-6 + ar * (0.1 - 0.05))) < 1e-18, "V2 = V02 + A_r (L - x)");
    /* pulling load: rod side carries it */
    in[1] = -1000.0;
    eha_model_initial_state(&m, 0.0, in, y);
    CHECKF(fabs(y[3] - 1000.0 / ar) < 1e-6 && y[2] == 0.0, "pulling load on the rod side");
    /* volumes must stay positive */
    y[0] = 0.1 + 50e-6 / ar + 1e-3;
    CHECKF(eha_model_rhs(&m, 0.0, y, in, dy) == EHA_ERR_STATE, "non-positive volume reported");
    CHECKF(eha_model_check(&m, y) == EHA_ERR_STATE, "and refused by the range check");
}

/* the analytic Jacobian at the loaded static balance against the hand
 * calculation of eqs. (1)-(2): dx/dt = v, m dv/dt = A_p p1 - A_r p2 - c v - F,
 * dp_i/dt = beta / V_i (... -/+ A v) */
static void test_jacobian(void)
{
    double p[EHA_MAXPARAM], y[EHA_MAXSTATE], jac[EHA_MAXSTATE * 6], in[2] = {0.0, 1000.0};
    eha_model m = *M;
    double ap = 0.25 * M_PI * 0.02 * 0.02, ar = ap - 0.25 * M_PI * 0.01 * 0.01, mass, c, beta, v1, v2;
    int nd = M->n_dyn, n = -1;
    defaults(p);
    p[P(M, "initial.position")] = 0.05;
    p[P(M, "pocv.pilot_ratio")] = 0.0;
    CHECK(eha_model_set_params(&m, p, M->n_param, NULL) == EHA_OK);
    mass = p[P(M, "load.mass")];
    c = p[P(M, "cylinder.viscous_damping")];
    beta = p[P(M, "fluid.bulk_modulus")];
    v1 = p[P(M, "cylinder.dead_volume_cap")] + ap * 0.05;
    v2 = p[P(M, "cylinder.dead_volume_rod")] + ar * 0.05;
    eha_model_initial_state(&m, 0.0, in, y);
    CHECK(eha_model_jacobian(&m, 0.0, y, in, NULL, jac, nd, &n) == EHA_OK);
    CHECKF(n == 1, "analytic: one evaluation (%d)", n);
    CHECK(jac[0 * nd + 1] == 1.0);
    CHECKF(fabs(jac[1 * nd + 1] + c / mass) < 1e-12 * c / mass, "dv'/dv = -c/m (%g)", jac[1 * nd + 1]);
    CHECKF(fabs(jac[1 * nd + 2] - ap / mass) < 1e-12 * ap / mass, "dv'/dp1 = A_p/m (%g)", jac[1 * nd + 2]);
    CHECKF(fabs(jac[1 * nd + 3] + ar / mass) < 1e-12 * ar / mass, "dv'/dp2 = -A_r/m (%g)", jac[1 * nd + 3]);
    CHECKF(fabs(jac[2 * nd + 1] + beta * ap / v1) < 1e-9 * beta * ap / v1, "dp1'/dv = -beta A_p/V1 (%g)",
           jac[2 * nd + 1]);
    CHECKF(fabs(jac[3 * nd + 1] - beta * ar / v2) < 1e-9 * beta * ar / v2, "dp2'/dv = beta A_r/V2 (%g)",
           jac[3 * nd + 1]);
    CHECKF(jac[0 * nd + 4] == 0.0 && jac[M->n_dyn * nd] == 0.0, "inactive columns and quadrature rows are 0");
    CHECK(eha_model_jacobian(&m, 0.0, y, in, NULL, jac, 3, &n) == EHA_ERR_USAGE);
    CHECK(eha_model_jacobian(&m, 0.0, NULL, in, NULL, jac, nd, &n) == EHA_ERR_NULL);
    y[0] = 0.1 + 50e-6 / ar + 1e-3; /* no rod-side volume left */
    CHECK(eha_model_jacobian(&m, 0.0, y, in, NULL, jac, nd, &n) == EHA_ERR_STATE);
}

/* external tables of any length: linear and zero-order hold, against the
 * hand values of a ramp sampled at 1 ms (value k at t = k ms) */
static void test_table_signals(void)
{
    static double t[5000], v[5000];
    eha_signal s;
    double r[4];
    long k;
    for (k = 0; k < 5000; ++k) { t[k] = 0.001 * (double)k; v[k] = (double)k; }
    memset(&s, 0, sizeof s);
    s.kind = EHA_SIG_TABLE;
    s.xt = t; s.xv = v; s.xn = 5000;
    CHECKF(eha_signal_check(&s) == EHA_OK, "external table ok");
    CHECKF(fabs(eha_signal_value(&s, 1.2345) - 1234.5) < 1e-9, "linear between samples");
    CHECKF(eha_signal_value(&s, -1.0) == 0.0 && eha_signal_value(&s, 9.0) == 4999.0, "held outside");
    eha_signal_eval(&s, 2.0005, r);
    CHECKF(fabs(r[1] - 1000.0) < 1e-6, "slope of the table");
    s.kind = EHA_SIG_HOLD;
    CHECKF(eha_signal_value(&s, 1.2345) == 1234.0, "hold between samples");
    CHECKF(eha_signal_value(&s, 3 * 0.1 - 1e-13) == 300.0, "a sample time a rounding short counts");
    CHECKF(eha_signal_value(&s, 0.0) == 0.0 && eha_signal_value(&s, 100.0) == 4999.0, "hold ends");
    for (k = 0; k < 5000; ++k)
        if (eha_signal_value(&s, 0.0 + (double)k * 0.001) != (double)k) break;
    CHECKF(k == 5000, "every control sample t_k = k ts picks sample k (first miss %ld)", k);
    t[10] = t[9];
    CHECKF(eha_signal_check(&s) == EHA_ERR_PARAM, "non-increasing external times rejected");
    t[10] = 0.010;
    v[7] = NAN;
    CHECKF(eha_signal_check(&s) == EHA_ERR_NONFINITE, "NaN in an external table rejected");
    v[7] = 7.0;
    s.xv = NULL;
    CHECKF(eha_signal_check(&s) == EHA_ERR_NULL, "missing external values rejected");
    memset(&s, 0, sizeof s);
    s.kind = EHA_SIG_HOLD;
    s.n = 2; s.t[0] = 0.0; s.v[0] = 1.0; s.t[1] = 1.0; s.v[1] = 2.0;
    CHECKF(eha_signal_value(&s, 0.99) == 1.0 && eha_signal_value(&s, 1.0) == 2.0, "inline hold");
}

static void test_signals(void)
{
    eha_signal s;
    double r[4];
    memset(&s, 0, sizeof s);
    s.kind = EHA_SIG_STEPS;
    s.offset = 1.0;
    s.n = 2;
    s.t[0] = 1.0; s.v[0] = 2.0;
    s.t[1] = 2.0; s.v[1] = 3.0;
    CHECKF(eha_signal_check(&s) == EHA_OK, "steps ok");
    CHECKF(eha_signal_value(&s, 0.5) == 1.0 && eha_signal_value(&s, 1.0) == 2.0 && eha_signal_value(&s, 5.0) == 3.0, "step values");
    s.t[1] = 0.5;
    CHECKF(eha_signal_check(&s) == EHA_ERR_PARAM, "non-increasing times rejected");
    memset(&s, 0, sizeof s);
    s.kind = EHA_SIG_SINE;
    s.amplitude = 2.0;
    s.frequency = 0.5;
    eha_signal_eval(&s, 0.3, r);
    CHECKF(fabs(r[1] - 2.0 * M_PI * cos(M_PI * 0.3)) < 1e-12, "sine derivative");
    CHECKF(fabs(r[3] + 2.0 * M_PI * M_PI * M_PI * cos(M_PI * 0.3)) < 1e-11, "sine third derivative");
    s.kind = 9;
    CHECKF(eha_signal_check(&s) == EHA_ERR_PARAM, "bad kind rejected");
    test_table_signals();
}

static void test_solvers_land_exactly(void)
{
    double p[EHA_MAXPARAM], y0[EHA_MAXSTATE], y[EHA_MAXSTATE], in[2] = {0.0, 1000.0};
    eha_model m = *M;
    eha_solver s;
    eha_signal load;
    int k, vp = S(M, "pump_vol");
    defaults(p);
    p[P(M, "initial.position")] = 0.05;
    eha_model_set_params(&m, p, M->n_param, NULL);
    memset(&load, 0, sizeof load);
    load.offset = 1000.0;
    eha_model_initial_state(&m, 0.0, in, y0);
    for (k = EHA_RK4; k <= EHA_EXTRAPOLATION; ++k) {
        if (k == 2) continue; /* the removed Rosenbrock */
        memcpy(y, y0, sizeof y);
        CHECKF(eha_solver_init(&s, k, 2e-5, 1e-7) == EHA_OK, "init %d", k);
        CHECKF(eha_solver_advance(&s, &m, 10.0, &load, 0.0, 0.01, y) == EHA_OK, "advance %d", k);
        /* 10 rad/s for 10 ms: the piston moves about eta D/(2 pi) w t / A_p */
        CHECKF(fabs(y[0] - 0.05) < 2e-3 && y[0] > 0.05, "method %d moved forward (%g)", k, y[0]);
        CHECKF(fabs(y[vp] - 0.95 * 24e-6 / (2 * M_PI) * 10.0 * 0.01) < 1e-12, "pumped volume %d", k);
    }
    CHECKF(eha_solver_init(&s, 7, 1e-5, 1e-6) == EHA_ERR_PARAM, "bad method");
    CHECKF(eha_solver_init(&s, 2, 1e-5, 1e-6) == EHA_ERR_PARAM, "removed method 2 refused");
    CHECKF(eha_solver_init(&s, EHA_RK4, 0.0, 1e-6) == EHA_ERR_PARAM, "zero rk4 step");
    eha_solver_init(&s, EHA_RK4, 1e-5, 1e-6);
    CHECKF(eha_solver_advance(&s, &m, NAN, &load, 0.0, 0.01, y) == EHA_ERR_NONFINITE, "NaN command");
    CHECKF(eha_solver_advance(&s, &m, 0.0, &load, 0.01, 0.0, y) == EHA_ERR_USAGE, "backwards step");
}

static void test_runner_reports_failure(void)
{
    static double out[200 * (EHA_NSIMCOL + EHA_MAXOUT)];
    static eha_sim sim;
    double p[EHA_MAXPARAM], t, yf[EHA_MAXSTATE];
    eha_model m = *M;
    eha_solver s;
    eha_signal ref, load, cmd;
    eha_ctrl c;
    double cp[EHA_OL_NPARAM] = {1.0, 104.72};
    long done = 0;
    int rc;
    defaults(p);
    p[P(M, "initial.position")] = 0.05;
    p[P(M, "cylinder.end_stop_stiffness")] = 1.0; /* no end stop to speak of */
    p[P(M, "cylinder.end_stop_damping")] = 0.0;
    p[P(M, "relief.pressure")] = 1e9;
    eha_model_set_params(&m, p, M->n_param, NULL);
    memset(&ref, 0, sizeof ref);
    memset(&load, 0, sizeof load);
    memset(&cmd, 0, sizeof cmd);
    cmd.offset = 104.72;
    eha_solver_init(&s, EHA_EXTRAPOLATION, 1e-5, 1e-6);
    CHECKF(eha_sim_init(&sim, &m, &s, &ref, &load, &cmd, 0.0, 0.01) == EHA_OK, "sim init");
    CHECKF(eha_ctrl_init(&c, EHA_CTRL_OPENLOOP, cp, EHA_OL_NPARAM, 0.01, NULL) == EHA_OK, "ctrl init");
    rc = eha_sim_run(&sim, &c, 200, out, &done);
    CHECKF(rc == EHA_ERR_STATE, "running through the end of the cylinder fails (rc %d)", rc);
    CHECKF(done > 10 && done < 200, "rows before the failure kept (%ld)", done);
    eha_sim_failure(&sim, &t, yf, M->n_dyn);
    CHECKF(t > 0.0 && yf[0] > 0.1, "failure time and state reported (t %g x %g)", t, yf[0]);
}

int main(void)
{
    M = eha_paper();
    defaults(p0);
    test_tables();
    test_validation();
    test_netlist_errors();
    test_equilibrium();
    test_jacobian();
    test_signals();
    test_solvers_land_exactly();
    test_runner_reports_failure();
    return check_report();
}
