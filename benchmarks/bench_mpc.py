"""Step time of the linear MPC (core/src/eha_ctrl_mpc.c): does it fit a 10 ms
control step?

    python3 benchmarks/bench_mpc.py [--repeat 20] [--callgrind] [--json OUT]

1. Runs the closed loops of the paper's cases with the MPC (``simulate``),
   records what the controller saw at every sample (x, v, p1, p2, the
   reference and its derivatives), and replays that sequence through the same
   C sources built on their own (benchmarks/mpc/mpc_step_timer.c, ``cc -O2
   -ffp-contract=off``, double). The replay reproduces the run's commands
   exactly (checked), so it times the real closed-loop sequence.
2. Per sample: the fastest of ``--repeat`` replays (the state is the same in
   each, so the minimum removes the machine's jitter, not work); reported: the
   worst sample over the run, the median, and the QP iterations there.
3. The bounded worst case: the same replay with ``tol = 0``, so that every
   sample runs all ``max_iter`` FISTA iterations.
4. With ``--callgrind``: instructions per step (valgrind's Ir) of the typical
   run and of the ``tol = 0`` run, a load-independent measure.

The floating-point operation count per step is the formula of
docs/controllers.md (section 20) evaluated at the iterations used.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
JOBS = [
    ("case3-sine", {}),
    ("case4-afsmc-vs-asmc", {}),
    ("case1-step-100kg", {"controller.mpc.prefilter_tau": 0.3}),
    ("case1-step-100kg", {}),   # the raw step: the box constraint active
]


def build(tmp: Path) -> Path:
    exe = tmp / "mpc_step_timer"
    srcs = [ROOT / "core" / "src" / f for f in
            ("eha_ctrl.c", "eha_ctrl_smc.c", "eha_ctrl_adrc.c", "eha_ctrl_arc.c",
             "eha_ctrl_vffpi.c", "eha_ctrl_mpc.c", "eha_status.c")]
    cmd = [os.environ.get("CC", "cc"), "-std=c11", "-O2", "-ffp-contract=off",
           f"-I{ROOT / 'core' / 'include'}", *map(str, srcs), str(HERE / "mpc" / "mpc_step_timer.c"),
           "-lm", "-o", str(exe)]
    subprocess.run(cmd, check=True)
    return exe


def record(case: str, ov: dict, tmp: Path, **param_over) -> tuple[Path, np.ndarray, dict]:
    import ehalab
    import ehalab.sim.controllers

    sc = ehalab.load_scenario(case).with_overrides(ov)
    r = ehalab.simulate(sc, "mpc")
    table = ehalab.sim.controllers.parameters("mpc")
    vec = dict(zip([t["key"] for t in table], sc.controller_vector("mpc")))
    vec.update(param_over)
    p = np.array(list(vec.values()), dtype=float)
    cols = ["t", "x_meas", "v", "p1", "p2", "x_ref", "dx_ref", "ddx_ref", "dddx_ref"]
    seq = np.stack([np.asarray(r[c], dtype=float) for c in cols], axis=1)[:-1]
    blob = np.concatenate([[sc["sim.sample_time"], len(p)], p, [len(seq)], seq.ravel()])
    f = tmp / f"seq{abs(hash((case, tuple(ov.items()), tuple(param_over.items()))))}.bin"
    blob.astype("<f8").tofile(f)
    return f, np.asarray(r["u"], dtype=float)[:-1], vec


def replay(exe: Path, f: Path, reps: int) -> np.ndarray:
    out = subprocess.run([str(exe), str(f), str(reps)], check=True, capture_output=True,
                         text=True).stdout
    return np.array([[float(v) for v in ln.split()] for ln in out.splitlines()])


def callgrind_ir(exe: Path, f: Path) -> float:
    """Instructions executed inside eha_ctrl_step over one replay (valgrind Ir)."""
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "cg.out"
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                        "--toggle-collect=eha_ctrl_step", str(exe), str(f), "1"],
                       check=True, capture_output=True)
        txt = out.read_text()
    for ln in txt.splitlines():
        if ln.startswith("summary:") or ln.startswith("totals:"):
            return float(ln.split()[1])
    raise RuntimeError("no callgrind summary")


def flops(n: int, preview: int, iters: float) -> float:
    """Floating-point operations of one step (docs/controllers.md, section 20)."""
    return 40 + 2 * n * (5 + preview + 1) + iters * (2 * n * n + 10 * n)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--callgrind", action="store_true")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    print(f"load average {os.getloadavg()}", flush=True)
    res = []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        exe = build(tmp)
        for case, ov in JOBS:
            for worst in (False, True):
                f, u_run, vec = record(case, ov, tmp, **({"tol": 0.0} if worst else {}))
                rows = replay(exe, f, a.repeat)
                if not worst:   # the replay is the run: the same commands, bit for bit
                    assert np.array_equal(rows[:, 1], u_run), case
                ns, it = rows[:, 3], rows[:, 2]
                k = int(np.argmax(ns))
                n, pv = int(vec["horizon"]), int(vec["preview"])
                row = {"case": case, "overrides": ov, "tol0": worst, "samples": len(rows),
                       "worst_us": ns[k] / 1e3, "worst_iters": int(it[k]),
                       "median_us": float(np.median(ns)) / 1e3, "max_iters": int(it.max()),
                       "mean_iters": float(it.mean()),
                       "flops_worst": flops(n, pv, it.max()), "flops_mean": flops(n, pv, it.mean())}
                if a.callgrind and shutil.which("valgrind"):
                    row["ir_per_step"] = callgrind_ir(exe, f) / len(rows)
                res.append(row)
                tag = "tol=0 (every sample max_iter)" if worst else "defaults"
                print(f"{case:22s} {json.dumps(ov):40s} {tag:30s} worst {row['worst_us']:7.1f} us "
                      f"({row['worst_iters']} it)  median {row['median_us']:6.1f} us  iters max "
                      f"{row['max_iters']} mean {row['mean_iters']:.1f}  flops worst "
                      f"{row['flops_worst']:.0f}" +
                      (f"  Ir/step {row['ir_per_step']:.0f}" if "ir_per_step" in row else ""),
                      flush=True)
    print(f"load average {os.getloadavg()}")
    if a.json:
        tmpf = a.json.with_suffix(".tmp")
        tmpf.write_text(json.dumps(res, indent=1))
        tmpf.replace(a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
