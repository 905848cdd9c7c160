"""Issue 19's cost checks, every ratio measured in this one run.

    python3 benchmarks/bench_drive.py --baseline DIR [--repeat 5]

- every `ehalab reproduce` run (the paper's cases with the controllers each
  compares) through this checkout against the source tree DIR (its src/ and
  build/libehacore.so, e.g. main before issue 19), interleaved child processes,
  best of 3 x --repeat runs each: the ratio this / baseline (goal <= 1.1), the
  solver's steps and rhs counts, and the largest difference of x, p1, p2 over
  each signal's range (the paper circuit's results unchanged: goal <= 1e-6);
- the eha-drive sine (eha-drive-sine, PID and AFSMC) against the paper circuit's
  same task (case3-sine) in this checkout: goal <= 2x.

Times are the CPU time of one simulate() call (bench_simulate.timed), which a
loaded machine inflates far less than wall time.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_simulate import timed  # noqa: E402

#: the runs of `ehalab reproduce` (docs/paper-reproduction.md)
PAPER = [("case1-step-100kg", "pid"), ("case1-step-100kg", "afsmc"),
         ("case1-step-130kg", "pid"), ("case1-step-130kg", "afsmc"),
         ("case2-multistep", "pid"), ("case2-multistep", "afsmc"),
         ("case3-sine", "pid"), ("case3-sine", "afsmc"),
         ("case4-afsmc-vs-asmc", "asmc"), ("case4-afsmc-vs-asmc", "afsmc"),
         ("openloop-speed-profile", "openloop")]
DRIVE = [("eha-drive-sine", "pid"), ("eha-drive-sine", "afsmc"),
         ("case3-sine", "pid"), ("case3-sine", "afsmc")]


def _best(jobs, repeat, tree=None, rounds=3, other=None):
    """Best of ``rounds`` interleaved rounds; ``other`` (a tree) timed between them."""
    mine, theirs = {}, {}
    for _ in range(rounds):
        for store, t in ((mine, tree), (theirs, other)) if other else ((mine, tree),):
            for k, v in timed(jobs, repeat, t).items():
                if k not in store or v[0] < store[k][0]:
                    store[k] = v
    return mine, theirs


def _range_diff(a, b) -> float:
    worst = 0.0
    for x, y in zip(a, b, strict=True):
        x, y = np.asarray(x), np.asarray(y)
        rng = float(np.ptp(x)) or 1.0
        worst = max(worst, float(np.max(np.abs(x - y))) / rng)
    return worst


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", type=Path, required=True,
                    help="source tree with src/ and build/libehacore.so")
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    new, old = _best(PAPER, a.repeat, None, other=a.baseline)
    print(f"paper runs, this checkout / {a.baseline} (CPU time, best of {3 * a.repeat}):")
    worst_r, worst_d = 0.0, 0.0
    for s, c in PAPER:
        n, o = new[f"{s}|{c}"], old[f"{s}|{c}"]
        r, d = n[0] / o[0], _range_diff(o[4], n[4])
        worst_r, worst_d = max(worst_r, r), max(worst_d, d)
        print(f"  {s:22s} {c:8s} {o[0] * 1e3:7.2f} -> {n[0] * 1e3:7.2f} ms  {r:5.3f}x  "
              f"(steps {o[1]} -> {n[1]}, rhs {o[3]} -> {n[3]}; max |diff| / range {d:.2g})")
    print(f"  worst ratio {worst_r:.3f}x (goal <= 1.1), worst difference {worst_d:.2g} (goal <= 1e-6)")
    drive, _ = _best(DRIVE, a.repeat)
    print("eha-drive-sine against case3-sine (this checkout):")
    for c in ("pid", "afsmc"):
        d, p = drive[f"eha-drive-sine|{c}"], drive[f"case3-sine|{c}"]
        print(f"  {c:6s} {p[0] * 1e3:7.2f} -> {d[0] * 1e3:7.2f} ms  {d[0] / p[0]:4.2f}x (goal <= 2; "
              f"steps {p[1]} -> {d[1]}, rhs {p[3]} -> {d[3]})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
