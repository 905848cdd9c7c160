"""A fit's outputs: ``fit.json``, the summary table, the fitted scenario, the
figures (fit against data and residuals per signal and experiment) and
``report.html``; the ``ehalab fit`` command."""

from __future__ import annotations

import html
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import atomic_path

__all__ = ["to_json", "fitted_overrides", "summary", "write_outputs", "add_cli"]


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def to_json(res) -> dict[str, Any]:
    """``{"params": {KEY: {"value", "unit", "stderr", "ci95"}}, "correlation", "rmse",
    "validation", "evaluations", "seconds"}`` plus the identifiability checks.

    Parameters
    ----------
    res : FitResult
        The fit.
    """
    return {
        "params": {n: {"value": _num(v), "unit": u, "stderr": _num(s),
                       "ci95": [_num(c[0]), _num(c[1])]}
                   for n, v, u, s, c in zip(res.names, res.values, res.units, res.stderr,
                                            res.ci95)},
        "correlation": {"keys": list(res.names),
                        "matrix": [[_num(x) for x in row] for row in res.correlation]},
        "rmse": dict(res.rmse), "validation": dict(res.validation),
        "evaluations": int(res.evaluations), "seconds": float(res.seconds),
        "identifiability": {"rank": res.rank, "condition": _num(res.condition),
                            "messages": list(res.unidentifiable)},
        "sensitivity": [{"key": k, "rms_per_percent": v} for k, v in res.sensitivity],
        "cost": {"start": res.cost_start, "final": res.cost},
        "interrupted": bool(res.interrupted),
    }


def fitted_overrides(res, experiment: int | None = None) -> dict[str, str]:
    """Scenario overrides with the fitted values (``"1.234e+09 Pa"``).

    Parameters
    ----------
    res : FitResult
        The fit.
    experiment : int, optional
        Per-experiment values of this experiment (1-based); default their mean.
    """
    out: dict[str, list[float]] = {}
    for n, v in zip(res.names, res.values):
        key, _, e = n.partition("@")
        if experiment is None or not e or int(e) == experiment:
            out.setdefault(key, []).append(float(v))
    units = {p.key: p.unit for p in res.params}
    return {k: f"{np.mean(v):.10g} {units[k]}".strip() for k, v in out.items()}


def summary(res) -> str:
    """Estimates with standard errors and intervals, the checks, the RMSE."""
    lines = [f"{'parameter':<40} {'value':>12} {'stderr':>11} {'95 % interval':>27}  unit"]
    for n, v, s, c, u in zip(res.names, res.values, res.stderr, res.ci95, res.units):
        lines.append(f"{n:<40} {v:>12.5g} {s:>11.3g} [{c[0]:>11.5g}, {c[1]:>11.5g}]  {u}")
    lines.append(f"cost {res.cost_start:.6g} -> {res.cost:.6g}; {res.message}; "
                 f"{res.evaluations} simulations in {res.seconds:.1f} s")
    lines.append(f"sensitivity matrix: rank {res.rank} of {len(res.names)}, condition "
                 f"{res.condition:.3g}")
    lines += [f"  ! {m}" for m in res.unidentifiable]
    lines.append("sensitivity (RMS weighted residual per 1 % change): "
                 + ", ".join(f"{k} {v:.3g}" for k, v in res.sensitivity))
    lines.append("RMSE on the fitted data: " + _fmt_rmse(res.rmse))
    if res.validation:
        lines.append("RMSE on held-out data:   " + _fmt_rmse(res.validation))
    if res.interrupted:
        lines.append("interrupted: the values are the best point found so far")
    return "\n".join(lines)


_SHOW = {"x": (1e3, "mm"), "v": (1e3, "mm/s"), "p1": (1e-5, "bar"), "p2": (1e-5, "bar")}


def _fmt_rmse(d: dict[str, float]) -> str:
    return ", ".join(f"{s} {v * _SHOW.get(s, (1, ''))[0]:.4g} {_SHOW.get(s, (1, ''))[1]}".strip()
                     for s, v in d.items())
