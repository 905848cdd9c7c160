"""The bench on every bundled circuit: which controller applies to which
circuit (a rule, :func:`not_applicable`), the nominal model it gets there
(:func:`nominal_model`, computed from the circuit's parameters at the case's
operating point) and the settings that carry a bench entry to the circuit
(:func:`circuit_overrides`). docs/bench.md, "Circuits", states the rule.

The bench's entries (:data:`ehalab.bench.league.CONTROLLERS`) are set on the paper
circuit: their gains and the controllers' defaults are in pump-speed units
(rad/s) with the paper plant's nominal model (docs/controllers.md, section 1).
On another circuit:

* **Nominal model from the circuit.** Every controller key that *is* a
  nominal-model quantity (:data:`NOMINAL_KEYS`: the velocity gain ``k_v`` /
  ``b0``, the input gain ``g_n`` of x''' = f + g u, ARC's force-rate gain
  ``g_f`` and areas) is set from :func:`nominal_model`; a zero stays zero
  (``k_v`` = 0 is "no feed-forward"). The output limit ``u_max`` is the
  circuit's command limit.
* **Gains in command units.** Where the circuit's command is not a pump speed
  (the valve circuit's normalised spool position), every other key whose unit
  holds the radian (a power p of rad/s: ``kp``, ``eta``, ``r0``, ``delta_2``...)
  is carried over at equal velocity-loop gain, multiplied by ``sigma**p`` with
  ``sigma = k_v(paper) / k_v(circuit)`` (command units per rad/s). Keys whose
  rad/s is a frequency (``omega_*``, ``*bandwidth*``) are not commands and
  stay. The base value is the entry's gain, else the controller default (both
  on the paper plant); a circuit scenario's own ``[controller.*]`` gains are
  its hand-set demo settings and do not enter the bench.
* **Applicability** (:data:`MODELS`): a controller applies to a circuit if its
  nominal model covers the circuit's actuator (pump or valve), it needs only
  signals the circuit measures, and, for the paper's literal controllers
  (``Entry.paper``), the command is the pump speed their gains are given in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

from ..model.scenario import load_at_start, load_scenario, piston_areas, schema

__all__ = ["Nominal", "MODELS", "NOMINAL_KEYS", "PAPER_CIRCUIT", "actuator", "nominal_model",
           "not_applicable", "circuit_overrides", "command_power"]

PAPER_CIRCUIT = "eha-paper"

#: what each kind of nominal model covers: the actuators ("pump", "valve") it applies to,
#: and why it does not apply to the others (docs/controllers.md, sections 1, 14-19)
MODELS: dict[str, tuple[tuple[str, ...], str]] = {
    # PID: no plant model, the command is generic (gains carried over in command units)
    "none": (("pump", "valve"), ""),
    # vffpi, adrc: x' = k_v u + f, a velocity source; the valve at its load pressure is a
    # flow source too (Q = k s sqrt(dp)), k_v from the circuit
    "velocity": (("pump", "valve"), ""),
    # the SMC family: x''' = f + g_n u, g_n from the circuit (section 19 gives the valve's);
    # the square-root pressure dependence is part of f and of the g mismatch
    "third-order": (("pump", "valve"), ""),
    # ARC: F_h' = g_F (u - v/k_v), the pump's flow matched to the chamber's
    "pump-force": (("pump",), "F_h' = g_F (u - v/k_v) is a pump's flow; the valve's "
                   "Q = k s sqrt(dp) (load- and direction-dependent gain) is not in it"),
}

#: controller keys that are nominal-model quantities, set from the circuit (Nominal's fields)
NOMINAL_KEYS = {"k_v": "k_v", "b0": "k_v", "g_n": "g_n", "g_f": "g_f",
                "piston_area": "piston_area", "annulus_area": "annulus_area"}


@dataclass(frozen=True)
class Nominal:
    """The nominal model of a case's circuit at its operating point (SI).

    Attributes
    ----------
    circuit : str
        Circuit name.
    actuator : str
        ``"pump"`` (servo pump, command in rad/s) or ``"valve"`` (4/3 valve,
        normalised spool command).
    k_v : float
        Velocity gain: steady piston velocity per unit command [m/s per unit].
    g_n : float
        Input gain g of x''' = f + g u [m/s^3 per unit].
    g_f : float
        Force-rate gain of F_h = A_a p1 - A_b p2 [N/s per unit] (pump circuits; nan for
        the valve).
    piston_area, annulus_area : float
        Areas on the cap (line 1) and rod (line 2) sides [m^2].
    u_max : float
        Command limit (servo speed limit, or 1 = full spool opening).
    sigma : float
        Command units per rad/s of the paper pump at the same velocity:
        ``k_v(paper) / k_v``.
    outputs : frozenset
        The measured signals the circuit declares (x, v, a, p1, p2, omega).
    how : str
        One line: the formula used.
    """

    circuit: str
    actuator: str
    k_v: float
    g_n: float
    g_f: float
    piston_area: float
    annulus_area: float
    u_max: float
    sigma: float
    outputs: frozenset
    how: str


def _types(circuit) -> set[str]:
    return {ln.split()[1] for ln in circuit.netlist.splitlines() if ln.startswith("comp ")}


def actuator(circuit) -> str:
    """``"pump"`` or ``"valve"``: what drives the circuit's cylinder (its components)."""
    t = _types(circuit)
    if "valve43" in t:
        return "valve"
    if "pump" in t or "shaft_pump" in t:
        return "pump"
    raise ValueError(f"circuit {circuit.name}: no pump or 4/3 valve drives it; the bench "
                     "knows pump- and valve-controlled actuators")


def _paper_k_v() -> float:
    return _pump(load_scenario("eha-paper-openloop"))[0]


def _pump(sc) -> tuple[float, float, float, float, float, str]:
    """k_v, g_n, g_f, A_a, A_b of a pump circuit at mid-stroke."""
    v = sc.values
    ap, ar = piston_areas(v)
    beta, m = v["plant.fluid.bulk_modulus"], v["plant.load.mass"]
    length = v["plant.cylinder.stroke"]
    x = 0.5 * length
    d_rad = v["plant.pump.volumetric_efficiency"] * v["plant.pump.displacement"] / (2 * math.pi)
    double = "double_rod_cylinder" in _types(sc.circuit)
    aa, ab = (ar, ar) if double else (ap, ar)
    v1 = v["plant.cylinder.dead_volume_cap"] + v.get("plant.line1.volume", 0.0) + aa * x
    v2 = v["plant.cylinder.dead_volume_rod"] + v.get("plant.line2.volume", 0.0) \
        + ab * (length - x)
    k_v = d_rad / aa
    if double:  # both lines sealed: the pump's flow enters one chamber and leaves the other
        g_f = beta * d_rad * aa * (1 / v1 + 1 / v2)
        how = "double rod, both lines sealed: g = beta eta_v D_rad A (1/V1 + 1/V2) / m"
    else:  # the rod line open to the low-pressure side through its POCV: cap side only
        g_f = beta * d_rad * aa / v1
        how = "single rod, rod line open to its low side: g = beta eta_v D_rad A_p / (m V1)"
    return k_v, g_f / m, g_f, aa, ab, how + ", at mid-stroke; k_v = eta_v D_rad / A"


def _valve(sc) -> tuple[float, float, float, float, str]:
    """k_v, g_n, A_p, A_r of the valve circuit, extending from rest at mid-stroke under the
    load at t0, at the null-point pressures (flow continuity Q_A/A_p = Q_B/A_r)."""
    v = sc.values
    ap, ar = piston_areas(v)
    beta, m = v["plant.fluid.bulk_modulus"], v["plant.load.mass"]
    length = v["plant.cylinder.stroke"]
    x = 0.5 * length
    ps, pt = v["plant.supply.pressure"], v["plant.tank.pressure"]
    k = v["plant.valve.rated_flow"] / math.sqrt(v["plant.valve.rated_pressure_drop"])
    f = load_at_start(v)
    # (ps - p1) / (p2 - pt) = (A_p / A_r)^2 and A_p p1 - A_r p2 = F
    r2 = (ap / ar) ** 2
    p2 = pt + (ap * (ps - r2 * pt) - f - ar * pt) / (r2 * ap + ar)
    p2 = min(max(p2, pt), ps)
    p1 = ps - r2 * (p2 - pt)
    v1 = v["plant.cylinder.dead_volume_cap"] + v.get("plant.line1.volume", 0.0) + ap * x
    v2 = v["plant.cylinder.dead_volume_rod"] + v.get("plant.line2.volume", 0.0) \
        + ar * (length - x)
    k_v = k * math.sqrt(max(ps - p1, 0.0)) / ap
    g = beta * k / m * (ap * math.sqrt(max(ps - p1, 0.0)) / v1
                        + ar * math.sqrt(max(p2 - pt, 0.0)) / v2)
    how = (f"4/3 valve, extending at the null-point pressures (p1 = {p1 / 1e5:.3g} bar, "
           f"p2 = {p2 / 1e5:.3g} bar): k_v = k sqrt(p_s - p1) / A_p, g = beta k / m "
           "(A_p sqrt(p_s - p1) / V1 + A_r sqrt(p2 - p_t) / V2), at mid-stroke")
    return k_v, g, ap, ar, how


@cache
def nominal_model(case: str) -> Nominal:
    """The nominal model of a bench case's circuit (docs/bench.md, "Circuits").

    Parameters
    ----------
    case : str
        Bundled scenario name (or path).

    Returns
    -------
    Nominal
        Computed from the scenario's parameters (its mass, fluid, cylinder, pump or
        valve) at mid-stroke; for the paper circuit this is the controllers' defaults
        (docs/controllers.md, section 1) at the scenario's mass.
    """
    sc = load_scenario(case)
    circ = sc.circuit
    kind = actuator(circ)
    named = {ln.split()[1] for ln in circ.netlist.splitlines() if ln.startswith("alias ")}
    outs = frozenset(n for n in ("x", "v", "a", "p1", "p2", "omega") if n in named)
    if kind == "pump":
        k_v, g_n, g_f, aa, ab, how = _pump(sc)
        u_max = sc.values.get("plant.servo.max_speed", sc.values.get("plant.motor.max_speed"))
    else:
        k_v, g_n, aa, ab, how = _valve(sc)
        g_f, u_max = math.nan, 1.0
    return Nominal(circ.name, kind, k_v, g_n, g_f, aa, ab, u_max, _paper_k_v() / k_v, outs,
                   how)


def not_applicable(entry, case: str) -> str | None:
    """Why a bench entry does not apply to a case's circuit (one line), or None.

    The rule (docs/bench.md): the entry's nominal model (``entry.model``, a key of
    :data:`MODELS`) must cover the circuit's actuator; the circuit must measure
    every signal the entry needs (``entry.needs``); the paper's literal
    controllers (``entry.paper``) need the pump-speed command their gains are
    given in.
    """
    nm = nominal_model(case)
    if entry.model not in MODELS:
        raise ValueError(f"bench controller {entry.name!r}: model {entry.model!r} is not one "
                         f"of {', '.join(MODELS)}")
    covers, why = MODELS[entry.model]
    if nm.actuator not in covers:
        return f"{entry.model} model: {why}"
    missing = [s for s in entry.needs if s not in nm.outputs]
    if missing:
        return f"needs {', '.join(missing)}, which {nm.circuit} does not measure"
    if entry.paper and nm.actuator != "pump":
        return ("the paper's gains are pump speeds (rpm per mm); a spool command has no "
                "paper gains (the tuned entries carry theirs over)")
    return None


def command_power(key: str, unit: str) -> int:
    """Power of the command unit (rad/s) in a controller key's unit: 0 for frequencies."""
    from ..model.units import angle_power

    name = key.rsplit(".", 1)[1]
    if name.startswith("omega") or "bandwidth" in name:
        return 0
    return int(round(angle_power(unit))) if unit else 0


def circuit_overrides(entry, case: str, settings: dict) -> dict:
    """The settings that carry ``entry`` (with ``settings``, its bench overrides
    on this case) to the case's circuit; ``{}`` on the paper circuit.

    Returns
    -------
    dict
        ``controller.<builtin>.<key>`` values (SI) to apply on top of ``settings``.
    """
    nm = nominal_model(case)
    if nm.circuit == PAPER_CIRCUIT:
        return {}
    pre = f"controller.{entry.builtin}."
    out: dict = {}
    for key, k in schema(PAPER_CIRCUIT).items():
        if not key.startswith(pre):
            continue
        name = key[len(pre):]
        base = settings.get(key, k.default)
        if name in NOMINAL_KEYS:
            out[key] = 0.0 if base == 0 else getattr(nm, NOMINAL_KEYS[name])
        elif name == "u_max":
            out[key] = nm.u_max
        elif nm.actuator != "pump":
            p = command_power(key, k.unit)
            if p:
                out[key] = base * nm.sigma ** p
    return out
