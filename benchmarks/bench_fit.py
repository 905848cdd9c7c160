"""Identification benchmark (issue 21, points 4 and 6).

1. Speed: ``ehalab.fit`` of the four parameters of ``ehalab.analysis.fit_demo``
   (bulk modulus, Coulomb and viscous friction, volumetric efficiency) plus
   each experiment's initial state, from the scenario's values, on two 20 s
   experiments at 1 kHz and at 500 Hz (5 um / 0.05 bar noise): simulations,
   wall time, and the share of the wall time spent in the C batch runs.
   Goal: <= 60 s on this 2-core machine.
2. What makes it converge (``--methods``, one 4 s experiment): plain scipy
   ``least_squares`` as the issue ran it (physical coordinates, scipy's own
   2-point differences), our scaled coordinates and 1e-3 steps without the
   growing horizon, with a 1e-2 step, and the default (growing horizon); the
   final cost against the cost at the truth.

Usage::

    EHALAB_CORE_LIB=build/libehacore.so PYTHONPATH=src \\
        python3 benchmarks/bench_fit.py [--duration 20] [--methods]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from ehalab.analysis import _fitsim, fit as fitmod
from ehalab.analysis.fit import fit
from ehalab.analysis.fit_demo import BASE, NOISE, PARAMS, SCENARIO, TRUTH, experiment

SD = {k: float(v) for k, v in NOISE.items()}


class _Clock:
    """Wall time spent inside the C batch runs (fitsim.evaluate)."""

    def __init__(self):
        self.t = 0.0
        self._orig = _fitsim.evaluate

    def __enter__(self):
        def timed(*a, **k):
            t0 = time.perf_counter()
            try:
                return self._orig(*a, **k)
            finally:
                self.t += time.perf_counter() - t0

        for mod in (_fitsim, fitmod, __import__("ehalab.analysis._fitproblem",
                                                fromlist=["x"])):
            mod.evaluate = timed
        return self

    def __exit__(self, *exc):
        for mod in (_fitsim, fitmod, __import__("ehalab.analysis._fitproblem",
                                                fromlist=["x"])):
            mod.evaluate = self._orig


def speed(duration: float, ts: float) -> None:
    data = [experiment(1 + i, duration, ts=ts, cmd_seed=i)[0] for i in range(2)]
    with _Clock() as clk:
        t0 = time.perf_counter()
        res = fit(SCENARIO, data, PARAMS, weights=SD, overrides=BASE)
        wall = time.perf_counter() - t0
    err = max(abs(res.value(k) / v - 1) for k, v in TRUTH.items())
    print(f"| 2 x {duration:g} s at {1 / ts:g} Hz | {len(res.names)} ({res.n_user} + initial "
          f"states) | {res.evaluations} | {wall:.1f} s | {100 * clk.t / wall:.0f} % | "
          f"{100 * err:.3f} % |", flush=True)


def methods(duration: float) -> None:
    from scipy.optimize import least_squares

    d = experiment(1, duration)[0]
    truth_res = fit(SCENARIO, [d], [f"{k}={v * 0.999}:{v * 1.001}" for k, v in TRUTH.items()],
                    weights=SD, overrides=BASE)
    c_truth = truth_res.cost
    print(f"cost at the truth (its initial state fitted): {c_truth:.1f}")

    def run(label, **kw):
        t0 = time.perf_counter()
        try:
            res = fit(SCENARIO, [d], PARAMS, weights=SD, overrides=BASE, **kw)
            errs = ", ".join(f"{k.split('.')[-1]} {100 * (res.value(k) / v - 1):+.2f} %"
                             for k, v in TRUTH.items())
            print(f"| {label} | {res.cost / c_truth:.3g} | {res.evaluations} | "
                  f"{time.perf_counter() - t0:.1f} s | {errs} |", flush=True)
        except Exception as exc:  # a failed variant is a result too
            print(f"| {label} | failed: {exc} | | | |", flush=True)

    orig = fitmod._search

    def plain(prob, starts, max_nfev, grow=True):
        # as the issue ran it: physical values, scipy's own 2-point Jacobian
        z0 = prob.z0()
        p0 = prob.values(z0)
        lo = np.array([q.lo for q in prob.quantities])
        hi = np.array([q.hi for q in prob.quantities])
        for e in prob.exps:
            e.horizon = None
        r0 = prob.fun(z0)

        def f(p):
            return prob.fun(np.array([q.to_z(v) for q, v in zip(prob.quantities, p)]))

        sol = least_squares(f, np.clip(p0, lo, hi), bounds=(lo, hi), max_nfev=max_nfev)
        z = np.array([q.to_z(v) for q, v in zip(prob.quantities, sol.x)])
        return z, 0.5 * float(r0 @ r0), False

    fitmod._search = plain
    run("scipy least_squares as the issue ran it (physical values, 2-point, rtol 1e-6)")
    fitmod._search = lambda p, s, m, grow=True: orig(p, s, m, grow=False)
    run("scaled coordinates, step 1e-3, no growing horizon")
    run("scaled coordinates, step 1e-2, no growing horizon", step=1e-2)
    fitmod._search = orig
    run("default: scaled, step 1e-3, growing horizon from 0.25 s")
    run("default at rtol 1e-8", rtol=1e-8)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--methods", action="store_true", help="the convergence comparison")
    ap.add_argument("--method-duration", type=float, default=4.0)
    a = ap.parse_args()
    print(f"cores: {os.cpu_count()}, workers: {_fitsim.workers()}")
    if a.methods:
        print("| method | final cost / cost at the truth | simulations | wall | errors |")
        print("|---|---|---|---|---|")
        methods(a.method_duration)
    print("| experiments | fitted | simulations | wall | in the C runs | largest error |")
    print("|---|---|---|---|---|---|")
    for ts in (1e-3, 2e-3):
        speed(a.duration, ts)


if __name__ == "__main__":
    main()
