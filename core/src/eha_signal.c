/* eha_signal.c - reference, load and command signals with derivatives. */
#include "eha/eha_signal.h"

#include <math.h>

#define TWO_PI 6.28318530717958647692

/* the points of a TABLE / HOLD signal: inline or external */
static long pts(const eha_signal *s, const double **t, const double **v)
{
    if (s->xn > 0) { *t = s->xt; *v = s->xv; return s->xn; }
    *t = s->t; *v = s->v;
    return s->n;
}

/* largest i with t[i] <= tq (0 when tq < t[1]); n >= 1 */
static long bisect(const double *t, long n, double tq)
{
    long lo = 0, hi = n - 1;
    if (tq >= t[hi]) return hi;
    while (hi - lo > 1) {
        long mid = lo + (hi - lo) / 2;
        if (t[mid] <= tq) lo = mid; else hi = mid;
    }
    return lo;
}

/* HOLD: the sample in force at tq, a time within 1e-7 of the spacing before
 * a sample counting as that sample (t_k = t0 + k ts against recorded times) */
static long hold_index(const double *t, long n, double tq)
{
    long i = bisect(t, n, tq);
    if (i + 1 < n && tq >= t[i + 1] - 1e-7 * (t[i + 1] - t[i])) ++i;
    return i;
}

int eha_signal_check(const eha_signal *s)
{
    int i;
    if (!s) return EHA_ERR_NULL;
    if (s->kind < EHA_SIG_CONST || s->kind > EHA_SIG_HOLD) return EHA_ERR_PARAM;
    if (!isfinite(s->offset) || !isfinite(s->amplitude) || !isfinite(s->frequency) ||
        !isfinite(s->phase) || !isfinite(s->t0)) return EHA_ERR_NONFINITE;
    if ((s->kind == EHA_SIG_TABLE || s->kind == EHA_SIG_HOLD) && s->xn > 0) {
        long j;
        if (!s->xt || !s->xv) return EHA_ERR_NULL;
        for (j = 0; j < s->xn; ++j) {
            if (!isfinite(s->xt[j]) || !isfinite(s->xv[j])) return EHA_ERR_NONFINITE;
            if (j > 0 && !(s->xt[j] > s->xt[j - 1])) return EHA_ERR_PARAM;
        }
    } else if (s->kind == EHA_SIG_STEPS || s->kind == EHA_SIG_TABLE || s->kind == EHA_SIG_HOLD) {
        if (s->n < 1 || s->n > EHA_SIGNAL_MAXPTS) return EHA_ERR_PARAM;
        for (i = 0; i < s->n; ++i) {
            if (!isfinite(s->t[i]) || !isfinite(s->v[i])) return EHA_ERR_NONFINITE;
            if (i > 0 && !(s->t[i] > s->t[i - 1])) return EHA_ERR_PARAM;
        }
    }
    if (s->kind == EHA_SIG_SINE && s->frequency < 0.0) return EHA_ERR_PARAM;
    return EHA_OK;
}

double eha_signal_value(const eha_signal *s, double t)
{
    int i;
    switch (s->kind) {
    case EHA_SIG_STEPS: {
        double v = s->offset;
        for (i = 0; i < s->n && t >= s->t[i]; ++i) v = s->v[i];
        return v;
    }
    case EHA_SIG_SINE: {
        double tt = t > s->t0 ? t - s->t0 : 0.0;
        return s->offset + s->amplitude * sin(TWO_PI * s->frequency * tt + s->phase);
    }
    case EHA_SIG_TABLE:
        if (s->xn > 0) {
            long j = bisect(s->xt, s->xn, t);
            if (t <= s->xt[0] || j == s->xn - 1) return s->xv[j];
            return s->xv[j] + (s->xv[j + 1] - s->xv[j]) * (t - s->xt[j]) / (s->xt[j + 1] - s->xt[j]);
        }
        if (t <= s->t[0]) return s->v[0];
        for (i = 1; i < s->n; ++i)
            if (t < s->t[i])
                return s->v[i - 1] + (s->v[i] - s->v[i - 1]) * (t - s->t[i - 1]) / (s->t[i] - s->t[i - 1]);
        return s->v[s->n - 1];
    case EHA_SIG_HOLD: {
        const double *tt, *vv;
        long n = pts(s, &tt, &vv);
        return vv[hold_index(tt, n, t)];
    }
    default:
        return s->offset;
    }
}

int eha_signal_eval(const eha_signal *s, double t, double out[4])
{
    int i;
    if (!s || !out) return EHA_ERR_NULL;
    out[0] = eha_signal_value(s, t);
    out[1] = out[2] = out[3] = 0.0;
    if (s->kind == EHA_SIG_SINE && t > s->t0) {
        double w = TWO_PI * s->frequency, ph = w * (t - s->t0) + s->phase;
        double a = s->amplitude;
        out[1] = a * w * cos(ph);
        out[2] = -a * w * w * sin(ph);
        out[3] = -a * w * w * w * cos(ph);
    } else if (s->kind == EHA_SIG_TABLE && s->xn > 0) {
        long j = bisect(s->xt, s->xn, t);
        if (t > s->xt[0] && j < s->xn - 1) out[1] = (s->xv[j + 1] - s->xv[j]) / (s->xt[j + 1] - s->xt[j]);
    } else if (s->kind == EHA_SIG_TABLE && t > s->t[0]) {
        for (i = 1; i < s->n; ++i)
            if (t < s->t[i]) { out[1] = (s->v[i] - s->v[i - 1]) / (s->t[i] - s->t[i - 1]); break; }
    }
    return isfinite(out[0]) ? EHA_OK : EHA_ERR_NONFINITE;
}
