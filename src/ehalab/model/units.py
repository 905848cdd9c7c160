"""Quantities with units (pint): every scenario value may be a plain number in
SI units or a string such as ``"24 cc/rev"``, ``"1.5 GPa"`` or ``"130 kg"``."""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
import threading
from functools import cache
from pathlib import Path

__all__ = ["registry", "to_si", "check_unit", "UnitError"]


_REGISTRY_LOCK = threading.Lock()


def registry():
    """The pint unit registry, built on first use: importing pint and parsing
    its definitions costs about 0.3 s, which a plain number or a command such
    as ``ehalab --help`` should not pay. pint's definition cache
    (``cache_folder=":auto:"``, the user cache directory) cuts the parse on
    later runs; without a writable cache the registry is built from scratch.
    Thread-safe: threads that ask at once get the same registry (two would
    make their quantities incompatible)."""
    with _REGISTRY_LOCK:
        return _registry()


@cache
def _registry():
    import pint

    try:
        reg = pint.UnitRegistry(cache_folder=":auto:")
    except Exception:  # pragma: no cover - unwritable cache directory
        reg = pint.UnitRegistry()
    if "rev" not in reg:
        reg.define("rev = revolution")
    return reg


def __getattr__(name: str):
    if name == "ureg":  # ``from ehalab.model.units import ureg`` still works
        return registry()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class UnitError(ValueError):
    """A value could not be read in the unit its key expects."""


@cache
def _unit(unit: str):
    return registry().Unit(unit) if unit else registry().dimensionless


def to_si(value: object, unit: str, key: str = "value") -> float:
    """Convert ``value`` to a float in ``unit``.

    Parameters
    ----------
    value : float, int, numpy scalar, 0-d array or str
        A number (taken as already in ``unit``) or a string holding a number
        and a unit, e.g. ``"24 cc/rev"`` or ``"2.7e-9 m^3/(s*Pa)"``. The unit
        is a product of unit names with ``*``, ``/``, parentheses and small
        integer powers (``**`` or ``^``, at most ``MAX_POWER``); no other
        arithmetic is evaluated.
    unit : str
        Target unit in pint syntax (``""`` for dimensionless).
    key : str
        Name used in error messages.

    Returns
    -------
    float
        The magnitude in ``unit``.

    Raises
    ------
    UnitError
        If the value cannot be read, or its unit has another dimension than
        ``unit``, counting the powers of angles (rad, rev, deg) too.
    """
    value = _plain(value)
    if isinstance(value, bool):
        raise UnitError(f"{key} = {value!r}: expected a number or a quantity string, not a bool")
    if isinstance(value, (int, float)):
        try:
            return float(value)
        except OverflowError:
            raise UnitError(f"{key} = {value!r}: too large for a float") from None
    if not isinstance(value, str):
        raise UnitError(f"{key} = {value!r}: expected a number or a quantity string "
                        f"(not {type(value).__name__})")
    text = value.strip()
    try:  # a bare number, also inside a string, is already in the key's SI unit
        return float(text)
    except ValueError:
        pass
    number, rest = _split(text, key, value)
    factors = _factors()
    f = factors.get(f"{rest}|{unit}")
    if f is not None:  # remembered: it passed every check below when first computed
        x = number * f
        if math.isfinite(x):
            return x
    u = _parsed_unit(rest, key, value)
    target = _unit(unit)
    # pint treats angles as dimensionless, so "24 cc" would silently become
    # 24 cc/rad, "10 Hz" 10 rad/s and "24 cc*rev" 4 pi^2 too large: the power
    # of the angle must match too (cc/rev, rpm, rad/s, deg where one is expected)
    from pint.errors import DimensionalityError, OffsetUnitCalculusError

    try:
        got, want = _angle_power(u), _angle_power(target)
    except (DimensionalityError, OffsetUnitCalculusError):
        # pint cannot take an offset unit (degC, degF) to root units inside a
        # product or a power: no SI factor exists for it
        raise UnitError(f"{key} = {value!r}: an offset unit (degC, degF) can only stand alone; "
                        f"{unit or 'a dimensionless number'} is expected") from None
    if got != want:
        example = _EXAMPLE.get(unit, unit or "a plain number")
        if got == 0:
            need = f"expected an angle in the unit, as in {example}"
        elif want == 0:
            need = f"expected no angle (the unit is {unit or 'dimensionless'})"
        else:
            need = (f"the angle appears to the power {_fmt(got)} but {unit} needs the power "
                    f"{_fmt(want)}, as in {example}")
        raise UnitError(f"{key} = {value!r}: {need}; pint alone would lose a factor of 2 pi")
    try:
        one, two = (float(registry().Quantity(n, u).to(target).magnitude) for n in (1.0, 2.0))
        if not (math.isfinite(one) and one != 0.0 and abs(two - 2.0 * one) <= 1e-12 * abs(one)):
            # an offset unit (degC) or something odder: no plain factor
            return float(registry().Quantity(number, u).to(target).magnitude)
    except DimensionalityError:
        raise UnitError(
            f"{key} = {value!r}: has units of {u:~} but {unit or 'a dimensionless number'}"
            " is expected") from None
    except OverflowError:
        raise UnitError(f"{key} = {value!r}: too large for a float") from None
    if len(factors) < _FACTORS_LIMIT:  # remembered, and computed the same way next time
        factors[f"{rest}|{unit}"] = one
        _save_factors(factors)
    return number * one


#: units :func:`check_unit` accepts without pint (the command units of the bundled circuits)
_PLAIN_UNITS = frozenset({"", "1", "rad/s", "m", "m/s", "N", "Pa"})


def check_unit(unit: str, key: str = "unit") -> str:
    """Check a unit string (a circuit's ``[command] unit``) with the parser of
    quantity strings: unit names pint knows, ``*``, ``/``, parentheses and whole
    powers, never an expression that pint would evaluate.

    Parameters
    ----------
    unit : str
        The unit, e.g. ``"rad/s"`` or ``""`` (dimensionless).
    key : str
        Name used in error messages.

    Returns
    -------
    str
        ``unit``.

    Raises
    ------
    UnitError
        Naming ``key``, the text and what cannot be read.
    """
    if not isinstance(unit, str):
        raise UnitError(f"{key} = {unit!r}: expected a unit string")
    if len(unit) > MAX_TEXT:
        raise UnitError(f"{key}: a {len(unit)}-character unit, the limit is {MAX_TEXT}")
    text = unit.strip()
    if text in _PLAIN_UNITS:  # no need to load pint for the units every circuit uses
        return unit
    rest = "1" + text if text.startswith("/") else text
    from pint.errors import PintError

    try:
        _parsed_unit(rest, key, unit)
    except (PintError, ValueError, AttributeError) as exc:
        if isinstance(exc, UnitError):
            raise
        raise UnitError(f"{key} = {unit!r}: not a unit ({exc})") from None
    return unit


def _plain(value: object) -> object:
    """numpy scalars and 0-d arrays as the Python number they hold (without
    importing numpy here)."""
    if type(value).__module__ == "numpy" and getattr(value, "ndim", None) == 0:
        return value.item()
    return value


#: largest absolute power of one unit in a quantity string ("m**3/rev" needs 3; 12 leaves room)
MAX_POWER = 12
#: longest quantity string read (a scenario value is a number and a short unit)
MAX_TEXT = 200

_NUMBER = re.compile(r"[+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|inf(?:inity)?(?![a-z])|"
                     r"nan(?![a-z]))", re.IGNORECASE)
_TOKEN = re.compile(r"\s*(\*\*|[*/^()]|[^\W\d][\w°µ]*|[°µΩ][\w°µ]*|[+-]?\d+|\S)")


def _split(text: str, key: str, given: str) -> tuple[float, str]:
    """``"24 cc/rev"`` -> (24.0, "cc/rev"): a number, then the unit text."""
    if len(text) > MAX_TEXT:
        raise UnitError(f"{key}: a {len(text)}-character value; a quantity is a number and a "
                        f"unit of at most {MAX_TEXT} characters")
    m = _NUMBER.match(text)
    if not m:
        raise UnitError(f"{key} = {given!r}: cannot read it as a quantity: expected a number "
                        'followed by a unit, e.g. "24 cc/rev" or "1.5 GPa"')
    rest = text[m.end():].strip()
    return float(m.group(0)), ("1" + rest if rest.startswith("/") else rest)


def _parsed_unit(rest: str, key: str, given: str):
    """The pint unit of ``rest``, read by :class:`_UnitParser` (never evaluated by pint)."""
    try:
        powers = _UnitParser(rest).parse() if rest else {}
    except UnitError as exc:
        raise UnitError(f"{key} = {given!r}: cannot read it as a quantity: {exc}") from None
    u = registry().dimensionless
    for name, p in powers.items():
        u = u * _unit(name) ** p
    return u


class _UnitParser:
    """unit := factor {("*" | "/" | juxtaposition) factor};
    factor := ("(" unit ")" | NAME | "1") [("**" | "^") INT]. Powers are kept as
    {name: int} and bounded at every step, so no input can make pint compute a
    huge power; every name must be one pint knows."""

    def __init__(self, text: str):
        self.tokens = [t for t in _TOKEN.findall(text) if t]
        self.i = 0
        self.depth = 0

    def parse(self) -> dict[str, int]:
        out = self.unit()
        if self.i < len(self.tokens):
            raise UnitError(self._unexpected())
        return out

    def _peek(self) -> str | None:
        return self.tokens[self.i] if self.i < len(self.tokens) else None

    def _unexpected(self) -> str:
        tok = self._peek()
        if tok is None:
            return "the unit ends too early"
        if tok in ("**", "^", "*", "/") or tok[0] in "+-" or tok[0].isdigit():
            return (f"{tok!r} in the unit: only a number followed by a unit is read (no "
                    "arithmetic); powers are written m**3 or m^3")
        return f"unexpected {tok!r} in the unit"

    def unit(self) -> dict[str, int]:
        out = self.factor()
        while True:
            tok = self._peek()
            if tok in ("*", "/"):
                self.i += 1
                _combine(out, self.factor(), 1 if tok == "*" else -1)
            elif tok is not None and tok != ")" and (tok == "(" or tok[0].isalpha()
                                                     or tok[0] in "°µΩ"):
                _combine(out, self.factor(), 1)  # "N m" = N*m, as pint reads it
            else:
                return out

    def factor(self) -> dict[str, int]:
        tok = self._peek()
        if tok == "(":
            self.depth += 1
            if self.depth > 4:
                raise UnitError("parentheses nested too deep")
            self.i += 1
            out = self.unit()
            if self._peek() != ")":
                raise UnitError("a '(' without its ')'")
            self.i += 1
            self.depth -= 1
        elif tok == "1":
            self.i += 1
            out = {}
        elif tok is not None and (tok[0].isalpha() or tok[0] in "°µΩ"):
            self.i += 1
            if tok not in registry():
                raise UnitError(f"unknown unit {tok!r}")
            out = {tok: 1}
        else:
            raise UnitError(self._unexpected())
        if self._peek() in ("**", "^"):
            self.i += 1
            p = self._int()
            out = {k: v * p for k, v in out.items()}
            _bound(out)
        return out

    def _int(self) -> int:
        tok = self._peek()
        paren = tok == "("
        if paren:
            self.i += 1
            tok = self._peek()
        if tok is None or not re.fullmatch(r"[+-]?\d+", tok):
            raise UnitError(f"a power must be a whole number, as in m**3 (got {tok!r})")
        self.i += 1
        if paren:
            if self._peek() != ")":
                raise UnitError("a '(' without its ')'")
            self.i += 1
        if len(tok.lstrip("+-")) > 3 or abs(int(tok)) > MAX_POWER:
            raise UnitError(f"the power {tok} is out of range (at most {MAX_POWER} in magnitude)")
        return int(tok)


def _combine(acc: dict[str, int], other: dict[str, int], sign: int) -> None:
    for k, v in other.items():
        acc[k] = acc.get(k, 0) + sign * v
    _bound(acc)


def _bound(powers: dict[str, int]) -> None:
    for k, v in powers.items():
        if abs(v) > MAX_POWER:
            raise UnitError(f"{k} to the power {v} is out of range (at most {MAX_POWER} in "
                            "magnitude)")


def _angle_power(u) -> float:
    """Power of the radian in ``u`` expressed in root units (rev, deg, rpm: 1)."""
    return dict((1.0 * u).to_root_units().units._units).get("radian", 0)



def angle_power(unit: str) -> float:
    """Power of the radian in ``unit`` in root units (``rad/s``, ``rpm``: 1; ``Hz``: 0).

    Parameters
    ----------
    unit : str
        A pint unit (``""``: dimensionless, 0).
    """
    return _angle_power(_unit(unit))

def _fmt(p: float) -> str:
    return str(int(p)) if float(p).is_integer() else f"{p:g}"


_EXAMPLE = {"m**3/rev": '"24 cc/rev"', "rad/s": '"1000 rpm" or "104.7 rad/s"', "rad": '"90 deg"'}


# ---- the conversion factors of "number unit" strings, remembered across runs ----
# Importing pint costs about 0.2 s (it also imports dask and babel when they are
# installed), most of a short ``ehalab run``. A string "<number> <unit>" whose unit
# is built from names, *, /, parentheses and integer powers is linear in the number
# (the number is the leftmost factor of a product), so its value is number x the
# factor pint gives for "1 <unit>". Those factors are kept in a small JSON file in
# the user's cache directory, keyed by pint's installation and this module, and
# every conversion, first or remembered, is computed the same way: the result does
# not depend on the state of the cache. Anything else goes through pint.
_FACTORS_FORMAT = 2  # 2: factors only of strings that pass _UnitParser
_FACTORS_LIMIT = 4096


def _cache_file() -> Path | None:
    if os.environ.get("EHALAB_UNIT_CACHE", "1") == "0":
        return None
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "ehalab" / "unit-factors.json"


@cache
def _factors_tag() -> str:
    """Which pint the remembered factors came from (its path and mtime)."""
    from importlib.util import find_spec

    spec = find_spec("pint")
    origin = spec.origin if spec and spec.origin else "?"
    try:
        stamp = os.stat(origin).st_mtime_ns
    except OSError:
        stamp = 0
    return f"{_FACTORS_FORMAT}:{origin}:{stamp}"


@cache
def _factors() -> dict[str, float]:
    path = _cache_file()
    try:
        d = json.loads(path.read_text(encoding="utf-8")) if path else {}
        if d.get("tag") == _factors_tag():
            return {k: float(v) for k, v in d["factors"].items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        pass  # no cache, unreadable or from another pint: start afresh
    return {}


def _save_factors(factors: dict[str, float]) -> None:
    path = _cache_file()
    if path is None:
        return
    try:  # atomic: a temporary file renamed over the old one
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".unit-factors-", suffix=".tmp")
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump({"tag": _factors_tag(), "factors": factors}, f)
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only home: the factors are recomputed next time
