"""The report's figure faults (issue 24, point 3): fig. 15's legend off the curves,
fig. 14's "paper: 0.147" note off its curve, fig. 17 in the claims' unit (rad/s).
Checked in display coordinates on the drawn figure: no vertex of a curve lies in
the legend's or the note's box."""

import numpy as np
import pytest

from ehalab.paper import plots


@pytest.fixture
def drawn(monkeypatch):
    figs = []

    def keep(fig, path, formats=("png",), dpi=150):
        fig.canvas.draw()
        figs.append(fig)
        return []

    monkeypatch.setattr(plots, "save", keep)
    return figs


def _sine(t, amp=20e-3, f=0.5, lag=0.0):
    return 50e-3 + amp * np.sin(2 * np.pi * f * (t - lag))


def _inside(box, ax):
    """Curve vertices of ``ax`` inside the display box ``box``."""
    hits = 0
    for line in ax.get_lines():
        xy = ax.transData.transform(np.column_stack(line.get_data()))
        hits += int(np.sum((xy[:, 0] >= box.x0) & (xy[:, 0] <= box.x1)
                           & (xy[:, 1] >= box.y0) & (xy[:, 1] <= box.y1)))
    return hits


def test_position_legend_leaves_the_curves_alone(drawn, tmp_path):
    t = np.linspace(0, 20, 2001)
    runs = [("AFSMC", {"t": t, "x_ref": _sine(t), "x": _sine(t, lag=0.05)}),
            ("ASMC (eta = 1.5)", {"t": t, "x_ref": _sine(t), "x": _sine(t, 21e-3, lag=0.1)})]
    plots.position(runs, tmp_path / "f15", figure="15", title="0.5 Hz, 20 mm sine")
    ax = drawn[0].axes[0]
    box = ax.get_legend().get_window_extent()
    assert _inside(box, ax) == 0
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        "reference", "AFSMC", "ASMC (eta = 1.5)"]


def test_fuzzy_note_leaves_its_curve_alone(drawn, tmp_path):
    t = np.linspace(0, 20, 2001)
    r = 0.15 + 0.0 * t
    r[:50] = np.linspace(0.149, 0.15, 50)
    plots.fuzzy_parameter([("AFSMC", {"t": t, "r_hat": r, "u": 0 * t})], tmp_path / "f14",
                          figure="14", paper_value=0.147)
    ax = drawn[0].axes[0]
    note = next(c for c in ax.texts if "paper: 0.147" in c.get_text())
    assert _inside(note.get_window_extent(), ax) == 0
    assert ax.get_ylim()[1] > 0.15  # headroom: the curve is not on the frame


def test_control_signals_in_rad_per_s(drawn, tmp_path):
    t = np.linspace(0, 20, 2001)
    u_hit = 1.5 * np.sign(np.sin(40 * t))
    plots.control_signals([("ASMC", {"t": t, "u_hit": u_hit, "u": 5 * np.sin(t)})],
                          tmp_path / "f17", figure="17", zoom=(10.0, 10.3))
    ax = drawn[0].axes[0]
    assert ax.get_ylabel() == "u_hit [rad/s]" and drawn[0].axes[1].get_ylabel().endswith(
        "[rad/s]")
    y = ax.get_lines()[0].get_ydata()
    assert np.max(np.abs(y)) == pytest.approx(1.5)  # eta = 1.5 rad/s, as the claim reads it


def test_reproduce_shows_one_bar_and_logs_every_line(tmp_path, capsys):
    """Off a terminal: one bar line per finished stage (not one line per run, figure and
    range run); every line in the log file, written also when the work fails."""
    from ehalab.paper.reproduce import _log, _Progress

    bar = _Progress(True, tmp_path / "reproduce.log")
    lines = [f"[run {i:2d}/12] case3-sine afsmc" for i in range(1, 13)]
    lines += [f"[fig {i:2d}/14] fig. {i}" for i in range(1, 15)]
    lines += [f"[range] case3-sine plant.load.mass = {m}" for m in range(106)]
    for ln in lines:
        _log(bar, ln)
    bar.close()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3  # runs done, figures done, the final bar
    assert "runs 12/12, figures -" in err[0] and "figures 14/14" in err[1]
    assert "range runs 106" in err[2] and "[" + "#" * 24 + "]" in err[2]
    log = (tmp_path / "reproduce.log").read_text().splitlines()
    assert [ln.split(" s  ", 1)[1] for ln in log] == lines
    quiet = _Progress(False, tmp_path / "q.log")
    _log(quiet, "[run  1/1] x")
    quiet.close()
    assert capsys.readouterr().err == "" and "[run  1/1] x" in (tmp_path / "q.log").read_text()
