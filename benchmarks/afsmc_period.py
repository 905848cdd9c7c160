"""What knowing the reference period buys the paper's AFSMC, beyond the league's budget.

The league tunes every entry with the same 300 trials, two TPE searches of 150 (docs/controllers.md,
section 18); with one search of 150 the period-free AFSMC (`afsmc-const`, harmonics 0) ended in a
sluggish corner. This script tunes `afsmc-paper` (Fourier basis on the reference period) and
`afsmc-const` by the same procedure (same searches, training cases, sensing, objective and seed)
with a larger, equal budget (``--trials``, split evenly over the searches),
then runs both on the paper's sine cases under the headline sensing (x, p1, p2) and prints
RMSE and TV(u) over the steady window (t >= 10 s).

    python3 benchmarks/afsmc_period.py [--trials 400]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import ehalab
from ehalab.bench import tuning
from ehalab.bench.entries import CONTROLLERS
from ehalab.bench.league import _case_overrides
from ehalab.bench.sensing import HEADLINE, sensing_overrides


def _run(name: str, gains: dict, case: str) -> tuple[float, float]:
    """RMSE [m] and TV(u) [rad/s] over t >= 10 s of one entry with ``gains`` on ``case``,
    set up as the league sets it up (its fixed settings, the reference period for the
    periodic entries, the headline sensing)."""
    e = next(c for c in CONTROLLERS if c.name == name)
    pre = f"controller.{e.builtin}."
    e = replace(e, gains={**e.gains, **{pre + k: v for k, v in gains.items()}})
    ov, _ = _case_overrides(case, e, False)
    ov.update(sensing_overrides(e, HEADLINE, case) or {})
    r = ehalab.simulate(case, controller=e.builtin, overrides=ov)
    m = r.metrics(t_start=10.0)
    return m["rmse"], m["total_variation_u"]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=400)
    a = p.parse_args()
    for name in ("afsmc-paper", "afsmc-const"):
        t0 = time.perf_counter()
        t = tuning.tune_entry(name, trials=a.trials, progress=False)
        gains = {**t["gains"]}
        print(f"{name}: {a.trials} trials in {time.perf_counter() - t0:.0f} s, objective "
              f"{t['objective']:.3f}, gains {gains}")
        for case in ("case3-sine", "case4-afsmc-vs-asmc"):
            rmse, tv = _run(name, gains, case)
            print(f"  {case}: RMSE {rmse * 1e3:.3f} mm, TV(u) {tv:.1f} rad/s (t >= 10 s)")


if __name__ == "__main__":
    main()
