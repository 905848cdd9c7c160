"""Closed-loop frequency domain of a built-in controller on the plant.

The plant's linear model comes from :func:`ehalab.linearize.linearize` (the
Jacobian of the C right-hand side, one implementation shared with ``ehalab
linearize``); it is discretised with a zero-order hold at the sample time.
The controller is linearised the same way, numerically, from its C step
function: the Jacobian of ``eha_ctrl_step`` with respect to its internal state
and to the measured signals (x, v, a, p1, p2) at the operating point, after
the controller has settled there. The loop is broken at the plant input:

    L(z) = -K(z) P(z),   S(z) = 1 / (1 + L(z))

and :func:`control.stability_margins` gives the gain and phase margins.

>>> from ehalab import margins
>>> m = margins.loop("vffpi", "case3-sine")      # doctest: +SKIP
>>> m.gain_margin_db, m.phase_margin_deg, m.sensitivity_peak   # doctest: +SKIP
"""

from __future__ import annotations

import ctypes as C
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["Loop", "loop", "controller_ss", "table", "bode_figure", "OPERATING_SCENARIO",
           "OperatingPoint", "OPERATING_POINTS", "QUICK_POINTS", "least_margins"]

#: whose plant and gains the bench linearises (case 3: the paper circuit, 100 kg, 10 ms), at
#: each of :data:`OPERATING_POINTS`
OPERATING_SCENARIO = "case3-sine"
#: measured signals a controller reads, in the order of the controller model's inputs
SIGNALS = ("x", "v", "a", "p1", "p2")
_ST_OFFSET = 16 + 8 * 48   # eha_ctrl: type, initialised (int), dt, p[48], then st[...]


def _n_states() -> int:
    """Length of ``eha_ctrl.st`` (``EHA_CTRL_MAXSTATE``: 96 + the MPC's QP data, 2 096),
    from the C core's offset of the ``out`` member that follows it. Every slot is
    linearised: the MPC keeps its warm-start plan and its velocity observer after the
    QP data (``ST_U``, ``ST_ESO`` in core/src/eha_ctrl_mpc.c), far beyond index 96."""
    from ..model import core as _core

    return (int(_core.lib.eha_ctrl_out_offset()) - _ST_OFFSET) // 8


@dataclass
class Loop:
    """The linearised loop of one controller.

    Attributes
    ----------
    controller : str
        Built-in controller name.
    plant, controller_model, loop : control.StateSpace
        Discrete plant P (input u, outputs x, v, a, p1, p2), controller K
        (inputs x, v, a, p1, p2, output u) and L = -K P.
    gain_margin_db, phase_margin_deg : float
        Margins of L (inf where the phase never crosses -180 deg).
    crossover_rad_s : float
        Gain-crossover frequency [rad/s].
    sensitivity_peak : float
        max ``|S(e^{j w dt})|`` up to the Nyquist frequency.
    stable : bool
        Closed-loop poles inside the unit circle.
    """

    controller: str
    plant: Any
    controller_model: Any
    loop: Any
    gain_margin_db: float
    phase_margin_deg: float
    crossover_rad_s: float
    sensitivity_peak: float
    stable: bool


def _plant(scenario, dt: float):
    import control

    from .linearize import linearize

    p = linearize(scenario)
    a, b = np.asarray(p.A), np.asarray(p.B)[:, :1]
    c, d = np.asarray(p.C), np.asarray(p.D)[:, :1]
    names = list(p.output_labels)
    iv = names.index("v")
    # acceleration = the v row of the state equation (v' = A_v x + B_v u)
    vrow = list(p.state_labels).index("v") if "v" in p.state_labels else 1
    rows = [c[names.index(s)] if s != "a" else a[vrow] for s in SIGNALS]
    dd = [d[names.index(s)] if s != "a" else b[vrow] for s in SIGNALS]
    del iv
    sys_c = control.ss(a, b, np.vstack(rows), np.vstack(dd))
    return control.c2d(sys_c, dt, method="zoh"), p


#: settings a controller is linearised with, over the scenario's (``params`` still win):
#: the MPC's QP solved to convergence. FISTA's stop at ``tol`` (1e-3 rad/s) makes the
#: command a non-differentiable function of the measurements at the scale of the central
#: differences (the iteration count changes with them), so the Jacobian of the running
#: controller is not its small-signal model; the converged QP is the law it approximates,
#: to within ``tol`` (docs/bench.md, "The margins")
EXACT_LAW: dict[str, dict[str, float]] = {"mpc": {"tol": 0.0, "max_iter": 10000.0}}


def controller_ss(name: str, scenario, op, dt: float, params: dict | None = None,
                  settle: int = 400):
    """Numerical linear model of a built-in controller at an operating point.

    Every slot of the controller's state (``eha_ctrl.st``, :func:`_n_states`) is a
    candidate; a joint random perturbation finds the slots that a step only carries
    (constants: gains, the QP data, unused memory), and the Jacobian is taken by central
    differences over the others.

    Parameters
    ----------
    name : str
        Built-in controller.
    scenario : Scenario
        Gains from its ``controller.<name>.*`` keys.
    op : OperatingPoint
        From the plant's linearisation (``.y`` the state, reference = x).
    dt : float
        Sample time [s].
    params : dict, optional
        Gain overrides (SI, by key), over :data:`EXACT_LAW`.
    settle : int
        Samples at the operating point before the Jacobian is taken.

    Returns
    -------
    control.StateSpace
        Discrete, inputs x, v, a, p1, p2, output u; states = the controller
        states that move.
    """
    import control

    from ..sim.controllers import Builtin

    ctrl = Builtin(name, scenario, {**EXACT_LAW.get(name, {}), **(params or {})}, dt)
    ctrl.reset()
    y = np.asarray(op.y, dtype=float)
    meas = np.array([float(y[0]), float(y[1]), 0.0, float(y[2]), float(y[3])])
    ev = _Evaluator(ctrl, meas)
    for _ in range(settle):
        ev.step(meas)
    ev.freeze()
    A, Cm, B, D = ev.jacobian()
    const = (np.abs(A - np.eye(A.shape[0])).max(axis=1, initial=0.0) <= 1e-9) & \
        (np.abs(B).max(axis=1, initial=0.0) <= 1e-12)
    off = np.abs(A - np.diag(np.diag(A))).max(axis=0, initial=0.0)
    keep = [j for j in range(A.shape[0]) if not const[j] and (abs(Cm[0, j]) > 0 or off[j] > 1e-12)]
    if not keep:
        return control.ss([], [], [], D, dt)
    return control.ss(A[np.ix_(keep, keep)], B[keep], Cm[:, keep], D, dt)


class _Evaluator:
    """One controller step from a frozen state, with state and measurement deviations."""

    def __init__(self, ctrl, meas: np.ndarray):
        self.ctrl, self.meas = ctrl, meas
        self.buf = ctrl.buffer
        self.st = np.frombuffer(self.buf, dtype=np.float64, count=_n_states(),
                                offset=_ST_OFFSET)

    def step(self, ym) -> float:
        m = self.ctrl._m
        m.t, m.x, m.v, m.a, m.p1, m.p2, m.omega = 0.0, ym[0], ym[1], ym[2], ym[3], ym[4], 0.0
        m.r[0], m.r[1], m.r[2], m.r[3] = self.meas[0], 0.0, 0.0, 0.0
        m.cmd = 0.0
        return self.ctrl.step_raw(m)

    def freeze(self) -> None:
        self.base = bytes(self.buf)
        self.s0 = self.st.copy()

    def restore(self) -> None:
        C.memmove(self.buf, self.base, len(self.base))

    def __call__(self, ds=None, dy=None) -> tuple[np.ndarray, float]:
        """The next state and the command after adding ``ds`` to the state, ``dy`` to the
        measurements (None: none)."""
        self.restore()
        if ds is not None:
            self.st += ds
        u = self.step(self.meas if dy is None else self.meas + dy)
        return self.st.copy(), u

    def moving(self) -> np.ndarray:
        """Indices of the slots a step does more with than carry: a joint random
        perturbation of every slot and measurement (both signs) that a slot's next value
        is not, bit for bit, its own perturbed value."""
        rng = np.random.default_rng(0)
        hs = 1e-6 * (np.abs(self.s0) + 1e-2) * rng.uniform(0.5, 1.5, self.s0.size)
        hy = 1e-6 * (np.abs(self.meas) + np.array([1e-2] * 3 + [1e3] * 2))
        fixed = np.ones(self.s0.size, dtype=bool)
        for sg in (1.0, -1.0):
            sp, _ = self(sg * hs, sg * hy * rng.uniform(0.5, 1.5, hy.size))
            fixed &= sp == self.s0 + sg * hs
        return np.flatnonzero(~fixed)

    def jacobian(self) -> tuple[np.ndarray, ...]:
        """A, C over the moving slots (the others as constants), B, D over the signals."""
        idx = self.moving()
        n = idx.size
        A, Cm = np.zeros((n, n)), np.zeros((1, n))
        for k, j in enumerate(idx):
            h = 1e-6 * (abs(self.s0[j]) + 1e-2)
            d = np.zeros(self.s0.size)
            d[j] = h
            sp, up = self(d)
            sm, um = self(-d)
            A[:, k] = (sp[idx] - sm[idx]) / (2 * h)
            Cm[0, k] = (up - um) / (2 * h)
        B, D = np.zeros((n, len(SIGNALS))), np.zeros((1, len(SIGNALS)))
        for i in range(len(SIGNALS)):
            h = 1e-6 * (abs(self.meas[i]) + (1e-2 if i < 3 else 1e3))
            d = np.zeros(len(SIGNALS))
            d[i] = h
            sp, up = self(dy=d)
            sm, um = self(dy=-d)
            B[:, i] = (sp[idx] - sm[idx]) / (2 * h)
            D[0, i] = (up - um) / (2 * h)
        self.restore()
        return A, Cm, B, D


def loop(name: str, scenario=OPERATING_SCENARIO, params: dict | None = None,
         overrides: dict | None = None) -> Loop:
    """Linearise plant and controller at the scenario's initial state.

    Parameters
    ----------
    name : str
        Built-in controller.
    scenario : str or Scenario
        The operating point (:func:`ehalab.linearize.linearize` with ``at=None``)
        and the controller's gains.
    params : dict, optional
        Gain overrides by key (SI).
    overrides : dict, optional
        Scenario overrides.
    """
    import control

    from ..model.scenario import load_scenario

    sc = load_scenario(scenario, overrides)
    dt = sc["sim.sample_time"]
    pd, pc = _plant(sc, dt)
    K = controller_ss(name, sc, pc.operating_point, dt, params)
    L = -(K * pd)
    gm_db, pm, wgc, ms = grid_margins(L, dt)
    cl = control.feedback(pd, K, sign=1)
    # |z| <= 1 + 1e-9: the frozen Fourier basis makes equal regressors (B_0 = B_1 at t = 0),
    # whose difference is a mode at exactly z = 1 that neither u nor y sees
    stable = bool(np.all(np.abs(control.poles(cl)) < 1.0 + 1e-9))
    return Loop(name, pd, K, L, gm_db, pm, wgc, ms, stable)


def grid_margins(L, dt: float, n: int = 20000) -> tuple[float, float, float, float]:
    """Gain margin [dB], phase margin [deg], gain crossover [rad/s] and sensitivity peak of a
    discrete SISO loop, from its frequency response on a dense grid up to Nyquist.

    The gain margin is the smallest -20 log10 |L| where the phase crosses -180 deg with
    |L| < 1 (the factor by which the loop gain may grow; inf if there is none), the phase
    margin the smallest 180 + angle(L), in (-180, 180], over every gain crossover (inf if |L|
    never crosses 1), both refined by linear interpolation. With several crossovers (the
    hydraulic resonance), a negative phase margin at one of them need not mean instability:
    the closed-loop poles decide (:attr:`Loop.stable`).
    """
    w = np.logspace(-3, math.log10(math.pi / dt), n)
    lw = control_response(L, w)
    mag, im, re = np.abs(lw), lw.imag, lw.real
    gms, pms, wcs = [], [], []
    for k in range(n - 1):
        if (im[k] == 0 or im[k] * im[k + 1] < 0) and (re[k] + re[k + 1]) < 0:
            f = im[k] / (im[k] - im[k + 1]) if im[k] != im[k + 1] else 0.0
            m = mag[k] + f * (mag[k + 1] - mag[k])
            if m < 1.0:  # the upper gain margin (a type-2 loop also crosses with |L| >> 1)
                gms.append(-20 * math.log10(m) if m > 0 else math.inf)
        if (mag[k] - 1) * (mag[k + 1] - 1) < 0:
            f = (1 - mag[k]) / (mag[k + 1] - mag[k])
            z = lw[k] + f * (lw[k + 1] - lw[k])
            pms.append(180.0 + math.degrees(math.atan2(z.imag, z.real)) % 360.0 - 360.0
                       if math.degrees(math.atan2(z.imag, z.real)) > 0 else
                       180.0 + math.degrees(math.atan2(z.imag, z.real)))
            wcs.append(w[k] + f * (w[k + 1] - w[k]))
    gm = min(gms) if gms else math.inf
    if pms:
        i = int(np.argmin(pms))
        pm, wc = pms[i], wcs[i]
    else:
        pm, wc = math.inf, math.nan
    ms = float(np.max(np.abs(1.0 / (1.0 + lw))))
    return gm, pm, wc, ms


@dataclass(frozen=True)
class OperatingPoint:
    """Where the loop is linearised: a piston position and a constant external load.

    Attributes
    ----------
    name : str
        Its label in the tables.
    position : float
        Piston position [m] (the stroke is 100 mm on the paper circuit).
    load : float
        External force [N], positive opposing extension (eq. 1).
    """

    name: str
    position: float
    load: float

    def overrides(self) -> dict:
        """Scenario overrides that put the plant's initial state here (at rest, in
        static equilibrium)."""
        return {"plant.initial.position": self.position, "load.kind": "const",
                "load.offset": self.load}


#: the operating range: mid-stroke under +load and -load (the pressurised chamber and the
#: POCV roles switch: the cap side holds +F, the rod side -F), the load reversal (F = 0),
#: and near both end stops (5 mm and 95 mm of the 100 mm stroke) under either load
OPERATING_POINTS: list[OperatingPoint] = [
    OperatingPoint("mid-stroke, +1 kN", 0.050, 1000.0),
    OperatingPoint("mid-stroke, -1 kN", 0.050, -1000.0),
    OperatingPoint("load reversal, 0 N", 0.050, 0.0),
    OperatingPoint("cap end 5 mm, +1 kN", 0.005, 1000.0),
    OperatingPoint("cap end 5 mm, -1 kN", 0.005, -1000.0),
    OperatingPoint("rod end 95 mm, +1 kN", 0.095, 1000.0),
    OperatingPoint("rod end 95 mm, -1 kN", 0.095, -1000.0),
]
#: the quick set's points (tests): +load and the reversal
QUICK_POINTS = OPERATING_POINTS[:1] + OPERATING_POINTS[2:3]
UNSTABLE_NOTE = ("linearised closed loop unstable: the nonlinear loop lives in a limit cycle "
                 "(see TV(u) in the league)")


def _point_row(e, gains: dict, pt: OperatingPoint) -> tuple[dict, Loop | None]:
    row = {"controller": e.name, "point": pt.name}
    try:
        lp = loop(e.builtin, OPERATING_SCENARIO, gains, pt.overrides())
    except Exception as exc:  # noqa: BLE001 - reported in the table, not fatal
        return {**row, "error": f"{type(exc).__name__}: {exc}"}, None
    if not lp.stable:
        return {**row, "gain_margin_db": None, "phase_margin_deg": None,
                "crossover_rad_s": None, "sensitivity_peak": None, "stable": False,
                "note": UNSTABLE_NOTE}, lp
    note = ("adaptation states included (basis frozen at t = 0)" if e.builtin in
            ("asmc", "afsmc", "arc") else "")
    return {**row, "gain_margin_db": _fin(lp.gain_margin_db),
            "phase_margin_deg": _fin(lp.phase_margin_deg),
            "crossover_rad_s": _fin(lp.crossover_rad_s),
            "sensitivity_peak": _fin(lp.sensitivity_peak), "stable": True, "note": note}, lp


def least_margins(rows: list[dict]) -> dict:
    """An entry's least margins over its operating points.

    Parameters
    ----------
    rows : list of dict
        Its :func:`table` rows, one per operating point.

    Returns
    -------
    dict
        ``least_gain_margin_db``, ``least_phase_margin_deg`` (the smallest over the
        points; None where none is finite), ``max_sensitivity`` (the largest Ms) and
        ``margin_point``: the point with the largest Ms, or the first whose linearised
        loop is unstable (then the margins are None and ``stable`` False).
    """
    out = {"controller": rows[0]["controller"] if rows else None, "least_gain_margin_db": None,
           "least_phase_margin_deg": None, "max_sensitivity": None, "margin_point": None,
           "stable": True}
    bad = [r for r in rows if r.get("error") or r.get("stable") is False]
    if bad:
        return {**out, "stable": False, "margin_point": bad[0]["point"],
                "note": bad[0].get("error") or bad[0].get("note")}
    for key, name in (("gain_margin_db", "least_gain_margin_db"),
                      ("phase_margin_deg", "least_phase_margin_deg")):
        xs = [r[key] for r in rows if r.get(key) is not None]
        out[name] = min(xs) if xs else None
    ms = [(r["sensitivity_peak"], r["point"]) for r in rows if r.get("sensitivity_peak")]
    if ms:
        out["max_sensitivity"], out["margin_point"] = max(ms)
    return out


def table(entries, quick: bool = False, sensing=None,
          points: list[OperatingPoint] | None = None) -> dict:
    """Margins of bench entries over the operating range of :data:`OPERATING_SCENARIO`.

    Parameters
    ----------
    entries : sequence of Entry
        Bench entries (``ehalab.bench.entries.Entry``).
    quick : bool
        Only :data:`QUICK_POINTS`.
    sensing : callable, optional
        ``sensing(entry)`` -> the entry's sensing overrides (its observer switch,
        ``controller.<builtin>.*`` keys, is linearised with it) or None.
    points : list of OperatingPoint, optional
        Default :data:`OPERATING_POINTS`.

    Returns
    -------
    dict
        ``rows`` (one per entry and point), ``least`` (:func:`least_margins` per
        entry), ``bode`` (at the first point), ``points``, ``text``, ``scenario``.
    """
    try:
        from . import linearize as _lin  # noqa: F401
    except ImportError:
        return {"rows": [], "least": [], "error": "Frequency domain: needs ehalab.linearize "
                "(the shared plant linearisation), not present in this build."}
    pts = points or (QUICK_POINTS if quick else OPERATING_POINTS)
    rows, least, bode = [], [], {}
    for e in entries:
        gains = {k.rsplit(".", 1)[1]: v for k, v in e.gains.items()}
        obs = (sensing(e) if sensing else None) or {}
        gains.update({k.rsplit(".", 1)[1]: v for k, v in obs.items()
                      if k.startswith(f"controller.{e.builtin}.")})
        if e.builtin in ("asmc", "smc") and gains.get("psi", None) in (None, 0.0) \
                and e.paper:
            why = "sign law (psi = 0): not linearisable"
            rows += [{"controller": e.name, "point": p.name, "error": why} for p in pts]
            least.append({"controller": e.name, "stable": None, "note": why,
                          "least_gain_margin_db": None, "least_phase_margin_deg": None,
                          "max_sensitivity": None, "margin_point": None})
            continue
        mine = []
        for i, pt in enumerate(pts):
            r, lp = _point_row(e, gains, pt)
            mine.append(r)
            if i == 0 and lp is not None:
                w = np.logspace(-1, math.log10(math.pi / lp.plant.dt), 300)
                resp = control_response(lp.loop, w)
                bode[e.name] = {"w": w.tolist(), "mag": np.abs(resp).tolist(),
                                "phase": np.degrees(np.unwrap(np.angle(resp))).tolist()}
        rows += mine
        least.append(least_margins(mine))
    text = (f"Loop broken at the pump-speed command, L = -K P, on {OPERATING_SCENARIO}'s plant "
            "(eha-paper) at rest at each operating point (position, constant load; static "
            "equilibrium), 10 ms ZOH; P from ehalab.linearize (the C right-hand side), K from "
            "the C controller's step function with the headline sensing's observer switch "
            "(every state slot that moves; the MPC with its QP converged, tol 0), both by "
            "central differences. Gain margin: the upper one, in dB ('–': the phase "
            "never crosses -180 deg with |L| < 1); phase margin: the worst over every gain "
            "crossover (a negative one at the hydraulic resonance need not mean instability: "
            "the closed-loop poles decide); Ms = max |1/(1 + L)| up to the Nyquist frequency, "
            "the robustness number to compare. The least margin of an entry: the smallest GM "
            "and PM and the largest Ms over the points, and the point that gave that Ms.")
    return {"rows": rows, "least": least, "bode": bode, "text": text,
            "scenario": OPERATING_SCENARIO, "points": [p.name for p in pts],
            "bode_point": pts[0].name}


def control_response(sys, w):
    """Complex frequency response of a SISO system on `w` [rad/s].

    A discrete state-space system is evaluated directly, ``C (zI - A)^-1 B + D`` at
    ``z = exp(j w dt)`` by one batched solve over the grid (python-control's
    ``frequency_response`` loops over the points in Python: 1.7 s for the 20 000
    of :func:`grid_margins`); any other system goes through python-control.
    """
    import control

    w = np.asarray(w, dtype=float)
    if isinstance(sys, control.StateSpace) and sys.isdtime(strict=True) \
            and sys.ninputs == 1 and sys.noutputs == 1:
        a, b, c, d = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
        if a.size == 0:
            return np.full(w.shape, complex(d[0, 0]))
        z = np.exp(1j * w * sys.dt)
        m = z[:, None, None] * np.eye(a.shape[0]) - a
        x = np.linalg.solve(m, np.broadcast_to(b.astype(complex), (w.size, *b.shape)))
        return (c @ x)[:, 0, 0] + d[0, 0]
    return np.squeeze(control.frequency_response(sys, w).complex)


def _fin(x: float) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None


def bode_figure(m: dict, path: str | Path) -> Path | None:
    """Bode plot of every loop of a :func:`table` result (PNG, atomic)."""
    if not m.get("bode"):
        return None
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for name, b in m["bode"].items():
        a1.semilogx(b["w"], 20 * np.log10(np.maximum(b["mag"], 1e-12)), label=name)
        a2.semilogx(b["w"], b["phase"], label=name)
    a1.axhline(0, color="k", lw=0.7)
    a2.axhline(-180, color="k", lw=0.7)
    a1.set_ylabel("|L| [dB]")
    a2.set_ylabel("phase of L [deg]")
    a2.set_xlabel("frequency [rad/s]")
    a1.set_title(f"loop gain L = -K P on {m.get('scenario')}'s plant, "
                 f"{m.get('bode_point', 'initial state')}")
    a1.grid(True, which="both", alpha=0.3)
    a2.grid(True, which="both", alpha=0.3)
    a1.legend(fontsize=8, ncol=3)
    fig.tight_layout()
    from ..sim.runplot import savefig

    return savefig(fig, path)
