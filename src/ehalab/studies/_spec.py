"""Study specifications from text: grid axes (``--vary``), distributions
(``--dist``) and tuning ranges (``--param``), with units and percentages."""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..model.scenario import Key, ScenarioError, circuit_schema
from ..model.units import UnitError, to_si

__all__ = ["Axis", "Dist", "TuneParam", "Spaced", "parse_vary", "parse_dist", "parse_param",
           "key_info", "canonical_key", "check_runs", "run_seed", "draw", "MAX_RUNS", "INT_MAX"]

#: the most runs one study may hold. The whole result table is returned in memory at the
#: end (about 300 bytes a run: ~2.5 GB at this limit) and a run takes ~10 ms of one core,
#: so 10**7 runs is ~1 core-day: larger designs are refused before anything is generated.
MAX_RUNS = 10_000_000
#: integer keys are stored exactly, in int64 columns
INT_MAX = 2**63 - 1

INDEXED_KEY = re.compile(r"^(?P<key>[\w.]+)\s*\[\s*(?P<i>\d+)\s*\]$")
_UNIT_TAIL = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?(?P<unit>.*)$")


def canonical_key(key: str) -> str:
    """The one spelling of a study key: stripped, ``KEY[i]`` with a plain decimal
    index (``reference.values[ 01 ]`` -> ``reference.values[1]``), so that two
    spellings of one key are one axis."""
    key = str(key).strip()
    m = INDEXED_KEY.match(key)
    return f"{m['key']}[{int(m['i'])}]" if m else key


def check_runs(n: int, what: str) -> int:
    """Refuse a design of more than :data:`MAX_RUNS` runs (before generating it)."""
    if n > MAX_RUNS:
        raise ScenarioError(f"{what} gives {n:,} runs; the limit is {MAX_RUNS:,} per study "
                            "(the result table is held in memory at the end, ~300 bytes a "
                            "run): split it into several studies or use fewer points")
    return n


def key_info(key: str, sch: dict[str, Key] | None = None) -> Key:
    """Schema entry of a study key (``KEY`` or ``KEY[i]`` for one entry of a list key;
    give it :func:`canonical_key` spellings) in ``sch`` (a circuit's schema; default:
    the paper circuit's).

    Raises
    ------
    ScenarioError
        For an unknown key.
    """
    sch = sch or circuit_schema()
    m = INDEXED_KEY.match(key)
    if m:
        k = sch.get(m["key"])
        if k is None or k.kind != "list":
            raise ScenarioError(f"{key}: {m['key']!r} is not a list-valued scenario key")
        return Key(canonical_key(key), k.unit, 0.0, None, None, k.doc)
    if key not in sch:
        import difflib

        near = difflib.get_close_matches(key, list(sch), n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise ScenarioError(f"unknown scenario key {key!r}{hint}")
    k = sch[key]
    if k.kind in ("list", "strlist"):
        raise ScenarioError(f"{key} is list-valued: vary one entry as {key}[i]")
    return k


def _num(text: Any, k: Key) -> float | int:
    """One value of a numeric key in SI: exact ``int`` for integer keys (never
    through float64), a finite float otherwise."""
    if isinstance(text, bool):
        raise ScenarioError(f"{k.key} = {text!r}: expected a number")
    if k.kind == "int":
        return _int(text, k)
    if isinstance(text, str):
        text = text.strip()
        try:  # a plain number is already in the key's SI unit
            x = float(text)
        except ValueError:
            try:
                x = to_si(text, k.unit, k.key)
            except UnitError as exc:
                raise ScenarioError(str(exc)) from None
    else:
        try:
            x = float(text)
        except (TypeError, ValueError, OverflowError):
            raise ScenarioError(f"{k.key} = {text!r}: expected a number") from None
    if not math.isfinite(x):
        raise ScenarioError(f"{k.key}: {text!r} is not a finite number")
    return x


def _int(text: Any, k: Key) -> int:
    if isinstance(text, (int, np.integer)):
        v = int(text)
    else:
        s = str(text).strip()
        v = _digits(s)
        if v is None:  # not digits: a float or a quantity, exact only below 2**53
            try:
                x = float(s) if not isinstance(text, str) else to_si(s, k.unit, k.key)
            except UnitError as exc:
                raise ScenarioError(str(exc)) from None
            except ValueError:
                raise ScenarioError(f"{k.key} = {text!r}: expected an integer") from None
            if not math.isfinite(x) or x != int(x):
                raise ScenarioError(f"{k.key} = {text!r}: must be an integer")
            if abs(x) >= 2**53:
                raise ScenarioError(f"{k.key} = {text!r}: write integers beyond 2**53 as "
                                    "digits (a float cannot hold them exactly)")
            v = int(x)
    if abs(v) > INT_MAX:
        raise ScenarioError(f"{k.key} = {v}: studies store integer keys exactly as int64; "
                            f"the limit is +-{INT_MAX}")
    return v


def _digits(s: str) -> int | None:
    try:
        return int(s.replace("_", "")) if len(s) <= 40 else None
    except ValueError:
        return None


class Spaced(Sequence):
    """``n`` evenly (or geometrically) spaced values from ``lo`` to ``hi``, computed on
    demand (a 10**7-point axis costs nothing until its runs are generated). Value
    ``i`` is ``lo + i (hi - lo) / (n - 1)`` (the last exactly ``hi``), as
    :func:`numpy.linspace`; log: ``lo (hi / lo) ** (i / (n - 1))``.

    Parameters
    ----------
    lo, hi : float
        First and last value (SI).
    n : int
        Number of values.
    log : bool
        Geometric spacing (``lo`` and ``hi`` > 0).
    """

    def __init__(self, lo: float, hi: float, n: int, log: bool = False):
        self.lo, self.hi, self.n, self.log = float(lo), float(hi), int(n), bool(log)

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(self.n))]
        if i < 0:
            i += self.n
        if not 0 <= i < self.n:
            raise IndexError(i)
        if self.n == 1 or i == 0:
            return self.lo
        if i == self.n - 1:
            return self.hi
        if self.log:
            return self.lo * (self.hi / self.lo) ** (i / (self.n - 1))
        return i * ((self.hi - self.lo) / (self.n - 1)) + self.lo

    def __eq__(self, other) -> bool:
        if isinstance(other, Spaced):
            return (self.lo, self.hi, self.n, self.log) == (other.lo, other.hi, other.n,
                                                            other.log)
        return list(self) == list(other) if isinstance(other, Sequence) else NotImplemented

    def __hash__(self) -> int:
        return hash((self.lo, self.hi, self.n, self.log))

    def __repr__(self) -> str:
        return f"Spaced({self.lo!r}, {self.hi!r}, {self.n}{', log' if self.log else ''})"


def _split_assign(spec: str, what: str) -> tuple[str, str]:
    if "=" not in spec:
        raise ScenarioError(f"{what} {spec!r}: expected KEY=...")
    key, rhs = spec.split("=", 1)
    return key.strip(), rhs.strip()


@dataclass(frozen=True)
class Axis:
    """One grid axis of a sweep: a key and its values.

    Attributes
    ----------
    key : str
        Scenario key (``KEY[i]`` for one entry of a list key), in its one spelling.
    values : sequence
        The grid values: SI floats, exact ints for integer keys, str for text keys; a
        tuple, or a lazy :class:`Spaced` range.
    """

    key: str
    values: Sequence

    def to_dict(self) -> dict:
        v = self.values
        if isinstance(v, Spaced):
            return {"key": self.key, "lo": v.lo, "hi": v.hi, "n": v.n, "log": v.log}
        return {"key": self.key, "values": list(v)}


def parse_vary(spec: str | tuple | Axis, sch: dict[str, Key] | None = None) -> Axis:
    """Parse ``KEY=lo:hi:n[:log]`` (n points, linear or geometric), ``KEY=a,b,c``
    (explicit list) or ``KEY=a`` (one value); units accepted on each value.

    Parameters
    ----------
    spec : str, tuple or Axis
        The text form, a ``(key, values)`` pair (values numbers in SI or
        quantity strings), or an :class:`Axis`.
    sch : dict of str to Key, optional
        The schema the key is looked up in (default: the ``eha-paper``
        circuit's; a study of another circuit passes that circuit's schema).

    Returns
    -------
    Axis

    Raises
    ------
    ScenarioError
        Unknown key, unreadable value or a wrong unit.
    """
    if isinstance(spec, Axis):
        spec = (spec.key, spec.values)
    if isinstance(spec, tuple):
        if len(spec) != 2:
            raise ScenarioError(f"axis {spec!r}: expected a (key, values) pair")
        key, vals = spec
        k = key_info(canonical_key(key), sch)
        if isinstance(vals, Spaced):
            _check_points(vals.n, k.key)
            if k.kind != "float":
                raise ScenarioError(f"{k.key}: a spaced axis needs a real-valued key")
            return Axis(k.key, vals)
        if isinstance(vals, (str, bytes)) or not hasattr(vals, "__len__"):
            raise ScenarioError(f"axis {k.key}: values must be a list, got {vals!r}")
        _check_points(len(vals), k.key)
        if k.kind == "str":
            return Axis(k.key, tuple(str(v) for v in vals))
        out = tuple(_num(v, k) for v in vals)
        if not out:
            raise ScenarioError(f"axis {k.key}: no values")
        return Axis(k.key, out)
    if not isinstance(spec, str):
        raise ScenarioError(f"--vary {spec!r}: expected KEY=..., a (key, values) pair or an Axis")
    key, rhs = _split_assign(spec, "--vary")
    k = key_info(canonical_key(key), sch)
    key = k.key
    if k.kind == "str":
        vals = tuple(v.strip() for v in rhs.split(",") if v.strip())
        if not vals:
            raise ScenarioError(f"--vary {spec!r}: no values")
        return Axis(key, vals)
    if ":" in rhs:
        parts = rhs.split(":")
        if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3].strip() != "log"):
            raise ScenarioError(f"--vary {spec!r}: expected KEY=lo:hi:n or KEY=lo:hi:n:log")
        lo, hi = _num(parts[0], k), _num(parts[1], k)
        try:
            n = int(parts[2])
        except ValueError:
            raise ScenarioError(f"--vary {spec!r}: the number of points {parts[2]!r} is not "
                                "an integer") from None
        if n < 1:
            raise ScenarioError(f"--vary {spec!r}: needs at least 1 point")
        _check_points(n, key)
        if k.kind == "int":
            raise ScenarioError(f"--vary {spec!r}: {key} is an integer key; list its values "
                                "(KEY=a,b,c)")
        log = len(parts) == 4
        if log and (lo <= 0 or hi <= 0):
            raise ScenarioError(f"--vary {spec!r}: a log axis needs positive bounds")
        return Axis(key, Spaced(lo, hi, n, log))
    vals = tuple(_num(v, k) for v in rhs.split(",") if v.strip())
    if not vals:
        raise ScenarioError(f"--vary {spec!r}: no values")
    return Axis(key, vals)


def _check_points(n: int, key: str) -> None:
    if n > MAX_RUNS:
        raise ScenarioError(f"axis {key} has {n:,} points; the limit is {MAX_RUNS:,} runs "
                            "per study")


@dataclass(frozen=True)
class Dist:
    """A distribution of one key: ``kind`` in normal | uniform | loguniform,
    parameters ``a, b`` in SI (normal: mean, sd; uniform / loguniform: lo, hi).

    Attributes
    ----------
    key : str
        Scenario key.
    kind : str
        ``normal``, ``uniform`` or ``loguniform``.
    a, b : float
        The distribution's parameters (SI).
    """

    key: str
    kind: str
    a: float
    b: float

    def sample(self, rng: np.random.Generator) -> float:
        """One draw.

        Parameters
        ----------
        rng : numpy.random.Generator
            The run's generator.
        """
        if self.kind == "normal":
            return float(rng.normal(self.a, self.b))
        if self.kind == "uniform":
            return float(rng.uniform(self.a, self.b))
        return float(math.exp(rng.uniform(math.log(self.a), math.log(self.b))))

    def to_dict(self) -> dict:
        return {"key": self.key, "kind": self.kind, "a": self.a, "b": self.b}


_DIST = re.compile(r"^(?P<kind>\w+)\s*\((?P<args>.*)\)\s*$")


def parse_dist(spec: str | Dist, sch: dict[str, Key] | None = None) -> Dist:
    """Parse ``KEY=normal(mean,sd)``, ``KEY=uniform(lo,hi)`` or ``KEY=loguniform(lo,hi)``.

    Units are accepted on every number (``normal(1.5GPa,0.1GPa)``). A
    percentage as the second argument is relative to the first:
    ``normal(1.5GPa,10%)`` has sd = 0.15 GPa, ``uniform(100kg,20%)`` is
    uniform on [80 kg, 120 kg] (centre +- 20 %).

    Parameters
    ----------
    spec : str or Dist
        The text (or an already parsed distribution).
    sch : dict of str to Key, optional
        The schema the key is looked up in (default: the ``eha-paper``
        circuit's; a study of another circuit passes that circuit's schema).

    Raises
    ------
    ScenarioError
        Unknown key or distribution, unreadable numbers, lo >= hi, sd < 0.
    """
    if isinstance(spec, Dist):
        k = key_info(canonical_key(spec.key), sch)
        if k.kind != "float":
            raise ScenarioError(f"dist {spec.key}: a {k.kind} key; sweep its values instead")
        return replace(spec, key=k.key) if k.key != spec.key else spec
    if not isinstance(spec, str):
        raise ScenarioError(f"--dist {spec!r}: expected KEY=DIST or a Dist")
    key, rhs = _split_assign(spec, "--dist")
    k = key_info(canonical_key(key), sch)
    key = k.key
    if k.kind != "float":
        raise ScenarioError(f"--dist {spec!r}: {key} is a{'n' if k.kind == 'int' else ''} "
                            f"{'integer' if k.kind == 'int' else 'text'} key; sweep its "
                            "values instead")
    m = _DIST.match(rhs)
    if not m or m["kind"] not in ("normal", "uniform", "loguniform"):
        raise ScenarioError(f"--dist {spec!r}: expected normal(mean,sd), uniform(lo,hi) or "
                            "loguniform(lo,hi)")
    args = [s.strip() for s in m["args"].split(",")]
    if len(args) != 2:
        raise ScenarioError(f"--dist {spec!r}: {m['kind']} takes two arguments")
    a = _num(args[0], k)
    kind = m["kind"]
    if args[1].endswith("%"):
        try:
            pct = float(args[1][:-1]) / 100.0
        except ValueError:
            raise ScenarioError(f"--dist {spec!r}: bad percentage {args[1]!r}") from None
        if not math.isfinite(pct):
            raise ScenarioError(f"--dist {spec!r}: the percentage {args[1]!r} is not finite")
        if kind == "normal":
            b = abs(a) * pct
        else:
            a, b = a - abs(a) * pct, a + abs(a) * pct
    else:
        b = _num(args[1], k)
    if kind == "normal" and not b >= 0:
        raise ScenarioError(f"--dist {spec!r}: the standard deviation must be >= 0")
    if kind != "normal" and not a < b:
        raise ScenarioError(f"--dist {spec!r}: needs lo < hi (got {a:g}, {b:g})")
    if kind == "loguniform" and a <= 0:
        raise ScenarioError(f"--dist {spec!r}: loguniform needs lo > 0")
    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(b - a)):
        raise ScenarioError(f"--dist {spec!r}: the parameters must be finite (got {a:g}, {b:g})")
    return Dist(key, kind, float(a), float(b))


@dataclass(frozen=True)
class TuneParam:
    """A tuned key: float range ``lo..hi`` (``log`` for a log scale), an integer
    range for integer keys, or ``choices`` for text keys.

    Attributes
    ----------
    key : str
        Scenario key.
    lo, hi : float
        Range (SI).
    log : bool
        Sample on a log scale.
    kind : str
        ``float``, ``int`` or ``str``.
    choices : tuple
        Values of a text key.
    unit : str
        The unit the range was given in (for output), ``""`` for SI.
    scale : float
        SI value of one ``unit``.
    """

    key: str
    lo: float = math.nan
    hi: float = math.nan
    log: bool = False
    kind: str = "float"
    choices: tuple = ()
    unit: str = ""  # the unit the user gave the range in ("rpm/mm"), for output
    scale: float = 1.0  # SI value of one such unit

    def user_value(self, value: Any) -> str:
        """``value`` (SI) in the user's unit, e.g. ``5.19 rpm/mm``.

        Parameters
        ----------
        value : float or str
            The value in SI units.
        """
        if self.kind == "str" or not self.unit:
            return f"{value:.6g}" if isinstance(value, float) else str(value)
        return f"{value / self.scale:.6g} {self.unit}"

    def suggest(self, trial) -> Any:
        """The optuna suggestion for this key.

        Parameters
        ----------
        trial : optuna.Trial
            The trial being asked.
        """
        if self.kind == "str":
            return trial.suggest_categorical(self.key, list(self.choices))
        if self.kind == "int":
            return trial.suggest_int(self.key, int(self.lo), int(self.hi), log=self.log)
        return trial.suggest_float(self.key, self.lo, self.hi, log=self.log)

    def to_dict(self) -> dict:
        return {"key": self.key, "lo": self.lo, "hi": self.hi, "log": self.log,
                "kind": self.kind, "choices": list(self.choices), "unit": self.unit,
                "scale": self.scale}


def parse_param(spec: str | TuneParam, sch: dict[str, Key] | None = None) -> TuneParam:
    """Parse ``KEY=lo:hi`` or ``KEY=lo:hi:log`` (units accepted), or ``KEY=a,b,c``
    for a text key.

    Parameters
    ----------
    spec : str or TuneParam
        The text (or an already parsed parameter); the unit of ``lo`` is kept
        for output (:meth:`TuneParam.user_value`).
    sch : dict of str to Key, optional
        The schema the key is looked up in (default: the ``eha-paper``
        circuit's; a study of another circuit passes that circuit's schema).

    Raises
    ------
    ScenarioError
        Unknown key, unreadable bounds, lo >= hi.
    """
    if isinstance(spec, TuneParam):
        k = key_info(canonical_key(spec.key), sch)
        return replace(spec, key=k.key) if k.key != spec.key else spec
    if not isinstance(spec, str):
        raise ScenarioError(f"--param {spec!r}: expected KEY=lo:hi or a TuneParam")
    key, rhs = _split_assign(spec, "--param")
    k = key_info(canonical_key(key), sch)
    key = k.key
    if k.kind == "str":
        choices = tuple(v.strip() for v in rhs.split(",") if v.strip())
        if not choices:
            raise ScenarioError(f"--param {spec!r}: no choices")
        return TuneParam(key, kind="str", choices=choices)
    parts = rhs.split(":")
    if len(parts) not in (2, 3) or (len(parts) == 3 and parts[2].strip() != "log"):
        raise ScenarioError(f"--param {spec!r}: expected KEY=lo:hi or KEY=lo:hi:log")
    lo, hi = _num(parts[0], k), _num(parts[1], k)
    if not lo < hi:
        raise ScenarioError(f"--param {spec!r}: needs lo < hi (got {lo:g}, {hi:g})")
    log = len(parts) == 3
    if log and lo <= 0:
        raise ScenarioError(f"--param {spec!r}: a log range needs lo > 0")
    unit = _UNIT_TAIL.match(parts[0].strip())["unit"].strip()
    scale = _num(f"1 {unit}", k) if unit else 1.0
    return TuneParam(key, lo, hi, log, "int" if k.kind == "int" else "float", unit=unit,
                     scale=scale)


def run_seed(seed: int, run: int) -> int:
    """The seed of run ``run`` of a study seeded with ``seed``: independent of
    batching, order and workers, below 2**53 (exact as a float).

    Parameters
    ----------
    seed : int
        The study seed.
    run : int
        The run id.
    """
    st = np.random.SeedSequence([int(seed), int(run)]).generate_state(1, np.uint64)[0]
    return int(st) >> 11


def draw(dists: list[Dist], rs: int) -> dict[str, float]:
    """The values of one Monte Carlo run with per-run seed ``rs`` (:func:`run_seed`).

    Parameters
    ----------
    dists : list of Dist
        The distributions.
    rs : int
        The run's seed.
    """
    rng = np.random.default_rng(rs)
    return {d.key: d.sample(rng) for d in dists}
