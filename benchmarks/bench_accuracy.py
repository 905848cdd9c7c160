"""Accuracy table: every solver at its default settings on every bundled
scenario and controller, against the converged reference (dopri5, rtol 1e-10;
see ehalab.accuracy), as max |dx| [um] / max |dp| [bar].

    python3 benchmarks/bench_accuracy.py [--baseline-lib PATH/libehacore.so]

With --baseline-lib, the default solver of another build of the core (e.g. the
main branch's) is run in a child process on the same cases and compared with
the same references, as one more column. tests/test_accuracy.py checks the
same table against tolerances.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

from ehalab.analysis import accuracy as A

SOLVERS = ["extrapolation", "dopri5", "rk4"]

_CHILD = """
import json, sys, warnings
import numpy as np
import ehalab
warnings.simplefilter("ignore")
out = {}
for s, c in json.loads(sys.argv[1]):
    r = ehalab.simulate(s, c)
    out[f"{s}|{c}"] = np.stack([r["x"], r["p1"], r["p2"], r["x_ref"]])
np.savez(sys.argv[2], **out)
"""


def _baseline(lib: str, cases: list[tuple[str, str]]) -> dict[str, np.ndarray]:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "base.npz"
        env = dict(os.environ, EHALAB_CORE_LIB=lib)
        subprocess.run([sys.executable, "-c", _CHILD, json.dumps(cases), str(out)], env=env,
                       check=True)
        with np.load(out) as d:
            return {k: d[k] for k in d.files}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline-lib", help="another libehacore.so: its default solver as a column")
    a = ap.parse_args()
    cases = A.bundled_cases()
    base = _baseline(a.baseline_lib, cases) if a.baseline_lib else {}
    rows, cols = [], list(SOLVERS)
    if base:
        cols.insert(1, "baseline")
    for s, c in cases:
        ref = A.reference(s, c)
        for solver in SOLVERS:
            rows.append(A.compare(s, c, solver, ref))
        if base:
            x, p1, p2, xr = base[f"{s}|{c}"]
            n = max(ref.horizon, 1)
            rmse = float(np.sqrt(np.mean((x - xr) ** 2)))
            rows.append(A.Accuracy(
                s, c, "baseline", float(np.max(np.abs(x[:n] - ref.x[:n]))) * 1e6,
                float(max(np.max(np.abs(p1[:n] - ref.p1[:n])), np.max(np.abs(p2[:n] - ref.p2[:n]))))
                / 1e5, float(ref.t[n - 1]), float(ref.t[-1]), abs(rmse / ref.rmse - 1.0)))
    print(A.markdown(rows, cols), end="")
    return 0


if __name__ == "__main__":
    warnings.simplefilter("ignore", RuntimeWarning)
    sys.exit(main())
