/* mpc_step_timer.c - replays a recorded closed-loop measurement sequence
 * through the MPC (eha_ctrl_mpc.c) and times every eha_ctrl_step call.
 * Built and driven by benchmarks/bench_mpc.py.
 *
 *   mpc_step_timer FILE REPS
 *
 * FILE (little-endian doubles): dt, n_params, params[n_params], n_samples,
 * then 9 per sample: t, x, v, p1, p2, r0, r1, r2, r3.
 * Prints one line per sample: k u iterations best_ns (the fastest of REPS
 * replays of the whole sequence; the controller state is identical in each
 * replay, so the minimum removes the machine's jitter, not work). */
#define _POSIX_C_SOURCE 200809L   /* clock_gettime */
#include "eha/eha_ctrl.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define MAXS 20000

static double buf[16 + EHA_CTRL_MAXPARAM + 9 * MAXS];
static double best[MAXS], uu[MAXS], its[MAXS];

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

int main(int argc, char **argv)
{
    FILE *fp;
    size_t got;
    double dt, *p, *s;
    int np, ns, reps, r, k, bad, rc;
    eha_ctrl c;
    if (argc < 3) { fprintf(stderr, "usage: %s FILE REPS\n", argv[0]); return 2; }
    reps = atoi(argv[2]);
    fp = fopen(argv[1], "rb");
    if (!fp) { perror(argv[1]); return 2; }
    got = fread(buf, sizeof(double), sizeof buf / sizeof buf[0], fp);
    fclose(fp);
    if (got < 3) return 2;
    dt = buf[0];
    np = (int)buf[1];
    p = buf + 2;
    ns = (int)buf[2 + np];
    s = buf + 3 + np;
    if (np > EHA_CTRL_MAXPARAM || ns > MAXS || got < (size_t)(3 + np + 9 * ns)) return 2;
    for (k = 0; k < ns; ++k) best[k] = 1e30;
    for (r = 0; r < reps; ++r) {
        rc = eha_ctrl_init(&c, EHA_CTRL_MPC, p, np, dt, &bad);
        if (rc != EHA_OK) { fprintf(stderr, "init: %s (%d)\n", eha_status_name(rc), bad); return 1; }
        for (k = 0; k < ns; ++k) {
            const double *q = s + 9 * k;
            eha_meas m;
            eha_real u;
            double t0, t1;
            memset(&m, 0, sizeof m);
            m.t = q[0]; m.x = q[1]; m.v = q[2]; m.p1 = q[3]; m.p2 = q[4];
            m.r[0] = q[5]; m.r[1] = q[6]; m.r[2] = q[7]; m.r[3] = q[8];
            t0 = now_ns();
            rc = eha_ctrl_step(&c, &m, &u);
            t1 = now_ns();
            if (rc != EHA_OK) { fprintf(stderr, "step %d: %s\n", k, eha_status_name(rc)); return 1; }
            if (t1 - t0 < best[k]) best[k] = t1 - t0;
            uu[k] = u;
            its[k] = c.out.r_hat;
        }
    }
    for (k = 0; k < ns; ++k) printf("%d %.17g %.0f %.0f\n", k, uu[k], its[k], best[k]);
    return 0;
}
