"""Measured data in: a CSV or Parquet file of a rig's (or ehalab's own) time
series, read into SI units for replay (``ehalab run --replay``) and
identification (``ehalab fit``); docs/identification.md.

Units come from ehalab's own metadata (the CSVW sidecar of a ``.csv``, the
schema metadata of a ``.parquet``; ehalab writes SI), else from the standard
result columns (``t, x, v, p1, p2, omega, u, f_ext`` and the circuit's outputs,
read as SI), or from a map ``COLUMN=SIGNAL[UNIT]`` for a foreign file
(``pos_mm=x[mm]``, ``pA=p1[bar]``, ``cmd=u[rpm]``, ``time_ms=t[ms]``).

What is handled and what is refused, each refusal one line naming the file,
the column and the row (rows counted from 1, the first data row after the
header):

- a time offset: times are shifted so the first sample is t = 0 (``t0`` kept);
- uneven sampling and gaps: kept as they are (a replayed command is held from
  each sample to the next, residuals are taken at the recorded times); a gap of
  more than 10 median spacings is noted in :attr:`Data.notes`;
- NaN in a measured signal: that sample is left out of the residuals;
- refused: a missing or non-increasing time, NaN in the time or in the command
  ``u`` or the force ``f_ext`` (a replay needs every sample), a mapped column
  that is not there, a unit of the wrong dimension, fewer than 2 rows.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Data", "DataError", "read_data", "parse_map", "REPLAY_SIGNALS", "check_table",
           "table_from_file", "initial_state", "replay_scenario"]

#: signals a replay takes from the file (the plant's inputs); every other signal is a measurement
REPLAY_SIGNALS = ("u", "f_ext")

_MAP = re.compile(r"^\s*(?P<col>[^=]+?)\s*=\s*(?P<sig>[A-Za-z_]\w*)\s*(\[(?P<unit>[^\]]*)\])?\s*$")


class DataError(ValueError):
    """A data file that cannot be used: the message names the file, the column and the row."""


@dataclass
class Data:
    """One experiment's time series in SI units (gauge pressures).

    Attributes
    ----------
    source : str
        The file it came from.
    t : ndarray
        Sample times [s], starting at 0 (the file's first time is :attr:`t0`).
    signals : dict of str to ndarray
        Signal name (a result column) -> values in its SI unit, one per sample
        (NaN where the file had none).
    units : dict of str to str
        SI unit of each signal.
    t0 : float
        The file's first time [s] (subtracted from :attr:`t`).
    notes : list of str
        What was handled on the way in (gaps, ignored columns).
    """

    source: str
    t: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str]
    t0: float = 0.0
    notes: list[str] = field(default_factory=list)

    @property
    def duration(self) -> float:
        """Time from the first to the last sample [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def sample_time(self) -> float:
        """Median spacing of the samples [s]."""
        return float(np.median(np.diff(self.t)))

    @property
    def even(self) -> bool:
        """True when every spacing is within 1e-6 of the median."""
        d = np.diff(self.t)
        return bool(np.all(np.abs(d - self.sample_time) <= 1e-6 * self.sample_time))


def parse_map(item: str) -> tuple[str, str, str]:
    """Read one ``COLUMN=SIGNAL[UNIT]`` map entry.

    Parameters
    ----------
    item : str
        E.g. ``"pos_mm=x[mm]"``, ``"pA=p1[bar]"``, ``"cmd=u[rpm]"``, ``"time=t"``.

    Returns
    -------
    tuple of str
        (column in the file, signal name, unit of the column; ``""`` = the signal's SI unit).

    Raises
    ------
    DataError
        When the entry is not of that form.
    """
    m = _MAP.match(item) if isinstance(item, str) else None
    if m is None:
        raise DataError(f"--map {item!r}: expected COLUMN=SIGNAL[UNIT], e.g. pos_mm=x[mm]")
    return m["col"], m["sig"], (m["unit"] or "").strip()


def _frame(p: Path):
    """The file as a DataFrame and the units its metadata gives (column -> unit)."""
    import pandas as pd

    units: dict[str, str] = {}
    ext = p.suffix.lower()
    if ext == ".csv":
        df = pd.read_csv(p)
        side = p.with_name(p.name + "-metadata.json")
        if side.is_file():
            meta = json.loads(side.read_text())
            for col in meta.get("tableSchema", {}).get("columns", []):
                if col.get("name") and col.get("schema:unitText") is not None:
                    units[col["name"]] = col["schema:unitText"]
    elif ext == ".parquet":
        from .._optional import require

        require("pyarrow", "io")
        import pyarrow.parquet as pq

        arrow = pq.read_table(p)
        df = arrow.to_pandas()
        for f in arrow.schema:
            if f.metadata and b"unit" in f.metadata:
                units[f.name] = f.metadata[b"unit"].decode()
    else:
        raise DataError(f"{p}: extension {p.suffix!r} is not .csv or .parquet")
    return df, units


def _factor(src: str, dst: str, where: str) -> float:
    """SI factor of a column given in unit ``src`` for a signal in ``dst``."""
    if src.strip() in ("", dst):
        return 1.0
    from .units import UnitError, to_si

    try:
        return to_si(f"1 {src}", dst, where)
    except UnitError as exc:
        raise DataError(f"{where}: unit {src!r} is not a {dst or 'dimensionless'} quantity "
                        f"({exc})") from None


def _known(circuit) -> dict[str, str]:
    from .columns import table

    units = {c: u for c, (u, _) in table(circuit).items()}
    units.setdefault("t", "s")
    return units


def read_data(path: str | Path, maps: list[str] | None = None, circuit=None) -> Data:
    """Read a measured (or simulated) run for replay or identification.

    Parameters
    ----------
    path : str or Path
        A ``.csv`` (with or without ehalab's sidecar) or ``.parquet`` file.
    maps : list of str, optional
        ``COLUMN=SIGNAL[UNIT]`` entries for columns that are not named and
        unitised as ehalab's (:func:`parse_map`).
    circuit : Circuit or str, optional
        Whose result columns are the known signals (default ``eha-paper``).

    Returns
    -------
    Data
        Times from 0 and every known or mapped signal in SI units.

    Raises
    ------
    DataError
        A missing file or column, a wrong unit, a bad time column or a NaN where a
        replay needs a value: one line naming the file, the column and the row.
    """
    p = Path(path)
    if not p.is_file():
        raise DataError(f"data file {str(path)!r} does not exist")
    df, meta_units = _frame(p)
    known = _known(circuit)
    entries = [parse_map(m) for m in (maps or [])]
    chosen: dict[str, tuple[str, str]] = {}  # signal -> (column, unit of the column)
    for col, sig, unit in entries:
        if col not in df.columns:
            raise DataError(f"{p}: --map {col}={sig}: no column {col!r} (columns: "
                            f"{', '.join(map(str, df.columns[:12]))})")
        if sig not in known:
            raise DataError(f"{p}: --map {col}={sig}: {sig!r} is not a signal of the circuit "
                            f"({', '.join(list(known)[:16])})")
        chosen[sig] = (col, unit or meta_units.get(col, known[sig]))
    mapped_cols = {c for c, _ in chosen.values()}
    for col in df.columns:
        c = str(col)
        if c in known and c not in chosen and c not in mapped_cols:
            chosen[c] = (c, meta_units.get(c, known[c]))
    notes = []
    ignored = [str(c) for c in df.columns if str(c) not in mapped_cols and str(c) not in chosen]
    if ignored:
        notes.append(f"columns not used (no --map): {', '.join(ignored[:12])}")
    if "t" not in chosen:
        raise DataError(f"{p}: no time column 't' (columns: {', '.join(map(str, df.columns[:12]))};"
                        " name one with --map COLUMN=t[UNIT])")
    if len(df) < 2:
        raise DataError(f"{p}: {len(df)} data row(s); at least 2 are needed")
    out: dict[str, np.ndarray] = {}
    for sig, (col, unit) in chosen.items():
        try:
            vals = df[col].to_numpy(dtype=float)
        except (TypeError, ValueError):
            bad = next(i for i, v in enumerate(df[col]) if not _is_number(v))
            raise DataError(f"{p}: column {col!r}, row {bad + 1}: {df[col].iloc[bad]!r} is not a "
                            "number") from None
        out[sig] = vals * _factor(unit, known[sig], f"{p}: column {col!r}")
    t = out.pop("t")
    tcol = chosen["t"][0]
    _check_times(t, p, tcol)
    for sig in REPLAY_SIGNALS:
        if sig in out and not np.all(np.isfinite(out[sig])):
            row = int(np.flatnonzero(~np.isfinite(out[sig]))[0])
            raise DataError(f"{p}: column {chosen[sig][0]!r}, row {row + 1}: {out[sig][row]} "
                            f"({sig} is replayed: every sample needs a value)")
    d = np.diff(t)
    med = float(np.median(d))
    big = np.flatnonzero(d > 10 * med)
    if big.size:
        notes.append(f"{big.size} gap(s) over 10 sample spacings, the first after row "
                     f"{big[0] + 1} (t = {t[big[0]]:g} s, {d[big[0]]:g} s long)")
    t0 = float(t[0])
    return Data(str(p), t - t0, out, {s: known[s] for s in out}, t0, notes)


def _is_number(v) -> bool:
    try:
        float(v)
        return True
    except (TypeError, ValueError):
        return False


def _check_times(t: np.ndarray, p: Path, col: str) -> None:
    if not np.all(np.isfinite(t)):
        row = int(np.flatnonzero(~np.isfinite(t))[0])
        raise DataError(f"{p}: column {col!r}, row {row + 1}: time is {t[row]}")
    d = np.diff(t)
    if np.any(d <= 0):
        row = int(np.flatnonzero(d <= 0)[0]) + 1
        raise DataError(f"{p}: column {col!r}, row {row + 1}: time {t[row]:g} s does not "
                        f"increase (row {row}: {t[row - 1]:g} s)")
    if not math.isfinite(float(t[-1] - t[0])) or t[-1] - t[0] <= 0:
        raise DataError(f"{p}: column {col!r}: the times span no interval")


def initial_state(data: Data, scenario) -> dict[str, float]:
    """Scenario overrides for the state at the first sample of ``data`` (the first
    finite one within the first 1 % of the record, for a channel that lost it): the
    position (clipped to the stroke), the velocity where measured, and both
    chamber pressures where both are measured (then ``plant.initial.equilibrium
    = 0``; otherwise the pressures stay the scenario's, by default the static
    balance with the load).

    Parameters
    ----------
    data : Data
        The experiment.
    scenario : Scenario
        The scenario it runs on (its keys decide which apply).

    Returns
    -------
    dict of str to float
        Dotted key -> SI value.
    """
    v = scenario.values
    out: dict[str, float] = {}

    def first(sig: str) -> float | None:  # the first finite sample within 1 % of the record
        a = data.signals.get(sig)
        if a is None:
            return None
        ok = np.flatnonzero(np.isfinite(a) & (data.t <= 0.01 * data.t[-1]))
        return float(a[ok[0]]) if ok.size else None

    x0 = first("x")
    if x0 is not None and "plant.initial.position" in v:
        out["plant.initial.position"] = min(max(x0, 0.0), v.get("plant.cylinder.stroke", math.inf))
    v0 = first("v")
    if v0 is not None and "plant.initial.velocity" in v:
        out["plant.initial.velocity"] = v0
    p1, p2 = first("p1"), first("p2")
    if p1 is not None and p2 is not None and "plant.initial.p1" in v:
        out.update({"plant.initial.p1": p1, "plant.initial.p2": p2})
        if "plant.initial.equilibrium" in v:
            out["plant.initial.equilibrium"] = 0.0
    return out


def replay_scenario(scenario, data: Data, initial: bool = True):
    """The scenario driven open loop by the recorded command (and force, if recorded).

    Parameters
    ----------
    scenario : Scenario
        The plant to drive.
    data : Data
        An experiment with a ``u`` column (and optionally ``f_ext``).
    initial : bool
        Start from the state at the first sample (:func:`initial_state`).

    Returns
    -------
    Scenario
        ``command`` (and ``load``) a zero-order-hold table over the recorded
        samples, the open-loop controller with gain 1, the sample time the
        data's median spacing and the duration its length.

    Raises
    ------
    DataError
        When the data has no command ``u``.
    """
    if "u" not in data.signals:
        raise DataError(f"{data.source}: no command column 'u' to replay (name it with --map "
                        "COLUMN=u[UNIT])")
    ts = data.sample_time
    n = int(math.floor(data.duration / ts + 1e-6))
    over: dict = {"sim.sample_time": ts, "sim.duration": n * ts,
                  "default_controller": "openloop", "controller.openloop.gain": 1.0}
    if "controller.openloop.u_max" in scenario.values:  # never clip what the rig got
        umax = float(np.max(np.abs(data.signals["u"])))
        over["controller.openloop.u_max"] = max(umax, scenario.values["controller.openloop.u_max"])
    if initial:
        over.update(initial_state(data, scenario))
    sc = scenario.with_overrides(over).with_table("command", data.t, data.signals["u"])
    if "f_ext" in data.signals:
        sc = sc.with_table("load", data.t, data.signals["f_ext"])
    return sc


_DEFAULT_COLUMN = {"command": "u", "load": "f_ext", "reference": "x_ref"}


def check_table(sig: str, t: np.ndarray, v: np.ndarray, where: str) -> None:
    """Refuse a table that is not as many increasing finite times as finite values.

    Parameters
    ----------
    sig : str
        The signal (``command``, ``load``, ``reference``), for messages.
    t, v : ndarray
        Times [s] and values.
    where : str
        Where it came from, for messages.

    Raises
    ------
    DataError
        Naming the entry at fault.
    """
    if t.ndim != 1 or t.shape != v.shape or t.size < 1:
        raise DataError(f"{where}: {sig} table of {t.size} times and {v.size} values: "
                        "needs the same number, at least one")
    for name, a in (("times", t), ("values", v)):
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise DataError(f"{where}: {sig} {name}[{bad[0]}] = {a[bad[0]]}: must be finite")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        raise DataError(f"{where}: {sig} times[{bad[0] + 1}] = {t[bad[0] + 1]:g} s: must be "
                        f"above times[{bad[0]}] = {t[bad[0]]:g} s (strictly increasing)")


def table_from_file(sc, sig: str) -> tuple[np.ndarray, np.ndarray]:
    """The table a scenario's ``sig.file`` / ``sig.column`` keys name.

    Parameters
    ----------
    sc : Scenario
        The scenario (its values; a relative path is relative to its file).
    sig : str
        ``command``, ``load`` or ``reference``.

    Returns
    -------
    tuple of ndarray
        (times from 0 [s], values in the signal's SI unit).

    Raises
    ------
    DataError
        A kind other than ``table``, times/values given as well, an unreadable file or
        a missing column.
    """
    v = sc.values
    key = f"{sig}.file"
    if v[f"{sig}.kind"] != "table":
        raise DataError(f"{key} = {v[key]!r} needs {sig}.kind = \"table\" (it is "
                        f"{v[f'{sig}.kind']!r})")
    if v[f"{sig}.times"] or v[f"{sig}.values"]:
        raise DataError(f"{key} = {v[key]!r}: give the table as a file or as {sig}.times/"
                        f"{sig}.values, not both")
    path = Path(v[key])
    if not path.is_absolute() and sc.source.endswith(".toml"):
        path = Path(sc.source).parent / path
    col = v[f"{sig}.column"] or _DEFAULT_COLUMN[sig]
    try:
        data = read_data(path, circuit=sc.circuit)
    except DataError as exc:
        raise DataError(f"{key}: {exc}") from None
    if col not in data.signals:
        raise DataError(f"{key} = {v[key]!r}: no column {col!r} ({sig}.column; it has "
                        f"{', '.join(data.signals)})")
    t, vals = np.ascontiguousarray(data.t), np.ascontiguousarray(data.signals[col])
    check_table(sig, t, vals, key)
    return t, vals
