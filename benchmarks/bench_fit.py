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
import math
import os
import time

import numpy as np

from ehalab.analysis import _fitsim
from ehalab.analysis import fit as fitmod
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
        t0, c0 = time.perf_counter(), time.process_time()
        res = fit(SCENARIO, data, PARAMS, weights=SD, overrides=BASE)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    err = max(abs(res.value(k) / v - 1) for k, v in TRUTH.items())
    print(f"| 2 x {duration:g} s at {1 / ts:g} Hz | {len(res.names)} ({res.n_user} + initial "
          f"states) | {res.evaluations} | {wall:.1f} s | {cpu:.1f} s | "
          f"{100 * clk.t / wall:.0f} % | {100 * err:.3f} % |", flush=True)


def _case(name: str, duration: float):
    """(data, params, overrides, truth) of a comparison case."""
    if name == "demo":  # fit_demo's experiment: +-15 mm, pressures well below the relief
        return [experiment(1, duration)[0]], PARAMS, BASE, TRUTH
    if name == "mass":  # two experiments, the load mass per experiment (100 and 400 kg)
        known = {k: v for k, v in TRUTH.items() if "efficiency" not in k}
        d1 = experiment(11, duration, cmd_seed=0)[0]
        d2 = experiment(13, duration, cmd_seed=1, truth={**TRUTH, "plant.load.mass": 400.0})[0]
        return ([d1, d2], ["plant.pump.volumetric_efficiency=0.7:1",
                           "plant.load.mass=20kg:1000kg:log:each"], {**BASE, **known},
                {"plant.pump.volumetric_efficiency": 0.9, "plant.load.mass@2": 400.0})
    # "hard": a command 2.4 times larger: the piston hits both end stops and p1 the relief
    from ehalab.analysis import fit_demo

    orig = fit_demo.command
    fit_demo.command = lambda t, seed=0, peak=12.0: orig(t, seed, peak)
    try:
        d = experiment(1, duration)[0]
    finally:
        fit_demo.command = orig
    return [d], PARAMS, BASE, TRUTH


def methods(duration: float, case: str) -> None:
    from scipy.optimize import least_squares

    data, params, over, truth = _case(case, duration)
    bounds = [f"{k}={v * 0.999}:{v * 1.001}" for k, v in truth.items() if "@" not in k]
    known = {k.split("@")[0]: v for k, v in truth.items() if "@" in k}
    c_truth = fit(SCENARIO, data, bounds, weights=SD, overrides=over, starts=1).cost \
        if not known else math.nan
    print(f"case {case}: cost at the truth (its initial state fitted): {c_truth:.1f}")

    def run(label, **kw):
        t0 = time.perf_counter()
        try:
            res = fit(SCENARIO, data, params, weights=SD, overrides=over, **kw)
            errs = ", ".join(f"{k.split('.')[-1]} {100 * (res.value(k) / v - 1):+.2f} %"
                             for k, v in truth.items())
            ratio = res.cost / c_truth if math.isfinite(c_truth) else res.cost
            print(f"| {case} | {label} | {ratio:.3g} | {res.evaluations} | "
                  f"{time.perf_counter() - t0:.1f} s | {errs} |", flush=True)
        except Exception as exc:  # a failed variant is a result too
            print(f"| {case} | {label} | failed: {exc} | | | |", flush=True)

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
    ap.add_argument("--cases", default="demo,mass,hard", help="comparison cases")
    ap.add_argument("--no-speed", action="store_true")
    a = ap.parse_args()
    print(f"cores: {os.cpu_count()}, workers: {_fitsim.workers()}")
    if a.methods:
        print("| case | method | final cost / cost at the truth | simulations | wall | errors |")
        print("|---|---|---|---|---|---|")
        for case in a.cases.split(","):
            methods(a.method_duration if case != "mass" else 2.0, case)
    if a.no_speed:
        return
    print("| experiments | fitted | simulations | wall | CPU (all threads) | wall in the C runs "
          "| largest error |")
    print("|---|---|---|---|---|---|---|")
    for ts in (1e-3, 2e-3):
        speed(a.duration, ts)


if __name__ == "__main__":
    main()
