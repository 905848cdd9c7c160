/* test_ctrl_mpc.c - unit tests of the linear MPC (eha_ctrl_mpc.c). Known
 * truths, not recorded outputs: the exact ZOH discretisation of systems with
 * a closed-form exponential, the KKT conditions of the box QP, the exactness
 * of the disturbance observer on its own model, offset-free tracking of the
 * linear model under constant disturbances, the box constraint, parameter
 * validation. Built in double and float (-DEHA_REAL_FLOAT). */
#include "eha/eha_ctrl.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "eha_check.h"
#include "eha_ctrl_check.h"

#ifdef EHA_REAL_FLOAT
#define KKT_TOL 1e-3
#define OBS_TOL 1.0
#define POS_TOL 2e-6
#define QP_TOL 1e-3
#else
#define KKT_TOL 1e-7
#define OBS_TOL 1e-6
#define POS_TOL 1e-9
#define QP_TOL 1e-9
#endif

static void test_table_and_checks(void)
{
    const eha_param_desc *t;
    double p[EHA_CTRL_MAXPARAM];
    eha_ctrl c;
    int n, i, bad;
    CHECK(eha_ctrl_params(EHA_CTRL_MPC, &t, &n) == EHA_OK);
    CHECK(n > 0 && n <= EHA_CTRL_MAXPARAM);
    CHECK(strcmp(eha_ctrl_name(EHA_CTRL_MPC), "mpc") == 0);
    for (i = 0; i < n; ++i) CHECK(t[i].def >= t[i].lo && t[i].def <= t[i].hi && t[i].doc[0]);
    n = defaults(EHA_CTRL_MPC, p);
    CHECK(eha_ctrl_init(&c, EHA_CTRL_MPC, p, n, 0.01, &bad) == EHA_OK);
    set(EHA_CTRL_MPC, p, "horizon", 10.5);
    CHECK(eha_ctrl_init(&c, EHA_CTRL_MPC, p, n, 0.01, &bad) == EHA_ERR_PARAM);
    CHECK(bad == key_index(EHA_CTRL_MPC, "horizon"));
    set(EHA_CTRL_MPC, p, "horizon", EHA_MPC_NMAX + 1.0);
    CHECK(eha_ctrl_init(&c, EHA_CTRL_MPC, p, n, 0.01, &bad) == EHA_ERR_PARAM);
    CHECK(bad == key_index(EHA_CTRL_MPC, "horizon"));
    n = defaults(EHA_CTRL_MPC, p);
    set(EHA_CTRL_MPC, p, "annulus_area", 1.0);
    CHECK(eha_ctrl_init(&c, EHA_CTRL_MPC, p, n, 0.01, &bad) == EHA_ERR_PARAM);
    CHECK(bad == key_index(EHA_CTRL_MPC, "annulus_area"));
    n = defaults(EHA_CTRL_MPC, p);
    set(EHA_CTRL_MPC, p, "preview", 4.0);
    CHECK(eha_ctrl_init(&c, EHA_CTRL_MPC, p, n, 0.01, &bad) == EHA_ERR_PARAM);
    CHECK(bad == key_index(EHA_CTRL_MPC, "preview"));
    n = defaults(EHA_CTRL_MPC, p);
    set(EHA_CTRL_MPC, p, "w_x", 0.0);
    set(EHA_CTRL_MPC, p, "w_du", 0.0);
    CHECK(eha_ctrl_init(&c, EHA_CTRL_MPC, p, n, 0.01, &bad) == EHA_ERR_PARAM);
    CHECK(bad == key_index(EHA_CTRL_MPC, "w_x"));
}

/* systems whose exponential is known in closed form */
static void test_discretise_closed_form(void)
{
    double a[5][6], e[5][6], h = 0.013, al = 37.0, b = 5.0, ea;
    memset(a, 0, sizeof a);
    a[0][1] = 1.0; a[1][5] = 1.0;            /* double integrator x' = v, v' = u */
    a[2][2] = -al; a[2][5] = b;              /* first-order lag */
    a[3][4] = 1.0;                           /* a chain without input */
    eha_mpc_discretise(a, h, e);
    ea = exp(-al * h);
    CHECK(fabs(e[0][0] - 1.0) < 1e-15 && fabs(e[0][1] - h) < 1e-15);
    CHECK(fabs(e[0][5] - h * h / 2) < 1e-16 && fabs(e[1][5] - h) < 1e-15);
    CHECKF(fabs(e[2][2] - ea) < 1e-15, "e22 %.17g vs %.17g", e[2][2], ea);
    CHECKF(fabs(e[2][5] - b * (1 - ea) / al) < 1e-15, "e25 %.17g", e[2][5]);
    CHECK(fabs(e[3][4] - h) < 1e-15 && fabs(e[4][4] - 1.0) < 1e-15 && e[4][5] == 0.0);
    /* a lightly damped oscillator with a large h (scaling and squaring) */
    memset(a, 0, sizeof a);
    a[0][1] = 1.0; a[1][0] = -22500.0; a[1][1] = -0.3;
    eha_mpc_discretise(a, 1.0, e);
    {
        double wd = sqrt(22500.0 - 0.0225), s = exp(-0.15);
        double e00 = s * (cos(wd) + 0.15 / wd * sin(wd));
        CHECKF(fabs(e[0][0] - e00) < 1e-11, "oscillator e00 %.17g vs %.17g", e[0][0], e00);
        CHECK(fabs(e[0][1] - s * sin(wd) / wd) < 1e-13);
    }
}

/* random box QPs: the FISTA solution satisfies the KKT conditions (the
 * projected-gradient fixed point x = clip(x - (H x + f) / L)) */
static unsigned lcg(unsigned *s) { *s = *s * 1664525u + 1013904223u; return *s >> 8; }
static double unif(unsigned *s) { return (double)lcg(s) / 16777216.0 * 2.0 - 1.0; }

static void test_fista_kkt(void)
{
    enum { NQ = 12 };
    unsigned seed = 12345;
    int trial;
    for (trial = 0; trial < 50; ++trial) {
        eha_real h[NQ * NQ], f[NQ], x[NQ];
        double a[NQ][NQ], worst = 0.0;
        int n = 2 + trial % (NQ - 1), i, j, k, it, nact = 0;
        eha_real invl, umax = 1;
        for (i = 0; i < n; ++i)
            for (j = 0; j < n; ++j) a[i][j] = unif(&seed);
        for (i = 0; i < n; ++i) {   /* H = A^T A + 0.01 I, f so that a few bounds are active */
            for (j = 0; j < n; ++j) {
                double acc = (i == j) ? 0.01 : 0.0;
                for (k = 0; k < n; ++k) acc += a[k][i] * a[k][j];
                h[i * n + j] = (eha_real)acc;
            }
            f[i] = (eha_real)(3.0 * unif(&seed));
            x[i] = 0;
        }
        invl = eha_mpc_inv_lipschitz(h, n);
        CHECK(invl > 0);
        it = eha_mpc_fista(h, f, n, invl, umax, 20000, (eha_real)1e-12, x);
        CHECK(it >= 1 && it <= 20000);
        for (i = 0; i < n; ++i) {   /* KKT: gradient sign at active bounds, zero inside */
            double g = (double)f[i], r;
            for (j = 0; j < n; ++j) g += (double)h[i * n + j] * (double)x[j];
            CHECK(fabs((double)x[i]) <= (double)umax);
            if (x[i] >= umax) { r = g > 0 ? g : 0; ++nact; }
            else if (x[i] <= -umax) { r = g < 0 ? -g : 0; ++nact; }
            else r = fabs(g);
            if (r > worst) worst = r;
        }
        CHECKF(worst < KKT_TOL, "trial %d n %d: KKT residual %g", trial, n, worst);
        (void)nact;
    }
}

/* The controller on its own prediction model (the dt model, exact ZOH):
 * the disturbance estimates converge to the true constant disturbances and
 * the position to the reference, without offset; |u| never exceeds u_max. */
static void test_closed_loop_on_model(void)
{
    double p[EHA_CTRL_MAXPARAM], ab[5][6], e[5][6], z[5], zn[5];
    eha_ctrl c;
    eha_meas m;
    eha_real u;
    const double dF = 1200.0, dq = -300.0, ap = 3.141592653589793e-4;
    int n = defaults(EHA_CTRL_MPC, p), bad, k, i, j, over = 0;
    double umax = (double)(eha_real)p[key_index(EHA_CTRL_MPC, "u_max")];
    set(EHA_CTRL_MPC, p, "tol", QP_TOL);   /* the offset is zero to the QP's tolerance */
    CHECK(eha_ctrl_init(&c, EHA_CTRL_MPC, p, n, 0.01, &bad) == EHA_OK);
    eha_mpc_model(p, ab);
    eha_mpc_discretise(ab, 0.01, e);
    /* at rest at 10 mm holding 1 kN; then a 30 mm step; the load is 1200 N and
     * an unknown force-rate offset acts from the start */
    z[0] = 0.01; z[1] = 0.0; z[2] = 1000.0; z[3] = dF; z[4] = dq;
    memset(&m, 0, sizeof m);
    for (k = 0; k < 600; ++k) {
        m.t = (eha_real)(k * 0.01);
        m.x = (eha_real)z[0]; m.v = (eha_real)z[1];
        m.p1 = (eha_real)(z[2] / ap); m.p2 = 0;
        m.r[0] = (eha_real)0.04;
        CHECK(eha_ctrl_step(&c, &m, &u) == EHA_OK);
        if (fabs((double)u) > umax) ++over;
        for (i = 0; i < 5; ++i) {
            double acc = e[i][5] * (double)u;
            for (j = 0; j < 5; ++j) acc += e[i][j] * z[j];
            zn[i] = acc;
        }
        memcpy(z, zn, sizeof z);
    }
    CHECK(over == 0);
    CHECKF(fabs((double)c.out.f_hat - dF) < OBS_TOL, "d_F estimate %g vs %g", (double)c.out.f_hat, dF);
    CHECKF(fabs(z[0] - 0.04) < POS_TOL, "offset %g m", z[0] - 0.04);
    /* a far step saturates: the command stays on the box */
    m.r[0] = (eha_real)1.0;
    CHECK(eha_ctrl_step(&c, &m, &u) == EHA_OK);
    CHECK((double)u == umax && c.out.saturated == 1);
}

static void test_nonfinite(void)
{
    double p[EHA_CTRL_MAXPARAM];
    eha_ctrl c;
    eha_meas m;
    eha_real u;
    int n = defaults(EHA_CTRL_MPC, p), bad;
    CHECK(eha_ctrl_init(&c, EHA_CTRL_MPC, p, n, 0.01, &bad) == EHA_OK);
    memset(&m, 0, sizeof m);
    m.x = 0.05; m.r[0] = 0.05;
    m.r[2] = (eha_real)NAN;   /* preview = 2 reads r'' */
    CHECK(eha_ctrl_step(&c, &m, &u) == EHA_ERR_NONFINITE);
    m.r[2] = 0; m.p1 = (eha_real)INFINITY;
    CHECK(eha_ctrl_step(&c, &m, &u) == EHA_ERR_NONFINITE);
}

int main(void)
{
    test_table_and_checks();
    test_discretise_closed_form();
    test_fista_kkt();
    test_closed_loop_on_model();
    test_nonfinite();
    return check_report();
}
