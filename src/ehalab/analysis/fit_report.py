"""A fit's outputs: ``fit.json``, the summary table, the fitted scenario, the
figures (fit against data and residuals per signal and experiment) and
``report.html``."""

from __future__ import annotations

import html
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import atomic_path, write_text

__all__ = ["to_json", "fitted_overrides", "summary", "write_outputs"]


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
        "interrupted": bool(res.interrupted), "interval": res.interval,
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
    for n, v in zip(res.names[:res.n_user], res.values):
        key, _, e = n.partition("@")
        if experiment is None or not e or int(e) == experiment:
            out.setdefault(key, []).append(float(v))
    units = {p.key: p.unit for p in res.params}
    return {k: f"{np.mean(v):.10g} {units[k]}".strip() for k, v in out.items()}


def summary(res) -> str:
    """Estimates with standard errors and intervals, the checks, the RMSE."""
    head = "95 % interval" + (" (profile)" if res.interval == "profile" else "")
    lines = [f"{'parameter':<40} {'value':>12} {'stderr':>11} {head:>27}  unit"]
    for n, v, s, c, u in zip(res.names, res.values, res.stderr, res.ci95, res.units):
        lines.append(f"{n:<40} {v:>12.5g} {s:>11.3g} [{c[0]:>11.5g}, {c[1]:>11.5g}]  {u}")
    lines.append(f"cost {res.cost_start:.6g} -> {res.cost:.6g}; {res.message}; "
                 f"{res.evaluations} simulations in {res.seconds:.1f} s")
    lines.append(f"sensitivity matrix: rank {res.rank} of {res.n_user}, condition "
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


def _figure(exp, rows: np.ndarray, title: str):
    """Measured against fitted (left) and the residual (right), one row per signal."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(exp.signals)
    fig, axes = plt.subplots(n, 2, figsize=(11, 2.4 * n + 0.6), squeeze=False,
                             gridspec_kw={"width_ratios": [3, 2]})
    ts = exp.scenario["sim.sample_time"]
    t_sim = np.arange(rows.shape[0]) * ts
    cols = exp.scenario.circuit.model.columns
    for ax, s in zip(axes, exp.signals):
        k, unit = _SHOW.get(s, (1.0, exp.data.units.get(s, "")))
        meas = exp.data.signals[s]
        sim = rows[:, cols.index(s)]
        ax[0].plot(exp.data.t, meas * k, ".", ms=1.5, color="0.55", label="measured")
        ax[0].plot(t_sim, sim * k, "-", lw=1.0, color="C0", label="fitted model")
        ax[0].set_ylabel(f"{s} [{unit}]")
        ax[0].legend(loc="best", fontsize=8)
        ok = np.isfinite(meas) & (exp.data.t <= t_sim[-1] + 1e-9)
        r = (np.interp(exp.data.t[ok], t_sim, sim) - meas[ok]) * k
        ax[1].plot(exp.data.t[ok], r, lw=0.5, color="C3")
        ax[1].axhline(0.0, color="k", lw=0.5)
        ax[1].set_ylabel(f"residual {s} [{unit}]")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def _save_fig(fig, path: Path) -> None:
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def write_outputs(res, out: str | Path, scenario_file: str | Path | None = None) -> list[Path]:
    """Write ``OUT/fit.json``, one figure per experiment, ``OUT/report.html`` and,
    if asked, the fitted scenario.

    Parameters
    ----------
    res : FitResult
        The fit.
    out : str or Path
        Output folder (created).
    scenario_file : str or Path, optional
        Where to write the fitted scenario (TOML).

    Returns
    -------
    list of Path
        The files written.
    """
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    files = [write_text(d / "fit.json", json.dumps(to_json(res), indent=2, allow_nan=False))]
    figs = []
    for kind, exps in (("fit", res.experiments), ("validation", res.validations)):
        for i, (exp, rows) in enumerate(zip(exps, res.series.get(kind, []))):
            p = d / f"{kind}-{i + 1}.png"
            _save_fig(_figure(exp, rows, f"{kind} {i + 1}: {exp.data.source}"), p)
            figs.append((f"{kind} {i + 1}: {exp.data.source}", p.name))
            files.append(p)
    files.append(write_text(d / "report.html", _html(res, figs)))
    if scenario_file:
        text = res.scenario().to_toml()
        head = (f"# fitted by ehalab fit to {', '.join(e.data.source for e in res.experiments)}"
                "\n")
        files.append(write_text(scenario_file, head + text))
    return files


def _html(res, figs: list[tuple[str, str]]) -> str:
    e = html.escape
    rows = "".join(
        f"<tr><td>{e(n)}</td><td>{v:.6g}</td><td>{s:.3g}</td><td>[{c[0]:.6g}, {c[1]:.6g}]</td>"
        f"<td>{e(u)}</td></tr>"
        for n, v, s, c, u in zip(res.names, res.values, res.stderr, res.ci95, res.units))
    corr = "".join("<tr><td>" + e(n) + "</td>" + "".join(f"<td>{x:+.3f}</td>" for x in row)
                   + "</tr>" for n, row in zip(res.names, res.correlation))
    warn = "".join(f"<li>{e(m)}</li>" for m in res.unidentifiable) or "<li>none</li>"
    sens = "".join(f"<li>{e(k)}: {v:.3g}</li>" for k, v in res.sensitivity)
    imgs = "".join(f"<h3>{e(t)}</h3><img src='{e(f)}' style='max-width:100%'>" for t, f in figs)
    return (
        "<!doctype html><html><head><meta charset='utf-8'><title>ehalab fit</title>"
        "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
        "td,th{padding:2px 8px;text-align:right}</style></head><body>"
        f"<h1>ehalab fit</h1><pre>{e(summary(res))}</pre>"
        "<h2>Estimates</h2><table><tr><th>parameter</th><th>value</th><th>stderr</th>"
        f"<th>95 % interval</th><th>unit</th></tr>{rows}</table>"
        f"<h2>Correlation</h2><table>{corr}</table>"
        f"<h2>Identifiability</h2><p>rank {res.rank} of {res.n_user}, condition "
        f"{res.condition:.3g}</p><ul>{warn}</ul>"
        f"<h2>Sensitivity</h2><p>RMS weighted residual per 1 % change</p><ol>{sens}</ol>"
        f"<h2>Fit against data</h2>{imgs}</body></html>")
