/* eha_ctrl_vffpi.c - velocity feed-forward + PI, the simple modern baseline.
 *
 * A pump-controlled cylinder is, below its hydraulic mode, a velocity source:
 * x' = k_v u with k_v = eta_v D / (2 pi A_p) [m/s per rad/s]. Feeding the
 * reference velocity forward and closing a PI loop on the position error,
 *
 *   u = kff r' / k_v + kp e + I,   e = r - x,   I_{k+1} = I_k + ki dt e_k
 *
 * (conditional integration while saturated if anti_windup = 1), makes the
 * tracking error obey e' = -k_v kp e - k_v I + (leakage, compressibility)
 * instead of e' = r' - ...: the feed-forward removes the velocity lag that a
 * plain PI(D) needs an error to produce. Uses the position only (no v, a, p).
 * Derivation: docs/controllers.md, section 15; tuning: section 18.
 *
 * State c->st: [0] integrator [rad/s], [1] 1 after the first sample,
 * [2..4] prefilter. No heap, no I/O; C11; double or float. */
#include "eha/eha_ctrl.h"

#include <math.h>

#define EHA_KV_DEFAULT 0.011549296585513720 /* 0.95 * 24e-6 / (2 pi) / (pi/4 0.02^2) */

#define VFFPI_PARAMS(X) \
    X(KP, "kp", "rad/s/m", 453.0, 0.0, 1e9, "proportional gain on e = x_ref - x (default: tuned, docs/controllers.md section 18)") \
    X(KI, "ki", "rad/s/(m*s)", 18600.0, 0.0, 1e12, "integral gain (default: tuned)") \
    X(KV, "k_v", "m/s/(rad/s)", EHA_KV_DEFAULT, 1e-12, 1e6, "velocity gain of the pump-cylinder, eta_v D / (2 pi A_p) (default: paper plant, extension)") \
    X(KFF, "feedforward", "", 1.0, 0.0, 10.0, "weight of the velocity feed-forward r' / k_v (1 = full, 0 = plain PI)") \
    X(AW, "anti_windup", "", 1.0, 0.0, 1.0, "1: conditional integration (freeze while saturated and the error drives further)") \
    X(PREFILTER, "prefilter_tau", "s", 0.0, 0.0, 1e4, "reference prefilter 1/(tau s + 1)^3; 0 = off (the reference's own derivative)") \
    X(UMAX, "u_max", "rad/s", 104.71975511965977, 1e-9, 1e9, "output saturation (servo speed limit)")

#define X_ENUM(ID, key, unit, def, lo, hi, doc) V_##ID,
enum { VFFPI_PARAMS(X_ENUM) V_NPARAM };
#undef X_ENUM
static const eha_param_desc vffpi_table[] = {VFFPI_PARAMS(EHA_PARAM_DESC)};

enum { ST_I = 0, ST_STARTED = 1, ST_Y = 2 };

int eha_vffpi_step(eha_ctrl *c, const eha_meas *m, eha_real *u)
{
    const eha_real *p = c->p;
    eha_real *st = c->st;
    eha_real rr[4], e, v, us;
    if (!isfinite((double)m->x) || !isfinite((double)m->r[0])) return EHA_ERR_NONFINITE;
    if (p[V_PREFILTER] <= 0 && !isfinite((double)m->r[1])) return EHA_ERR_NONFINITE;
    if (st[ST_STARTED] == 0) {
        st[ST_STARTED] = 1;
        st[ST_Y] = st[ST_Y + 1] = st[ST_Y + 2] = m->x;
    }
    eha_ctrl_reference(st + ST_Y, p[V_PREFILTER], c->dt, m, rr);
    e = rr[0] - m->x;
    v = p[V_KFF] * rr[1] / p[V_KV] + p[V_KP] * e + st[ST_I];
    us = eha_ctrl_sat(c, v, p[V_UMAX]);
    if (!(p[V_AW] > (eha_real)0.5 && c->out.saturated && v * e > 0))
        st[ST_I] += p[V_KI] * c->dt * e;
    c->out.u_eq = p[V_KFF] * rr[1] / p[V_KV];
    c->out.u_hit = v - c->out.u_eq;
    *u = us;
    return EHA_OK;
}

/* what eha_ctrl_* dispatches on (eha_ctrl.c lists every kind) */
const eha_ctrl_kind eha_ctrl_vffpi_kind = {
    .name = "vffpi", .table = vffpi_table, .n_params = V_NPARAM,
    .step = eha_vffpi_step,
};
