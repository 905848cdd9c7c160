"""The paper's section 4 as data: its cases and its quantitative claims.

This module is the single source of truth for what "reproducing the paper"
means. :data:`CASES` names the bundled scenarios of the paper's four cases and
the paper's figures each one stands for; :data:`CLAIMS` lists every
quantitative statement of section 4 with

* the text quoted from the paper and the paper's value,
* how ehalab measures the same thing (a function over the runs),
* the criterion, with the paper's tolerance where it gives one,
* whether ehalab reproduces it (``reproduced``) and, where it does not or
  where the text must be read in a particular way, the reason (``note``).

``ehalab reproduce`` (:mod:`ehalab.paper.reproduce`) evaluates the claims for its
report, ``docs/paper-reproduction.md`` tabulates them and
``tests/test_reproduction.py`` asserts that every claim still comes out as
``reproduced`` says. The paper: Tho, Phuong and Danh, *Development of an
Adaptive Fuzzy Sliding Mode Controller of an Electrohydraulic Actuator Based
on a Virtual Prototyping*, section 4.2.

Runs are passed as a mapping ``{(scenario_name, controller): Result}``
(see :func:`ehalab.paper.reproduce.run_cases`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from ..analysis import metrics
from ..analysis.summary import step_results, step_segments

__all__ = ["Case", "Claim", "Outcome", "Range", "STATUSES", "CASES", "CLAIMS", "evaluate",
           "evaluate_all", "check_ranges", "counts", "headline", "step_segments",
           "step_results", "claims_markdown"]

Runs = Mapping[tuple[str, str], object]

BAR = 1e5
MM = 1e-3


# ---------------------------------------------------------------------------
# Cases
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Case:
    """One of the paper's cases as a bundled scenario.

    Parameters
    ----------
    scenario : str
        Bundled scenario name (its ``compare`` key lists the controllers).
    title : str
        Short title.
    section : str
        The paper's section number.
    figures : tuple of str
        The paper's figures this case reproduces.
    t_steady : float or None
        Start [s] of the "steady state" window for the windowed metrics
        (max ``|e|`` after the transient); None for step cases.
    text : str
        One paragraph for the report: what the paper shows and what we see.
    """

    scenario: str
    title: str
    section: str
    figures: tuple[str, ...]
    t_steady: float | None
    text: str


CASES: dict[str, Case] = {c.scenario: c for c in [
    Case("case1-step-100kg", "Case 1: 40 mm step, 100 kg", "4.2.1", ("6",), None,
         "A 40 mm step (10 -> 50 mm) against a constant 1 kN load. The paper's PID overshoots "
         "strongly and settles slowly; the AFSMC does not overshoot. ehalab agrees "
         "qualitatively: the PID overshoots by about 20 % and needs about 15 s to settle in a "
         "2 % band, the AFSMC follows its prefiltered reference without measurable overshoot. "
         "The paper's 64 mm peak (60 % overshoot) is out of reach of any consistent reading of "
         "the PID gains (see docs/paper-reproduction.md)."),
    Case("case1-step-130kg", "Case 1: 40 mm step, 130 kg", "4.2.1", ("7", "8"), None,
         "The same step with the load mass raised to 130 kg. As in the paper, the PID now "
         "oscillates about the set point (a sustained ~21 Hz oscillation of the lightly damped "
         "hydraulic mode, excited by the derivative action at 10 ms sampling) while the AFSMC "
         "response is almost unchanged; its Fourier estimate of f is shown for figure 8."),
    Case("case2-multistep", "Case 2: multi-step", "4.2.2", ("9", "10"), None,
         "Steps 10 -> 50 -> 30 -> 60 mm, 15 s per level, 1 kN, 100 kg. The AFSMC is accurate "
         "after about 1.7 s on every step; the PID overshoots and needs 15 s or more. The cap "
         "side carries the load: P1 stays at F/A_p = 31.8 bar (paper 31.5 bar) and P2 at tank "
         "pressure."),
    Case("case3-sine", "Case 3: 0.1 Hz sine", "4.2.3", ("11", "12", "13", "14"), 10.0,
         "A 30 mm, 0.1 Hz sine with a 1 kN sine force 90 degrees ahead. The PID cannot follow "
         "(errors of tens of mm); the AFSMC stays within 1 mm after its start-up transient, as "
         "the paper states. The load moves from chamber 1 (extension) to chamber 2 "
         "(retraction); the fuzzy gain r settles after about 2.5 s."),
    Case("case4-afsmc-vs-asmc", "Case 4: AFSMC vs ASMC", "4.2.4",
         ("15", "16", "17", "18", "19"), 10.0,
         "A 20 mm, 0.5 Hz sine with a 1.1 kN sine force. The ASMC's sign law (eta = 1.5 rad/s) "
         "chatters at the sample rate and errs more than twice as much as the AFSMC, which "
         "stays well inside the paper's +-1.5 mm once its Fourier approximator has learnt the "
         "periodic load. Both errors are smaller than the paper's; the fuzzy gain r is held at "
         "its projection bound 0.18 rad/s (paper 0.94, unstated units)."),
]}


# ---------------------------------------------------------------------------
# Helpers over runs
# ---------------------------------------------------------------------------
def _data(runs: Runs, case: str, ctrl: str) -> dict[str, np.ndarray]:
    res = runs[(case, ctrl)]
    return res.data if hasattr(res, "data") else res


def _err(d: Mapping[str, np.ndarray]) -> np.ndarray:
    return d["x_ref"] - d["x"]


def _max_e(runs: Runs, case: str, ctrl: str, t0: float = -math.inf,
           t1: float = math.inf) -> float:
    d = _data(runs, case, ctrl)
    m = (d["t"] >= t0) & (d["t"] < t1)
    return float(np.max(np.abs(_err(d)[m])))


def _steps(runs: Runs, case: str, ctrl: str) -> list[metrics.StepInfo]:
    return step_results(runs[(case, ctrl)])


def _settle(si: metrics.StepInfo, window: float) -> float:
    """Settling time, with 'never settled in the window' read as the window length."""
    return window if math.isnan(si.settling_time) else si.settling_time


def _mean_between(d, key, t0, t1) -> float:
    m = (d["t"] >= t0) & (d["t"] < t1)
    return float(np.mean(d[key][m]))


# --- measures: each returns a dict with at least "value" ---------------------
C1, C1H, C2, C3, C4 = ("case1-step-100kg", "case1-step-130kg", "case2-multistep",
                       "case3-sine", "case4-afsmc-vs-asmc")


def _m_c1_pid_overshoot(runs):
    si = _steps(runs, C1, "pid")[0]
    return {"value": si.overshoot, "peak_mm": si.peak / MM}


def _m_c1_pid_peak(runs):
    sc = runs[(C1, "pid")].scenario
    si = _steps(runs, C1, "pid")[0]
    x0 = sc["reference.offset"]
    return {"value": (si.peak - x0) / MM, "peak_abs_mm": si.peak / MM, "os": si.overshoot}


def _m_c1_afsmc_overshoot(runs):
    return {"value": _steps(runs, C1, "afsmc")[0].overshoot}


def _m_c1_settling_ratio(runs):
    win = runs[(C1, "pid")].scenario["sim.duration"]
    tp = _settle(_steps(runs, C1, "pid")[0], win)
    ta = _settle(_steps(runs, C1, "afsmc")[0], win)
    return {"value": tp / ta, "t_pid": tp, "t_afsmc": ta}


def _m_c1_sse(runs):
    ep = _steps(runs, C1, "pid")[0].steady_state_error
    ea = _steps(runs, C1, "afsmc")[0].steady_state_error
    return {"value": max(abs(ep), abs(ea)) / MM, "pid": ep / MM, "afsmc": ea / MM}


def _osc(runs, case, t0=15.0):
    d = _data(runs, case, "pid")
    m = d["t"] >= t0
    v = d["v"][m] - np.mean(d["v"][m])
    f = np.fft.rfftfreq(v.size, float(d["t"][1] - d["t"][0]))
    return float(np.sqrt(np.mean(v * v))), float(f[np.argmax(np.abs(np.fft.rfft(v)))])


def _m_c1h_pid_osc(runs):
    v130, f130 = _osc(runs, C1H)
    v100, _ = _osc(runs, C1)
    return {"value": v130 / MM, "v100": v100 / MM, "freq": f130, "ratio": v130 / v100}


def _rms_e(runs, case, ctrl, t0):
    d = _data(runs, case, ctrl)
    m = d["t"] >= t0
    return float(np.sqrt(np.mean(_err(d)[m] ** 2)))


def _m_c1h_pid_error(runs):
    e130, e100 = _rms_e(runs, C1H, "pid", 15.0), _rms_e(runs, C1, "pid", 15.0)
    return {"value": e130 / MM, "e100": e100 / MM, "ratio": e130 / e100}


def _m_c1h_afsmc_unchanged(runs):
    x100 = _data(runs, C1, "afsmc")["x"]
    x130 = _data(runs, C1H, "afsmc")["x"]
    si = _steps(runs, C1H, "afsmc")[0]
    return {"value": float(np.max(np.abs(x130 - x100))) / MM, "os": si.overshoot}


def _m_c2_afsmc(runs):
    sis = _steps(runs, C2, "afsmc")
    win = min(te - ts for ts, _, _, te in step_segments(runs[(C2, "afsmc")].scenario))
    return {"value": max(_settle(s, win) for s in sis), "os": max(s.overshoot for s in sis)}


def _m_c2_pid(runs):
    sis = _steps(runs, C2, "pid")
    win = min(te - ts for ts, _, _, te in step_segments(runs[(C2, "pid")].scenario))
    return {"value": min(_settle(s, win) for s in sis), "os": min(s.overshoot for s in sis),
            "unsettled": sum(math.isnan(s.settling_time) for s in sis), "window": win}


def _m_c2_p1(runs):
    res = runs[(C2, "afsmc")]
    d = res.data
    levels = [_mean_between(d, "p1", te - 2.0, te) / BAR
              for _, _, _, te in step_segments(res.scenario)]
    worst = max(levels, key=lambda p: abs(p - 31.5))
    f = res.scenario["load.offset"]
    return {"value": worst, "levels": levels,
            "static": f / (math.pi / 4 * res.scenario["plant.cylinder.piston_diameter"] ** 2)
            / BAR}


def _m_c2_p2(runs):
    d = _data(runs, C2, "afsmc")
    return {"value": float(np.max(np.abs(d["p2"]))) / BAR}


def _m_c2_p1_positive(runs):
    d = _data(runs, C2, "afsmc")
    return {"value": float(np.min(d["p1"])) / BAR}


def _m_c3_pid(runs):
    ep, ea = _max_e(runs, C3, "pid", 10.0), _max_e(runs, C3, "afsmc", 10.0)
    return {"value": ep / MM, "afsmc": ea / MM, "ratio": ep / ea}


def _m_c3_afsmc(runs):
    return {"value": _max_e(runs, C3, "afsmc", 10.0) / MM}


def _m_c3_afsmc_initial(runs):
    return {"value": _max_e(runs, C3, "afsmc", 0.0, 10.0) / MM,
            "after_1s": _max_e(runs, C3, "afsmc", 1.0, 10.0) / MM}


def _m_c3_load_ends(runs):
    d = _data(runs, C3, "afsmc")
    sc = runs[(C3, "afsmc")].scenario
    dev = np.abs(d["x_ref"] - sc["reference.offset"])
    # the sample nearest each extreme of the reference (local maxima of |x_ref - offset|)
    ends = np.zeros(dev.size, dtype=bool)
    ends[1:-1] = (dev[1:-1] >= dev[:-2]) & (dev[1:-1] >= dev[2:]) & \
        (dev[1:-1] >= 0.99 * sc["reference.amplitude"])
    return {"value": float(np.max(np.abs(d["f_ext"][ends]))) / sc["load.amplitude"] * 100.0}


def _phase_split(runs, case):
    d = _data(runs, case, "afsmc")
    m = d["t"] >= d["t"][-1] / 2
    ext = d["dx_ref"] > 0
    f1 = float(np.mean((d["p1"] > d["p2"])[ext & m]))
    f2 = float(np.mean((d["p2"] > d["p1"])[~ext & m]))
    return {"value": min(f1, f2) * 100.0, "ext": f1 * 100.0, "ret": f2 * 100.0}


def _peak_ratio(runs, case, ctrl="afsmc"):
    d = _data(runs, case, ctrl)
    m = d["t"] >= d["t"][-1] / 2
    p1, p2 = float(np.max(d["p1"][m])), float(np.max(d["p2"][m]))
    return {"value": p2 / p1, "p1": p1 / BAR, "p2": p2 / BAR,
            "always": float(np.mean(d["p2"][m] > d["p1"][m])) * 100.0}


def _m_c3_r(runs):
    d = _data(runs, C3, "afsmc")
    r25 = float(np.interp(2.5, d["t"], d["r_hat"]))
    rend = float(d["r_hat"][-1])
    return {"value": rend, "r25": r25, "drift": abs(rend - r25) / rend * 100.0}


def _m_c4_afsmc(runs):
    return {"value": _max_e(runs, C4, "afsmc", 10.0) / MM}


def _m_c4_asmc(runs):
    es, ea = _max_e(runs, C4, "asmc", 10.0), _max_e(runs, C4, "afsmc", 10.0)
    return {"value": es / MM, "ratio": es / ea, "afsmc": ea / MM}


def _tv(runs, case, ctrl, t0):
    d = _data(runs, case, ctrl)
    return metrics.total_variation(d["u"][d["t"] >= t0])


def _m_c4_chatter(runs):
    ts, ta = _tv(runs, C4, "asmc", 10.0), _tv(runs, C4, "afsmc", 10.0)
    return {"value": ts / ta, "asmc": ts, "afsmc": ta}


def _m_c4_hit(runs):
    d = _data(runs, C4, "asmc")
    m = d["t"] >= 10.0
    eta = runs[(C4, "asmc")].scenario["controller.asmc.eta"]
    uh = d["u_hit"][m]
    on = np.isclose(np.abs(uh), eta, rtol=1e-3)
    flips = int(np.sum(np.diff(np.sign(uh)) != 0))
    return {"value": float(np.mean(on)) * 100.0, "flips_per_s": flips / float(np.ptp(d["t"][m]))}


def _m_c4_r(runs):
    d = _data(runs, C4, "afsmc")
    m = d["t"] >= 10.0
    return {"value": float(d["r_hat"][-1]), "tv": float(np.sum(np.abs(np.diff(d["r_hat"])))),
            "rmin": float(np.min(d["r_hat"][m]))}


# ---------------------------------------------------------------------------
# Claims
# ---------------------------------------------------------------------------
#: the four claim statuses, in the order the headline counts them
STATUSES = ("reproduced", "calibrated", "by-construction", "differs")


@dataclass(frozen=True)
class Range:
    """An unstated parameter a claim depends on, and the values it is checked at.

    Parameters
    ----------
    key : str
        Scenario key (``plant.cylinder.viscous_damping``, ``controller.afsmc.r0``).
    low, high : float
        For a ``reproduced`` claim: the ends of the plausible range [SI]. For a
        ``calibrated`` claim: the ends of the measured interval where the claim
        holds.
    plausible : tuple of float, optional
        ``calibrated`` only: the plausible range, wider than (low, high); the
        claim must fail at one of its ends (else it is reproduced and the data
        is out of date).
    """

    key: str
    low: float
    high: float
    plausible: tuple[float, float] | None = None


#: plant parameters the paper does not give, with their plausible ranges
#: (docs/paper-reproduction.md, "Unstated parameters"); the defaults sit inside
DAMPING = Range("plant.cylinder.viscous_damping", 500.0, 2000.0)
LEAKAGE = Range("plant.cylinder.leakage_resistance", 1e13, 1e15)
ETA_V = Range("plant.pump.volumetric_efficiency", 0.90, 0.98)
SERVO = Range("plant.servo.time_constant", 0.0, 0.005)
#: 0 = the fixed-pilot model (opens at plant.pocv.pilot_pressure), 5 = a high area ratio
PILOT = Range("plant.pocv.pilot_ratio", 0.0, 5.0)
PLANT = (DAMPING, LEAKAGE, ETA_V, SERVO, PILOT)
#: AFSMC choices the paper leaves open (docs/controllers.md, section 12)
R0 = Range("controller.afsmc.r0", 0.0, 0.18)
DELTA2 = Range("controller.afsmc.delta_2", 1e4, 2.5e5)
PREFILTER = Range("controller.afsmc.prefilter_tau", 0.2, 0.4)
SINE = PLANT + (R0, DELTA2)
STEP = SINE + (PREFILTER,)


def _cal(ranges: tuple[Range, ...], **held: tuple[float, float]) -> tuple[Range, ...]:
    """`ranges` with the entries named in `held` (by the key's last part) narrowed to
    the measured interval where the claim holds; the plausible range is kept."""
    out = []
    for r in ranges:
        iv = held.pop(r.key.rsplit(".", 1)[1], None)
        out.append(r if iv is None else Range(r.key, iv[0], iv[1], (r.low, r.high)))
    if held:
        raise KeyError(f"no range for {sorted(held)}")
    return tuple(out)



@dataclass(frozen=True)
class Claim:
    """One quantitative claim of the paper's section 4.

    Parameters
    ----------
    id : str
        Stable identifier (used by tests and the docs).
    case : str
        Scenario name of the case (key of :data:`CASES`).
    figure : str
        The paper's figure(s) the claim refers to.
    quote : str
        The paper's words.
    paper : str
        The paper's value or statement, short.
    measure : callable
        ``measure(runs) -> dict`` with at least ``"value"``; other keys are
        named in `ours`.
    ours : str
        Format string over the measure's dict, for ehalab's value.
    criterion : str
        What must hold, in words (the paper's tolerance where it gives one).
    check : callable
        ``check(measured) -> bool`` implementing `criterion`.
    status : str
        One of :data:`STATUSES`: ``reproduced`` (holds at the ends of the
        plausible range of every unstated parameter in `ranges`),
        ``calibrated`` (holds only near a chosen value: `ranges` gives the
        measured interval), ``by-construction`` (true by the scenario's or
        controller's definition), ``differs`` (ehalab does not meet it).
    ranges : tuple of Range
        The unstated parameters the claim depends on (non-empty for
        ``reproduced`` and ``calibrated``).
    note : str
        How the text was read, and the reason where we differ.
    needs : tuple of str
        Further cases the measure reads (besides `case`).
    """

    id: str
    case: str
    figure: str
    quote: str
    paper: str
    measure: Callable[[Runs], dict]
    ours: str
    criterion: str
    check: Callable[[dict], bool]
    status: str = "reproduced"
    ranges: tuple[Range, ...] = PLANT
    note: str = ""
    needs: tuple[str, ...] = ()

    @property
    def cases(self) -> tuple[str, ...]:
        """Every case the measure reads."""
        return (self.case, *[c for c in self.needs if c != self.case])

    @property
    def expected_pass(self) -> bool:
        """Whether the criterion must hold at the defaults."""
        return self.status != "differs"


@dataclass(frozen=True)
class Outcome:
    """A claim evaluated over runs.

    Attributes
    ----------
    claim : Claim
        The claim.
    measured : dict
        What ehalab measured (``value`` and, for ranges, the per-key checks).
    passed : bool
        Whether the criterion holds.
    ranges : tuple of dict
        With :func:`check_ranges`: ``{key, low, high, holds, detail}`` per range entry.
    """

    claim: Claim
    measured: dict = field(default_factory=dict)
    passed: bool = False
    ranges: tuple[dict, ...] = ()

    @property
    def ours(self) -> str:
        """ehalab's value, formatted."""
        return self.claim.ours.format(**self.measured)

    @property
    def status(self) -> str:
        """The documented status (one of :data:`STATUSES`)."""
        return self.claim.status

    @property
    def problems(self) -> list[str]:
        """Why the measurement contradicts the documented status (empty: it agrees)."""
        c, out = self.claim, []
        if self.passed != c.expected_pass:
            out.append(f"criterion {'fails' if c.expected_pass else 'holds'} at the defaults")
        for r in self.ranges:
            if not r["holds"]:
                out.append(f"fails at a range end of {r['key']} ({r['detail']})")
        if c.status == "calibrated" and self.ranges:
            pl = [r for r in self.ranges if "holds_plausible" in r]
            if pl and all(r["holds_plausible"] for r in pl):
                out.append("holds across the whole plausible range: it is reproduced")
        return out

    @property
    def regression(self) -> bool:
        """True when the measurement contradicts the documented status."""
        return bool(self.problems)

    def to_dict(self) -> dict:
        """JSON-ready summary."""
        c = self.claim
        d = {"id": c.id, "case": c.case, "figure": c.figure, "quote": c.quote,
             "paper": c.paper, "ours": self.ours, "criterion": c.criterion,
             "passed": self.passed, "status": c.status, "regression": self.regression,
             "problems": self.problems, "note": c.note,
             "measured": {k: v for k, v in self.measured.items()
                          if isinstance(v, (int, float))}}
        if c.status in ("reproduced", "calibrated"):
            d["range"] = [dict(r) for r in self.ranges]
        return d


CLAIMS: list[Claim] = [
    # --- case 1, 100 kg ------------------------------------------------------
    Claim("c1-pid-overshoot", C1, "6",
          "The PID controller exhibited a peak overshoot of approximately 64 mm",
          "large overshoot", _m_c1_pid_overshoot,
          "{value:.1f} % (peak {peak_mm:.1f} mm)",
          "PID overshoot >= 10 % of the 40 mm step", lambda m: m["value"] >= 10.0,
          note="The PID gains Kp = 0.43, Ki = 0.095, Kd = 0.06 have no stated units; they are "
               "read as e in mm and u in rpm (kp = 0.43 rpm/mm).",
          status="reproduced", ranges=PLANT),
    Claim("c1-pid-peak-64mm", C1, "6",
          "a peak overshoot of approximately 64 mm", "peak 64 mm on a 40 mm step (60 %)",
          _m_c1_pid_peak, "{value:.1f} mm above the start ({os:.1f} %)",
          "peak within 10 % of 64 mm", lambda m: abs(m["value"] - 64.0) <= 6.4,
          status="differs", ranges=(),
          note="Out of reach of a consistent model. With the ideal pump the plant is "
               "x/u = eta D/(2 pi A_p)/s = 1.21 mm/s per rpm; with the PID this gives "
               "zeta = 0.74, omega_n = 0.33 rad/s and 18 % overshoot (from the PI zero), 15 s "
               "settling, as ehalab's full plant shows. 60 % overshoot needs all gains 18x "
               "smaller (zeta = 0.17), and then the peak comes at 36 s and settling takes "
               "250 s, unlike the paper's figure 6."),
    Claim("c1-afsmc-no-overshoot", C1, "6",
          "the AFSMC's response, which was shown to be free of overshoot", "no overshoot",
          _m_c1_afsmc_overshoot, "{value:.2f} %", "AFSMC overshoot <= 2 %",
          lambda m: m["value"] <= 2.0,
          note="The AFSMC tracks the step through a third-order prefilter (tau = 0.3 s); "
               "overshoot is measured against the raw step. "
               "Calibrated: with the prefilter faster than tau = 0.264 s the servo limit clips "
               "the AFSMC's command and it overshoots (8.8 % at 0.2 s).",
          status="calibrated", ranges=_cal(STEP, prefilter_tau=(0.27, 0.4))),
    Claim("c1-settling", C1, "6",
          "the PID controller's settling time was much longer than that of the AFSMC",
          "much longer", _m_c1_settling_ratio,
          "{value:.1f}x ({t_pid:.1f} s vs {t_afsmc:.2f} s)",
          "PID 2 % settling time >= 3x AFSMC's", lambda m: m["value"] >= 3.0,
          status="reproduced", ranges=STEP),
    Claim("c1-steady-error", C1, "6",
          "both controllers attained the desired low steady-state error", "low",
          _m_c1_sse, "PID {pid:+.2f} mm, AFSMC {afsmc:+.2f} mm",
          "|steady-state error| <= 1 mm (2.5 % of the step) for both at 20 s",
          lambda m: m["value"] <= 1.0,
          status="reproduced", ranges=STEP),
    # --- case 1, 130 kg ------------------------------------------------------
    Claim("c1-130kg-pid-oscillates", C1H, "7",
          "showing an oscillation phenomenon along the desired tracking trajectory",
          "PID oscillates at 130 kg", _m_c1h_pid_osc,
          "v RMS {value:.1f} mm/s at {freq:.0f} Hz ({ratio:.0f}x the 100 kg run)",
          "PID velocity RMS for t >= 15 s >= 5 mm/s and >= 10x the 100 kg run's",
          lambda m: m["value"] >= 5.0 and m["ratio"] >= 10.0,
          note="A sustained oscillation of the lightly damped hydraulic mode (zeta ~ 0.03), "
               "excited by the derivative action at 10 ms sampling; at 100 kg the mode is "
               "fast enough to stay stable. "
               "Calibrated, a knife edge: the 130 kg run oscillates while the 100 kg run does not"
               " only for viscous damping 906-1039 N s/m (at 900 both oscillate, above 1047 "
               "neither), leakage resistance above 4.2e13 Pa s/m^3, eta_v above 0.914 and a servo"
               " lag below 2.8 ms. The mechanism (the unfiltered sampled derivative destabilising"
               " the hydraulic mode, the swing capped by the relief valve) is robust; that 130 kg"
               " and not 100 kg sits on the wrong side of it is not.",
          needs=(C1,),
          status="calibrated",
          ranges=_cal(PLANT,
                     viscous_damping=(910.0, 1035.0),
                     leakage_resistance=(4.3e13, 1e15),
                     volumetric_efficiency=(0.915, 0.98),
                     time_constant=(0.0, 0.0027))),
    Claim("c1-130kg-pid-error", C1H, "7",
          "Increasing the load to 130 kg resulted in increased steady-state error for the "
          "PID controller", "larger error", _m_c1h_pid_error,
          "RMS {value:.2f} mm vs {e100:.2f} mm at 100 kg",
          "PID RMS error for t >= 15 s larger at 130 kg than at 100 kg",
          lambda m: m["ratio"] > 1.0,
          note="The increase comes from the oscillation; the mean error hardly changes. "
               "Calibrated: follows the oscillation (damping 648-1070 N s/m, leakage resistance "
               "above 2.9e13, servo lag below 3.6 ms).",
          needs=(C1,),
          status="calibrated",
          ranges=_cal(PLANT,
                     viscous_damping=(650.0, 1065.0),
                     leakage_resistance=(3e13, 1e15),
                     time_constant=(0.0, 0.0035))),
    Claim("c1-130kg-afsmc-unchanged", C1H, "7, 8",
          "the overall response of the proposed control remained almost unchanged",
          "almost unchanged", _m_c1h_afsmc_unchanged,
          "max |x(130 kg) - x(100 kg)| = {value:.3f} mm, overshoot {os:.2f} %",
          "AFSMC position differs by <= 1 mm from the 100 kg run; overshoot <= 2 %",
          lambda m: m["value"] <= 1.0 and m["os"] <= 2.0,
          needs=(C1,),
          note="Calibrated: holds for a servo lag below 5.0 ms and a prefilter slower than 0.264 "
               "s.",
          status="calibrated",
          ranges=_cal(STEP,
                     time_constant=(0.0, 0.0048),
                     prefilter_tau=(0.27, 0.4))),
    # --- case 2 --------------------------------------------------------------
    Claim("c2-afsmc-2s", C2, "9",
          "after approximately 2 s, the proposed AFSMC controller was able to provide a highly "
          "accurate position response without substantial overshooting", "about 2 s",
          _m_c2_afsmc, "2 % settling <= {value:.2f} s, overshoot <= {os:.2f} %",
          "AFSMC 2 % settling <= 2.5 s and overshoot <= 2 % on every step",
          lambda m: m["value"] <= 2.5 and m["os"] <= 2.0,
          note="Calibrated: the settling time is the prefilter's (tau = 0.266 ... 0.332 s gives 2"
               " % settling under 2.5 s without overshoot) and needs a servo lag below 3.2 ms (at"
               " 5 ms a step does not settle in 15 s).",
          status="calibrated",
          ranges=_cal(STEP,
                     time_constant=(0.0, 0.0031),
                     prefilter_tau=(0.27, 0.33))),
    Claim("c2-pid-10s", C2, "9",
          "the PID controller's tracking response only reached its steady state after 10 s and "
          "undergoes peak overshooting", "steady after 10 s, overshoot", _m_c2_pid,
          "2 % settling >= {value:.1f} s ({unsettled} of 3 steps not settled within "
          "{window:.0f} s), overshoot >= {os:.1f} %",
          "PID 2 % settling within 10 s +- 25 % (7.5 ... 12.5 s) and overshoot >= 10 % on "
          "every step",
          lambda m: 7.5 <= m["value"] <= 12.5 and m["os"] >= 10.0, status="differs", ranges=(),
          note="Ours settles later than the paper's: about 15 s, the same as in case 1, and two "
               "of the three steps not within their 15 s. The paper's PID units are unstated; "
               "the reading that matches its 10 s does not match its case-1 figure."),
    Claim("c2-p1-31.5bar", C2, "10",
          "the pressure P_1 at port 1 ... remaining at 31.5 bar at steady-state", "31.5 bar",
          _m_c2_p1, "{value:.2f} bar (F/A_p = {static:.2f} bar)",
          "steady P1 (last 2 s of each level) within 3 % of 31.5 bar",
          lambda m: all(abs(p - 31.5) <= 0.03 * 31.5 for p in m["levels"]),
          note="Statics fix it: 1 kN on the 20 mm piston is 31.83 bar; the paper's 31.5 bar is "
               "1 % lower.",
          status="reproduced", ranges=STEP),
    Claim("c2-p2-zero", C2, "10", "the pressure, P_2, at the cylinder's port 2 was nearly zero",
          "nearly zero", _m_c2_p2, "max |P2| = {value:.3f} bar",
          "|P2| <= 1 bar (gauge) over the whole run", lambda m: m["value"] <= 1.0,
          status="reproduced", ranges=STEP),
    Claim("c2-p1-positive", C2, "10", "the pressure P_1 at port 1 was always greater than zero",
          "P1 > 0", _m_c2_p1_positive, "min P1 = {value:.2f} bar", "P1 > 0 over the whole run",
          lambda m: m["value"] > 0.0,
          status="reproduced", ranges=STEP),
    # --- case 3 --------------------------------------------------------------
    Claim("c3-load-zero-at-ends", C3, "11",
          "at the two ends of the piston stroke, the load force becomes zero", "F = 0 at the ends",
          _m_c3_load_ends, "|F| <= {value:.2f} % of 1 kN",
          "|F| <= 2 % of its amplitude where the reference is at its extremes",
          lambda m: m["value"] <= 2.0, status="by-construction", ranges=(),
          note="True by the scenario's definition, not a reproduction: F = 1 kN sin(2 pi 0.1 t + "
               "90 deg) against "
               "x_ref = 50 mm + 30 mm sin(2 pi 0.1 t)."),
    Claim("c3-pid-fails", C3, "12",
          "the position response of the EHA controlled by the PID controller could not align "
          "with the reference, and the tracking error has increased significantly",
          "PID error large", _m_c3_pid, "{value:.1f} mm vs AFSMC {afsmc:.2f} mm",
          "PID max |e| in the second period >= 5x AFSMC's", lambda m: m["ratio"] >= 5.0,
          status="reproduced", ranges=SINE),
    Claim("c3-afsmc-1mm", C3, "12", "keeping the steady-state error within 1 mm", "<= 1 mm",
          _m_c3_afsmc, "{value:.2f} mm", "AFSMC max |e| for t >= 10 s (second period) <= 1 mm",
          lambda m: m["value"] <= 1.0,
          note="Calibrated on the servo lag only: 0.44-0.48 mm for a lag up to 4 ms, then a "
               "cliff (0.79 mm at 4.5 ms, 0.98 mm at 4.9 ms with a converged solver, 1.07 mm "
               "at 5 ms); the interval checked ends at 4.5 ms, clear of the solver's error at "
               "the cliff. With the paper's fixed-pilot POCV (pilot_ratio = 0) it is 0.68 mm.",
          status="calibrated", ranges=_cal(SINE, time_constant=(0.0, 0.0045))),
    Claim("c3-afsmc-initial", C3, "12",
          "at the initial stage, the piston can track the reference with great accuracy",
          "accurate from the start", _m_c3_afsmc_initial,
          "{value:.2f} mm for 0 <= t < 10 s ({after_1s:.2f} mm from t = 1 s on)",
          "AFSMC max |e| <= 1 mm over the first period, start included",
          lambda m: m["value"] <= 1.0, status="differs", ranges=(),
          note="The piston starts at rest while the sine reference starts at 18.8 mm/s: the "
               "first 0.3 s show a start-up error of about 3 mm. From t = 1 s on the error "
               "stays under 1 mm; leaving the first second out (as an earlier version did) "
               "would hide the difference."),
    Claim("c3-pressure-phase", C3, "13",
          "resulting in P_1 > 0 and P_2 = 0 during piston extension. Conversely, the opposite "
          "holds when the piston retracts", "P1 loaded on extension, P2 on retraction",
          lambda runs: _phase_split(runs, C3),
          "P1 > P2 in {ext:.0f} % of extension, P2 > P1 in {ret:.0f} % of retraction",
          ">= 90 % of the samples of the second period on each side",
          lambda m: m["value"] >= 90.0,
          note="Reproduced up to a 5 ms servo lag (91 % / 93 % there; it fails above 5.2 ms). "
               "With the paper's fixed-pilot POCV (pilot_ratio = 0) it was calibrated: it "
               "held only up to about 4.5 ms.",
          status="reproduced", ranges=SINE),
    Claim("c3-p2-greater", C3, "13",
          "The P_2 pressure is persistently greater than P_1 since chamber 2's effective area "
          "is always smaller", "P2 > P1", lambda runs: _peak_ratio(runs, C3),
          "peak P2/P1 = {value:.2f} ({p2:.1f} vs {p1:.1f} bar)",
          "peak P2 > peak P1 (second period)", lambda m: m["value"] > 1.0,
          note="Read as 'the peak of P2 exceeds the peak of P1': the same force on the smaller "
               "annulus needs A_p/A_r = 1.33 times the pressure. Taken literally (P2 > P1 at "
               "every instant) it contradicts the sentence before it; P2 > P1 holds in about "
               "half of the samples.",
          status="reproduced", ranges=SINE),
    Claim("c3-r-settles", C3, "14",
          "After approximately 2.5 s, the fuzzy parameter ... reaches its optimal estimation "
          "value of 0.147", "settled after 2.5 s", _m_c3_r,
          "r(2.5 s) = {r25:.3f}, r(20 s) = {value:.3f} rad/s (drift {drift:.0f} %)",
          "r changes by <= 15 % of its final value after 2.5 s",
          lambda m: m["drift"] <= 15.0,
          note="r keeps creeping up slowly because s phi(s) >= 0 (docs/controllers.md, "
               "section 7). "
               "Calibrated, and only because r barely moves: r0 = 0.15 and delta_2 = 5e4 almost "
               "freeze r. From r0 = 0 it reaches 0.015 after 20 s (drift 65 %); our figure 14 "
               "shows r stepping at each stroke reversal, not settling.",
          status="calibrated",
          ranges=_cal(SINE,
                     volumetric_efficiency=(0.9, 0.96),
                     r0=(0.01, 0.18))),
    Claim("c3-r-0.147", C3, "14", "its optimal estimation value of 0.147", "0.147",
          _m_c3_r, "{value:.3f} rad/s", "final r within 25 % of 0.147",
          lambda m: abs(m["value"] - 0.147) <= 0.25 * 0.147,
          note="The paper gives no unit for r; ours is in rad/s of pump speed, added to u "
               "(docs/controllers.md). The agreement in value may be a coincidence of units. "
               "Calibrated: the final r is essentially the chosen r0 = 0.15 (from r0 = 0: 0.015, "
               "from 0.05: 0.051); it matches 0.147 only for r0 above 0.109.",
          status="calibrated", ranges=_cal(SINE, r0=(0.11, 0.18))),
    # --- case 4 --------------------------------------------------------------
    Claim("c4-afsmc-1.5mm", C4, "16",
          "The tracking error of the AFSMC at the steady-state was within +-1.5 mm", "+-1.5 mm",
          _m_c4_afsmc, "{value:.2f} mm", "AFSMC max |e| for t >= 10 s <= 1.5 mm",
          lambda m: m["value"] <= 1.5,
          note="'Steady state' = after five periods, once the Fourier approximator has "
               "learnt the periodic load. Calibrated on the initial fuzzy gain: from r0 = 0 "
               "the error is 1.65 mm (it holds for r0 above 0.013; 1.47 mm from r0 = 0 with "
               "the paper's fixed-pilot POCV, pilot_ratio = 0).",
          status="calibrated", ranges=_cal(SINE, r0=(0.013, 0.18))),
    Claim("c4-asmc-larger", C4, "16",
          "the position error of the ASMC ... was greater (within +-10 mm)", "+-10 mm",
          _m_c4_asmc, "{value:.2f} mm ({ratio:.1f}x AFSMC)",
          "ASMC max |e| for t >= 10 s in the paper's band, 5 ... 10 mm, and >= 2x AFSMC's",
          lambda m: m["ratio"] >= 2.0 and 5.0 <= m["value"] <= 10.0, status="differs", ranges=(),
          note="Ours stays well inside the paper's +-10 mm (about 2 mm): with the same "
               "Fourier equivalent control for both controllers only the hitting law differs, "
               "and the sign law's limit cycle at the sample rate costs about 1 mm more than "
               "the AFSMC. The ratio holds; the size of the ASMC's error does not."),
    Claim("c4-asmc-chattering", C4, "17",
          "the control signal of the ASMC was not smooth ... The ASMC generated the chattering "
          "phenomenon", "chattering", _m_c4_chatter,
          "TV(u) {asmc:.0f} vs {afsmc:.0f} rad/s ({value:.0f}x)",
          "total variation of u for t >= 10 s: ASMC >= 3x AFSMC", lambda m: m["value"] >= 3.0,
          status="reproduced", ranges=SINE),
    Claim("c4-asmc-hitting-step", C4, "17a",
          "the hitting control gain of the ASMC being fixed at 1.5, resulting in a step signal "
          "of the auxiliary control action", "+-1.5 switching", _m_c4_hit,
          "|u_hit| = eta in {value:.0f} % of samples, {flips_per_s:.0f} sign flips/s",
          "|u_hit| = 1.5 rad/s in >= 95 % of the samples for t >= 10 s",
          lambda m: m["value"] >= 95.0, status="by-construction", ranges=(),
          note="True by the controller's definition (the sign law u_hit = eta sgn(s)), not a "
               "reproduction; eta = 1.5 is read in rad/s of pump speed, the unit of u."),
    Claim("c4-r-0.94", C4, "18a",
          "The result is a smooth curve of the fuzzy parameter ... with an optimal value of 0.94",
          "0.94", _m_c4_r, "{value:.3f} rad/s (at r_max)", "final r within 25 % of 0.94",
          lambda m: abs(m["value"] - 0.94) <= 0.25 * 0.94, status="differs", ranges=(),
          note="The paper gives no unit for r. In rad/s of pump speed, r = 0.94 would push "
               "the hydraulic mode out of the stability window of the 10 ms loop "
               "(docs/controllers.md, section 10), so r is projected onto [0, 0.18 rad/s] and "
               "rests at the bound; it is smooth (no chattering), as the paper says."),
    Claim("c4-p2-greater", C4, "19",
          "the pressure at port 2 is always larger than at port 1", "P2 > P1",
          lambda runs: _peak_ratio(runs, C4), "peak P2/P1 = {value:.2f} ({p2:.1f} vs {p1:.1f} "
          "bar)", "peak P2 > peak P1 (t >= 10 s)", lambda m: m["value"] > 1.0,
          note="Read as for case 3 (c3-p2-greater): peaks, from the area ratio 1.33.",
          status="reproduced", ranges=SINE),
]


def evaluate(claim: Claim, runs: Runs) -> Outcome:
    """Measure one claim over the runs.

    Parameters
    ----------
    claim : Claim
        The claim.
    runs : mapping
        ``{(scenario, controller): Result}``; must hold the runs the claim uses.

    Returns
    -------
    Outcome
        The measured values and whether the criterion holds.
    """
    measured = claim.measure(runs)
    return Outcome(claim, measured, bool(claim.check(measured)))


#: ``runner(case, overrides) -> {(case, controller): Result}``: the case's
#: compared controllers run with the overrides (see :func:`ehalab.paper.reproduce.range_runner`)
Runner = Callable[[str, Mapping[str, float]], Runs]


def _at(claim: Claim, runner: Runner, key: str, value: float) -> tuple[bool, str]:
    from ..sim.result import SimulationError

    try:
        runs: dict = {}
        for case in claim.cases:
            runs.update(runner(case, {key: value}))
        m = claim.measure(runs)
        return bool(claim.check(m)), claim.ours.format(**m)
    except (SimulationError, ValueError) as exc:
        return False, f"run failed: {exc}"


def check_ranges(outcome: Outcome, runner: Runner) -> Outcome:
    """Evaluate a claim at both ends of each of its ranges.

    Every range entry gets ``{key, low, high, holds, detail}`` (``holds``:
    the criterion holds at both ends); for a ``calibrated`` claim with a
    plausible range also ``plausible_low, plausible_high, holds_plausible``.
    ``by-construction`` and ``differs`` claims are returned unchanged.

    Parameters
    ----------
    outcome : Outcome
        The claim evaluated at the defaults (:func:`evaluate`).
    runner : callable
        ``runner(case, overrides) -> {(case, controller): Result}``
        (:func:`ehalab.paper.reproduce.range_runner`).

    Returns
    -------
    Outcome
        The same outcome with ``ranges`` filled in.
    """
    c = outcome.claim
    if c.status not in ("reproduced", "calibrated"):
        return outcome
    rows = []
    for r in c.ranges:
        lo, hi = _at(c, runner, r.key, r.low), _at(c, runner, r.key, r.high)
        row = {"key": r.key, "low": r.low, "high": r.high, "holds": lo[0] and hi[0],
               "detail": f"at {r.low:g}: {lo[1]}; at {r.high:g}: {hi[1]}"}
        if c.status == "calibrated" and r.plausible is not None:
            plo, phi = (_at(c, runner, r.key, v) for v in r.plausible)
            row.update({"plausible_low": r.plausible[0], "plausible_high": r.plausible[1],
                        "holds_plausible": plo[0] and phi[0],
                        "detail_plausible": f"at {r.plausible[0]:g}: {plo[1]}; "
                                            f"at {r.plausible[1]:g}: {phi[1]}"})
        rows.append(row)
    return Outcome(c, outcome.measured, outcome.passed, tuple(rows))


def evaluate_all(runs: Runs, cases: list[str] | None = None,
                 runner: Runner | None = None) -> list[Outcome]:
    """Evaluate every claim whose runs are present (and whose cases are in `cases`).

    Parameters
    ----------
    runs : mapping
        ``{(scenario_name, controller): Result}``.
    cases : list of str, optional
        Only claims of these cases.
    runner : callable, optional
        With a runner, also evaluate each claim at the ends of its ranges
        (:func:`check_ranges`).

    Returns
    -------
    list of Outcome
        One per claim evaluated.
    """
    out = []
    for c in CLAIMS:
        if cases is not None and not set(c.cases) <= set(cases):
            continue
        if any(not any(k[0] == case for k in runs) for case in c.cases):
            continue
        o = evaluate(c, runs)
        out.append(check_ranges(o, runner) if runner is not None else o)
    return out


def counts(outcomes: list[Outcome]) -> dict[str, int]:
    """Number of claims per status, every status present (the headline).

    Parameters
    ----------
    outcomes : list of Outcome
        Evaluated claims.
    """
    return {s: sum(o.status == s for o in outcomes) for s in STATUSES}


def headline(outcomes: list[Outcome]) -> str:
    """One sentence counting each status (and the regressions, if any).

    Parameters
    ----------
    outcomes : list of Outcome
        Evaluated claims.
    """
    n = counts(outcomes)
    text = (f"{len(outcomes)} claims: {n['reproduced']} reproduced, {n['calibrated']} "
            f"calibrated, {n['by-construction']} by construction, {n['differs']} differ")
    bad = sum(o.regression for o in outcomes)
    return text + (f"; {bad} contradicted by this run (regressions)." if bad else ".")


def _md_escape(s: str) -> str:
    return s.replace("|", "\\|")


def _range_md(o: Outcome) -> str:
    if not o.ranges:
        return "–"
    parts = []
    for r in o.ranges:
        mark = "holds" if r["holds"] else "**fails**"
        txt = f"`{r['key'].split('.', 1)[1]}` {r['low']:g}…{r['high']:g} {mark}"
        if "holds_plausible" in r:
            txt += (f" (plausible {r['plausible_low']:g}…{r['plausible_high']:g}: "
                    f"{'holds' if r['holds_plausible'] else 'fails'})")
        parts.append(txt)
    return "; ".join(parts)


def claims_markdown(outcomes: list[Outcome], notes: bool = True) -> str:
    """The paper-vs-ehalab table in Markdown.

    Parameters
    ----------
    outcomes : list of Outcome
        Evaluated claims.
    notes : bool
        Add each claim's note under the table.
    """
    head = "| id | fig. | the paper | ehalab | criterion | status | range checked |"
    rows = [head, "|---|---|---|---|---|---|---|"]
    for o in outcomes:
        c = o.claim
        res = f"**{o.status}**" + (" — **contradicted**" if o.regression else "")
        rows.append(f"| `{c.id}` | {c.figure} | \"{_md_escape(c.quote)}\" ({c.paper}) | "
                    f"{_md_escape(o.ours)} | {_md_escape(c.criterion)} | {res} | "
                    f"{_md_escape(_range_md(o))} |")
    text = "\n".join(rows) + "\n"
    if notes:
        lines = [f"* `{o.claim.id}` ({o.status}): {o.claim.note}" for o in outcomes
                 if o.claim.note]
        if lines:
            text += "\nNotes:\n\n" + "\n".join(lines) + "\n"
    return text
