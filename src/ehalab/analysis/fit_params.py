"""The parameters of a fit (``KEY=LOW:HIGH[:log][:each]``, scaled coordinates) and the
sensor noise levels that weight its residuals (``--weights``)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

from ..model.scenario import Scenario, ScenarioError
from ..model.units import UnitError, to_si

__all__ = ["Param", "parse_param", "noise_levels", "parse_weights"]

_PARAM = re.compile(r"^(?P<key>[\w.]+)=(?P<lo>[^:]+):(?P<hi>[^:]+)(?P<opts>(:(log|each))*)$")


@dataclass(frozen=True)
class Param:
    """One fitted parameter.

    Attributes
    ----------
    key : str
        Scenario key (``plant.fluid.bulk_modulus``).
    lo, hi : float
        Bounds in the key's SI unit.
    log : bool
        Searched log-spaced (for a parameter spanning decades).
    each : bool
        One value per experiment (a load mass that differs between runs), else shared.
    unit : str
        The key's SI unit.
    """

    key: str
    lo: float
    hi: float
    log: bool = False
    each: bool = False
    unit: str = ""

    def to_z(self, p: float) -> float:
        """Scaled coordinate in [0, 1] of value ``p``."""
        if self.log:
            return math.log(p / self.lo) / math.log(self.hi / self.lo)
        return (p - self.lo) / (self.hi - self.lo)

    def from_z(self, z: float) -> float:
        """Value of the scaled coordinate ``z``."""
        z = min(max(z, 0.0), 1.0)
        if self.log:
            return self.lo * (self.hi / self.lo) ** z
        return self.lo + z * (self.hi - self.lo)


def parse_param(text: str, scenario: Scenario) -> Param:
    """Read ``KEY=LOW:HIGH[:log][:each]`` (units accepted) against the scenario's schema.

    Parameters
    ----------
    text : str
        E.g. ``plant.fluid.bulk_modulus=0.5GPa:3GPa:log``.
    scenario : Scenario
        Whose keys are admissible (plant keys of its circuit).

    Returns
    -------
    Param
        The parameter with SI bounds.

    Raises
    ------
    ScenarioError
        Unknown or non-plant key, unreadable bounds, bounds the wrong way round or
        outside the key's limits, a log range not above zero.
    """
    import difflib

    from ..model.scenario import circuit_schema

    m = _PARAM.match(text.replace(" ", "")) if isinstance(text, str) else None
    if m is None:
        raise ScenarioError(f"--param {text!r}: expected KEY=LOW:HIGH[:log][:each], e.g. "
                            "plant.fluid.bulk_modulus=0.5GPa:3GPa:log")
    key = m["key"]
    sch = circuit_schema(scenario.circuit)
    if key not in sch or not key.startswith("plant.") or sch[key].kind != "float":
        close = difflib.get_close_matches(key, [k for k in sch if k.startswith("plant.")], n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ScenarioError(f"--param {key}: not a plant parameter of circuit "
                            f"{scenario.circuit.name}{hint} (ehalab keys plant)")
    k = sch[key]
    try:
        lo, hi = (to_si(m[b], k.unit, f"--param {key} {b}") for b in ("lo", "hi"))
    except UnitError as exc:
        raise ScenarioError(str(exc)) from None
    opts = set(filter(None, m["opts"].split(":")))
    if not lo < hi:
        raise ScenarioError(f"--param {key}={m['lo']}:{m['hi']}: the lower bound {lo:g} "
                            f"{k.unit} must be below the upper bound {hi:g} {k.unit}")
    if (k.lo is not None and lo < k.lo) or (k.hi is not None and hi > k.hi):
        raise ScenarioError(f"--param {key}: bounds [{lo:g}, {hi:g}] {k.unit} leave the key's "
                            f"limits [{k.lo:g}, {k.hi:g}] {k.unit}")
    if "log" in opts and lo <= 0:
        raise ScenarioError(f"--param {key}: a :log range needs a lower bound above 0 "
                            f"(got {lo:g} {k.unit})")
    return Param(key, lo, hi, "log" in opts, "each" in opts, k.unit)


def noise_levels(weights: dict[str, Any] | None, base: Scenario) -> dict[str, float]:
    """``{signal: noise sd}`` in SI from values with units.

    Parameters
    ----------
    weights : dict or None
        Signal -> noise standard deviation, units accepted (``{"x": "5 um"}``).
    base : Scenario
        Whose result columns (and their units) are the signals.
    """
    from ..model.columns import table

    units = {c: u for c, (u, _) in table(base.circuit).items()}
    out = {}
    for s, v in (weights or {}).items():
        if s not in units:
            raise ScenarioError(f"--weights {s}: not a result column ({', '.join(list(units))})")
        try:
            out[s] = to_si(v, units[s], f"--weights {s}")
        except UnitError as exc:
            raise ScenarioError(str(exc)) from None
        if not out[s] > 0:
            raise ScenarioError(f"--weights {s} = {v!r}: a noise level must be above 0")
    return out


def parse_weights(text: str | None) -> dict[str, str]:
    """``"x=5um,p1=0.05bar"`` -> ``{"x": "5um", "p1": "0.05bar"}`` (``--weights``).

    Parameters
    ----------
    text : str or None
        Comma-separated ``SIGNAL=NOISE_SD``.
    """
    out = {}
    for item in filter(None, (text or "").split(",")):
        if "=" not in item:
            raise ValueError(f"--weights {item!r}: expected SIGNAL=NOISE_SD, e.g. x=5um,p1=0.05bar")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out
