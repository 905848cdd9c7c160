"""A look at one run: position against reference, tracking error, pump speed
and pressures (or any chosen signals), each axis with its unit.

Used by :meth:`ehalab.Result.plot`, ``ehalab plot RUN.csv`` and
``ehalab run ... --plot``. Figures are plain :class:`matplotlib.figure.Figure`
objects (no pyplot state, no display needed) unless shown in a window.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .._atomic import atomic_path
from ..model.columns import unit as column_unit
from .runfile import atomic_write

__all__ = ["DEFAULT_SIGNALS", "PANELS", "figure", "new_figure", "draw", "save_figure", "check_figure_path",
           "show", "has_display", "savefig"]

#: the signals drawn when none are named
DEFAULT_SIGNALS = ("x_ref", "x", "e", "u", "omega", "p1", "p2")

#: panel -> (its signals, display unit, factor from SI, axis label)
PANELS: dict[str, tuple[tuple[str, ...], str, float, str]] = {
    "position": (("x_ref", "x", "x_meas"), "mm", 1e3, "position"),
    "error": (("e",), "mm", 1e3, "tracking error e = x_ref - x"),
    "velocity": (("v", "dx_ref"), "mm/s", 1e3, "velocity"),
    "speed": (("u", "omega", "u_eq", "u_hit", "u_raw", "r_hat"), "rpm", 60 / (2 * math.pi),
              "pump speed"),
    "pressure": (("p1", "p2", "p_acc", "p_supply"), "bar", 1e-5, "pressure (gauge)"),
    "force": (("f_ext", "f_hat_force"), "kN", 1e-3, "external force"),
    "flow": (("q_pump", "q_pocv1", "q_pocv2", "q_relief1", "q_relief2", "q_leak"), "L/min", 6e4,
             "flow"),
}

_LABELS = {"x_ref": "reference x_ref", "x": "position x", "x_meas": "measured x", "e": "e",
           "u": "command u", "omega": "pump speed omega", "p1": "P1 (cap side)",
           "p2": "P2 (rod side)", "f_ext": "F (opposing extension)"}
_FORMATS = (".png", ".pdf", ".svg")


def _panel_of(signal: str) -> str:
    for name, (members, *_rest) in PANELS.items():
        if signal in members:
            return name
    return signal


def _series(data: Mapping[str, np.ndarray], signal: str) -> np.ndarray:
    if signal == "e":
        return np.asarray(data["x_ref"]) - np.asarray(data["x"])
    return np.asarray(data[signal])


def _check_signals(data: Mapping[str, np.ndarray], signals: Sequence[str]) -> None:
    known = [c for c in data if c != "t"] + (["e"] if "x" in data and "x_ref" in data else [])
    for s in signals:
        if s not in known:
            raise ValueError(f"signal {s!r}: not a column of this run (known: {', '.join(known)})")


def draw(fig, data: Mapping[str, np.ndarray], signals: Sequence[str] | None = None,
         units: Mapping[str, str] | None = None, title: str = ""):
    """Draw a run into an empty figure, one panel per kind of signal.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        An empty figure.
    data : mapping of str to ndarray
        Columns of the run in SI units (``t`` and the named signals).
    signals : sequence of str, optional
        Columns to draw (``e`` is the tracking error); default
        :data:`DEFAULT_SIGNALS` (those present).
    units : mapping of str to str, optional
        SI unit of each column for signals outside :data:`PANELS` (default
        :func:`ehalab.model.columns.unit`).
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        ``fig``.
    """
    if signals is None:
        signals = [s for s in DEFAULT_SIGNALS
                   if s in data or (s == "e" and "x" in data and "x_ref" in data)]
    else:
        _check_signals(data, signals)
    if not signals:
        raise ValueError("nothing to draw: no signal named and none of the default ones present")
    panels: dict[str, list[str]] = {}
    for s in signals:
        panels.setdefault(_panel_of(s), []).append(s)
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    t = np.asarray(data["t"])
    for ax, (panel, members) in zip(axes, panels.items()):
        if panel in PANELS:
            _, disp, factor, label = PANELS[panel]
        else:  # a column of its own: its SI unit
            disp = (units or {}).get(panel) or column_unit(panel)
            factor, label = 1.0, panel
        for s in members:
            style = {"color": "0.15", "ls": "--", "lw": 1.0} if s == "x_ref" else {}
            ax.plot(t, _series(data, s) * factor, label=_LABELS.get(s, s), **style)
        ax.set_ylabel(f"{label} [{disp}]" if disp else f"{label} [-]")
        ax.grid(True, alpha=0.3)
        if len(members) > 1:
            ax.legend(loc="best", fontsize=8)
        ax.ticklabel_format(axis="y", useOffset=False)
    axes[-1].set_xlabel("time t [s]")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def figure(data: Mapping[str, np.ndarray], signals: Sequence[str] | None = None,
           units: Mapping[str, str] | None = None, title: str = ""):
    """A new figure of a run (see :func:`draw`).

    Parameters
    ----------
    data : mapping of str to ndarray
        Columns of the run in SI units.
    signals : sequence of str, optional
        Columns to draw, default :data:`DEFAULT_SIGNALS`.
    units : mapping of str to str, optional
        SI units of columns outside :data:`PANELS`.
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (not registered with pyplot).
    """
    n = len({_panel_of(s) for s in (signals or DEFAULT_SIGNALS)})
    fig = new_figure(figsize=(7.5, 1.9 * n + 0.8))
    return draw(fig, data, signals, units, title)


def new_figure(figsize: tuple[float, float]):
    """A pyplot-free figure that shows itself inline in a notebook (``_repr_png_``).

    Parameters
    ----------
    figsize : tuple of float
        Width and height [in].
    """
    from matplotlib.figure import Figure

    class _Figure(Figure):
        def _repr_png_(self) -> bytes:
            import io

            buf = io.BytesIO()
            self.savefig(buf, format="png", dpi=100)
            return buf.getvalue()

    return _Figure(figsize=figsize, layout="constrained", dpi=150)


def check_figure_path(path: str | Path) -> Path:
    """Check, before any work, that ``path`` can take a figure (.png, .pdf, .svg).

    Parameters
    ----------
    path : str or Path
        The figure file.
    """
    p = Path(path)
    if p.suffix.lower() not in _FORMATS:
        raise ValueError(f"figure file {str(path)!r}: extension {p.suffix!r} is not one of "
                         f"{', '.join(_FORMATS)}")
    if not p.parent.is_dir():
        raise ValueError(f"figure file {str(path)!r}: directory {str(p.parent)!r} does not exist")
    if p.is_dir():
        raise ValueError(f"figure file {str(path)!r} is a directory")
    return p


def save_figure(fig, path: str | Path, dpi: float = 150) -> Path:
    """Write a figure atomically; the format follows the extension.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or Path
        ``.png``, ``.pdf`` or ``.svg``.
    dpi : float
        Resolution of raster output.
    """
    p = check_figure_path(path)
    fmt = p.suffix.lower()[1:]
    return atomic_write(p, lambda tmp: fig.savefig(tmp, format=fmt, dpi=dpi))


def has_display() -> bool:
    """Whether an interactive window can be opened (a display on Linux; macOS and Windows always)."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def show(data: Mapping[str, np.ndarray], signals: Sequence[str] | None = None,
         units: Mapping[str, str] | None = None, title: str = "") -> None:
    """Draw a run in an interactive window (blocks until it is closed).

    Parameters
    ----------
    data : mapping of str to ndarray
        Columns of the run in SI units.
    signals : sequence of str, optional
        Columns to draw.
    units : mapping of str to str, optional
        SI units of columns outside :data:`PANELS`.
    title : str
        Window title.

    Raises
    ------
    ValueError
        Without a display (give an output file instead).
    """
    if not has_display():
        raise ValueError("no display to open a window on (DISPLAY is not set): write the plot to "
                         "a file (Result.plot().savefig('fig.png'), ehalab run --plot FIG.png, "
                         "ehalab plot RUN -o FIG.png)")
    import matplotlib.pyplot as plt

    n = len({_panel_of(s) for s in (signals or DEFAULT_SIGNALS)})
    fig = plt.figure(figsize=(7.5, 1.9 * n + 0.8), layout="constrained")
    draw(fig, data, signals, units, title)
    plt.show()


def savefig(fig, path: Path) -> Path:
    """Save a pyplot figure atomically at 100 dpi (its folder created) and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        A figure made with pyplot (closed afterwards).
    path : Path
        The image file.
    """
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    return path
