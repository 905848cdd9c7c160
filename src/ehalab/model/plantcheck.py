"""A scenario's plant at t = 0, checked before anything runs: can the relief valves
hold the initial load, are the initial pressures below the relief settings; and the warnings
of a start that runs but surprises (a load the relief cannot hold later in the run).
:mod:`ehalab.model.scenario` calls them and re-exports them."""

from __future__ import annotations

import math
from typing import Any

from .schema import ScenarioError

__all__ = ["piston_areas", "relief_hold", "load_at_start", "check_start", "start_warnings"]


def piston_areas(v: dict[str, Any]) -> tuple[float, float]:
    """Piston areas [m^2]: (cap side A_p, rod side A_r = A_p - rod).

    Parameters
    ----------
    v : dict
        Scenario values (SI): ``plant.cylinder.piston_diameter``, ``rod_diameter``.
    """
    ap = 0.25 * math.pi * v["plant.cylinder.piston_diameter"] ** 2
    return ap, ap - 0.25 * math.pi * v["plant.cylinder.rod_diameter"] ** 2


def relief_hold(v: dict[str, Any], full_open: bool = False) -> tuple[float, float]:
    """Largest static loads [N] the relief valve holds: (pushing, pulling).

    A load F opposing extension is held by the cap chamber, A_p p1 - A_r p_t = F,
    and p1 cannot stay above the relief setting p_set (fully open at
    p_set + p_tr); a pulling load by the rod chamber, A_r p2 - A_p p_t = -F.

    Parameters
    ----------
    v : dict
        Scenario values (SI).
    full_open : bool
        Use the fully open pressure p_set + p_tr instead of the setting.
    """
    ap, ar = piston_areas(v)
    pr = v["plant.relief.pressure"] + (v["plant.relief.transition_pressure"] if full_open else 0.0)
    pt = v["plant.tank.pressure"]
    return ap * pr - ar * pt, ar * pr - ap * pt


def load_at_start(v: dict[str, Any]) -> float:
    """The external load f_ext(0) [N] of a scenario's load signal.

    Parameters
    ----------
    v : dict
        Scenario values (SI): the ``load.*`` keys.
    """
    kind, off, t, vals = (v[f"load.{k}"] for k in ("kind", "offset", "times", "values"))
    if kind == "steps":
        return next((b for a, b in reversed(list(zip(t, vals))) if a <= 0.0), off)
    if kind == "table":
        return vals[0] if vals else off
    if kind == "sine":
        return off + v["load.amplitude"] * math.sin(v["load.phase"])
    return off


#: the keys the relief-valve start checks need (circuits with a tank, a relief
#: valve and the paper's initial keys)
_RELIEF_KEYS = ("plant.relief.pressure", "plant.relief.transition_pressure", "plant.tank.pressure",
                "plant.cylinder.piston_diameter", "plant.initial.equilibrium", "plant.initial.p1",
                "plant.initial.p2")


def check_start(v: dict[str, Any]) -> None:
    """Refuse a starting state the plant cannot be in: an equilibrium load beyond
    what the fully open relief valve holds, or given pressures outside
    [vapour pressure, relief fully open]."""
    if not all(k in v for k in _RELIEF_KEYS):
        return
    p_vap = v["plant.fluid.vapour_pressure"] - v["plant.fluid.atmospheric_pressure"]
    p_full = v["plant.relief.pressure"] + v["plant.relief.transition_pressure"]
    full = (f"the relief valve's full opening, plant.relief.pressure + "
            f"plant.relief.transition_pressure = {p_full:g} Pa")
    if v["plant.initial.equilibrium"] > 0.5:
        f = load_at_start(v) + v["plant.cylinder.viscous_damping"] * v["plant.initial.velocity"]
        ap, ar = piston_areas(v)
        pt = v["plant.tank.pressure"]
        p1 = (f + ar * pt) / ap
        side, p = ("p1 (cap side)", p1) if p1 >= pt else ("p2 (rod side)", (ap * pt - f) / ar)
        x0, stroke = v["plant.initial.position"], v["plant.cylinder.stroke"]
        on_stop = x0 <= 0.0 if p1 >= pt else x0 >= stroke
        if p > p_full and not on_stop:  # on its end stop the stop carries the load
            push, pull = relief_hold(v)
            raise ScenarioError(
                f"plant.relief.pressure = {v['plant.relief.pressure']:g} Pa holds a static load of "
                f"at most {push:.4g} N pushing (opposing extension) and {pull:.4g} N pulling, but "
                f"the load at t = 0 is {f:g} N (load.*, plus plant.cylinder.viscous_damping x "
                f"plant.initial.velocity) and would start the run with {side} = {p:.4g} Pa, above "
                f"{full}: lower the load, raise plant.relief.pressure, or start the piston on "
                f"the end stop the load pushes it to (plant.initial.position = "
                f"{0.0 if p1 >= pt else stroke:g} m)")
        return
    for key in ("plant.initial.p1", "plant.initial.p2"):
        if v[key] < p_vap:
            raise ScenarioError(
                f"{key} = {v[key]:g} Pa (gauge) is below the vapour pressure, "
                f"plant.fluid.vapour_pressure - plant.fluid.atmospheric_pressure = {p_vap:g} Pa "
                "gauge: no chamber pressure can start there")
        if v[key] > p_full:
            raise ScenarioError(f"{key} = {v[key]:g} Pa (gauge) is above {full}: the valve "
                                "cannot hold it")


def start_warnings(sc: Any) -> list[str]:
    """Legal but physically pinned scenarios: a load that, during the run,
    exceeds what the relief valve holds drives the piston onto its end stop,
    so every controller gives the same (meaningless) result.

    Parameters
    ----------
    sc : Scenario

    Returns
    -------
    list of str
        One sentence per problem (empty when none).
    """
    v = sc.values
    if not all(k in v for k in _RELIEF_KEYS):
        return []
    kind, off, t, vals = (v[f"load.{k}"] for k in ("kind", "offset", "times", "values"))
    cand = [(0.0, load_at_start(v))]
    if kind in ("steps", "table"):
        cand += [(a, b) for a, b in zip(t, vals) if a <= v["sim.duration"]]
    elif kind == "sine" and v["load.frequency"] > 0 and v["load.amplitude"] != 0:
        cand += [(math.nan, off + abs(v["load.amplitude"])), (math.nan, off - abs(v["load.amplitude"]))]
    push, pull = relief_hold(v)
    out = []
    t_hi, f_hi = max(cand, key=lambda c: c[1])
    t_lo, f_lo = min(cand, key=lambda c: c[1])
    when = (lambda tt: "" if math.isnan(tt) else f" at t = {tt:g} s")  # noqa: E731
    if f_hi > push:
        out.append(f"the load reaches {f_hi:g} N{when(t_hi)}, more than the {push:.4g} N the relief "
                   f"valve holds at plant.relief.pressure = {v['plant.relief.pressure']:g} Pa: the "
                   "piston is driven onto (or held on) its end stop, and the run shows the relief "
                   "valve, not the controller")
    if -f_lo > pull:
        out.append(f"the load reaches {f_lo:g} N{when(t_lo)}, a pull beyond the {pull:.4g} N the "
                   f"relief valve holds at plant.relief.pressure = {v['plant.relief.pressure']:g} "
                   "Pa: the piston is drawn onto (or held on) its end stop, and the run shows the "
                   "relief valve, not the controller")
    return out
