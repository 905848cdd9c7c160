/* eha_solver.c - RK4, Dormand-Prince 5(4) and linearly implicit Euler
 * extrapolation (order 4) integrators. */
#include "eha/eha_solver.h"

#include <math.h>
#include <string.h>

/* a helper inlined into each sized copy of the extrapolation body, so that its
 * sizes are literal there too */
#if defined(__GNUC__)
#define EX_INLINE inline __attribute__((always_inline))
#else
#define EX_INLINE inline
#endif

/* sizes from the model (variable-length arrays on the stack: no heap) */
#define N (c->n)
#define ND (c->nd)
/* nominal magnitudes (the model's state table): absolute error floor = rtol * nominal */
#define nominal (c->m->nominal)

int eha_solver_init(eha_solver *s, int method, double h, double rtol)
{
    if (!s) return EHA_ERR_NULL;
    memset(s, 0, sizeof *s);
    if (method < EHA_RK4 || method > EHA_EXTRAPOLATION || method == 2) return EHA_ERR_PARAM;
    if (!isfinite(h) || h < 0.0 || (method == EHA_RK4 && !(h > 0.0))) return EHA_ERR_PARAM;
    if (method != EHA_RK4 && !(rtol > 1e-14 && rtol < 1.0)) return EHA_ERR_PARAM;
    s->method = method;
    s->h = h;
    s->rtol = rtol;
    s->h_min = 1e-12;
    s->h_max = 0.0;
    s->max_steps = 1000000;
    s->h_next = h;
    s->n_watch = 0;
    s->watch_max = -HUGE_VAL;
    return EHA_OK;
}

int eha_solver_set_error_estimate(eha_solver *s, int refined)
{
    if (!s) return EHA_ERR_NULL;
    if (refined != 0 && refined != 1) return EHA_ERR_PARAM;
    s->refine = refined;
    return EHA_OK;
}

typedef struct {
    const eha_model *m;
    const eha_signal *load;
    double u;
    eha_solver *s;
    int n, nd;
    double t_load, f_load; /* the load at the last time asked for (the Jacobian's
                            * columns all ask at one time) */
} ctx;

static int f(ctx *c, double t, const double *y, double *dy)
{
    double in[EHA_NINPUT];
    in[EHA_IN_U] = c->u;
    if (c->load && t != c->t_load) {
        c->t_load = t;
        c->f_load = eha_signal_value(c->load, t);
    }
    in[EHA_IN_F] = c->f_load;
    c->s->stats.rhs_evals++;
    return eha_model_rhs(c->m, t, y, in, dy);
}

static int fail(eha_solver *s, int status, double t, const double *y)
{
    int i;
    s->fail_status = status;
    s->fail_t = t;
    for (i = 0; i < s->n_fail; ++i) s->fail_y[i] = y[i];
    return status;
}

/* an accepted state: the watched states' running maximum (eha_solver.h:
 * the in-loop extremum of the pressures, between samples included), then
 * the physical-range check (the model's check callback) */
static inline int accepted(eha_solver *s, const eha_model *m, const double *y)
{
    int i;
    for (i = 0; i < s->n_watch; ++i)
        if (y[s->watch[i]] > s->watch_max) s->watch_max = y[s->watch[i]];
    return eha_model_check(m, y);
}

static double err_norm(const ctx *c, const eha_solver *s, const double *y0, const double *y1, const double *e)
{
    int i;
    double m = 0.0;
    for (i = 0; i < ND; ++i) {
        double a = fabs(y0[i]) > fabs(y1[i]) ? fabs(y0[i]) : fabs(y1[i]);
        double r = fabs(e[i]) / (s->rtol * (a + nominal[i]));
        if (r > m || r != r) m = r;
    }
    return m;
}

/* ---------------- RK4 ---------------- */
static int rk4(eha_solver *s, ctx *c, double t0, double t1, double *y)
{
    double k1[N], k2[N], k3[N], k4[N], yt[N];
    double span = t1 - t0, h;
    double nn = floor(span / s->h + 0.5);
    long n, k;
    int i, rc;
    /* the same budget as the adaptive methods: never more than max_steps */
    if (!(nn <= (double)s->max_steps)) return fail(s, EHA_ERR_STEP, t0, y);
    n = (long)nn;
    if (n < 1) n = 1;
    h = span / (double)n;
    for (k = 0; k < n; ++k) {
        double t = t0 + (double)k * h;
        if ((rc = f(c, t, y, k1)) != EHA_OK) return fail(s, rc, t, y);
        for (i = 0; i < N; ++i) yt[i] = y[i] + 0.5 * h * k1[i];
        if ((rc = f(c, t + 0.5 * h, yt, k2)) != EHA_OK) return fail(s, rc, t, y);
        for (i = 0; i < N; ++i) yt[i] = y[i] + 0.5 * h * k2[i];
        if ((rc = f(c, t + 0.5 * h, yt, k3)) != EHA_OK) return fail(s, rc, t, y);
        for (i = 0; i < N; ++i) yt[i] = y[i] + h * k3[i];
        if ((rc = f(c, t + h, yt, k4)) != EHA_OK) return fail(s, rc, t, y);
        for (i = 0; i < N; ++i) y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        s->stats.steps++;
        if ((rc = accepted(s, c->m, y)) != EHA_OK) return fail(s, rc, t + h, y);
    }
    return EHA_OK;
}

static double first_step(eha_solver *s, double span)
{
    double h = s->h_next > 0.0 ? s->h_next : (s->h > 0.0 ? s->h : 1e-5);
    if (s->h_max > 0.0 && h > s->h_max) h = s->h_max;
    if (h > span) h = span;
    return h;
}

/* ---------------- Dormand-Prince 5(4) ---------------- */
static int dopri5(eha_solver *s, ctx *c, double t0, double t1, double *y)
{
    static const double c2 = 1.0 / 5, c3 = 3.0 / 10, c4 = 4.0 / 5, c5 = 8.0 / 9;
    static const double a21 = 1.0 / 5;
    static const double a31 = 3.0 / 40, a32 = 9.0 / 40;
    static const double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
    static const double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561, a54 = -212.0 / 729;
    static const double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247, a64 = 49.0 / 176, a65 = -5103.0 / 18656;
    static const double b1 = 35.0 / 384, b3 = 500.0 / 1113, b4 = 125.0 / 192, b5 = -2187.0 / 6784, b6 = 11.0 / 84;
    static const double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920, e5 = -17253.0 / 339200, e6 = 22.0 / 525, e7 = -1.0 / 40;
    double k1[N], k2[N], k3[N], k4[N], k5[N], k6[N], k7[N], yt[N], yn[N], er[N];
    double t = t0, h = first_step(s, t1 - t0);
    long nst = 0;
    int i, rc, have_k1 = 0;
    while (t < t1) {
        double err, fac;
        int last = 0;
        if (++nst > s->max_steps) return fail(s, EHA_ERR_STEP, t, y);
        if (h >= t1 - t || t + h >= t1 - 1e-12 * (t1 - t0)) { h = t1 - t; last = 1; }
        if (!have_k1) { if ((rc = f(c, t, y, k1)) != EHA_OK) return fail(s, rc, t, y); have_k1 = 1; }
        for (i = 0; i < N; ++i) yt[i] = y[i] + h * a21 * k1[i];
        rc = f(c, t + c2 * h, yt, k2);
        if (rc == EHA_OK) { for (i = 0; i < N; ++i) yt[i] = y[i] + h * (a31 * k1[i] + a32 * k2[i]); rc = f(c, t + c3 * h, yt, k3); }
        if (rc == EHA_OK) { for (i = 0; i < N; ++i) yt[i] = y[i] + h * (a41 * k1[i] + a42 * k2[i] + a43 * k3[i]); rc = f(c, t + c4 * h, yt, k4); }
        if (rc == EHA_OK) { for (i = 0; i < N; ++i) yt[i] = y[i] + h * (a51 * k1[i] + a52 * k2[i] + a53 * k3[i] + a54 * k4[i]); rc = f(c, t + c5 * h, yt, k5); }
        if (rc == EHA_OK) { for (i = 0; i < N; ++i) yt[i] = y[i] + h * (a61 * k1[i] + a62 * k2[i] + a63 * k3[i] + a64 * k4[i] + a65 * k5[i]); rc = f(c, t + h, yt, k6); }
        if (rc == EHA_OK) { for (i = 0; i < N; ++i) yn[i] = y[i] + h * (b1 * k1[i] + b3 * k3[i] + b4 * k4[i] + b5 * k5[i] + b6 * k6[i]); rc = f(c, t + h, yn, k7); }
        if (rc != EHA_OK) {
            s->stats.rejected++;
            h *= 0.25;
            if (h < s->h_min) return fail(s, rc, t, y);
            continue;
        }
        for (i = 0; i < N; ++i)
            er[i] = h * (e1 * k1[i] + e3 * k3[i] + e4 * k4[i] + e5 * k5[i] + e6 * k6[i] + e7 * k7[i]);
        err = err_norm(c, s, y, yn, er);
        if (err != err) err = 1e10;
        if (err <= 1.0) {
            /* Hairer's stiffness indicator h |lambda| ~ |k7 - k6| / |yn - yt| */
            double num = 0.0, den = 0.0;
            for (i = 0; i < ND; ++i) {
                double a = (k7[i] - k6[i]) / nominal[i], b = (yn[i] - yt[i]) / nominal[i];
                num += a * a; den += b * b;
            }
            if (den > 0.0 && h * h * num / den > 3.25 * 3.25) s->stats.stiff_hits++;
            t = last ? t1 : t + h;
            memcpy(y, yn, sizeof yn);
            memcpy(k1, k7, sizeof k7);
            s->stats.steps++;
            if ((rc = accepted(s, c->m, y)) != EHA_OK) return fail(s, rc, t, y);
            fac = err > 0.0 ? 0.9 * pow(err, -0.2) : 5.0;
            if (fac > 5.0) fac = 5.0;
            if (!last || fac < 1.0) h *= fac;
            if (s->h_max > 0.0 && h > s->h_max) h = s->h_max;
            if (last) s->h_next = h;
        } else {
            s->stats.rejected++;
            fac = 0.9 * pow(err, -0.2);
            if (fac < 0.2) fac = 0.2;
            h *= fac;
            if (h < s->h_min) return fail(s, EHA_ERR_STEP, t, y);
        }
    }
    return EHA_OK;
}

/* Number of active dynamic states: the servo states (the last two) are
 * constant and unused for an ideal servo, the acceleration state for a
 * first-order one, so their Jacobian rows and columns vanish and the implicit
 * methods factor only the leading nd x nd block. */
#define active_dim(m) ((m)->n_active)

/* Jacobian of f with respect to the active dynamic states (the model's:
 * analytic blocks or finite differences, eha_model_jacobian) and, for a
 * time-dependent load, the explicit time derivative tt = df/dt by a forward
 * difference; f0 = f(t, y). */
static int jacobian(eha_solver *s, ctx *c, double t, const double *y, const double *f0,
                    int tdep, double jac[N][ND], double *tt)
{
    double ft[N], in[EHA_NINPUT];
    int i, rc, nrhs = 0;
    in[EHA_IN_U] = c->u;
    in[EHA_IN_F] = c->load ? eha_signal_value(c->load, t) : 0.0;
    rc = eha_model_jacobian(c->m, t, y, in, f0, &jac[0][0], ND, &nrhs);
    s->stats.rhs_evals += nrhs;
    if (rc != EHA_OK) return rc;
    for (i = 0; i < N; ++i) tt[i] = 0.0;
    if (tdep) {
        double dt = 1.4901161193847656e-08 * (fabs(t) + 1.0);
        if ((rc = f(c, t + dt, y, ft)) != EHA_OK) return rc;
        for (i = 0; i < N; ++i) tt[i] = (ft[i] - f0[i]) / dt;
    }
    s->stats.jac_evals++;
    return EHA_OK;
}

/* ---------------- W = I - hd J on the active block ----------------
 * LU with partial pivoting of the leading nd x nd block, in place. The
 * reciprocals of the pivots are kept in dinv so that the solves, done many
 * times per factorisation, multiply instead of divide (a division costs
 * about 5x a multiplication and sits on the serial chain of the back
 * substitution). The _n functions are written for any nd; the callers pass
 * the common 4 x 4 block (ideal servo) as a literal constant, so that the
 * compiler inlines and fully unrolls that case. */
static inline int w_factor_n(int ld, double a[][ld], double *dinv, int *piv, double jac[][ld],
                             double hd, int nd)
{
    int i, j, k;
    for (i = 0; i < nd; ++i)
        for (j = 0; j < nd; ++j) a[i][j] = (i == j ? 1.0 : 0.0) - hd * jac[i][j];
    for (k = 0; k < nd; ++k) {
        int p = k;
        double m = fabs(a[k][k]), inv;
        for (i = k + 1; i < nd; ++i)
            if (fabs(a[i][k]) > m) { m = fabs(a[i][k]); p = i; }
        if (!(m > 0.0)) return EHA_ERR_SINGULAR;
        piv[k] = p;
        if (p != k)
            for (j = 0; j < nd; ++j) { double tmp = a[k][j]; a[k][j] = a[p][j]; a[p][j] = tmp; }
        inv = 1.0 / a[k][k];
        dinv[k] = inv;
        for (i = k + 1; i < nd; ++i) {
            double l = a[i][k] * inv;
            a[i][k] = l;
            for (j = k + 1; j < nd; ++j) a[i][j] -= l * a[k][j];
        }
    }
    return EHA_OK;
}

static inline void lu_solve_n(int ld, double a[][ld], const double *dinv, const int *piv,
                              double *b, int nd)
{
    int i, j;
    for (i = 0; i < nd; ++i) {
        double tmp = b[piv[i]];
        b[piv[i]] = b[i];
        b[i] = tmp;
    }
    for (i = 1; i < nd; ++i)
        for (j = 0; j < i; ++j) b[i] -= a[i][j] * b[j];
    for (i = nd - 1; i >= 0; --i) {
        for (j = i + 1; j < nd; ++j) b[i] -= a[i][j] * b[j];
        b[i] *= dinv[i];
    }
}

/* ld: the row length of a and jac (the dynamic-state count) */
static inline int w_factor(int ld, double a[][ld], double *dinv, int *piv, double jac[][ld],
                           double hd, int nd)
{
    return nd == 4 ? w_factor_n(ld, a, dinv, piv, jac, hd, 4)
         : nd == 6 && ld >= 6 ? w_factor_n(ld, a, dinv, piv, jac, hd, 6) : w_factor_n(ld, a, dinv, piv, jac, hd, nd);
}

static inline void lu_solve(int ld, double a[][ld], const double *dinv, const int *piv, double *b,
                            int nd)
{
    if (nd == 4) lu_solve_n(ld, a, dinv, piv, b, 4);
    else lu_solve_n(ld, a, dinv, piv, b, nd);
}

/* The active block's rows that vanish (a state whose rate does not depend on
 * any active state there, e.g. a cavity volume while its line is above the
 * vapour pressure): their rows of W = I - hs J are unit rows, so each such
 * state's increment is its right-hand side, and the other states solve the
 * smaller system W_rr d_r = b_r + hs J_rz b_z. w_couple lists the coupled
 * states (act, m of them) and the free ones (fre, nd - m), and gathers the
 * coupled block into jc when there are free states; with none (m = nd: the
 * paper's circuit) the solver runs exactly the full-block code. */
static inline int w_couple(int ld, double jac[][ld], int nd, int *act, int *fre, double jc[][ld])
{
    int i, j, m = 0, nf = 0;
    for (i = 0; i < nd; ++i) {
        int nz = 0;
        for (j = 0; j < nd; ++j) nz |= jac[i][j] != 0.0;
        if (nz) act[m++] = i;
        else fre[nf++] = i;
    }
    if (m < nd)
        for (i = 0; i < m; ++i)
            for (j = 0; j < m; ++j) jc[i][j] = jac[act[i]][act[j]];
    return m;
}

static EX_INLINE void w_solve_reduced(int ld, double a[][ld], const double *dinv, const int *piv, double *b,
                            int nd, int m, const int *act, const int *fre, double jac[][ld], double hs)
{
    double bc[EHA_MAXSTATE];
    int i, q;
    for (i = 0; i < m; ++i) bc[i] = b[act[i]];
    for (q = 0; q < nd - m; ++q) {
        double bz = b[fre[q]];
        if (bz == 0.0) continue; /* a free state at rest (a cavity's rate is 0): nothing to add */
        for (i = 0; i < m; ++i) bc[i] += hs * jac[act[i]][fre[q]] * bz;
    }
    /* eha-drive without cavitation: 6 coupled states, as a literal size */
    if (m == 6) lu_solve_n(ld, a, dinv, piv, bc, 6);
    else lu_solve(ld, a, dinv, piv, bc, m);
    for (i = 0; i < m; ++i) b[act[i]] = bc[i];
}

/* the solve with W's factors: the full block exactly as without free states,
 * else the reduced system */
static inline void w_solve(int ld, double a[][ld], const double *dinv, const int *piv, double *b,
                           int nd, int m, const int *act, const int *fre, double jac[][ld], double hs)
{
    if (m == nd) lu_solve(ld, a, dinv, piv, b, nd);
    else w_solve_reduced(ld, a, dinv, piv, b, nd, m, act, fre, jac, hs);
}

/* ---------------- linearly implicit Euler extrapolation (order 4) ----------
 * Deuflhard's linearly implicit Euler with the harmonic step sequence
 * n = 1, 2, 3, 4 and polynomial extrapolation in h (Hairer & Wanner, Solving
 * ODEs II, IV.9): T_j1 = n_j substeps of y_{i+1} = y_i + (I - hJ)^-1 h f(t_i, y_i)
 * (+ h^2 T for the explicit time dependence), T_{j,k+1} = T_{j,k} + (T_{j,k} -
 * T_{j-1,k}) / (n_j / n_{j-k} - 1). T_44 is of order 4, T_44 - T_43 estimates
 * the error. One Jacobian per step, four small LU factorisations. */
#define EX_K 4
#ifndef EX_JAC_REUSE
#define EX_JAC_REUSE 4
#endif
#ifndef EX_LIN
#define EX_LIN 1000.0
#endif
/* 1 / (n_k / n_m - 1) = (m + 1) / (k - m) for the harmonic sequence (0-based
 * k > m): the tableau multiplies instead of divides */
static const double ex_inv[EX_K][EX_K] = {
    {0.0, 0.0, 0.0, 0.0},
    {1.0, 0.0, 0.0, 0.0},
    {0.5, 2.0, 0.0, 0.0},
    {1.0 / 3.0, 1.0, 3.0, 0.0}};
/* The quadratures (states ND..N-1) are explicit Euler sums in every row, so
 * their extrapolated value T_44 is one fixed combination of the four rows'
 * increments S_j: T_44 = y + sum_j w_j S_j with the Aitken-Neville weights
 * w_j = prod_{l != j} n_j / (n_j - n_l) of n = 1, 2, 3, 4 (-1/6, 4, -27/2,
 * 32/3; they sum to one). With S_j = h_j sum_m f_jm + n_j h_j^2 T (h_j = h /
 * n_j), T_44 = y + h sum_j (w_j / n_j) sum_m f_jm + h^2 T sum_j w_j / n_j:
 * the substeps only add f (ex_wn = w_j / n_j, ex_wt = their sum). The
 * tableau, the copies and the error norm then run over the ND dynamic states
 * only. */
static const double ex_wn[EX_K] = {-1.0 / 6.0, 2.0, -4.5, 8.0 / 3.0};
static const double ex_wt = -1.0 / 6.0 + 2.0 - 4.5 + 8.0 / 3.0;

/* 0.9 err^(-1/4), the step factor of an order-4 estimate, without pow */
static double ex_fac(double err) { return 0.9 / sqrt(sqrt(err)); }

/* The body is written once over the sizes n_ (states) and nd_ (dynamic
 * states); extrapolation() calls it with the common sizes as literal
 * constants (the paper's circuit: 16 states, 6 dynamic), so that the compiler
 * unrolls that case's loops, and with the model's sizes otherwise. */
#undef N
#undef ND
#define N n_
#define ND nd_
static inline int ex_body(eha_solver *s, ctx *c, double t0, double t1, double *y, const int n_,
                          const int nd_)
{
    double jac[N][ND], jc[ND][ND], f0[N], f1[N], ft[N], yt[N], yn[N], tt[N], er[N];
    double tab[EX_K][ND], qrow[EX_K][N];
    double wa[2][ND][ND], wd[2][ND]; /* W factors: row 1 (kept for the error filter), rows 2..4 */
    int wp[2][ND], act[ND], fre[ND], na;
    double t = t0, h = first_step(s, t1 - t0), h_full;
    long nst = 0;
    int i, j, k, rc, have_f0 = 0, jac_age = EX_JAC_REUSE, rejected = 0, nd = active_dim(c->m);
    int reuse = EX_JAC_REUSE, calm = 0, stale = 0, first = 1; /* first: a sample's first step or one after a rejection */
    int tdep = c->load && (c->load->kind == EHA_SIG_SINE || c->load->kind == EHA_SIG_TABLE);
    memset(jac, 0, sizeof jac);
    memset(tt, 0, sizeof tt);
    na = nd;
    while (t < t1) {
        double err = 0.0, fac;
        int last = 0;
        if (++nst > s->max_steps) return fail(s, EHA_ERR_STEP, t, y);
        /* land on t1: stretch the step by up to 10 % rather than leave a
         * sliver (a full step's work for a few microseconds) */
        h_full = h;
        if (1.1 * h >= t1 - t || t + h >= t1 - 1e-12 * (t1 - t0)) { h = t1 - t; last = 1; }
        if (!have_f0) { if ((rc = f(c, t, y, f0)) != EHA_OK) return fail(s, rc, t, y); have_f0 = 1; }
        /* the linearly implicit Euler keeps its h-expansion (hence the
         * extrapolation its order) for any fixed matrix: J is re-evaluated
         * only every EX_JAC_REUSE steps or after a rejected step, the
         * Jacobian-validity test below guarding stability */
        if (jac_age >= reuse || rejected) {
            jac_age = 0;
            if ((rc = jacobian(s, c, t, y, f0, tdep, jac, tt)) != EHA_OK) return fail(s, rc, t, y);
            na = w_couple(ND, jac, nd, act, fre, jc);
        }
        ++jac_age;
        rejected = 0;
        stale = 0;
        memcpy(yt, y, sizeof yt); /* the quadratures of yt stay at y: nothing reads them */
        for (;;) {
            rc = EHA_OK;
            for (k = 0; k < EX_K && rc == EHA_OK; ++k) {
                int nsub = k + 1, m;
                double hs = h / (double)nsub, hs2 = hs * hs;
                rc = na == nd ? w_factor(ND, wa[k > 0], wd[k > 0], wp[k > 0], jac, hs, nd)
                              : w_factor(ND, wa[k > 0], wd[k > 0], wp[k > 0], jc, hs, na);
                if (rc != EHA_OK) break;
                memcpy(yt, y, ND * sizeof yt[0]);
                for (m = 0; m < nsub; ++m) {
                    const double *fm = f0;
                    if (m > 0) {
                        if ((rc = f(c, t + (double)m * hs, yt, ft)) != EHA_OK) break;
                        fm = ft;
                        for (i = ND; i < N; ++i) qrow[k][i] += ft[i];
                    } else {
                        memcpy(qrow[k] + ND, f0 + ND, (N - ND) * sizeof f0[0]);
                    }
                    for (i = 0; i < ND; ++i) er[i] = hs * fm[i] + hs2 * tt[i];
                    /* any fixed matrix keeps the h-expansion, so the rows
                     * without feedback (inactive servo states) are explicit */
                    w_solve(ND, wa[k > 0], wd[k > 0], wp[k > 0], er, nd, na, act, fre, jac, hs);
                    for (i = 0; i < ND; ++i) yt[i] += er[i];
                }
                if (rc != EHA_OK) break;
                memcpy(tab[k], yt, sizeof tab[k]);
                /* extrapolate: tab[k-1..0] hold the previous row, update in
                 * place; then tab[0] is T_{k+1,k+1}, tab[1] T_{k+1,k} */
                for (m = k - 1; m >= 0; --m) {
                    double r = ex_inv[k][m];
                    for (i = 0; i < ND; ++i) tab[m][i] = tab[m + 1][i] + (tab[m + 1][i] - tab[m][i]) * r;
                }
            }
            if (rc == EHA_OK) {
                for (i = 0; i < ND; ++i) er[i] = tab[0][i] - tab[1][i];
                /* Shampine's filter: the estimate through (I - hJ)^-1 (row 1's
                 * factors). A stiff component, e.g. the ~15 us layer of a line
                 * open to tank after each command jump, leaves an error
                 * c / (h |lambda|) in T_44 - T_43 that is real but damped by
                 * the next step; unfiltered it is nearly independent of h, and
                 * each sample began with a cascade of rejected steps down to
                 * h ~ 1 / |lambda|. Non-stiff components (h |lambda| << 1) pass
                 * unchanged. */
                w_solve(ND, wa[0], wd[0], wp[0], er, nd, na, act, fre, jac, h);
                err = err_norm(c, s, y, tab[0], er);
                if (err != err) err = 1e10;
                if (err > 1.0 && first && s->refine) {
                    /* the refined estimate (eha_solver.h): filtered once more */
                    w_solve(ND, wa[0], wd[0], wp[0], er, nd, na, act, fre, jac, h);
                    err = err_norm(c, s, y, tab[0], er);
                    if (err != err) err = 1e10;
                }
            } else {
                err = 1e10;
            }
            if (err <= 1.0) {
                /* Jacobian validity: a valve that opens or closes inside the
                 * step makes the frozen J wrong and the extrapolation error
                 * estimate unreliable. Reject the step when the neglected
                 * nonlinearity h (f(y1) - f(y0) - J (y1 - y0) - h df/dt) exceeds the
                 * tolerance by more than EX_LIN. f(y1) is reused as the next f0. */
                double lin;
                memcpy(yn, tab[0], sizeof tab[0]);
                for (i = ND; i < N; ++i) {
                    double acc = ex_wt * h * tt[i];
                    for (k = 0; k < EX_K; ++k) acc += ex_wn[k] * qrow[k][i];
                    yn[i] = y[i] + h * acc;
                }
                if ((rc = f(c, t + h, yn, f1)) == EHA_OK) {
                    for (i = 0; i < ND; ++i) {
                        double acc = f1[i] - f0[i] - tt[i] * h;
                        for (j = 0; j < ND; ++j) acc -= jac[i][j] * (yn[j] - y[j]);
                        er[i] = h * acc;
                    }
                    lin = err_norm(c, s, y, yn, er) / EX_LIN;
                    if (lin != lin) lin = 1e10;
                } else {
                    lin = 1e10;
                }
                if (lin <= 1.0) break;
                err = lin;
                stale = 1;
                s->stats.stiff_hits++;
            }
            s->stats.rejected++;
            first = 1;
            fac = rc == EHA_OK ? ex_fac(err) : 0.25;
            if (fac < 0.2) fac = 0.2;
            h *= fac;
            last = 0;
            if (h < s->h_min) return fail(s, rc == EHA_OK ? EHA_ERR_STEP : rc, t, y);
            if (jac_age > 1) {
                /* retry with a fresh J. A J that went stale within a step or
                 * two (a valve in its band) would fail the next steps too, each
                 * failure costing a whole step: refresh J every step for a
                 * while, then stretch the reuse again */
                if (stale) { reuse = 1; calm = 0; }
                rejected = 1;
                break;
            }
        }
        if (rejected) continue;
        first = 0;
        if (reuse < EX_JAC_REUSE && ++calm >= EX_JAC_REUSE) { ++reuse; calm = 0; }
        t = last ? t1 : t + h;
        memcpy(y, yn, sizeof yn);
        memcpy(f0, f1, sizeof f1);
        s->stats.steps++;
        if ((rc = accepted(s, c->m, y)) != EHA_OK) return fail(s, rc, t, y);
        fac = err > 0.0 ? ex_fac(err) : 4.0;
        if (fac > 4.0) fac = 4.0;
        if (!last || fac < 1.0) h *= fac;
        /* a last step cut short to land on t1 says little about the next
         * sample: carry the longer of its proposal and the uncut step */
        if (last && h < h_full && h_full < t1 - t0) h = h_full;
        if (s->h_max > 0.0 && h > s->h_max) h = s->h_max;
        if (last) s->h_next = h;
    }
    return EHA_OK;
}

#undef N
#undef ND
#define N (c->n)
#define ND (c->nd)

static int extrapolation(eha_solver *s, ctx *c, double t0, double t1, double *y)
{
    if (c->n == 16 && c->nd == 6) return ex_body(s, c, t0, t1, y, 16, 6);
    /* the same circuit with its energy ledger on (16 more quadratures) */
    if (c->n == 32 && c->nd == 6) return ex_body(s, c, t0, t1, y, 32, 6);
    if (c->n == 17 && c->nd == 6) return ex_body(s, c, t0, t1, y, 17, 6); /* its heat only */
    if (c->n == 22 && c->nd == 9) return ex_body(s, c, t0, t1, y, 22, 9); /* eha-drive */
    return ex_body(s, c, t0, t1, y, c->n, c->nd);
}

int eha_solver_advance(eha_solver *s, const eha_model *m, double u,
                       const eha_signal *load, double t0, double t1, double *y)
{
    ctx c;
    if (!s || !m || !y) return EHA_ERR_NULL;
    if (!m->ready || m->n_state < 1) return EHA_ERR_USAGE;
    s->n_fail = m->n_dyn;
    if (!isfinite(u)) return fail(s, EHA_ERR_NONFINITE, t0, y);
    if (!(t1 > t0) || !isfinite(t1)) return EHA_ERR_USAGE;
    c.m = m;
    c.n = m->n_state;
    c.nd = m->n_dyn;
    c.load = load;
    c.t_load = NAN;
    c.f_load = 0.0;
    c.u = u;
    c.s = s;
    s->fail_status = EHA_OK;
    switch (s->method) {
    case EHA_RK4: return rk4(s, &c, t0, t1, y);
    case EHA_DOPRI5: return dopri5(s, &c, t0, t1, y);
    case EHA_EXTRAPOLATION: return extrapolation(s, &c, t0, t1, y);
    default: return EHA_ERR_USAGE;
    }
}
