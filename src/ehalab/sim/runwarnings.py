"""What a run warns about beyond its numbers (issue 19): cavitation (which line,
for how long, the largest cavity; docs/model.md [K1]) and an accumulator that ran
empty or full ([A1]); :func:`ehalab.simulate` warns them, the run's summary lists
the cavities."""

from __future__ import annotations

import numpy as np

__all__ = ["run_warnings", "cavities", "CAVITY_FLOOR"]

#: a vapour cavity smaller than this [m^3] (1 mm^3, the cavity band) is not reported
CAVITY_FLOOR = 1e-9


def cavities(d) -> list[tuple[str, float, float, float]]:
    """The cavities a run held.

    Parameters
    ----------
    d : dict of str to array
        The run's columns (``Result.data``).

    Returns
    -------
    list of tuple
        (column, largest cavity [m^3], its time [s], time with a cavity [s]) of every
        cavity column (a name with ``cav``) that held one above :data:`CAVITY_FLOOR`.
    """
    t = np.asarray(d["t"], float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    out = []
    for col in d:
        if "cav" not in col:
            continue
        c = np.asarray(d[col], float)
        held = c > CAVITY_FLOOR
        if held.any():
            k = int(np.argmax(c))
            out.append((col, float(c[k]), float(t[k]), float(held.sum()) * dt))
    return out


def run_warnings(res) -> list[str]:
    """What a run should warn about beyond its numbers: cavitation (which line, for
    how long, the largest cavity) and an accumulator that ran empty or full.

    Parameters
    ----------
    res : Result
        A run of :func:`ehalab.simulate`.

    Returns
    -------
    list of str
        One message per finding (empty for a run with none).
    """
    d, msgs = res.data, []
    if not any("cav" in c or c.endswith(("_empty", "_full")) for c in d):
        return msgs  # a circuit with neither (the paper's): nothing to look at
    t = np.asarray(d["t"], float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    for col, largest, t_max, dur in cavities(d):
        msgs.append(f"cavitation: {col} held a vapour cavity for {dur:.3g} s, the largest "
                    f"{largest * 1e6:.3g} cm^3 at t = {t_max:.3g} s (the line reached the vapour "
                    "pressure: its oil is conserved, the pump delivers only what its inlet fills)")
    for col in d:
        for end, what in (("_empty", "ran empty (its pressure at or below the pre-charge)"),
                          ("_full", "ran full (its gas beyond its rated pressure ratio)")):
            if col.endswith(end) and np.any(np.asarray(d[col]) > 0.5):
                on = np.asarray(d[col]) > 0.5
                msgs.append(f"{col[: -len(end)]} {what} for {on.sum() * dt:.3g} s from "
                            f"t = {t[np.argmax(on)]:.3g} s")
    return msgs
