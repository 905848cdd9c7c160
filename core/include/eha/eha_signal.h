/* eha_signal.h - time signals (references, loads, open-loop commands) with
 * analytic derivatives up to third order. Fixed-size, no heap. */
#ifndef EHA_SIGNAL_H
#define EHA_SIGNAL_H

#include "eha_status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define EHA_SIGNAL_MAXPTS 64

typedef enum eha_signal_kind {
    EHA_SIG_CONST = 0, /* value = offset                                          */
    EHA_SIG_STEPS = 1, /* offset, then value v[i] from time t[i] on (piecewise constant) */
    EHA_SIG_SINE = 2,  /* offset + amplitude sin(2 pi f (t - t0) + phase), t >= t0;
                          before t0 the value at t0 is held                        */
    EHA_SIG_TABLE = 3, /* piecewise linear through (t[i], v[i]), held outside      */
    EHA_SIG_HOLD = 4   /* zero-order hold: v[0] before t[1], v[i] on [t[i], t[i+1]),
                          v[n-1] from t[n-1] on (a recorded, sampled signal); a time
                          within 1e-7 of the local spacing before t[i] counts as t[i] */
} eha_signal_kind;

typedef struct eha_signal {
    int kind;
    int n;                 /* number of points (STEPS, TABLE) */
    double offset, amplitude, frequency, phase, t0;
    double t[EHA_SIGNAL_MAXPTS];
    double v[EHA_SIGNAL_MAXPTS];
    /* TABLE / HOLD of any length: when xn > 0 the points are xt[0..xn-1],
     * xv[0..xn-1] (caller-owned, alive and unchanged while the signal is used;
     * a copy of the struct shares them) instead of t, v, n. Lookup by bisection. */
    const double *xt;
    const double *xv;
    long xn;
} eha_signal;

/* Checks kind, sizes, finiteness and increasing times. */
int eha_signal_check(const eha_signal *s);
/* out[0..3] = value and first three time derivatives at t. */
int eha_signal_eval(const eha_signal *s, double t, double out[4]);
/* value only (fast path used inside the plant right-hand side) */
double eha_signal_value(const eha_signal *s, double t);

#ifdef __cplusplus
}
#endif
#endif
