"""Cost of interruptibility (docs/reliability.md): simulate()'s C loop runs in
~20 ms chunks in a worker thread so that Ctrl-C is seen at once. This measures,
side by side in one run, the chunked loop against one eha_sim_run call over the
whole run (the loop before the change), checks that both give bitwise the same
rows, and measures how long after SIGINT a long run stops.

    python benchmarks/bench_interrupt.py
"""

from __future__ import annotations

import ctypes as C
import importlib
import os
import signal
import statistics
import threading
import time

import numpy as np

import ehalab
from ehalab.model import core as _core
from ehalab.sim.controllers import Builtin

S = importlib.import_module("ehalab.sim.simulate")  # ehalab.simulate is the function


def one_call(sc):
    pl = S.Plant(sc)
    ctrl = Builtin("pid", sc)
    n = pl.n_samples
    out = np.zeros((n, len(pl.columns)))
    done = C.c_long(0)
    _core.lib.eha_sim_run(pl.sim, ctrl.buffer, n, _core.dptr(out), C.byref(done))
    return out


def chunked(sc):
    pl = S.Plant(sc)
    ctrl = Builtin("pid", sc)
    n = pl.n_samples
    out = np.zeros((n, len(pl.columns)))
    S._run_chunked(pl, ctrl, n, out)
    return out


def best(fn, sc, k=15):
    ts = []
    for _ in range(k):
        t0 = time.perf_counter()
        fn(sc)
        ts.append(time.perf_counter() - t0)
    return min(ts), statistics.median(ts)


def main() -> None:
    sc = ehalab.load_scenario("case1-step-100kg")
    assert np.array_equal(one_call(sc), chunked(sc)), "chunked rows differ"
    print("rows bitwise equal: yes")
    for _ in range(2):  # interleaved, so load changes hit both
        a, b = best(one_call, sc), best(chunked, sc)
        print(f"20 s PID run: one call {a[0] * 1e3:.2f} ms (median {a[1] * 1e3:.2f}), chunked "
              f"{b[0] * 1e3:.2f} ms (median {b[1] * 1e3:.2f}); ratio of minima {b[0] / a[0]:.3f}")
    slow = {"sim.duration": "10 s", "plant.servo.natural_frequency": 1e6,
            "plant.servo.damping_ratio": 0.01}
    t_sig = {}

    def fire():
        t_sig["t"] = time.perf_counter()
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(1.0, fire)
    timer.start()
    try:
        ehalab.simulate("case1-step-100kg", "pid", slow)
    except ehalab.SimulationInterrupted as exc:
        lag = time.perf_counter() - t_sig["t"]
        print(f"stiff 10 s run interrupted after {len(exc.partial.t)} samples; stopped "
              f"{lag * 1e3:.1f} ms after SIGINT")
    finally:
        timer.cancel()
    print(f"load average: {', '.join(f'{x:.1f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
