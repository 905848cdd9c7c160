"""Summary plots of a study (PNG) and an HTML page that shows them."""

from __future__ import annotations

import html
import json
import math
from pathlib import Path

import numpy as np

from ._batch import METRIC_UNITS, METRICS

__all__ = ["make_report"]

_MAIN = ["iae", "itae", "rmse", "max_abs_error", "total_variation_u", "hydraulic_energy"]


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _unit(m: str) -> str:
    u = METRIC_UNITS.get(m, "")
    if not u and "." in m:  # a scenario key: its unit from the schema
        try:
            from ._spec import key_info

            u = key_info(m).unit
        except ValueError:
            u = ""
    return u.replace("**", "^").replace("*", " ")


def _label(m: str) -> str:
    u = _unit(m)
    return f"{m} [{u}]" if u else m


def _log_keys(res) -> set[str]:
    """Parameters sampled on a log scale (drawn on log axes)."""
    spec = res.spec
    out = {d["key"] for d in spec.get("dists", []) if d.get("kind") == "loguniform"}
    out |= {p["key"] for p in spec.get("params", []) if p.get("log")}
    for a in spec.get("axes", []):
        if "values" not in a:  # a spaced axis: lo, hi, n, log
            if a.get("log"):
                out.add(a["key"])
            continue
        v = [x for x in a["values"] if isinstance(x, (int, float))]
        if len(v) >= 3 and min(v) > 0 and np.allclose(np.diff(np.log(v)), math.log(v[1] / v[0])) \
                and not np.allclose(np.diff(v), v[1] - v[0]):
            out.add(a["key"])
    return out


def _axis(ax, which: str, key: str, log: bool = False) -> None:
    """Label with unit; log scale for log-sampled keys; SI prefixes instead of an offset."""
    from matplotlib.ticker import EngFormatter, MaxNLocator

    axis = getattr(ax, f"{which}axis")
    if log:
        getattr(ax, f"set_{which}label")(_label(key))
        getattr(ax, f"set_{which}scale")("log")
        return
    # the unit with an SI prefix on each tick (1.5 GPa, 54 mm s): no offset text
    getattr(ax, f"set_{which}label")(key)
    axis.set_major_locator(MaxNLocator(nbins=4))
    axis.set_major_formatter(EngFormatter(unit=_unit(key), places=None))


def _title(res) -> str:
    names = [str(s) for s in res.spec.get("scenarios", [])] or [res.spec["scenario_name"]]
    return f"{res.kind}: {', '.join(Path(n).stem if n.endswith('.toml') else n for n in names)}" \
        f" / {res.spec['controller']}"


def _param_cols(res) -> list[str]:
    spec = res.spec
    if res.kind == "sweep":
        return [a["key"] for a in spec["axes"]]
    if res.kind == "montecarlo":
        return [d["key"] for d in spec["dists"]]
    return [p["key"] for p in spec["params"]]


def _hist(ok, out: Path, title: str) -> Path:
    plt = _plt()
    ms = [m for m in _MAIN if m in ok and ok[m].notna().any()]
    n = len(ms)
    cols = 3
    rows = max(1, math.ceil(n / cols))
    fig, axs = plt.subplots(rows, cols, figsize=(4 * cols, 3 * rows), squeeze=False)
    for ax, m in zip(axs.flat, ms, strict=False):
        v = ok[m].to_numpy(dtype=float)
        v = v[np.isfinite(v)]
        lo, hi = (float(v.min()), float(v.max())) if len(v) else (0.0, 1.0)
        if hi <= lo:  # a constant: one bar at its value, not a unit-wide bin around it
            w = 0.01 * abs(lo) or 1e-12
            lo, hi = lo - w, hi + w
        ax.hist(v, bins=min(40, max(5, int(math.sqrt(len(v))) + 1)), range=(lo, hi), color="C0",
                alpha=0.8)
        _axis(ax, "x", m)
        ax.set_ylabel("runs")
    for ax in list(axs.flat)[n:]:
        ax.axis("off")
    fig.suptitle(title)
    fig.tight_layout()
    p = out / "metric_distributions.png"
    fig.savefig(p, dpi=150)
    plt.close(fig)
    return p


def _sweep_plots(res, ok, out: Path, metric: str) -> list[Path]:
    plt = _plt()
    axes = res.spec["axes"]
    paths = []
    num = [a for a in axes if a["key"] in ok and ok[a["key"]].dtype.kind in "iuf"]
    if len(axes) == 1 or len(num) < 2:
        key = axes[0]["key"]
        ms = [m for m in _MAIN if m in ok]
        fig, axs = plt.subplots(2, 3, figsize=(12, 6), squeeze=False)
        others = [a["key"] for a in axes[1:]]
        groups = ok.groupby(others) if others else [((), ok)]
        for ax, m in zip(axs.flat, ms, strict=False):
            for name, g in groups:
                g = g.sort_values(key)
                vals = np.atleast_1d(name)
                lab = ", ".join(f"{k}={v}" for k, v in zip(others, vals, strict=False))
                ax.plot(g[key], g[m], "o-", ms=3, label=lab or None)
            _axis(ax, "x", key, key in _log_keys(res))
            _axis(ax, "y", m)
            if others and ax is axs.flat[0]:
                ax.legend(fontsize=7)
        fig.suptitle(_title(res))
        fig.tight_layout()
        p = out / "sweep_curves.png"
        fig.savefig(p, dpi=150)
        plt.close(fig)
        paths.append(p)
    else:
        kx, ky = num[0]["key"], num[1]["key"]
        xs, ys = sorted(set(ok[kx])), sorted(set(ok[ky]))
        fig, ax = plt.subplots(figsize=(6.5, 5))
        grid = np.full((len(ys), len(xs)), np.nan)
        agg = ok.groupby([ky, kx])[metric].mean()
        for (yv, xv), val in agg.items():
            grid[ys.index(yv), xs.index(xv)] = val
        im = ax.pcolormesh(np.arange(len(xs) + 1), np.arange(len(ys) + 1), grid,
                           shading="flat", cmap="viridis")
        ax.set_xticks(np.arange(len(xs)) + 0.5, [f"{v:.3g}" for v in xs], rotation=45,
                      fontsize=7)
        ax.set_yticks(np.arange(len(ys)) + 0.5, [f"{v:.3g}" for v in ys], fontsize=7)
        ax.set_xlabel(_label(kx))
        ax.set_ylabel(_label(ky))
        fig.colorbar(im, ax=ax, label=_label(metric))
        ax.set_title(f"{metric} (blank: failed runs)")
        fig.tight_layout()
        p = out / f"sweep_heatmap_{metric}.png"
        fig.savefig(p, dpi=150)
        plt.close(fig)
        paths.append(p)
    return paths


def _scatter(ok, params: list[str], metric: str, out: Path, name: str,
             log: set[str] = frozenset()) -> Path | None:
    params = [c for c in params if c in ok and ok[c].dtype.kind in "fi"]
    if not params or metric not in ok:
        return None
    plt = _plt()
    n = len(params)
    cols = min(3, n)
    rows = math.ceil(n / cols)
    fig, axs = plt.subplots(rows, cols, figsize=(4 * cols, 3.2 * rows), squeeze=False)
    for ax, c in zip(axs.flat, params, strict=False):
        ax.plot(ok[c], ok[metric], ".", ms=3, alpha=0.6)
        _axis(ax, "x", c, c in log)
        _axis(ax, "y", metric)
    for ax in list(axs.flat)[n:]:
        ax.axis("off")
    fig.tight_layout()
    p = out / name
    fig.savefig(p, dpi=150)
    plt.close(fig)
    return p


def _importances(res) -> dict[str, float]:
    study = getattr(res, "study", None)
    if study is not None:
        try:
            import optuna

            ev = optuna.importance.PedAnovaImportanceEvaluator()
            return dict(optuna.importance.get_param_importances(study, evaluator=ev))
        except Exception:  # noqa: BLE001 - too few trials, old optuna: fall back below
            pass
    # fallback: |Spearman rank correlation| of each parameter with the objective
    df = res.df.drop_duplicates("trial") if "trial" in res.df else res.df
    df = df[np.isfinite(df.get("objective", df.get("itae")).astype(float))]
    out = {}
    for p in _param_cols(res):
        if p in df and df[p].dtype.kind in "fi" and len(df) > 2:
            r = df[p].rank().corr(df["objective"].rank())
            out[p] = abs(float(r)) if np.isfinite(r) else 0.0
    tot = sum(out.values()) or 1.0
    return {k: v / tot for k, v in sorted(out.items(), key=lambda kv: -kv[1])}


def _tune_plots(res, out: Path) -> list[Path]:
    plt = _plt()
    df = res.df.drop_duplicates("trial").sort_values("trial")
    paths = []
    fig, ax = plt.subplots(figsize=(7, 4))
    obj = df["objective"].to_numpy(dtype=float)
    ok = np.isfinite(obj)
    ax.plot(df["trial"][ok], obj[ok], "o", ms=4, alpha=0.6, label="trial")
    if res.spec.get("direction", "minimize") == "minimize":
        best = np.fmin.accumulate(np.where(ok, obj, np.inf))
    else:
        best = np.fmax.accumulate(np.where(ok, obj, -np.inf))
    ax.plot(df["trial"], best, "-", color="C3", label="best so far")
    if (~ok).any():
        ax.plot(df["trial"][~ok], np.full((~ok).sum(), np.nanmax(obj) if ok.any() else 0),
                "x", color="k", label="failed")
    ax.set_xlabel("trial")
    ax.set_ylabel(f"{res.spec['aggregate']} {_label(res.spec['objective'])}")
    ax.set_yscale("log" if ok.any() and np.all(obj[ok] > 0) else "linear")
    ax.legend()
    ax.set_title("tuning history")
    fig.tight_layout()
    p = out / "tune_history.png"
    fig.savefig(p, dpi=150)
    plt.close(fig)
    paths.append(p)
    imp = _importances(res)
    if imp:
        fig, ax = plt.subplots(figsize=(6, 0.5 + 0.5 * len(imp)))
        ks = list(imp)[::-1]
        ax.barh(ks, [imp[k] for k in ks], color="C2")
        ax.set_xlabel("importance")
        ax.set_title("parameter importance")
        fig.tight_layout()
        p = out / "tune_importance.png"
        fig.savefig(p, dpi=150)
        plt.close(fig)
        paths.append(p)
    p = _scatter(df[np.isfinite(df["objective"])], _param_cols(res), "objective", out,
                 "tune_params.png", _log_keys(res))
    if p:
        paths.append(p)
    return paths


def make_report(res, outdir: str | Path, metric: str | None = None) -> Path:
    """Write the summary plots of a study and ``report.html`` into ``outdir``.

    Parameters
    ----------
    res : StudyResult
        A finished study.
    outdir : str or Path
        Report directory (created).
    metric : str, optional
        Metric of heat maps and scatter plots (default: the tuning objective, else itae).

    Returns
    -------
    Path
        The HTML file.
    """
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    df = res.df
    metric = metric or res.spec.get("objective", "itae")
    ok = df[df["status"] == "ok"] if len(df) else df
    title = _title(res)
    imgs: list[Path] = []
    if len(ok):
        imgs.append(_hist(ok, out, title))
        if res.kind == "sweep":
            imgs += _sweep_plots(res, ok, out, metric)
        elif res.kind == "montecarlo":
            p = _scatter(ok, _param_cols(res), metric, out, "mc_sensitivity.png", _log_keys(res))
            if p:
                imgs.append(p)
        else:
            imgs += _tune_plots(res, out)
    counts = df["status"].value_counts().to_dict() if len(df) else {}
    cols = [c for c in METRICS if c in ok]
    stats = ok[cols].describe(percentiles=[0.05, 0.5, 0.95]).T if len(ok) else None
    bad = df[df["status"] != "ok"][["run", "status", "error"]].head(50) if len(df) else None
    from ..paper.report import CSS

    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
             f"</title><style>{CSS}</style></head><body>",
             f"<header><div class='wrap'><h1>{html.escape(title)}</h1>",
             f"<p>{len(df)} runs: " + ", ".join(f"{html.escape(str(k))} {v}"
                                               for k, v in counts.items()) + "</p></div></header>",
             "<main class='wrap'>"]
    if getattr(res, "best_params", None):
        parts.append("<h2>Best</h2><p>" + html.escape(
            f"{res.objective_text()} at {res.best_text()}") + "</p>")
    for p in imgs:
        parts.append(f"<h2>{html.escape(p.stem.replace('_', ' '))}</h2>"
                     f"<img src='{html.escape(p.name)}' alt='{html.escape(p.stem)}'>")
    if stats is not None:
        parts.append("<h2>Metrics of completed runs (SI units)</h2>" +
                     stats.to_html(float_format=lambda v: f"{v:.4g}"))
    if bad is not None and len(bad):
        parts.append("<h2>Failed or invalid runs (first 50)</h2>" + bad.to_html(index=False))
    parts.append("<h2>Specification</h2><pre>" +
                 html.escape(json.dumps(res.spec, indent=1, default=str)) + "</pre>")
    parts.append("</main></body></html>")
    page = out / "report.html"
    page.write_text("\n".join(parts))
    return page
