/* eha_ctrl_smc.c - sliding-mode family for the EHA, relative degree 3:
 *   "smc"   classic SMC, fixed f_hat = a0, hitting law eta sgn(s) or eta sat(s/psi)
 *   "asmc"  adaptive SMC: f_hat = A_hat^T B(t) (Fourier basis), A_hat' = -(1/q_a) s B
 *   "afsmc" adaptive fuzzy SMC: same A_hat, u_hit = r_hat phi(s) (7-label fuzzy
 *           partition, centre-average defuzzification), r_hat' = g_n s phi(s) / delta_2
 *
 * Derivation, sign conventions, discretisation and the table of the paper's
 * equation errors: docs/controllers.md.
 *
 * Conventions: e = x_ref - x, s = e'' + 2 lambda e' + lambda^2 e [m/s^2].
 * Plant x''' = f + g u + d, g ~ g_n. Control u [rad/s of pump speed]:
 *   u_eq  = (x_ref''' - f_hat + 2 lambda e'' + lambda^2 e') / g_n
 *   u_hit = eta sgn(s) | eta sat(s/psi)        (smc, asmc; eta in rad/s)
 *   u_hit = r_hat phi(s)                       (afsmc; r_hat in rad/s, phi in [-3, 3])
 *   u     = sat(u_eq + u_hit, u_max)
 * Adaptation (forward Euler at the sample time dt, applied after u_k is formed,
 * so u_k uses A_hat_k and r_hat_k):
 *   A_{k+1} = Pi_amax( A_k - dt [ s_k B_k / q_a + sigma_a (A_k - A_init) ] )
 *   r_{k+1} = Pi_[r_min, r_max]( r_k + dt [ g_n s_k phi(s_k) / delta_2 - sigma_r (r_k - r0) ] )
 * both frozen for the sample when freeze_on_saturation = 1, the output is
 * saturated and s_k has the sign of u_raw (conditional adaptation / anti-windup).
 *
 * No heap, no I/O, no mutable globals; C11; double or float (EHA_REAL_FLOAT). */
#include "eha/eha_ctrl.h"

#include <math.h>
#include <string.h>

/* ---------------------------------------------------------------------------
 * Parameter tables. X(ID, key, unit, default, lo, hi, doc).
 * Default plant operating point for g_n: paper preset (m = 100 kg, piston 20 mm,
 * beta = 1.5 GPa, eta_v = 0.95, D = 24 cc/rev, V01 = 50 cm^3) at x = 50 mm,
 * cap-side term only (the rod line is open to tank through its POCV when the
 * 1 kN load holds the cap side pressurised):
 *   g_n = beta eta_v (D / 2 pi) A_p / (m (V01 + A_p x)) = 260.24 (m/s^3)/(rad/s).
 * --------------------------------------------------------------------------- */
#define EHA_GN_DEFAULT 260.2424295251446
#define EHA_UMAX_DEFAULT 104.71975511965977
#define EHA_NHARM_MAX 32

#define SMC_COMMON(X) \
    X(LAMBDA, "lambda", "1/s", 10.0, 1e-6, 1e6, "sliding-surface bandwidth: s = e'' + 2 lambda e' + lambda^2 e (double pole at -lambda)") \
    X(GN, "g_n", "m/s**3/(rad/s)", EHA_GN_DEFAULT, 1e-9, 1e12, "nominal input gain g_n of x''' = f + g u (default: paper plant at x = 50 mm, cap side only)") \
    X(UMAX, "u_max", "rad/s", EHA_UMAX_DEFAULT, 1e-9, 1e9, "output saturation (servo speed limit, 1000 rpm)") \
    X(SENSING, "sensing", "", 0.0, 0.0, 1.0, "0: ideal sensors (v, a from the measurement); 1: position only, v and a from a 3rd-order observer") \
    X(OBS_BW, "observer_bandwidth", "rad/s", 30.0, 1e-3, 1e6, "sensing = 1: triple pole of the position observer (z = exp(-w dt))") \
    X(PREFILTER, "prefilter_tau", "s", 0.0, 0.0, 1e4, "reference prefilter 1/(tau s + 1)^3 giving r, r', r'', r'''; 0 = off (use the reference's own derivatives)") \
    X(A0, "a0", "m/s**3", 0.0, -1e12, 1e12, "smc: the fixed estimate f_hat; asmc/afsmc: initial value of the constant Fourier coefficient")

#define SMC_HIT(X, PSIDEF) \
    X(ETA, "eta", "rad/s", 1.5, 0.0, 1e9, "hitting gain in pump-speed units (paper's eta / g_n): u_hit = eta sgn(s) or eta sat(s/psi)") \
    X(PSI, "psi", "m/s**2", PSIDEF, 0.0, 1e9, "boundary-layer thickness; 0 = sign function (eq. 17), > 0 = sat(s/psi) (eq. 25)")

#define SMC_ADAPT(X) \
    X(HARM, "harmonics", "", 1.0, 0.0, (double)EHA_NHARM_MAX, "number n of Fourier harmonics in B(t) (2n+1 basis functions)") \
    X(PERIOD, "period", "s", 10.0, 1e-6, 1e9, "fundamental period T of the Fourier basis") \
    X(QA, "q_a", "s**2", 5.0e-4, 1e-12, 1e12, "adaptation 'inertia' Q_A (= delta_1) of A_hat' = -(1/q_a) s B") \
    X(AMAX, "a_max", "m/s**3", 3.0e4, 0.0, 1e12, "projection bound |a_i| <= a_max on every Fourier coefficient; 0 = no bound") \
    X(SIGMA_A, "sigma_a", "1/s", 0.0, 0.0, 1e6, "leakage (sigma-modification) of A_hat towards its initial value; 0 = off") \
    X(FREEZE, "freeze_on_saturation", "", 1.0, 0.0, 1.0, "1: freeze adaptation while the output is saturated in the direction s drives it")

#define SMC_FUZZY(X) \
    X(SMAX, "s_max", "m/s**2", 1.0, 1e-12, 1e12, "fuzzy universe [-s_max, s_max]: NB/PB centres at -/+ s_max (saturated outside)") \
    X(B1, "mf_b1", "", 1.0 / 3.0, 1e-6, 1.0, "centre of PS (and -NS) as a fraction of s_max; uniform = 1/3") \
    X(B2, "mf_b2", "", 2.0 / 3.0, 1e-6, 1.0, "centre of PM (and -NM) as a fraction of s_max; uniform = 2/3; must exceed mf_b1 and be < 1") \
    X(DELTA2, "delta_2", "m**2/(rad**2*s**2)", 5.0e4, 1e-12, 1e12, "adaptation 'inertia' of r_hat' = g_n s phi(s) / delta_2") \
    X(R0, "r0", "rad/s", 0.15, 0.0, 1e9, "initial fuzzy gain r_hat(0) (and leakage target)") \
    X(RMIN, "r_min", "rad/s", 0.0, 0.0, 1e9, "projection lower bound of r_hat") \
    X(RMAX, "r_max", "rad/s", 0.18, 0.0, 1e9, "projection upper bound of r_hat") \
    X(SIGMA_R, "sigma_r", "1/s", 0.0, 0.0, 1e6, "leakage of r_hat towards r0; 0 = off (r_hat never decreases)")

/* not in the paper: the plant's known velocity-to-flow part as feed-forward */
#define SMC_FF(X) \
    X(KV, "k_v", "m/s/(rad/s)", 0.0, 0.0, 1e6, "velocity feed-forward u_ff = r' / k_v (the pump speed that delivers the reference velocity, eta_v D / (2 pi A_p) = 0.011549 for the paper plant); 0 = off, the paper's law")

/* smc: boundary layer by default (robust); asmc: the paper's sign law (eq. 17, case 4) */
#define SMC_PARAMS(X) SMC_COMMON(X) SMC_HIT(X, 4.0) SMC_FF(X)
#define ASMC_PARAMS(X) SMC_COMMON(X) SMC_HIT(X, 0.0) SMC_ADAPT(X) SMC_FF(X)
#define AFSMC_PARAMS(X) SMC_COMMON(X) SMC_ADAPT(X) SMC_FUZZY(X) SMC_FF(X)

#define X_ENUM_S(ID, key, unit, def, lo, hi, doc) S_##ID,
#define X_ENUM_A(ID, key, unit, def, lo, hi, doc) A_##ID,
#define X_ENUM_F(ID, key, unit, def, lo, hi, doc) F_##ID,
enum { SMC_PARAMS(X_ENUM_S) S_NPARAM };
enum { ASMC_PARAMS(X_ENUM_A) A_NPARAM };
enum { AFSMC_PARAMS(X_ENUM_F) F_NPARAM };
#undef X_ENUM_S
#undef X_ENUM_A
#undef X_ENUM_F

static const eha_param_desc smc_table[] = {SMC_PARAMS(EHA_PARAM_DESC)};
static const eha_param_desc asmc_table[] = {ASMC_PARAMS(EHA_PARAM_DESC)};
static const eha_param_desc afsmc_table[] = {AFSMC_PARAMS(EHA_PARAM_DESC)};

/* State layout in c->st[] */
enum {
    ST_STARTED = 0, /* 1 after the first sample */
    ST_RHAT = 1,    /* r_hat [rad/s] */
    ST_XH = 2,      /* observer x_hat, v_hat, a_hat */
    ST_VH = 3,
    ST_AH = 4,
    ST_Y1 = 5,      /* prefilter cascade y1, y2, y3 (y3 = filtered reference) */
    ST_Y2 = 6,
    ST_Y3 = 7,
    ST_A = 8        /* A_hat[0 .. 2n] */
};

typedef char eha_smc_static_check_state[(ST_A + 2 * EHA_NHARM_MAX + 1 <= EHA_CTRL_MAXSTATE) ? 1 : -1];
typedef char eha_smc_static_check_param[(F_NPARAM <= EHA_CTRL_MAXPARAM && A_NPARAM <= EHA_CTRL_MAXPARAM) ? 1 : -1];

/* One view over the three parameter layouts; absent entries get neutral values. */
typedef struct smc_cfg {
    int adaptive, fuzzy, sensing, nharm, freeze;
    eha_real lambda, gn, umax, obs_bw, tau_r, a0, kv;
    eha_real eta, psi;
    eha_real period, qa, amax, sigma_a;
    eha_real smax, b1, b2, delta2, r0, rmin, rmax, sigma_r;
} smc_cfg;

static void get_cfg(const eha_ctrl *c, smc_cfg *g)
{
    const eha_real *p = c->p;
    memset(g, 0, sizeof *g);
    switch (c->type) {
    case EHA_CTRL_SMC:
        g->lambda = p[S_LAMBDA]; g->gn = p[S_GN]; g->umax = p[S_UMAX];
        g->sensing = p[S_SENSING] > (eha_real)0.5; g->obs_bw = p[S_OBS_BW];
        g->tau_r = p[S_PREFILTER]; g->a0 = p[S_A0];
        g->eta = p[S_ETA]; g->psi = p[S_PSI];
        g->period = 1; g->qa = 1; g->kv = p[S_KV];
        break;
    case EHA_CTRL_ASMC:
        g->adaptive = 1;
        g->lambda = p[A_LAMBDA]; g->gn = p[A_GN]; g->umax = p[A_UMAX];
        g->sensing = p[A_SENSING] > (eha_real)0.5; g->obs_bw = p[A_OBS_BW];
        g->tau_r = p[A_PREFILTER]; g->a0 = p[A_A0];
        g->eta = p[A_ETA]; g->psi = p[A_PSI];
        g->nharm = (int)lround((double)p[A_HARM]); g->period = p[A_PERIOD]; g->qa = p[A_QA];
        g->amax = p[A_AMAX]; g->sigma_a = p[A_SIGMA_A]; g->freeze = p[A_FREEZE] > (eha_real)0.5;
        g->kv = p[A_KV];
        break;
    default: /* EHA_CTRL_AFSMC */
        g->adaptive = 1; g->fuzzy = 1;
        g->lambda = p[F_LAMBDA]; g->gn = p[F_GN]; g->umax = p[F_UMAX];
        g->sensing = p[F_SENSING] > (eha_real)0.5; g->obs_bw = p[F_OBS_BW];
        g->tau_r = p[F_PREFILTER]; g->a0 = p[F_A0];
        g->nharm = (int)lround((double)p[F_HARM]); g->period = p[F_PERIOD]; g->qa = p[F_QA];
        g->amax = p[F_AMAX]; g->sigma_a = p[F_SIGMA_A]; g->freeze = p[F_FREEZE] > (eha_real)0.5;
        g->smax = p[F_SMAX]; g->b1 = p[F_B1]; g->b2 = p[F_B2]; g->delta2 = p[F_DELTA2];
        g->r0 = p[F_R0]; g->rmin = p[F_RMIN]; g->rmax = p[F_RMAX]; g->sigma_r = p[F_SIGMA_R];
        g->kv = p[F_KV];
        break;
    }
}

/* Cross-parameter checks (each value is already inside its table range). */
int eha_smc_check(const eha_ctrl *c, int *bad)
{
    const eha_real *p;
    int t;
#define BAD(i) do { if (bad) *bad = (i); return EHA_ERR_PARAM; } while (0)
    if (bad) *bad = -1;
    if (!c) return EHA_ERR_NULL;
    p = c->p;
    t = c->type;
    if (t == EHA_CTRL_SMC) {
        if (!eha_ctrl_is_integer(p[S_SENSING])) BAD(S_SENSING);
        return EHA_OK;
    }
    if (t == EHA_CTRL_ASMC) {
        if (!eha_ctrl_is_integer(p[A_SENSING])) BAD(A_SENSING);
        if (!eha_ctrl_is_integer(p[A_HARM])) BAD(A_HARM);
        if (!eha_ctrl_is_integer(p[A_FREEZE])) BAD(A_FREEZE);
        /* highest harmonic below the Nyquist frequency of the sample rate */
        if (p[A_HARM] > 0 && p[A_HARM] / p[A_PERIOD] >= (eha_real)0.5 / c->dt) BAD(A_HARM);
        if (p[A_AMAX] > 0 && fabs((double)p[A_A0]) > (double)p[A_AMAX]) BAD(A_A0);
        return EHA_OK;
    }
    if (t == EHA_CTRL_AFSMC) {
        if (!eha_ctrl_is_integer(p[F_SENSING])) BAD(F_SENSING);
        if (!eha_ctrl_is_integer(p[F_HARM])) BAD(F_HARM);
        if (!eha_ctrl_is_integer(p[F_FREEZE])) BAD(F_FREEZE);
        if (p[F_HARM] > 0 && p[F_HARM] / p[F_PERIOD] >= (eha_real)0.5 / c->dt) BAD(F_HARM);
        if (p[F_AMAX] > 0 && fabs((double)p[F_A0]) > (double)p[F_AMAX]) BAD(F_A0);
        if (!(p[F_B1] < (eha_real)1)) BAD(F_B1);
        if (!(p[F_B2] > p[F_B1])) BAD(F_B2);
        if (!(p[F_B2] < (eha_real)1)) BAD(F_B2);
        if (p[F_RMAX] < p[F_RMIN]) BAD(F_RMAX);
        if (p[F_R0] < p[F_RMIN] || p[F_R0] > p[F_RMAX]) BAD(F_R0);
        return EHA_OK;
    }
#undef BAD
    return EHA_ERR_PARAM;
}

int eha_smc_reset(eha_ctrl *c)
{
    smc_cfg g;
    if (!c) return EHA_ERR_NULL;
    get_cfg(c, &g);
    memset(c->st, 0, sizeof c->st);
    memset(&c->out, 0, sizeof c->out);
    c->st[ST_RHAT] = g.fuzzy ? g.r0 : (eha_real)0;
    c->st[ST_A] = g.a0;
    c->out.r_hat = c->st[ST_RHAT];
    return EHA_OK;
}

/* ---- building blocks (static, pure) ---- */

static eha_real satf(eha_real v)
{
    if (v > (eha_real)1) return (eha_real)1;
    if (v < (eha_real)-1) return (eha_real)-1;
    return v;
}

/* Fuzzy hitting law, eq. (28)-(29) with the corrected shape: 7 triangular
 * labels NB..PB centred at c = s_max * {-1, -b2, -b1, 0, b1, b2, 1}, each
 * triangle reaching zero at its neighbours' centres, NB / PB flat beyond
 * -/+ s_max (a Ruspini partition: the memberships sum to one). Output
 * singletons at {-3, -2, -1, 0, 1, 2, 3} (times r). Centre-average
 * defuzzification: phi(s) = sum_i k_i mu_i(s) / sum_i mu_i(s). Uniform
 * (b1 = 1/3, b2 = 2/3): phi(s) = 3 sat(s / s_max) exactly. */
static eha_real fuzzy_phi(eha_real s, eha_real smax, eha_real b1, eha_real b2)
{
    eha_real cen[7], mu[7], num = 0, den = 0;
    int i;
    cen[0] = -smax; cen[1] = -b2 * smax; cen[2] = -b1 * smax; cen[3] = 0;
    cen[4] = b1 * smax; cen[5] = b2 * smax; cen[6] = smax;
    for (i = 0; i < 7; ++i) {
        eha_real m = 0;
        if (s <= cen[i]) {
            if (i == 0) m = 1;
            else if (s > cen[i - 1]) m = (s - cen[i - 1]) / (cen[i] - cen[i - 1]);
        } else {
            if (i == 6) m = 1;
            else if (s < cen[i + 1]) m = (cen[i + 1] - s) / (cen[i + 1] - cen[i]);
        }
        mu[i] = m;
    }
    for (i = 0; i < 7; ++i) {
        num += (eha_real)(i - 3) * mu[i];
        den += mu[i];
    }
    return num / den; /* den >= 1/2 everywhere (two adjacent labels sum to 1) */
}

/* B(t) = [1, cos(w t), sin(w t), ..., cos(n w t), sin(n w t)], w = 2 pi / T.
 * The phase is reduced modulo T in double so that long runs keep accuracy. */
static void basis(eha_real t, eha_real period, int n, eha_real *B)
{
    const double two_pi = 6.283185307179586476925286766559;
    double tau = fmod((double)t, (double)period);
    int k;
    B[0] = 1;
    for (k = 1; k <= n; ++k) {
        double ph = two_pi * (double)k * tau / (double)period;
        B[2 * k - 1] = (eha_real)cos(ph);
        B[2 * k] = (eha_real)sin(ph);
    }
}

static int finite_r(eha_real v) { return isfinite((double)v); }

int eha_smc_step(eha_ctrl *c, const eha_meas *m, eha_real *u)
{
    smc_cfg g;
    eha_real *st;
    eha_real B[2 * EHA_NHARM_MAX + 1];
    eha_real rr[4], x, v, a, e0, e1, e2, s, fhat, ueq, uhit, phi = 0, uraw, us, dt, lam;
    int nb, i, first;

    if (!c || !m || !u) return EHA_ERR_NULL;
    get_cfg(c, &g);
    st = c->st;
    dt = c->dt;
    lam = g.lambda;

    /* inputs that this configuration uses must be finite */
    if (!finite_r(m->t) || !finite_r(m->x) || !finite_r(m->r[0])) return EHA_ERR_NONFINITE;
    if (g.tau_r <= 0 && (!finite_r(m->r[1]) || !finite_r(m->r[2]) || !finite_r(m->r[3])))
        return EHA_ERR_NONFINITE;
    if (!g.sensing && (!finite_r(m->v) || !finite_r(m->a))) return EHA_ERR_NONFINITE;

    first = st[ST_STARTED] == 0;
    if (first) {
        st[ST_STARTED] = 1;
        st[ST_XH] = m->x; st[ST_VH] = 0; st[ST_AH] = 0;
        st[ST_Y1] = m->x; st[ST_Y2] = m->x; st[ST_Y3] = m->x;
    }

    /* ---- reference (as given, or through the 3rd-order prefilter, which
     * starts at rest at the first measured position) and signals (ideal
     * sensors, or the position-only observer): both in eha_ctrl.c ---- */
    eha_ctrl_reference(st + ST_Y1, g.tau_r, dt, m, rr);
    if (g.sensing) {
        if (!first) eha_ctrl_observer(st + ST_XH, g.obs_bw, dt, m->x);
        x = st[ST_XH]; v = st[ST_VH]; a = st[ST_AH];
    } else {
        x = m->x; v = m->v; a = m->a;
    }

    /* ---- sliding variable and equivalent control ---- */
    e0 = rr[0] - x;
    e1 = rr[1] - v;
    e2 = rr[2] - a;
    s = e2 + 2 * lam * e1 + lam * lam * e0;

    nb = g.adaptive ? 2 * g.nharm + 1 : 1;
    if (g.adaptive) {
        basis(m->t, g.period, g.nharm, B);
        fhat = 0;
        for (i = 0; i < nb; ++i) fhat += st[ST_A + i] * B[i];
    } else {
        B[0] = 1;
        fhat = g.a0;
    }
    ueq = (rr[3] - fhat + 2 * lam * e2 + lam * lam * e1) / g.gn;
    if (g.kv > 0) ueq += rr[1] / g.kv;

    /* ---- hitting law ---- */
    if (g.fuzzy) {
        phi = fuzzy_phi(s, g.smax, g.b1, g.b2);
        uhit = st[ST_RHAT] * phi;
    } else if (g.psi > 0) {
        uhit = g.eta * satf(s / g.psi);
    } else {
        uhit = (s > 0) ? g.eta : ((s < 0) ? -g.eta : (eha_real)0);
    }

    uraw = ueq + uhit;
    if (!finite_r(uraw)) return EHA_ERR_NONFINITE;
    us = uraw;
    c->out.saturated = 0;
    if (us > g.umax) { us = g.umax; c->out.saturated = 1; }
    else if (us < -g.umax) { us = -g.umax; c->out.saturated = 1; }

    c->out.s = s;
    c->out.u_eq = ueq;
    c->out.u_hit = uhit;
    c->out.f_hat = fhat;
    c->out.u_raw = uraw;
    c->out.r_hat = st[ST_RHAT];

    /* ---- adaptation (forward Euler, after use) ---- */
    if (g.adaptive && !(g.freeze && c->out.saturated && s * uraw > 0)) {
        eha_real gam = 1 / g.qa;
        for (i = 0; i < nb; ++i) {
            eha_real a_i = st[ST_A + i];
            eha_real a_init = (i == 0) ? g.a0 : (eha_real)0;
            a_i -= dt * (gam * s * B[i] + g.sigma_a * (a_i - a_init));
            if (g.amax > 0) {
                if (a_i > g.amax) a_i = g.amax;
                else if (a_i < -g.amax) a_i = -g.amax;
            }
            st[ST_A + i] = a_i;
        }
        if (g.fuzzy) {
            eha_real r = st[ST_RHAT];
            r += dt * (g.gn * s * phi / g.delta2 - g.sigma_r * (r - g.r0));
            if (r > g.rmax) r = g.rmax;
            if (r < g.rmin) r = g.rmin;
            st[ST_RHAT] = r;
        }
    }
    *u = us;
    return EHA_OK;
}

/* what eha_ctrl_* dispatches on (eha_ctrl.c lists every kind) */
const eha_ctrl_kind eha_ctrl_smc_kind = {
    .name = "smc", .table = smc_table, .n_params = S_NPARAM,
    .check = eha_smc_check, .reset = eha_smc_reset, .step = eha_smc_step,
};
const eha_ctrl_kind eha_ctrl_asmc_kind = {
    .name = "asmc", .table = asmc_table, .n_params = A_NPARAM,
    .check = eha_smc_check, .reset = eha_smc_reset, .step = eha_smc_step,
};
const eha_ctrl_kind eha_ctrl_afsmc_kind = {
    .name = "afsmc", .table = afsmc_table, .n_params = F_NPARAM,
    .check = eha_smc_check, .reset = eha_smc_reset, .step = eha_smc_step,
};
