"""The outputs of ``ehalab bench``: the league as JSON, Markdown and one
self-contained HTML page, a CSV of every run, and PNG plots. Every file is
written to a temporary name and renamed into place."""

from __future__ import annotations

import base64
import json
import math
from html import escape
from pathlib import Path

from .._atomic import write_text
from ..sim.runplot import savefig

__all__ = ["write", "league_markdown", "savefig"]

MM = 1e-3


def _mm(x, spec=".3g") -> str:
    return "–" if x is None else format(x / MM, spec)


def _num(x, spec=".3g") -> str:
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


COLUMNS = [
    ("rank", lambda r: str(r["rank"])),
    ("controller", lambda r: f"`{r['controller']}`"),
    ("failed runs", lambda r: f"{r['failures']} / {r['runs']}"),
    ("steady \\|e\\| nominal [mm]", lambda r: _mm(r["nominal_steady_error"])),
    ("RMSE nominal [mm]", lambda r: _mm(r["nominal_rmse"])),
    ("worst variant [mm]", lambda r: (_mm(r["worst_steady_error"]) + f" ({r['worst_variant']})"
                                      if r["worst_variant"] else "–")),
    ("MC median / p95 [mm]", lambda r: f"{_mm(r['mc_p50'])} / {_mm(r['mc_p95'])}"),
    ("p95 all [mm]", lambda r: _mm(r["p95_all"])),
    ("TV(u) [u]", lambda r: _num(r["nominal_tv_u"], ".4g")),
    ("E_hyd [J]", lambda r: _num(r["nominal_energy"], ".3g")),
    ("p_peak [bar]", lambda r: _num(None if r.get("nominal_peak_pressure") is None
                                    else 1e-5 * r["nominal_peak_pressure"], ".3g")),
    ("saturated [%]", lambda r: _num(None if r["nominal_saturated"] is None
                                     else 100 * r["nominal_saturated"], ".2g")),
]


def _rows(case: dict) -> list[list[str]]:
    """Table cells: a ranked row, or "n/a", the controller and its reason."""
    return [[f(r) for _, f in COLUMNS] if r.get("rank") is not None else
            ["n/a", f"`{r['controller']}`", r["na"]] + ["–"] * (len(COLUMNS) - 3)
            for r in case["rows"]]


def _case_text(c: dict) -> str:
    """One line per case: its circuit, its nominal model and its steady error."""
    nm = c.get("nominal_model") or {}
    unit = "rad/s" if nm.get("actuator") == "pump" else "unit spool"
    what = ("u = pump speed command [rad/s]" if nm.get("actuator") == "pump" else
            "u = normalised spool command; E_hyd = the supply's energy")
    txt = f"Circuit `{c.get('circuit', '')}`"
    if nm:
        txt += (f" ({nm['actuator']}-controlled; nominal model k_v = {nm['k_v']:.4g} m/s per "
                f"{unit}, g_n = {nm['g_n']:.4g} m/s^3 per {unit}: {nm['how']})")
    return txt + f". {what}. Steady error: {c['steady_error']}."


def _margin_rows(lg: dict) -> list[list[str]]:
    m = lg.get("margins") or {}
    out = []
    for r in m.get("rows", []):
        if r.get("error"):
            out.append([f"`{r['controller']}`", "–", "–", "–", "–", r["error"]])
            continue
        out.append([f"`{r['controller']}`", _num(r["gain_margin_db"], ".3g"),
                    _num(r["phase_margin_deg"], ".3g"), _num(r["crossover_rad_s"], ".3g"),
                    _num(r["sensitivity_peak"], ".3g"), r.get("note", "")])
    return out


MARGIN_HEAD = ["controller", "gain margin [dB]", "phase margin [deg]", "crossover [rad/s]",
               "sensitivity peak Ms", "note"]


def league_markdown(lg: dict) -> str:
    """The league tables (one per case) and the margins table, in Markdown."""
    cfg = lg.get("config", {})
    lines = ["# ehalab bench: the controller league", "",
             f"Cases: {', '.join(cfg.get('cases', []))}. Robustness set: "
             f"{'; '.join(cfg.get('variants', []))}; plus a Monte Carlo of "
             f"{cfg.get('mc_runs')} draws per case and controller over "
             f"{', '.join(d.split('=')[0] for d in cfg.get('mc_dists', []))}. "
             f"Reference: on step cases every controller gets the same prefilter "
             f"(tau = {cfg.get('prefilter_tau_steps')} s), on sine cases none does. Sensing: "
             "ideal sensors of what each controller reads, except in the position-only "
             "variant, where every controller sees only the noisy, quantised position "
             "(SMC family: its observer; ARC needs pressures and is not applicable).",
             "",
             "Ranked by failed runs, then the 95th percentile of the steady error over every "
             "robustness and Monte Carlo run ('p95 all'), then nominal RMSE. Steady error: "
             "max |e| over the steady window on sine cases, |e| at the last sample on step "
             "cases; the other metrics over the same window.", ""]
    for case, c in lg["cases"].items():
        lines += [f"## {case}", "", _case_text(c), "",
                  "| " + " | ".join(h for h, _ in COLUMNS) + " |",
                  "|" + "---|" * len(COLUMNS)]
        lines += ["| " + " | ".join(r) + " |" for r in _rows(c)]
        bad = [r for r in c["rows"] if r.get("failed_variants")]
        if bad:
            lines += ["", "Failed variants: " + "; ".join(
                f"`{r['controller']}`: {', '.join(r['failed_variants'])}" for r in bad) + "."]
        lines.append("")
    mrows = _margin_rows(lg)
    if mrows:
        m = lg["margins"]
        lines += ["## Frequency domain", "", m.get("text", ""), "",
                  "| " + " | ".join(MARGIN_HEAD) + " |", "|" + "---|" * len(MARGIN_HEAD)]
        lines += ["| " + " | ".join(r) + " |" for r in mrows]
        lines.append("")
    elif lg.get("margins", {}).get("error"):
        lines += ["## Frequency domain", "", lg["margins"]["error"], ""]
    lines.append(f"Elapsed {lg.get('elapsed_s', 0):.0f} s with {cfg.get('workers')} workers.")
    return "\n".join(lines) + "\n"


def _plot_case(case: str, c: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    import numpy as np

    rows = [r for r in c["rows"] if r.get("rank") is not None]
    names = [r["controller"] for r in rows]
    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(9, 4.2))
    series = [("nominal", "nominal_steady_error"), ("worst variant", "worst_steady_error"),
              ("MC p95", "mc_p95"), ("p95 all", "p95_all")]
    w = 0.8 / len(series)
    for i, (lab, key) in enumerate(series):
        vals = [np.nan if r[key] is None else r[key] / MM for r in rows]
        ax.bar(x + (i - 1.5) * w, vals, w, label=lab)
    ax.set_xticks(x, names, rotation=30, ha="right")
    ax.set_yscale("log")
    ax.set_ylabel(f"steady error [mm] ({c['steady_error']})")
    ax.set_title(f"{case}: league (ranked left to right)")
    ax.grid(True, which="both", axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return savefig(fig, path)


def _table_html(head: list[str], rows: list[list[str]]) -> str:
    h = "".join(f"<th>{escape(x.replace(chr(92), ''))}</th>" for x in head)
    body = "".join("<tr>" + "".join(f"<td>{escape(c.replace('`', ''))}</td>" for c in r)
                   + "</tr>" for r in rows)
    return f"<table><thead><tr>{h}</tr></thead><tbody>{body}</tbody></table>"


def _img(p: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(p.read_bytes()).decode("ascii")


def write(out: Path, lg: dict, runs) -> dict:
    """Write league.json, league.md, league.html, runs.csv and ``figures/*.png``."""
    out = Path(out)
    figs = {}
    for case, c in lg["cases"].items():
        if any(r.get("rank") is not None for r in c["rows"]):
            figs[case] = _plot_case(case, c, out / "figures" / f"league-{case}.png")
    bode = None
    if lg.get("margins", {}).get("rows"):
        from ..analysis import margins

        bode = margins.bode_figure(lg["margins"], out / "figures" / "margins-bode.png")
    md = league_markdown(lg)
    files = {"json": str(out / "league.json"), "md": str(out / "league.md"),
             "html": str(out / "league.html"), "csv": str(out / "runs.csv"),
             "figures": [str(p) for p in figs.values()] + ([str(bode)] if bode else [])}
    cols = [c for c in ["case", "controller", "variant", "kind", "run", "status", "error",
                        "rmse", "max_abs_error", "final_error", "total_variation_u",
                        "hydraulic_energy", "energy_pump", "saturated_fraction", "max_pressure",
                        "solver_steps"]
            if c in runs.columns]
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "runs.csv", runs[cols].to_csv(index=False))
    css = ("body{font:14px/1.5 system-ui,sans-serif;max-width:1200px;margin:20px auto;"
           "padding:0 20px;color:#1d232b} table{border-collapse:collapse;width:100%;"
           "font-size:13px} th,td{border-bottom:1px solid #dde2e7;padding:4px 6px;"
           "text-align:left} th{background:#f6f8fa} img{max-width:100%}")
    parts = ["<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
             f"<title>ehalab bench</title><style>{css}</style></head><body>",
             "<h1>ehalab bench: the controller league</h1>"]
    intro = md.split("\n## ")[0].split("\n", 2)[2]
    parts += [f"<p>{escape(p)}</p>" for p in intro.strip().split("\n\n")]
    head = [h for h, _ in COLUMNS]
    for case, c in lg["cases"].items():
        parts.append(f"<h2>{escape(case)}</h2><p>{escape(_case_text(c).replace('`', ''))}</p>")
        parts.append(_table_html(head, _rows(c)))
        if case in figs:
            parts.append(f"<img alt='{escape(case)}' src='{_img(figs[case])}'>")
    mrows = _margin_rows(lg)
    if mrows or lg.get("margins", {}).get("error"):
        parts.append("<h2>Frequency domain</h2>")
        m = lg["margins"]
        parts.append(f"<p>{escape(m.get('text') or m.get('error', ''))}</p>")
        if mrows:
            parts.append(_table_html(MARGIN_HEAD, mrows))
        if bode:
            parts.append(f"<img alt='Bode' src='{_img(bode)}'>")
    parts.append(f"<p>Elapsed {lg.get('elapsed_s', 0):.0f} s. Every run: runs.csv and the "
                 "Parquet studies under runs/.</p></body></html>")
    write_text(out / "league.md", md)
    write_text(out / "league.html", "\n".join(parts))
    js = {k: v for k, v in lg.items() if k != "files"}
    js["files"] = files
    write_text(out / "league.json", json.dumps(js, indent=1, default=_jsonable))
    return files


def _jsonable(x):
    try:
        import numpy as np

        if isinstance(x, np.generic):
            return x.item()
    except ImportError:  # pragma: no cover
        pass
    return str(x)
