"""Figures of the paper's kinds (matplotlib, Agg backend, no display needed).

One function per kind of figure; each takes the runs to draw as a list of
``(label, data)`` pairs, where ``data`` is a :class:`ehalab.Result` or its
``.data`` dict (SI columns), or one Result alone, draws in display units (mm, bar, kN, rpm),
saves the figure under ``path`` with each suffix of ``formats`` and returns
the written paths. The figure is closed afterwards.

===============================  =========================================
function                         the paper's figures
===============================  =========================================
:func:`position`                 6, 7, 9, 12, 15 (position vs reference)
:func:`tracking_error`           16
:func:`pressures`                10, 13, 19 (P1 and P2)
:func:`load_force`               11
:func:`estimated_f`              8 (the Fourier estimate of f)
:func:`fuzzy_parameter`          14, 18 (r, optionally with u)
:func:`control_signals`          17 (hitting and total control)
===============================  =========================================
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .._atomic import atomic_path  # noqa: E402

__all__ = ["STYLE", "COLORS", "position", "tracking_error", "pressures", "load_force",
           "estimated_f", "fuzzy_parameter", "control_signals", "save"]

RPM = 60.0 / (2.0 * math.pi)  # rad/s -> rpm

#: matplotlib rc parameters of every figure
STYLE = {
    "figure.figsize": (7.0, 3.8),
    "figure.dpi": 100,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.05,
    "font.size": 9.5,
    "axes.titlesize": 10.5,
    "axes.titleweight": "bold",
    "axes.labelsize": 9.5,
    "axes.grid": True,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "grid.color": "#d9d9d9",
    "grid.linewidth": 0.6,
    "legend.fontsize": 8.5,
    "legend.frameon": True,
    "legend.framealpha": 0.9,
    "legend.edgecolor": "#cccccc",
    "lines.linewidth": 1.4,
    "pdf.fonttype": 42,
}

#: one colour per controller (and for the reference and the two chambers)
COLORS = {"reference": "#222222", "afsmc": "#1f5fa8", "pid": "#e07b00", "asmc": "#c0262d",
          "smc": "#6a3d9a", "p1": "#1f5fa8", "p2": "#c0262d", "force": "#2a8a4a"}
#: line styles per controller, as in the paper (solid AFSMC, dotted/dashed others)
LINESTYLES = {"afsmc": "-", "pid": (0, (4, 1.5)), "asmc": (0, (5, 2)), "smc": "-."}

Series = Sequence[tuple[str, object]]


def _d(data) -> Mapping[str, np.ndarray]:
    return data.data if hasattr(data, "data") else data


def _key(label: str) -> str:
    return label.split()[0].lower()


def _color(label: str) -> str:
    return COLORS.get(_key(label), None)


def _ls(label: str):
    return LINESTYLES.get(_key(label), "-")


def _legend_above_curves(ax, headroom: float = 0.3) -> None:
    """One row of legend in a band added above the curves (``headroom`` of the data's
    range): ``loc="best"`` puts it on an oscillating curve (fig. 15)."""
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + headroom * (hi - lo))
    ax.legend(loc="upper center", ncol=len(ax.get_lines()), borderaxespad=0.3,
              columnspacing=1.2, handlelength=2.4)


def _title(ax, figure: str | None, title: str) -> None:
    ax.set_title(f"Fig. {figure}: {title}" if figure else title, loc="left")


def save(fig, path: str | Path, formats: Sequence[str] = ("png", "pdf"),
         dpi: float = 150) -> list[Path]:
    """Save ``fig`` as ``path.<fmt>`` for each format (each file atomically), close it,
    return the paths.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or Path
        File path; its suffix is replaced by each format's.
    formats : sequence of str
        File formats.
    dpi : float
        Resolution of raster formats.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for fmt in formats:
        p = path.with_suffix(f".{fmt}")
        with atomic_path(p) as tmp:
            fig.savefig(tmp, format=fmt, dpi=dpi, metadata=_metadata(fmt))
        out.append(p)
    plt.close(fig)
    return out


def _metadata(fmt: str) -> dict:
    # reproducible files: no creation date in PDF and PNG
    if fmt == "pdf":
        return {"CreationDate": None, "Creator": "ehalab", "Producer": None}
    if fmt == "png":
        return {"Software": None}
    return {}


def _figure(nrows: int = 1, height: float | None = None):
    with plt.rc_context(STYLE):
        h = height or (STYLE["figure.figsize"][1] if nrows == 1 else 2.5 * nrows + 0.4)
        fig, axes = plt.subplots(nrows, 1, figsize=(STYLE["figure.figsize"][0], h),
                                 sharex=True, squeeze=False)
    return fig, [a[0] for a in axes]


def _finish(fig, axes, path, formats, dpi) -> list[Path]:
    axes[-1].set_xlabel("time [s]")
    for ax in axes:
        ax.set_xlim(left=0.0)
        ax.margins(x=0)
    fig.align_ylabels(axes)
    fig.tight_layout()
    return save(fig, path, formats, dpi)


_PARAMS = """    Parameters
    ----------
"""
_RETURNS = """
    Returns
    -------
    list of Path
        The files written.
    """
#: the parameters every figure function shares (inserted into each docstring by _styled)
_COMMON_PARAMS = """    series : sequence of (str, Result or dict), or Result
        The runs to draw, each with its legend label (the controller first), or one Result.
    path : str or Path
        File path without suffix; one file per format is written.
    figure : str, optional
        The paper's figure number for the title.
    title : str
        Figure title.
    formats : sequence of str
        File formats (``png``, ``pdf``, ``svg``).
    dpi : float
        Resolution of raster formats.
"""


def _as_series(series) -> Series:
    """A bare Result (or column dict) as a one-run series, labelled by its controller."""
    if hasattr(series, "data") or isinstance(series, Mapping):
        return [(str(getattr(series, "controller", "run")).upper(), series)]
    return series


def _styled(fn):
    """Run the plotting function under :data:`STYLE`."""

    def wrapper(series, *args, **kwargs):
        with plt.rc_context(STYLE):
            return fn(_as_series(series), *args, **kwargs)

    doc = fn.__doc__.rstrip() + "\n"
    if _PARAMS not in doc:
        doc += "\n" + _PARAMS
    wrapper.__doc__ = doc.replace(_PARAMS, _PARAMS + _COMMON_PARAMS, 1) + _RETURNS
    wrapper.__name__ = fn.__name__
    wrapper.__wrapped__ = fn
    return wrapper


@_styled
def position(series: Series, path: str | Path, figure: str | None = None,
             title: str = "position vs reference", formats: Sequence[str] = ("png", "pdf"),
             dpi: float = 150) -> list[Path]:
    """Piston position of each run against the (first run's) reference [mm].

    Parameters
    ----------
    """
    fig, (ax,) = _figure()
    d0 = _d(series[0][1])
    ax.plot(d0["t"], d0["x_ref"] * 1e3, color=COLORS["reference"], ls=(0, (2, 2)), lw=1.1,
            label="reference")
    for label, data in series:
        d = _d(data)
        ax.plot(d["t"], d["x"] * 1e3, color=_color(label), ls=_ls(label), label=label)
    ax.set_ylabel("position x [mm]")
    _legend_above_curves(ax)
    _title(ax, figure, title)
    return _finish(fig, [ax], path, formats, dpi)


@_styled
def tracking_error(series: Series, path: str | Path, figure: str | None = None,
                   title: str = "tracking error", formats: Sequence[str] = ("png", "pdf"),
                   dpi: float = 150, band: float | None = None) -> list[Path]:
    """Tracking error e = x_ref - x of each run [mm]; ``band`` draws +-band [mm].

    Parameters
    ----------
    band : float, optional
        Half-width of a band drawn around zero [mm].
    """
    fig, (ax,) = _figure()
    for label, data in series:
        d = _d(data)
        ax.plot(d["t"], (d["x_ref"] - d["x"]) * 1e3, color=_color(label), ls=_ls(label),
                lw=1.0, label=label)
    if band:
        for sgn in (1, -1):
            ax.axhline(sgn * band, color="#888888", lw=0.8, ls=":")
        ax.text(0.995, band, f" ±{band:g} mm", transform=ax.get_yaxis_transform(),
                ha="right", va="bottom", fontsize=8, color="#666666")
    ax.axhline(0.0, color="#888888", lw=0.6)
    ax.set_ylabel("error e [mm]")
    ax.legend(loc="upper right")
    _title(ax, figure, title)
    return _finish(fig, [ax], path, formats, dpi)


@_styled
def pressures(series: Series, path: str | Path, figure: str | None = None,
              title: str = "chamber pressures", formats: Sequence[str] = ("png", "pdf"),
              dpi: float = 150) -> list[Path]:
    """P1 and P2 (gauge) [bar], one panel per run, panels lettered (a), (b), ...

    Parameters
    ----------
    """
    fig, axes = _figure(len(series))
    for i, (ax, (label, data)) in enumerate(zip(axes, series, strict=True)):
        d = _d(data)
        ax.plot(d["t"], d["p1"] / 1e5, color=COLORS["p1"], label="P1 (cap side)")
        ax.plot(d["t"], d["p2"] / 1e5, color=COLORS["p2"], ls=(0, (4, 1.5)),
                label="P2 (rod side)")
        ax.set_ylabel("pressure [bar]")
        # where it hides least (P1 runs along the top under a load opposing extension)
        ax.legend(loc="best", title=label, title_fontsize=8.5)
        letter = f" ({chr(97 + i)})" if len(series) > 1 else ""
        if i == 0:
            _title(ax, f"{figure}{letter}" if figure else None, title)
        else:
            ax.set_title(f"({chr(97 + i)})", loc="left")
    return _finish(fig, axes, path, formats, dpi)


@_styled
def load_force(series: Series, path: str | Path, figure: str | None = None,
               title: str = "external load force", formats: Sequence[str] = ("png", "pdf"),
               dpi: float = 150, show_reference: bool = True) -> list[Path]:
    """External force [kN] (positive opposes extension), with the reference on a twin axis.

    Parameters
    ----------
    show_reference : bool
        Also draw the position reference on a twin axis.
    """
    fig, (ax,) = _figure()
    label, data = series[0]
    d = _d(data)
    ax.plot(d["t"], d["f_ext"] / 1e3, color=COLORS["force"], label="load force F")
    ax.set_ylabel("force F [kN]")
    ax.axhline(0.0, color="#888888", lw=0.6)
    handles, labels = ax.get_legend_handles_labels()
    if show_reference:
        ax2 = ax.twinx()
        ax2.spines["right"].set_visible(True)
        ax2.grid(False)
        (h,) = ax2.plot(d["t"], d["x_ref"] * 1e3, color=COLORS["reference"], ls=(0, (2, 2)),
                        lw=1.0, label="reference position")
        ax2.set_ylabel("reference x_ref [mm]")
        handles.append(h)
        labels.append(h.get_label())
    ax.legend(handles, labels, loc="upper right")
    _title(ax, figure, title)
    return _finish(fig, [ax], path, formats, dpi)


@_styled
def estimated_f(series: Series, path: str | Path, figure: str | None = None,
                title: str = "estimated f (Fourier approximator)",
                formats: Sequence[str] = ("png", "pdf"), dpi: float = 150) -> list[Path]:
    """The AFSMC's estimate f_hat = A^T B of the lumped function f [m/s^3].

    Parameters
    ----------
    """
    fig, (ax,) = _figure()
    for label, data in series:
        d = _d(data)
        ax.plot(d["t"], d["f_hat"], color=_color(label), ls=_ls(label), label=label)
    ax.set_ylabel("estimate of f [m/s³]")
    ax.ticklabel_format(axis="y", style="plain", useOffset=False)  # no bare "1e3" offset
    ax.legend(loc="best")
    _title(ax, figure, title)
    return _finish(fig, [ax], path, formats, dpi)


@_styled
def fuzzy_parameter(series: Series, path: str | Path, figure: str | None = None,
                    title: str = "fuzzy parameter r", formats: Sequence[str] = ("png", "pdf"),
                    dpi: float = 150, with_control: bool = False,
                    paper_value: float | None = None) -> list[Path]:
    """The adapted fuzzy gain r_hat [rad/s]; with ``with_control`` a second panel
    (b) shows the total control u [rpm]; ``paper_value`` draws the paper's r.

    Parameters
    ----------
    with_control : bool
        Add panel (b) with the total control u.
    paper_value : float, optional
        The paper's value of r, drawn as a line.
    """
    fig, axes = _figure(2 if with_control else 1)
    ax = axes[0]
    for label, data in series:
        d = _d(data)
        ax.plot(d["t"], d["r_hat"], color=_color(label), ls=_ls(label), label=f"{label}: r̂")
    ax.set_ylabel("r̂ [rad/s]")
    ax.set_ylim(bottom=0.0)
    if paper_value is not None:
        top = max(ax.get_ylim()[1], paper_value)
        ax.set_ylim(0.0, 1.12 * top)
        ax.axhline(paper_value, color="#888888", lw=0.8, ls=":")
        # below its line, on the left: the curve runs along the top (r_hat near r_max)
        ax.annotate(f"paper: {paper_value:g} (unit not stated)", (0.01, paper_value),
                    xycoords=ax.get_yaxis_transform(), xytext=(0, -4),
                    textcoords="offset points", ha="left", va="top", fontsize=8,
                    color="#666666")
    ax.legend(loc="lower right")
    _title(ax, f"{figure}{' (a)' if with_control else ''}" if figure else None, title)
    if with_control:
        ax = axes[1]
        for label, data in series:
            d = _d(data)
            ax.plot(d["t"], d["u"] * RPM, color=_color(label), ls=_ls(label), lw=1.0,
                    label=f"{label}: u")
        ax.set_ylabel("control u [rpm]")
        ax.set_title("(b) total control signal", loc="left")
        ax.legend(loc="upper right")
    return _finish(fig, axes, path, formats, dpi)


@_styled
def control_signals(series: Series, path: str | Path, figure: str | None = None,
                    title: str = "hitting and total control signal",
                    formats: Sequence[str] = ("png", "pdf"), dpi: float = 150,
                    zoom: tuple[float, float] | None = None) -> list[Path]:
    """(a) the hitting (auxiliary) control u_hit and (b) the total control u, in rad/s
    (the unit of the controller's eta and of the claims about it; 1 rad/s = 9.55 rpm).
    ``zoom = (t0, t1)`` adds a column with both signals over that time span.

    Parameters
    ----------
    zoom : tuple of float, optional
        (t0, t1) [s] of an extra column with both signals.
    """
    if zoom is None:
        fig, axes = _figure(2)
        cols = [axes]
    else:
        fig = plt.figure(figsize=(STYLE["figure.figsize"][0] + 1.0, 5.4))
        gs = fig.add_gridspec(2, 2, width_ratios=[3.2, 1.0])
        left = [fig.add_subplot(gs[0, 0])]
        left.append(fig.add_subplot(gs[1, 0], sharex=left[0]))
        right = [fig.add_subplot(gs[0, 1], sharey=left[0])]
        right.append(fig.add_subplot(gs[1, 1], sharex=right[0], sharey=left[1]))
        axes = left
        cols = [left, right]
    for label, data in series:
        d = _d(data)
        for k, col in enumerate(cols):
            m = slice(None) if k == 0 else (d["t"] >= zoom[0]) & (d["t"] <= zoom[1])
            style = {"lw": 0.6} if k == 0 else {"lw": 0.8, "marker": ".", "ms": 3}
            col[0].plot(d["t"][m], d["u_hit"][m], color=_color(label), label=label,
                        **style)
            col[1].plot(d["t"][m], d["u"][m], color=_color(label), label=label, **style)
    axes[0].set_ylabel("u_hit [rad/s]")
    axes[1].set_ylabel("control u [rad/s]")
    _title(axes[0], f"{figure} (a)" if figure else None, f"{title}: hitting control")
    axes[1].set_title("(b) total control signal", loc="left")
    axes[0].legend(loc="upper right")
    if zoom is not None:
        for ax in cols[1]:
            ax.set_xlim(*zoom)
            ax.tick_params(labelleft=False)
        cols[1][0].set_title(f"zoom {zoom[0]:g}-{zoom[1]:g} s", loc="left")
        cols[1][1].set_xlabel("time [s]")
        for ax in axes:
            ax.set_xlim(0.0, float(_d(series[0][1])["t"][-1]))
        axes[-1].set_xlabel("time [s]")
        fig.align_ylabels(axes)
        fig.tight_layout()
        return save(fig, path, formats, dpi)
    return _finish(fig, axes, path, formats, dpi)
