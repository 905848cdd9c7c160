/* eha_ctrl_adrc.c - linear active disturbance rejection control (ADRC) with
 * an extended state observer (ESO), for the EHA as a velocity source.
 *
 * Model used by the observer: x' = b0 u + f, with b0 = k_v = eta_v D /
 * (2 pi A_p) [m/s per rad/s] and f the "total disturbance" [m/s] (leakage,
 * compressibility, load-dependent flow, b0 error). The hydraulic mode
 * (omega_h = 150 rad/s, 24 Hz) lies too close to the 50 Hz Nyquist limit of
 * the 10 ms loop for a third-order ESO to estimate x'' and x''' (its
 * bandwidth would have to exceed omega_h); so the ESO is of first order plus
 * the extended state, and the hydraulic mode is left to robustness
 * (docs/controllers.md, section 16).
 *
 * Discrete ESO (current estimator, exact for a constant f under ZOH):
 *   predict  z1b = z1 + dt (z2 + b0 u_{k-1}),  z2b = z2
 *   correct  z1 = z1b + l1 (x_k - z1b),        z2 = z2b + l2 (x_k - z1b)
 * with l1 = 1 - beta^2, l2 = (1 - beta)^2 / dt, beta = exp(-omega_o dt):
 * both error poles at z = beta. u_{k-1} is the command actually applied
 * (after saturation), so the observer does not wind up.
 * Control law:  u_k = sat( (r' + omega_c (r - z1) - z2) / b0 )
 * giving e' = -omega_c e once z tracks. Uses the position only.
 *
 * State c->st: [0] z1 [m], [1] z2 [m/s], [2] u_{k-1} [rad/s], [3] started,
 * [4..6] prefilter. No heap, no I/O; C11; double or float. */
#include "eha/eha_ctrl.h"

#include <math.h>

#define EHA_KV_DEFAULT 0.011549296585513720

#define ADRC_PARAMS(X) \
    X(B0, "b0", "m/s/(rad/s)", EHA_KV_DEFAULT, 1e-12, 1e6, "input gain of the ESO model x' = b0 u + f (default: k_v of the paper plant)") \
    X(WC, "omega_c", "rad/s", 9.85, 0.0, 1e6, "controller bandwidth: e' = -omega_c e (default: tuned, docs/controllers.md section 18)") \
    X(WO, "omega_o", "rad/s", 26.7, 1e-6, 1e6, "observer bandwidth: both ESO error poles at z = exp(-omega_o dt) (default: tuned)") \
    X(PREFILTER, "prefilter_tau", "s", 0.0, 0.0, 1e4, "reference prefilter 1/(tau s + 1)^3; 0 = off (the reference's own derivative)") \
    X(UMAX, "u_max", "rad/s", 104.71975511965977, 1e-9, 1e9, "output saturation (servo speed limit)")

#define X_ENUM(ID, key, unit, def, lo, hi, doc) D_##ID,
enum { ADRC_PARAMS(X_ENUM) D_NPARAM };
#undef X_ENUM
static const eha_param_desc adrc_table[] = {ADRC_PARAMS(EHA_PARAM_DESC)};

enum { ST_Z1 = 0, ST_Z2 = 1, ST_U = 2, ST_STARTED = 3, ST_Y = 4 };

int eha_adrc_step(eha_ctrl *c, const eha_meas *m, eha_real *u)
{
    const eha_real *p = c->p;
    eha_real *st = c->st;
    eha_real dt = c->dt, b0 = p[D_B0];
    eha_real rr[4], v, us;
    if (!isfinite((double)m->x) || !isfinite((double)m->r[0])) return EHA_ERR_NONFINITE;
    if (p[D_PREFILTER] <= 0 && !isfinite((double)m->r[1])) return EHA_ERR_NONFINITE;
    if (st[ST_STARTED] == 0) {
        st[ST_STARTED] = 1;
        st[ST_Z1] = m->x;
        st[ST_Z2] = 0;
        st[ST_Y] = st[ST_Y + 1] = st[ST_Y + 2] = m->x;
    } else {
        eha_real beta = (eha_real)exp(-(double)(p[D_WO] * dt));
        eha_real l1 = 1 - beta * beta, l2 = (1 - beta) * (1 - beta) / dt;
        eha_real z1b = st[ST_Z1] + dt * (st[ST_Z2] + b0 * st[ST_U]);
        eha_real inn = m->x - z1b;
        st[ST_Z1] = z1b + l1 * inn;
        st[ST_Z2] = st[ST_Z2] + l2 * inn;
    }
    eha_ctrl_reference(st + ST_Y, p[D_PREFILTER], dt, m, rr);
    v = (rr[1] + p[D_WC] * (rr[0] - st[ST_Z1]) - st[ST_Z2]) / b0;
    us = eha_ctrl_sat(c, v, p[D_UMAX]);
    st[ST_U] = us;
    c->out.f_hat = st[ST_Z2];
    c->out.u_eq = (rr[1] - st[ST_Z2]) / b0;
    c->out.u_hit = v - c->out.u_eq;
    *u = us;
    return EHA_OK;
}

/* what eha_ctrl_* dispatches on (eha_ctrl.c lists every kind) */
const eha_ctrl_kind eha_ctrl_adrc_kind = {
    .name = "adrc", .table = adrc_table, .n_params = D_NPARAM,
    .step = eha_adrc_step,
};
