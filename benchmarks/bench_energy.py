"""Heat off costs nothing; the ledger and heat on, what they cost (issue 20).

    python3 benchmarks/bench_energy.py [--baseline-lib PATH] [--baseline-runs DIR]

1. Every paper run of a baseline ``ehalab reproduce`` (``--baseline-runs``, its
   ``runs/`` folder) against today's build: the CSV text byte for byte
   (``plant.thermal.model = "isothermal"``, the default).
2. Wall time of the paper's hard cases (case3-sine, case4) with this build and
   with a baseline core (``--baseline-lib``), each in its own process, run
   alternately side by side: the ratio (<= 1.05 is the target).
3. The ledger on (``energy=True``) against off, same build: its overhead.
4. The 30-minute duty cycle with heat on: wall time and real-time factor.

Timings are as good as the machine is quiet; the ratios are measured side by side.
"""

from __future__ import annotations

import argparse
import filecmp
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = [("case3-sine", "afsmc"), ("case4-afsmc-vs-asmc", "asmc"), ("case3-sine", "pid")]

_TIMER = r"""
import json, sys, time
sys.path.insert(0, {src!r})
import ehalab
out = {{}}
for sc, c in {cases!r}:
    s = ehalab.load_scenario(sc)
    ehalab.simulate(s, c)
    best = []
    for _ in range({reps}):
        t0 = time.perf_counter()
        ehalab.simulate(s, c, **{kw!r})
        best.append(time.perf_counter() - t0)
    out[sc + "/" + c] = min(best)
print(json.dumps(out))
"""


def _time(lib: str, src: str, reps: int, kw: dict | None = None) -> dict:
    code = _TIMER.format(src=src, cases=CASES, reps=reps, kw=kw or {})
    env = {**os.environ, "EHALAB_CORE_LIB": lib}
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                       check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def bitwise(runs: Path) -> tuple[int, int]:
    """(same, total) paper runs, CSV text byte for byte against ``runs``."""
    sys.path.insert(0, str(ROOT / "src"))
    import ehalab

    same = total = 0
    with tempfile.TemporaryDirectory() as tmp:
        for f in sorted(runs.glob("*.csv")):
            sc, ctrl = f.stem.split("__")
            p = Path(tmp) / f.name
            ehalab.simulate(sc, ctrl).to_csv(p)
            total += 1
            same += filecmp.cmp(p, f, shallow=False)
    return same, total


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--baseline-lib", default="/work/baseline-build/libehacore.so")
    ap.add_argument("--baseline-src", default="/work/baseline-src/src")
    ap.add_argument("--baseline-runs", default="/work/baseline/paper/runs")
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--figure", help="also draw the duty cycle's oil temperature there (.png)")
    ap.add_argument("--duty-only", action="store_true", help="only the duty cycle")
    a = ap.parse_args()
    lib = os.environ.get("EHALAB_CORE_LIB", str(ROOT / "build" / "libehacore.so"))
    src = str(ROOT / "src")
    if a.duty_only:
        duty(src, a.figure)
        return
    if Path(a.baseline_runs).is_dir():
        same, total = bitwise(Path(a.baseline_runs))
        print(f"paper runs byte for byte equal to the baseline's: {same} / {total}")
    if Path(a.baseline_lib).exists():
        best_new: dict = {}
        best_old: dict = {}
        for _ in range(a.rounds):  # alternately, so that the load shifts hit both alike
            for k, v in _time(a.baseline_lib, a.baseline_src, a.reps).items():
                best_old[k] = min(v, best_old.get(k, v))
            for k, v in _time(lib, src, a.reps).items():
                best_new[k] = min(v, best_new.get(k, v))
        for k in best_new:
            print(f"{k:28s} baseline {1e3 * best_old[k]:7.2f} ms  today {1e3 * best_new[k]:7.2f} ms"
                  f"  ratio {best_new[k] / best_old[k]:.3f}")
    on = _time(lib, src, a.reps, {"energy": True})
    off = _time(lib, src, a.reps)
    for k in on:
        print(f"{k:28s} ledger on / off: {on[k] / off[k]:.3f}")
    duty(src, a.figure)


def duty(src: str, figure: str | None) -> None:
    """The 30-minute duty cycle with heat on: time, temperatures, the figure."""
    sys.path.insert(0, src)
    import time

    import ehalab

    t0 = time.perf_counter()
    r = ehalab.simulate("eha-duty-cycle-30min")
    dt = time.perf_counter() - t0
    dur = r.scenario["sim.duration"]
    print(f"eha-duty-cycle-30min (heat on): {dt:.2f} s for {dur:g} s, {dur / dt:.0f}x real "
          f"time; T_oil {r['T_oil'][0] - 273.15:.2f} -> {r['T_oil'][-1] - 273.15:.2f} degC")
    if figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import numpy as np

        t = r["t"] / 60.0
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
        ax1.plot(t, r["T_oil"] - 273.15, lw=1.2)
        ax1.axhline(r.scenario["plant.thermal.ambient_temperature"] - 273.15, color="0.5",
                    ls="--", lw=0.8, label="ambient")
        ax1.set_ylabel("oil temperature [degC]")
        ax1.legend(loc="lower right")
        ax1.grid(alpha=0.3)
        # the mean loss power per reference period (10 s), from the pump's energy
        # and the load's work at the samples: what heats the oil
        n = int(round(10.0 / r.scenario["sim.sample_time"]))
        e = r["energy_pump"][::n]
        w = np.concatenate([[0.0], np.cumsum(np.diff(r["t"]) * 0.5 * (
            (r["f_ext"] * r["v"])[1:] + (r["f_ext"] * r["v"])[:-1]))])[::n]
        ax2.step(t[::n][1:], np.diff(e - w) / 10.0, where="pre", lw=1.0)
        ax2.set_ylabel("losses after the pump [W]\n(mean per 10 s period)")
        ax2.set_xlabel("time [min]")
        ax2.grid(alpha=0.3)
        fig.suptitle("eha-duty-cycle-30min: the case-3 motion for 30 min, lumped thermal model")
        fig.tight_layout()
        fig.savefig(figure, dpi=110)
        print(f"wrote {figure}")


if __name__ == "__main__":
    main()
