"""The paper circuit through the component model against the hand-fused plant
it replaced (issue 9, point 7), like for like, side by side in one run.

The baseline is commit 957f44e: the hand-fused plant (``core/src/eha_plant.c``)
with issue 10's solver, the last commit before the circuits merge. Build it from
``git archive`` and run::

    git archive 957f44e | tar -x -C /tmp/fused957
    cmake -S /tmp/fused957 -B /tmp/fused957/build -G Ninja -DCMAKE_BUILD_TYPE=Release
    cmake --build /tmp/fused957/build
    python benchmarks/bench_circuits.py --fused /tmp/fused957 [--callgrind]

Each round times ``eha_sim_run`` (the whole C loop, no Python per sample; CPU
time of the process, which load inflates far less than wall time) of every job
in one subprocess per implementation (each through its own Python front),
alternating, best of ``--repeat`` runs each; the ratio components /
fused is printed per job and round, with both implementations' step, rejected
step, rhs and Jacobian counts (the same work within a few % is what makes the
ratio like for like). ``--callgrind`` also counts instructions (valgrind
callgrind, load independent): per run (all of ``eha_sim_run``) and per
right-hand side (``eha_model_rhs`` / ``eha_plant_rhs``, inclusive, divided by
its calls).
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import re
import subprocess
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HOPSAN = str(ROOT / "benchmarks" / "scenarios" / "hopsan-openloop-sine.toml")
JOBS = [("case1-step-100kg", "pid"), ("case1-step-100kg", "afsmc"),
        ("case3-sine", "pid"), ("case3-sine", "asmc"), ("case3-sine", "afsmc"),
        ("case4-afsmc-vs-asmc", "pid"), ("case4-afsmc-vs-asmc", "asmc"),
        ("case4-afsmc-vs-asmc", "afsmc"), (HOPSAN, "openloop")]

CHILD = r'''
import ctypes as C, json, sys, time
import numpy as np
import ehalab
from ehalab.model import core as _core
from ehalab.sim.controllers import Builtin
from ehalab.sim.plant import Plant
jobs, repeat = json.loads(sys.argv[1]), int(sys.argv[2])
out = {}
for case, ctl in jobs:
    try:  # the fused plant's fixed pilot: pilot ratio 0 (a key the fused front lacks)
        sc = ehalab.load_scenario(case, ["plant.pocv.pilot_ratio=0"])
    except Exception:
        sc = ehalab.load_scenario(case)
    best = 1e9
    for _ in range(repeat):
        pl, b = Plant(sc), Builtin(ctl, sc)
        ncol = len(getattr(pl, "columns", None) or getattr(_core, "OUT_NAMES", []))
        buf, done = np.zeros((pl.n_samples, ncol)), C.c_long()
        t0 = time.process_time()
        rc = _core.lib.eha_sim_run(pl.sim, b.buffer, pl.n_samples, _core.dptr(buf), C.byref(done))
        best = min(best, time.process_time() - t0)
        assert rc == 0 and done.value == pl.n_samples, (case, ctl, rc)
    st = (C.c_long * 5)()
    _core.lib.eha_sim_stats(pl.sim, st)
    out[f"{case}/{ctl}"] = {"t": best, "stats": list(st)[:4]}
print(json.dumps(out))
'''


def _env(tree: Path, lib: Path) -> dict:
    return dict(os.environ, EHALAB_CORE_LIB=str(lib), PYTHONPATH=str(tree / "src"),
                OPENBLAS_NUM_THREADS="1")


def _run(tree: Path, lib: Path, jobs: list, repeat: int) -> dict:
    r = subprocess.run([sys.executable, "-c", CHILD, json.dumps(jobs), str(repeat)],
                       env=_env(tree, lib), capture_output=True, text=True)
    if r.returncode:
        raise SystemExit(f"{tree}: {r.stderr[-2000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def _callgrind_edges(path: str) -> dict:
    """{(caller, callee): [inclusive Ir, calls]} from a callgrind output file."""
    names: dict[str, str] = {}
    edges: dict = defaultdict(lambda: [0, 0])

    def name(spec: str) -> str:
        m = re.match(r"\((\d+)\)(?: (.*))?", spec)
        if not m:
            return spec
        if m.group(2):
            names[m.group(1)] = m.group(2)
        return names.get(m.group(1), spec)

    fn = callee = None
    pending = False
    for line in open(path):
        line = line.rstrip("\n")
        if line.startswith("fn="):
            fn = name(line[3:])
        elif line.startswith("cfn="):
            callee = name(line[4:])
        elif line.startswith("calls="):
            edges[fn, callee][1] += int(line[6:].split()[0])
            pending = True
        elif pending:
            edges[fn, callee][0] += int(line.split()[1])
            pending = False
    return edges


def _instructions(tree: Path, lib: Path, rhs: str) -> dict:
    """Instructions per run and per rhs call of each job (one run each under callgrind)."""
    res = {}
    with tempfile.TemporaryDirectory() as d:
        for job in JOBS:
            base = os.path.join(d, "cg")
            for f in glob.glob(base + "*"):
                os.unlink(f)
            cmd = ["valgrind", "--tool=callgrind", "--compress-pos=no",
                   f"--callgrind-out-file={base}.%p",
                   sys.executable, "-c", CHILD, json.dumps([job]), "1"]
            r = subprocess.run(cmd, env=_env(tree, lib), capture_output=True, text=True)
            if r.returncode:
                raise SystemExit(f"callgrind {tree}: {r.stderr[-2000:]}")
            stats = json.loads(r.stdout.strip().splitlines()[-1])
            run = incl = calls = 0
            for f in glob.glob(base + "*"):
                edges = _callgrind_edges(f)
                # the C loop: what its caller of eha_sim_apply calls (ctypes may
                # leave eha_sim_run itself unnamed)
                loop = {c for (c, x) in edges if x == "eha_sim_apply"}
                run += sum(v[0] for (c, x), v in edges.items() if c in loop)
                incl += sum(v[0] for (c, x), v in edges.items() if x == rhs)
                calls += sum(v[1] for (c, x), v in edges.items() if x == rhs)
            key = f"{job[0]}/{job[1]}"
            res[key] = {"run": run, "rhs": incl / max(calls, 1), "calls": calls,
                        "stats": stats[key]["stats"]}
    return res


def _short(key: str) -> str:
    case, ctl = key.rsplit("/", 1)
    return f"{Path(case).stem}/{ctl}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fused", required=True, type=Path,
                    help="source tree of commit 957f44e, built in build/")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=7, help="runs per job and round (best of)")
    ap.add_argument("--callgrind", action="store_true", help="also count instructions")
    a = ap.parse_args()
    new_lib = Path(os.environ.get("EHALAB_CORE_LIB", ROOT / "build" / "libehacore.so"))
    old_lib = a.fused / "build" / "libehacore.so"
    print(f"load average at start: {os.getloadavg()}")
    best: dict[str, list[float]] = defaultdict(lambda: [1e9, 1e9])
    for k in range(a.rounds):
        old = _run(a.fused, old_lib, JOBS, a.repeat)
        new = _run(ROOT, new_lib, JOBS, a.repeat)
        for key in old:
            o, n = old[key], new[key]
            best[key][0] = min(best[key][0], o["t"])
            best[key][1] = min(best[key][1], n["t"])
            so, sn = o["stats"], n["stats"]
            print(f"round {k + 1}  {_short(key):30s} fused {o['t'] * 1e3:7.2f} ms  components "
                  f"{n['t'] * 1e3:7.2f} ms  ratio {n['t'] / o['t']:.2f}   steps {so[0]}/{sn[0]} "
                  f"rej {so[1]}/{sn[1]} rhs {so[2]}/{sn[2]} jac {so[3]}/{sn[3]}")
    print(f"load average at end: {os.getloadavg()}")
    print("\nbest of all rounds:")
    for key, (o, n) in best.items():
        print(f"  {_short(key):30s} fused {o * 1e3:7.2f} ms  components {n * 1e3:7.2f} ms  "
              f"ratio {n / o:.2f}")
    if a.callgrind:
        print("\ninstructions (callgrind, one run each): per run | per rhs call")
        io = _instructions(a.fused, old_lib, "eha_plant_rhs")
        inew = _instructions(ROOT, new_lib, "eha_model_rhs")
        for key in io:
            o, n = io[key], inew[key]
            print(f"  {_short(key):30s} run {o['run'] / 1e6:8.1f} M -> {n['run'] / 1e6:8.1f} M "
                  f"ratio {n['run'] / o['run']:.2f} | rhs {o['rhs']:6.0f} -> {n['rhs']:6.0f} "
                  f"({o['calls']} / {n['calls']} calls)")


if __name__ == "__main__":
    main()
