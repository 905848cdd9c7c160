"""Speed of ehalab.simulate(): the hard cases against the same model in plain
scipy, against real time, against Hopsan, and against another build of the core
(e.g. the main branch's), every ratio measured in this one run.

    python3 benchmarks/bench_simulate.py [--baseline DIR [--set KEY=VALUE]] [--repeat 7]

- case3-sine 20 s with PID and AFSMC (10 ms samples, default ``extrapolation``
  solver, rtol 1e-6) against the same closed loop with the same equations as a
  Python right-hand side (ehalab.reference.refmodel.python_rhs) integrated by scipy's
  solve_ivp (LSODA, rtol 1e-6, restarted at every sample like the core):
  goal >= 100x, and >= 4000x real time.
- benchmarks/scenarios/hopsan-openloop-sine.toml, the open-loop 20 s job that
  HopsanCLI 2.24 ran in 307 ms (2 million fixed 1e-5 s steps at 154 ns, issue
  10; Hopsan is not installed here, so that figure is quoted): goal <= 7.5 ms,
  i.e. >= 40x Hopsan.
- with --baseline DIR: case3-sine and case4-afsmc-vs-asmc with PID, ASMC and
  AFSMC, this core against another source tree's, run through that tree's own
  Python front (DIR/src) and core (DIR/build/libehacore.so), e.g. commit 3a9c5df
  that issue 10 measured (``git archive 3a9c5df | tar -x -C DIR``, then CMake
  Release, Ninja, into DIR/build): each timed as the best of --repeat runs, the
  two interleaved in child processes, three rounds (goal >= 3x on these cases),
  with each run's step, rejection and rhs counts and its max |dx| and max |dp|
  against the converged reference (dopri5, rtol 1e-10; ehalab.accuracy) of
  this checkout's plant. ``--set`` overrides a key in this checkout's runs only:
  ``--set plant.pocv.pilot_ratio=0`` is the plant 3a9c5df modelled (the
  pilot-area-ratio POCV came later), i.e. the like-for-like comparison.

Times are the CPU time of one simulate() call (best of the repeats; one core,
single-threaded), which a loaded machine inflates far less than wall time; the
scipy loop is timed the same way.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
HOPSAN = HERE / "scenarios" / "hopsan-openloop-sine.toml"
HOPSAN_S = 0.307  # HopsanCLI 2.24, same circuit and job, fixed 1e-5 s (issue 10)
HARD = [("case3-sine", "pid"), ("case3-sine", "asmc"), ("case3-sine", "afsmc"),
        ("case4-afsmc-vs-asmc", "pid"), ("case4-afsmc-vs-asmc", "asmc"),
        ("case4-afsmc-vs-asmc", "afsmc")]

_CHILD = """
import json, sys, time, warnings
import ehalab
warnings.simplefilter("ignore")
cases, repeat, over = json.loads(sys.argv[1]), int(sys.argv[2]), json.loads(sys.argv[3])
out = {}
for s, c in cases:
    sc = ehalab.load_scenario(s, over) if over else ehalab.load_scenario(s)
    ehalab.simulate(sc, c)
    best = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        r = ehalab.simulate(sc, c)
        best = min(best, time.process_time() - t0)
    out[f"{s}|{c}"] = [best, r.stats["steps"], r.stats["rejected"], r.stats["rhs_evals"],
                       [list(map(float, r[k])) for k in ("x", "p1", "p2")]]
print(json.dumps(out))
"""


def timed(cases, repeat: int, tree: Path | None = None, over: dict | None = None) -> dict[str, list]:
    """Best-of-``repeat`` CPU time of simulate() per case, its counts and its
    x, p1, p2, in a child process running this checkout's front and core, or
    those of the source tree ``tree`` (its src/ and build/libehacore.so), with
    the scenario overrides ``over``."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")  # CPU time: one thread
    if tree:
        env["EHALAB_CORE_LIB"] = str(tree / "build" / "libehacore.so")
        env["PYTHONPATH"] = str(tree / "src")
    out = subprocess.run([sys.executable, "-c", _CHILD, json.dumps(cases), str(repeat),
                          json.dumps(over or {})],
                         env=env, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def scipy_run(scenario: str, controller: str) -> tuple[float, np.ndarray]:
    """The same closed loop with a Python rhs and solve_ivp (LSODA, rtol 1e-6)."""
    import ehalab
    from ehalab.reference.refmodel import simulate_scipy
    from ehalab.sim.controllers import PID, Builtin

    sc = ehalab.load_scenario(scenario)
    ctrl = PID.from_scenario(sc) if controller == "pid" else Builtin(controller, sc)
    t0 = time.process_time()
    out = simulate_scipy(sc, ctrl, "LSODA", 1e-6, rhs="python")
    return time.process_time() - t0, out["x"]


def _off(run: list, ref) -> tuple[float, float]:
    """max |dx| [um] and max |dp| [bar] of a run's x, p1, p2 against the
    reference over its compared span (ehalab.accuracy)."""
    n = max(ref.horizon, 1)
    x, p1, p2 = (np.asarray(v)[:n] for v in run)
    dp = max(np.max(np.abs(p1 - ref.p1[:n])), np.max(np.abs(p2 - ref.p2[:n])))
    return float(np.max(np.abs(x - ref.x[:n]))) * 1e6, float(dp) / 1e5


def compare_trees(tree: Path, repeat: int, over: dict) -> None:
    """The six hard runs, this checkout (with the overrides ``over``) against
    ``tree`` (its defaults), interleaved, best of all rounds, with counts and
    accuracy against the converged reference of this checkout's plant."""
    import ehalab
    from ehalab.analysis import accuracy as A

    new, old = {}, {}
    for _ in range(3):  # interleaved, best of all
        for store, t, o in ((new, None, over), (old, tree, None)):
            for k, v in timed(HARD, repeat, t, o).items():
                store[k] = v if k not in store or v[0] < store[k][0] else store[k]
    print(f"this checkout{' with ' + str(over) if over else ''} against {tree} (its own front and "
          f"core; best of {3 * repeat} runs each; dx um / dp bar against dopri5 rtol 1e-10):")
    for s, c in HARD:
        n, o = new[f"{s}|{c}"], old[f"{s}|{c}"]
        ref = A.reference(ehalab.load_scenario(s, over), c)
        span = "" if ref.horizon >= len(ref.t) else f" over 0-{ref.t[ref.horizon - 1]:g} s"
        (dxo, dpo), (dxn, dpn) = _off(o[4], ref), _off(n[4], ref)
        print(f"  {s:20s} {c:6s} {o[0] * 1e3:7.2f} ms -> {n[0] * 1e3:7.2f} ms  "
              f"{o[0] / n[0]:4.2f}x  (steps {o[1]} -> {n[1]}, rejected {o[2]} -> {n[2]}, "
              f"rhs {o[3]} -> {n[3]}; dx {dxo:.3g} -> {dxn:.3g} um, dp {dpo:.2g} -> {dpn:.2g} "
              f"bar{span})")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", type=Path,
                    help="another source tree, built into DIR/build, to compare with")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override for this checkout's runs against --baseline (e.g. "
                         "plant.pocv.pilot_ratio=0, the plant 3a9c5df models)")
    ap.add_argument("--repeat", type=int, default=7)
    a = ap.parse_args()
    import ehalab

    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}, load average {os.getloadavg()[0]:.2f}")
    sine = [("case3-sine", "pid"), ("case3-sine", "afsmc")]
    ours = timed(sine + [(str(HOPSAN), "openloop")], a.repeat)
    for s, c in sine:
        t_c = ours[f"{s}|{c}"][0]
        t_s, xs = scipy_run(s, c)
        x = ehalab.simulate(s, c)["x"]
        print(f"{s} {c:6s} 20 s: ehalab {t_c * 1e3:7.2f} ms ({20.0 / t_c:,.0f}x real time, goal "
              f">= 4000x); scipy LSODA + Python rhs {t_s:6.2f} s; ratio {t_s / t_c:,.0f}x (goal "
              f">= 100x); max |x - x_scipy| = {np.max(np.abs(x - xs)) * 1e6:.3g} um")
    t_h, steps = ours[f"{HOPSAN}|openloop"][0], ours[f"{HOPSAN}|openloop"][1]
    print(f"hopsan-openloop-sine 20 s: ehalab {t_h * 1e3:.2f} ms ({steps} steps; goal <= 7.5 ms); "
          f"HopsanCLI {HOPSAN_S * 1e3:.0f} ms (quoted): ratio {HOPSAN_S / t_h:.0f}x (goal >= 40x)")
    if a.baseline:
        compare_trees(a.baseline, a.repeat, dict(kv.split("=", 1) for kv in a.set))
    return 0


if __name__ == "__main__":
    sys.exit(main())
