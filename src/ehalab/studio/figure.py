"""The studio's plots as one matplotlib figure (PNG or SVG export): the
panels of :func:`ehalab.studio.api.panels`, the same as the page's, in the
style of ehalab's paper figures (:data:`ehalab.paper.plots.STYLE`)."""

from __future__ import annotations

from typing import IO

import matplotlib.pyplot as plt

from ..paper.plots import COLORS, STYLE

__all__ = ["studio_figure"]

_PALETTE = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"]


def _col(res, name: str):
    return res["x_ref"] - res["x"] if name == "e" else res[name]


def studio_figure(runs: list[tuple[str, object]], pinned: tuple[str, object] | None,
                  out: IO[bytes], fmt: str, panels: list[dict], title: str = "",
                  band: dict | None = None) -> None:
    """Draw ``runs`` (label, Result) and an optional pinned run into ``out``.

    Parameters
    ----------
    runs : list of (str, Result)
        One or two controllers' runs.
    pinned : (str, Result) or None
        The pinned run, drawn grey and dashed.
    out : binary file
        Where the figure goes.
    fmt : {"png", "svg"}
        Format.
    panels : list of dict
        The six panels (:func:`ehalab.studio.api.panels`).
    title : str
        Figure title.
    band : dict, optional
        :func:`ehalab.studio.api.robustness` of the first run's gains: drawn as the
        min-max and 5-95 % bands of x and of e = x_ref - x.
    """
    drawn = [(label, res, COLORS.get(label, _PALETTE[i % len(_PALETTE)]), "-")
             for i, (label, res) in enumerate(runs)]
    if pinned is not None:  # underneath the current runs
        drawn.insert(0, (pinned[0], pinned[1], "#888888", "--"))
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(3, 2, figsize=(11, 8.5), sharex=True)
        for ax, panel in zip(axes.flat, panels):
            twin = ax.twinx() if panel["y2"] else None
            curves = [c for c in panel["cols"] if c[0] != "x_ref"]
            for _, scale, clabel, _ in [c for c in panel["cols"] if c[0] == "x_ref"]:
                ref = runs[0][1]
                ax.plot(ref.t, scale * ref["x_ref"], color="#222222", ls="--", lw=1.0,
                        label=clabel, zorder=5)
            cols = [c[0] for c in curves]
            if band is not None and ("x" in cols or "e" in cols):
                b, ref = band["band"], runs[0][1]["x_ref"]
                y = {q: 1e3 * (b[q] if "x" in cols else ref - b[q]) for q in b}
                ax.fill_between(band["t"], y["min"], y["max"], color="#1f5fa8", alpha=0.10, lw=0,
                                label=f"MC min-max ({band['controller']}, {band['ok']} draws)")
                ax.fill_between(band["t"], y["p5"], y["p95"], color="#1f5fa8", alpha=0.22, lw=0,
                                label="MC 5-95 %")
            for label, res, color, ls in drawn:
                for j, (c, scale, clabel, axis) in enumerate(curves):
                    if c not in res.data and c != "e":
                        continue
                    target = twin if axis == 1 and twin is not None else ax
                    target.plot(res.t, scale * _col(res, c), color=color,
                                ls=ls if j == 0 or axis == 1 else ":", lw=1.0 if axis else 1.4,
                                alpha=0.6 if axis else 1.0, label=f"{clabel} ({label})")
            ax.set_title(panel["title"])
            ax.set_ylabel(panel["y"])
            handles, labels = ax.get_legend_handles_labels()
            if twin is not None:
                twin.set_ylabel(panel["y2"])
                h2, l2 = twin.get_legend_handles_labels()
                handles, labels = handles + h2, labels + l2
            ax.legend(handles, labels, loc="best", fontsize=7)
        for ax in axes[-1]:
            ax.set_xlabel("t [s]")
        if title:
            fig.suptitle(title)
        fig.tight_layout()
        fig.savefig(out, format=fmt, dpi=120 if fmt == "png" else None)
        plt.close(fig)
