"""Linearisation of the plant at an operating point: a python-control
``StateSpace`` from the pump speed command and the external force to the
measured signals, by central differences of the C core's right-hand side
(the same function every solver integrates, so the linear model is the
Jacobian of exactly what :func:`ehalab.simulate` runs).

The method, the choice of operating points and the check against the hand
value of the hydraulic natural frequency are in ``docs/linearize.md``.
"""

from __future__ import annotations

import ctypes as C
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..model import core as _core
from ..model.scenario import Scenario, ScenarioError, load_scenario, piston_areas
from ..model.units import UnitError, to_si

__all__ = ["linearize", "operating_point", "OperatingPoint", "HydraulicMode", "hydraulic_mode",
           "hand_frequency", "bode_figure", "ValveState", "UNITS", "INPUTS", "OUTPUTS"]

#: SI unit of every state, input and output of the linear model
UNITS = {"x": "m", "v": "m/s", "p1": "Pa", "p2": "Pa", "omega": "rad/s",
         "servo_omega_dot": "rad/s^2", "u": "rad/s", "f_ext": "N"}
#: inputs of the linear model: pump speed command and external force (opposing extension)
INPUTS = ("u", "f_ext")
#: outputs of the linear model: the measured signals
OUTPUTS = ("x", "v", "p1", "p2")

_REL_STEP = 1e-6



@dataclass(frozen=True)
class ValveState:
    """Opening of one regularised valve at the operating point.

    Attributes
    ----------
    name : str
        ``pocv1``, ``pocv2``, ``relief1`` or ``relief2``.
    opening : float
        Regularised opening ``lambda`` in [0, 1] (docs/model.md [M5]), from
        the flow, or where the valve has no pressure drop across it from the
        small-signal conductance.
    conductance : float
        Small-signal conductance ``-dQ/dp_line`` [m^3/(s Pa)] (flow into the
        line for the POCVs, out of it for the relief paths), as the
        linearisation sees it, including the slope of the opening.
    """

    name: str
    opening: float
    conductance: float

    @property
    def status(self) -> str:
        """``closed``, ``open`` or ``in transition`` (where the linear model is
        valid only for pressure changes well inside the transition band)."""
        if self.opening < 0.01:
            return "closed"
        if self.opening > 0.99:
            return "open"
        return f"in transition ({100 * self.opening:.0f} % open)"


@dataclass(frozen=True)
class OperatingPoint:
    """Where the plant is linearised.

    Attributes
    ----------
    t : float
        Time of the operating point [s].
    state : dict of str to float
        The active dynamic states (SI units: m, m/s, Pa gauge, rad/s, rad/s^2).
    u : float
        Pump speed command held there [rad/s].
    f_ext : float
        External force there [N], positive opposing extension.
    valves : tuple of ValveState
        State of the valve regularisations.
    how : str
        How the point was found (initial state, a run to time t, a static
        equilibrium at a position).
    y : ndarray
        The full state vector of the core (dynamic states and quadratures).
    u_unit : str
        Unit of the command (rad/s for a pump, ``""`` for a normalised spool).
    """

    t: float
    state: dict[str, float]
    u: float
    f_ext: float
    valves: tuple[ValveState, ...]
    how: str
    y: np.ndarray = field(repr=False)
    u_unit: str = "rad/s"

    def describe(self) -> str:
        """Several lines of text: the point, its states with units and the valves."""
        lines = [f"operating point: {self.how}",
                 "  " + ", ".join(f"{k} = {_fmt(k, v)}" for k, v in self.state.items()),
                 (f"  u = {self.u:.6g} rad/s ({self.u * 30 / math.pi:.4g} rpm), "
                  if self.u_unit == "rad/s" else
                  f"  u = {self.u:.6g} {self.u_unit or '(normalised)'}, ")
                 + f"f_ext = {self.f_ext:.6g} N",
                 "  valve regularisation: " + ("; ".join(
                     f"{vs.name} {vs.status} (G = {vs.conductance:.3g} m^3/(s Pa))"
                     for vs in self.valves) or "no regularised check or relief valves")]
        return "\n".join(lines)


def _fmt(key: str, value: float) -> str:
    if key in ("p1", "p2"):
        return f"{value / 1e5:.5g} bar"
    if key == "x":
        return f"{value * 1e3:.5g} mm"
    return f"{value:.5g} {UNITS.get(key, '')}".rstrip()


@dataclass(frozen=True)
class HydraulicMode:
    """The oil-column mode of the cylinder (the slowest oscillatory pair of the
    piston-and-chambers block).

    Attributes
    ----------
    natural_frequency : float
        Undamped natural frequency omega_h [rad/s].
    damping_ratio : float
        Damping ratio zeta_h [-].
    poles : tuple of complex
        The pair of poles it comes from [1/s].
    """

    natural_frequency: float
    damping_ratio: float
    poles: tuple[complex, complex]

    def describe(self) -> str:
        """One line with units."""
        w = self.natural_frequency
        return (f"hydraulic natural frequency omega_h = {w:.5g} rad/s ({w / (2 * math.pi):.4g} Hz), "
                f"damping ratio zeta_h = {self.damping_ratio:.4g}")


class _RHS:
    """The core's rhs of the scenario's circuit at fixed parameters: f(y, u, F) -> dy."""

    def __init__(self, sc: Scenario):
        self.model = sc.circuit.model
        try:
            self.plant = self.model.instance(sc.plant_vector())
        except ValueError as exc:
            raise ScenarioError(str(exc)) from None
        n = self.model.n_state
        self._y, self._dy, self._in = np.zeros(n), np.zeros(n), np.zeros(2)

    def __call__(self, y: np.ndarray, u: float, f: float) -> np.ndarray:
        self._y[:] = y
        self._in[0], self._in[1] = u, f
        rc = _core.lib.eha_model_rhs(self.plant, 0.0, _core.dptr(self._y), _core.dptr(self._in),
                                     _core.dptr(self._dy))
        if rc:
            raise ValueError(f"the plant's right-hand side fails at the operating point: "
                             f"{_core.status_name(rc)}")
        return self._dy.copy()

    def initial_state(self, f: float) -> np.ndarray:
        """The state ``eha_sim_init`` starts from (command 0, force ``f``)."""
        y = np.zeros(self.model.n_state)
        inp = np.array([0.0, float(f)])
        rc = _core.lib.eha_model_initial_state(self.plant, 0.0, _core.dptr(inp), _core.dptr(y))
        if rc:
            raise ValueError(f"initial state: {_core.status_name(rc)}")
        return y

    def index(self, name: str) -> int | None:
        """Index of a state by name, None if the circuit has no such state."""
        names = self.model.state_names
        return names.index(name) if name in names else None

    def nominal(self, i: int) -> float:
        """The solvers' nominal scale of state ``i`` (the finite-difference step's scale)."""
        return self.model.states[i][2] or 1.0


def _jacobian(rhs: _RHS, y: np.ndarray, u: float, f: float) -> tuple[np.ndarray, np.ndarray]:
    """[A | B] over every dynamic state of the circuit, by central differences."""
    nd = rhs.model.n_dyn
    a = np.zeros((nd, nd))
    for i in range(nd):
        h = _REL_STEP * (abs(y[i]) + rhs.nominal(i))
        yp, ym = y.copy(), y.copy()
        yp[i] += h
        ym[i] -= h
        a[:, i] = (rhs(yp, u, f)[:nd] - rhs(ym, u, f)[:nd]) / (2 * h)
    b = np.zeros((nd, 2))
    hu = _REL_STEP * (abs(u) + 1.0)
    b[:, 0] = (rhs(y, u + hu, f)[:nd] - rhs(y, u - hu, f)[:nd]) / (2 * hu)
    hf = _REL_STEP * (abs(f) + 1e3)
    b[:, 1] = (rhs(y, u, f + hf)[:nd] - rhs(y, u, f - hf)[:nd]) / (2 * hf)
    return a, b


def _active(a: np.ndarray, b: np.ndarray) -> list[int]:
    """The dynamic states that evolve: a state whose derivative depends on nothing
    (an ideal servo's speed states) stays at its value and is left out."""
    return [i for i in range(a.shape[0]) if np.any(a[i] != 0.0) or np.any(b[i] != 0.0)]


def _parse_at(at: Any) -> tuple[str, float] | None:
    """``at`` as ("t", seconds) or ("x", metres); None for the initial state."""
    if at is None:
        return None
    if isinstance(at, dict):
        if len(at) != 1 or next(iter(at)) not in ("t", "x"):
            raise ValueError(f"at = {at!r}: expected {{'t': time}} or {{'x': position}}")
        (kind, val), = at.items()
        unit = "s" if kind == "t" else "m"
        try:
            return kind, to_si(val, unit, f"at {kind}")
        except UnitError as exc:
            raise ValueError(str(exc)) from None
    if isinstance(at, (int, float)) and not isinstance(at, bool):
        return "t", float(at)
    if isinstance(at, str):
        text = at.strip()
        if "=" in text:
            kind, val = (s.strip() for s in text.split("=", 1))
            if kind not in ("t", "x"):
                raise ValueError(f"at = {at!r}: expected t=TIME (e.g. t=2s) or x=POSITION "
                                 "(e.g. x=30mm)")
            return _parse_at({kind: val})
        for kind, unit in (("t", "s"), ("x", "m")):
            try:
                return kind, to_si(text, unit, "at")
            except UnitError:
                continue
        raise ValueError(f"at = {at!r}: expected a time (t=2s), a position (x=30mm) or a number "
                         "of seconds")
    raise ValueError(f"at = {at!r}: expected None, a time in s, 't=...' or 'x=...'")


#: the eha-paper circuit's regularised valves: (name, flow quadrature state, line
#: pressure state, sign of the flow into the line, parameter group)
_VALVES = (("pocv1", "pocv1_vol", "p1", 1.0, "pocv"), ("pocv2", "pocv2_vol", "p2", 1.0, "pocv"),
           ("relief1", "relief1_vol", "p1", -1.0, "relief"),
           ("relief2", "relief2_vol", "p2", -1.0, "relief"))


def _valves(rhs: _RHS, y: np.ndarray, u: float, f: float, sc: Scenario) -> tuple[ValveState, ...]:
    out = []
    for name, flow, line, sign, kind in _VALVES:
        iq, ip = rhs.index(flow), rhs.index(line)
        if iq is None or ip is None or f"plant.{kind}.conductance" not in sc.values:
            continue  # a circuit without this valve
        g_max, g_leak = sc[f"plant.{kind}.conductance"], sc[f"plant.{kind}.leak_conductance"]
        h = _REL_STEP * (abs(y[ip]) + rhs.nominal(ip))
        yp, ym = y.copy(), y.copy()
        yp[ip] += h
        ym[ip] -= h
        g = -sign * (rhs(yp, u, f)[iq] - rhs(ym, u, f)[iq]) / (2 * h)
        # the small-signal conductance is G(lambda) plus the opening's slope times the
        # drop; at a valve's regularised corners (closed, open) it is G(lambda) itself
        opening = min(max((g - g_leak) / (g_max - g_leak), 0.0), 1.0)
        out.append(ValveState(name, opening, g))
    return tuple(out)


def _run_to(sc: Scenario, controller: Any, t_at: float) -> tuple[float, np.ndarray, float]:
    """Run the closed loop (as :func:`ehalab.simulate`) to the sample nearest
    ``t_at``: its time, full state and the command computed there."""
    from ..sim.control import step_controller
    from ..sim.loop import Loop, controller_for
    from ..sim.plant import Plant

    ts, dur = sc["sim.sample_time"], sc["sim.duration"]
    if not 0.0 <= t_at <= dur + 1e-12:
        raise ValueError(f"at t = {t_at:g} s: outside the scenario's run [0, {dur:g}] s "
                         "(sim.duration)")
    k = int(round(t_at / ts))
    if controller is None:
        controller = sc["default_controller"]
    ctrl, label = controller_for(controller, sc)  # a built-in one steps from Python here
    pl = Plant(sc)
    loop = Loop(pl, ctrl, label)
    loop.start()
    row = np.zeros(len(pl.columns))
    for _ in range(k):  # the loop of ehalab.simulate, without keeping the rows
        pl.advance(loop.sample(row))
    m = pl.measure()
    u = step_controller(ctrl, label, m.t, m, pl.state_dict)
    return pl.time(), pl.state(), pl.command(u, None)[0]


def operating_point(scenario: str | Scenario | dict, at: Any = None, *, controller: Any = None,
                    overrides: dict | list | None = None) -> OperatingPoint:
    """The operating point at which :func:`linearize` linearises the plant.

    Parameters
    ----------
    scenario : str, Path, Scenario or dict
        The scenario (see :func:`ehalab.load_scenario`).
    at : None, float, str or dict, optional
        ``None``: the scenario's initial state (t = 0, command 0, or the
        open-loop command at t = 0). A number or ``"t=2s"`` / ``{"t": "2 s"}``:
        the state of the closed-loop run at the sample nearest that time, with
        the command computed there held. ``"x=30mm"`` / ``{"x": 0.03}``: the
        static equilibrium at that position (at rest, pressures from the force
        balance with the load at t = 0, command 0).
    controller : str or object, optional
        Controller of the run for a time ``at`` (default: the scenario's).
    overrides : dict or list of str, optional
        Dotted-key overrides with units, as for :func:`ehalab.simulate`.

    Returns
    -------
    OperatingPoint
        Time, states, inputs and the valve regularisations' state.
    """
    return _point(load_scenario(scenario, overrides), at, controller)[1]


def _point(sc: Scenario, at: Any, controller: Any) -> tuple[Scenario, OperatingPoint]:
    """The scenario the point lives in (moved to the position for ``x=``) and the point."""
    where = _parse_at(at)
    if where is not None and where[0] == "x":
        x = where[1]
        if not 0.0 <= x <= sc["plant.cylinder.stroke"]:
            raise ValueError(f"at x = {x:g} m: outside the stroke [0, "
                             f"{sc['plant.cylinder.stroke']:g}] m (plant.cylinder.stroke)")
        sc = sc.with_overrides({"plant.initial.position": x, "plant.initial.velocity": 0.0,
                                "plant.initial.equilibrium": 1})
    rhs = _RHS(sc)
    load = sc.signal("load")
    if where is not None and where[0] == "t":
        t, y, u = _run_to(sc, controller, where[1])
        how = f"t = {t:.6g} s of the {controller or sc['default_controller']} run of {sc.name}"
    else:
        t = 0.0
        u = 0.0
        if (controller or sc["default_controller"]) == "openloop":
            u = _core.lib.eha_signal_value(C.byref(sc.signal("command")), 0.0)
        # the state eha_sim_init starts from; u is the command held over the first sample
        y = rhs.initial_state(_core.lib.eha_signal_value(C.byref(load), 0.0))
        how = (f"static equilibrium of {sc.name} at x = {where[1] * 1e3:.6g} mm" if where
               else f"initial state of {sc.name}")
    f = _core.lib.eha_signal_value(C.byref(load), t)
    idx = _active(*_jacobian(rhs, y, u, f))
    state = {rhs.model.state_names[i]: float(y[i]) for i in idx}
    valves = _valves(rhs, y, u, f, sc)
    return sc, OperatingPoint(t, state, float(u), float(f), valves, how, y,
                              sc.circuit.command[0])


def linearize(scenario: str | Scenario | dict, at: Any = None, *, controller: Any = None,
              overrides: dict | list | None = None):
    """Linear model of the plant at an operating point.

    The state matrix and the input matrix are central differences of the C
    core's right-hand side of the scenario's circuit (relative step 1e-6 of
    each state's magnitude plus its nominal scale) over the dynamic states
    that evolve: for ``eha-paper`` ``x, v, p1, p2``, plus ``omega`` with
    first-order servo dynamics, plus ``servo_omega_dot`` with second-order
    dynamics (an ideal servo's speed states are constant and left out).

    Parameters
    ----------
    scenario : str, Path, Scenario or dict
        The scenario (see :func:`ehalab.load_scenario`).
    at : None, float, str or dict, optional
        The operating point, see :func:`operating_point` (default: the
        scenario's initial state).
    controller : str or object, optional
        Controller of the run when ``at`` is a time.
    overrides : dict or list of str, optional
        Dotted-key overrides with units.

    Returns
    -------
    control.StateSpace
        Inputs ``u`` (pump speed command [rad/s]) and ``f_ext`` (external force
        [N], positive opposing extension); outputs ``x`` [m], ``v`` [m/s],
        ``p1``, ``p2`` [Pa gauge]; states as above. Extra attributes:
        ``units`` (name -> SI unit), ``operating_point`` (:class:`OperatingPoint`)
        and ``hydraulic_mode`` (:class:`HydraulicMode`).

    Notes
    -----
    At a saturated command (``|u|`` at ``plant.servo.max_speed``) the model's
    gain from ``u`` is that of the saturated servo, zero. The valve
    regularisation's state at the point is in ``operating_point.valves``: a
    valve ``in transition`` makes the model valid only for pressure changes
    small against its transition band.
    """
    import control

    sc, op = _point(load_scenario(scenario, overrides), at, controller)
    rhs = _RHS(sc)
    a_full, b_full = _jacobian(rhs, op.y, op.u, op.f_ext)
    idx = _active(a_full, b_full)
    a, b = a_full[np.ix_(idx, idx)], b_full[idx]
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError(f"linearisation at {op.how}: the Jacobian is not finite "
                         f"({op.describe()})")
    states = [rhs.model.state_names[i] for i in idx]
    outputs = [o for o in OUTPUTS if o in states]
    c = np.zeros((len(outputs), len(idx)))
    for r, name in enumerate(outputs):
        c[r, states.index(name)] = 1.0
    d = np.zeros((len(outputs), 2))
    sys = control.ss(a, b, c, d, inputs=list(INPUTS), outputs=outputs, states=states,
                     name=f"{sc.name} linearised")
    units = {s_[0]: s_[1] for s_ in rhs.model.states}
    units.update(UNITS)
    units["u"] = sc.circuit.command[0]
    sys.units = {k: units.get(k, "") for k in (*INPUTS, *outputs, *states)}
    sys.operating_point = op
    sys.hydraulic_mode = hydraulic_mode(a[np.ix_(*[[states.index(n) for n in OUTPUTS]] * 2)])
    return sys


def hydraulic_mode(a: Any) -> HydraulicMode:
    """The hydraulic mode of a linear plant model.

    Parameters
    ----------
    a : ndarray or control.StateSpace
        State matrix whose first four states are ``x, v, p1, p2`` (as
        :func:`linearize` returns), or the state-space model itself.

    Returns
    -------
    HydraulicMode
        From the eigenvalues of the piston-and-chambers block (the servo
        states do not feed back from it): the oscillatory pair, or, if the
        block is overdamped, the two slowest non-zero real poles taken as one
        second-order mode (``omega_h = sqrt(p_a p_b)``,
        ``zeta_h = -(p_a + p_b) / (2 omega_h)``).
    """
    a = np.asarray(getattr(a, "A", a), dtype=float)[:4, :4]
    ev = np.linalg.eigvals(a)
    scale = np.max(np.abs(ev)) or 1.0
    osc = [e for e in ev if e.imag > 1e-9 * scale]
    if osc:
        p = min(osc, key=abs)
        pair = (complex(p), complex(p.conjugate()))
    else:
        real = sorted((e for e in ev if abs(e) > 1e-9 * scale), key=abs)
        if len(real) < 2:
            raise ValueError("the piston-and-chambers block has fewer than two non-zero poles")
        pair = (complex(real[0]), complex(real[1]))
    wn = math.sqrt(abs(pair[0] * pair[1]))
    zeta = -(pair[0] + pair[1]).real / (2 * wn)
    return HydraulicMode(wn, zeta, pair)


#: circuits whose hydraulic mode has the hand values below (pump-fed single-rod cylinder)
_SINGLE_ROD_EHA = ("eha-paper", "eha-accumulator")


def hand_frequency(scenario: str | Scenario | dict, op: OperatingPoint) -> tuple[float, str]:
    """Hand value of the hydraulic natural frequency at an operating point
    (docs/linearize.md), constant bulk modulus, no leakage or friction.

    Parameters
    ----------
    scenario : str, Path, Scenario or dict
        Supplies the geometry, the mass and the bulk modulus.
    op : OperatingPoint
        Gives the position and which line a POCV holds at tank.

    Returns
    -------
    tuple of (float, str)
        omega_h [rad/s] and its formula: ``sqrt(beta A_p^2/(m V1))`` with the rod
        line at tank (POCV 2 open), ``sqrt(beta A_r^2/(m V2))`` with the cap line
        at tank (POCV 1 open), ``sqrt(beta/m (A_p^2/V1 + A_r^2/V2))`` with both
        lines sealed.
    """
    sc = load_scenario(scenario)
    if sc.circuit.name not in _SINGLE_ROD_EHA:
        return math.nan, f"no hand value for the {sc.circuit.name} circuit"
    v = sc.values
    x = op.state["x"]
    ap, ar = piston_areas(v)
    v1 = v["plant.cylinder.dead_volume_cap"] + ap * x
    v2 = v["plant.cylinder.dead_volume_rod"] + ar * (v["plant.cylinder.stroke"] - x)
    k = v["plant.fluid.bulk_modulus"] / v["plant.load.mass"]
    opening = {vs.name: vs.opening for vs in op.valves}
    opening = {"pocv1": opening.get("pocv1", 0.0), "pocv2": opening.get("pocv2", 0.0)}
    cap, rod = ap ** 2 / v1, ar ** 2 / v2
    if opening["pocv2"] > 0.5 >= opening["pocv1"]:
        return math.sqrt(k * cap), "sqrt(beta A_p^2/(m V1)), rod line at tank"
    if opening["pocv1"] > 0.5 >= opening["pocv2"]:
        return math.sqrt(k * rod), "sqrt(beta A_r^2/(m V2)), cap line at tank"
    return math.sqrt(k * (cap + rod)), "sqrt(beta/m (A_p^2/V1 + A_r^2/V2)), both lines sealed"


def bode_figure(sys: Any, outputs: tuple[str, ...] = ("x", "p1")):
    """Bode diagram of the linear model from the pump speed command.

    Parameters
    ----------
    sys : control.StateSpace
        A model from :func:`linearize`.
    outputs : tuple of str
        Outputs to plot, one column each.

    Returns
    -------
    matplotlib.figure.Figure
        Magnitude (in the output's unit per rad/s, logarithmic) and phase [deg]
        over frequency [Hz], the hydraulic natural frequency marked.
    """
    from ..sim.runplot import new_figure

    wh = sys.hydraulic_mode.natural_frequency
    w = np.logspace(math.log10(wh) - 3, math.log10(wh) + 2, 800)
    fig = new_figure((5 * len(outputs), 5.5))
    axes = fig.subplots(2, len(outputs), squeeze=False, sharex=True)
    for j, name in enumerate(outputs):
        h = np.asarray(sys[sys.output_labels.index(name), 0](1j * w)).reshape(-1)
        mag, ax_m, ax_p = np.abs(h), axes[0, j], axes[1, j]
        ax_m.loglog(w / (2 * math.pi), mag)
        ax_p.semilogx(w / (2 * math.pi), np.degrees(np.unwrap(np.angle(h))))
        for ax in (ax_m, ax_p):
            ax.axvline(wh / (2 * math.pi), color="0.6", ls="--", lw=0.8)
            ax.grid(True, which="both", alpha=0.3)
        ax_m.set_title(f"{name} / u")
        ax_m.set_ylabel(f"|{name} / u| [{sys.units[name]} per rad/s]")
        ax_p.set_ylabel("phase [deg]")
        ax_p.set_xlabel("frequency [Hz]")
    fig.suptitle(f"{sys.name}: {sys.operating_point.how}\n{sys.hydraulic_mode.describe()}",
                 fontsize=9)
    return fig


def _cmd_linearize(a) -> int:
    if a.bode:  # before the work: an unwritable --bode must not cost a linearisation
        from ..sim.runplot import check_figure_path

        check_figure_path(a.bode)
    from ..sim.controllers import check_controller_keys

    check_controller_keys(a.set, a.controller, load_scenario(a.scenario))
    sys = linearize(a.scenario, a.at, controller=a.controller, overrides=a.set)
    op = sys.operating_point
    print(op.describe())
    print(sys.hydraulic_mode.describe())
    sc = load_scenario(a.scenario, a.set)
    if op.how.startswith("static equilibrium"):
        sc = sc.with_overrides({"plant.initial.position": op.state["x"]})
    wh, formula = hand_frequency(sc, op)
    print(f"  hand value {formula}: {wh:.5g} rad/s" if math.isfinite(wh) else f"  ({formula})")
    print("poles [1/s]: " + ", ".join(f"{p:.5g}" for p in sys.poles()))
    if a.matrices:
        np.set_printoptions(precision=5, linewidth=110)
        print(sys)
    if a.bode:
        from ..sim.runplot import check_figure_path, save_figure

        check_figure_path(a.bode)
        save_figure(bode_figure(sys), a.bode)
        print(f"wrote {a.bode}")
    return 0


def add_cli(sub) -> None:
    """Register ``ehalab linearize``."""
    p = sub.add_parser("linearize", help="linear plant model at an operating point: hydraulic "
                       "natural frequency and damping, poles, Bode plot")
    p.add_argument("scenario", help="bundled scenario name or TOML path")
    p.add_argument("--at", default=None, metavar="t=TIME|x=POSITION",
                   help="operating point: a time of the closed-loop run (t=2s) or a static "
                   "equilibrium at a position (x=30mm); default: the initial state")
    p.add_argument("--controller", "-c", default=None,
                   help="controller of the run for --at t=... (default: the scenario's)")
    p.add_argument("--set", "-s", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, units accepted")
    p.add_argument("--bode", metavar="FILE", help="write a Bode plot (.png, .pdf or .svg)")
    p.add_argument("--matrices", action="store_true", help="print the A, B, C, D matrices")
    p.set_defaults(func=_cmd_linearize)
