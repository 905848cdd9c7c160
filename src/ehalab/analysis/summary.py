"""The summary of a run that fits its scenario, with units.

- **step** references (``reference.kind = "steps"``): per step the overshoot
  [%], the 2 % settling time [s], the 10-90 % rise time [s] and the
  steady-state error [mm] (:func:`ehalab.analysis.metrics.step_info`, relative to the
  step size and from the step instant, as MATLAB's ``stepinfo``); the summary
  line shows the worst overshoot, the longest settling time and the last
  step's steady error;
- **sine** references: max ``|e|`` and RMSE over the steady window (from one
  reference period after its start, and no earlier than half the run: the
  start-up transient and the adaptation are left out), plus the whole-run RMSE;
- **open loop** (controller ``openloop``): the fastest extension and
  retraction speeds [mm/s], the pressure ranges [bar] and the travel [mm] (a
  tracking error against a reference nobody follows means nothing);
- anything else: IAE, RMSE and max ``|e|`` over the run.

Every kind adds the control effort (total variation of u), the pump's
hydraulic energy where the run has it (exact: the solver's quadrature), the
peak line pressure (the in-loop extremum over every solver step), and a run that
cavitates its cavities (:func:`ehalab.sim.runwarnings.run_warnings` gives the same as
warnings: which line, for how long, the largest cavity; an accumulator that ran empty or
full).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..sim.runwarnings import cavities
from . import metrics

__all__ = ["Summary", "summarize", "steady_window_start", "step_segments", "step_results"]

RPM = 60 / (2 * math.pi)


@dataclass
class Summary:
    """Scenario-fitting figures of a run.

    Attributes
    ----------
    kind : str
        ``step``, ``sine``, ``openloop`` or ``tracking``.
    title : str
        ``scenario / controller``.
    items : dict of str to tuple
        Key -> (value in SI, SI unit, display factor, display unit, label), in
        display order.
    steps : list of dict
        For step references, one dict of :class:`ehalab.analysis.metrics.StepInfo` fields (SI) per step.
    """

    kind: str
    title: str
    items: dict[str, tuple[float, str, float, str, str]] = field(default_factory=dict)
    steps: list[dict] = field(default_factory=list)

    def add(self, key: str, value: float, unit: str, label: str, factor: float = 1.0,
            display: str | None = None) -> None:
        """Add a figure (value in the SI ``unit``, shown times ``factor`` in ``display``).

        Parameters
        ----------
        key : str
            Name in :meth:`values`.
        value : float
            Value in SI units.
        unit : str
            Its SI unit.
        label : str
            Text label.
        factor : float
            Display value per SI value.
        display : str, optional
            Display unit (default: ``unit``).
        """
        self.items[key] = (float(value), unit, factor, unit if display is None else display, label)

    def values(self) -> dict[str, float]:
        """Key -> value in SI units (what :meth:`ehalab.Result.metrics` adds)."""
        return {k: v[0] for k, v in self.items.items()}

    def lines(self) -> list[str]:
        """The summary as text: a title line, then one line per group."""
        out = [f"{self.title} ({self.kind})"]
        parts = []
        for value, _, factor, disp, label in self.items.values():
            text = "not reached" if math.isnan(value) else f"{value * factor:.4g} {disp}".rstrip()
            parts.append(f"{label} = {text}")
        for i in range(0, len(parts), 4):
            out.append("  " + ", ".join(parts[i:i + 4]))
        return out

    def __str__(self) -> str:
        return "\n".join(self.lines())


def steady_window_start(scenario) -> float:
    """Start of the steady window of a sine reference [s]: one period after the
    sine's start, and no earlier than half the run (half the run if the run is
    shorter than one period).

    Parameters
    ----------
    scenario : Scenario
        A scenario with a sine reference.
    """
    f = scenario["reference.frequency"]
    period = 1.0 / f if f > 0 else 0.0
    half = 0.5 * scenario["sim.duration"]
    first = scenario["reference.start"] + period
    return max(first, half) if first < scenario["sim.duration"] else half


def step_segments(scenario) -> list[tuple[float, float, float, float]]:
    """The steps of a ``steps`` reference as ``(t_step, x_initial, x_final, t_end)``.

    Parameters
    ----------
    scenario : Scenario
        A scenario with ``reference.kind = "steps"``.

    Returns
    -------
    list of tuple
        One tuple per step [s, m, m, s]; ``t_end`` is the next step or the end
        of the run.
    """
    times = list(scenario["reference.times"])
    values = list(scenario["reference.values"])
    starts = [scenario["reference.offset"]] + values[:-1]
    ends = times[1:] + [scenario["sim.duration"] + 1e-9]
    return list(zip(times, starts, values, ends, strict=True))


def step_results(res) -> list[metrics.StepInfo]:
    """:func:`ehalab.analysis.metrics.step_info` of every step of a step-reference run.

    Parameters
    ----------
    res : Result
        A run with ``reference.kind = "steps"``.
    """
    d = res.data
    return [metrics.step_info(d["t"], d["x"], ts, x0, xf, t_end=te)
            for ts, x0, xf, te in step_segments(res.scenario)]


def _step(s: Summary, res) -> None:
    d = res.data
    # a "step" to the value it starts from (steps 10 -> 50 -> 50 mm, or the offset) has no
    # overshoot or rise time, and a step after the run's end has no samples: neither is
    # summarised as a step (the run and its file are fine; metrics.step_info would refuse)
    segs = [(ts, x0, xf, te) for ts, x0, xf, te in step_segments(res.scenario)
            if xf != x0 and np.count_nonzero((d["t"] >= ts) & (d["t"] < te)) >= 2]
    if not segs:
        _tracking(s, res)
        return
    sis = [metrics.step_info(d["t"], d["x"], ts, x0, xf, t_end=te) for ts, x0, xf, te in segs]
    for si, (ts, x0, xf, _) in zip(sis, segs):
        s.steps.append({"t_step": ts, "x_initial": x0, "x_final": xf, **si.__dict__})
    worst = max(sis, key=lambda si: si.overshoot)
    settle = [si.settling_time for si in sis]
    s.add("overshoot", worst.overshoot, "%", "overshoot")
    s.add("settling_time", math.nan if any(map(math.isnan, settle)) else max(settle), "s",
          "settling time (2 %)")
    rise = [si.rise_time for si in sis]
    s.add("rise_time", math.nan if any(map(math.isnan, rise)) else max(rise), "s",
          "rise time (10-90 %)")
    s.add("steady_state_error", sis[-1].steady_state_error, "m", "steady error", 1e3, "mm")
    s.add("iae", metrics.iae(d["t"], d["x_ref"], d["x"]), "m s", "IAE", 1e3, "mm s")


def _sine(s: Summary, res) -> None:
    d, sc = res.data, res.scenario
    t0 = steady_window_start(sc)
    if t0 < d["t"][-2]:
        s.add("t_steady", t0, "s", "steady from")
        s.add("max_abs_error_steady", metrics.max_abs_error(d["t"], d["x_ref"], d["x"], t0), "m",
              "steady max|e|", 1e3, "mm")
        s.add("rmse_steady", metrics.rmse(d["t"], d["x_ref"], d["x"], t0), "m", "steady RMSE",
              1e3, "mm")
    s.add("rmse", metrics.rmse(d["t"], d["x_ref"], d["x"]), "m", "RMSE (whole run)", 1e3, "mm")
    s.add("iae", metrics.iae(d["t"], d["x_ref"], d["x"]), "m s", "IAE", 1e3, "mm s")


def _openloop(s: Summary, res) -> None:
    d = res.data
    v = d["v"]
    s.add("v_max_extend", max(float(np.max(v)), 0.0), "m/s", "fastest extension", 1e3, "mm/s")
    s.add("v_max_retract", max(float(-np.min(v)), 0.0), "m/s", "fastest retraction", 1e3, "mm/s")
    s.add("travel", float(np.max(d["x"]) - np.min(d["x"])), "m", "travel", 1e3, "mm")
    s.add("x_final", float(d["x"][-1]), "m", "final x", 1e3, "mm")
    for p in ("p1", "p2"):
        if p in d and np.all(np.isfinite(d[p])):
            s.add(f"{p}_max", float(np.max(d[p])), "Pa", f"{p.upper()} max", 1e-5, "bar")
            s.add(f"{p}_min", float(np.min(d[p])), "Pa", f"{p.upper()} min", 1e-5, "bar")
    if res.scenario.circuit.command[0] == "rad/s":  # a pump (not a valve's spool)
        s.add("omega_max", float(np.max(np.abs(d["omega"]))), "rad/s", "max |pump speed|", RPM,
              "rpm")


def _tracking(s: Summary, res) -> None:
    d = res.data
    s.add("iae", metrics.iae(d["t"], d["x_ref"], d["x"]), "m s", "IAE", 1e3, "mm s")
    s.add("rmse", metrics.rmse(d["t"], d["x_ref"], d["x"]), "m", "RMSE", 1e3, "mm")
    s.add("max_abs_error", metrics.max_abs_error(d["t"], d["x_ref"], d["x"]), "m", "max|e|", 1e3,
          "mm")


def summarize(res) -> Summary:
    """The summary that fits the run's scenario (see the module docstring).

    Parameters
    ----------
    res : Result
        A run of :func:`ehalab.simulate`.

    Returns
    -------
    Summary
        Its figures with units; ``str()`` gives the text the CLI prints.
    """
    sc = res.scenario
    if res.controller == "openloop":
        kind = "openloop"
    elif sc["reference.kind"] == "steps":
        kind = "step"
    elif sc["reference.kind"] == "sine":
        kind = "sine"
    else:
        kind = "tracking"
    s = Summary(kind, f"{sc.name} / {res.controller}")
    {"openloop": _openloop, "step": _step, "sine": _sine, "tracking": _tracking}[kind](s, res)
    d = res.data
    if kind != "openloop":
        unit = sc.circuit.command[0]  # the circuit's command: a pump speed or a spool command
        if unit == "rad/s":
            s.add("total_variation_u", metrics.total_variation(d["u"]), "rad/s", "TV(u)", RPM,
                  "rpm")
        else:
            s.add("total_variation_u", metrics.total_variation(d["u"]), unit, "TV(u)", 1.0,
                  unit or "(normalised command)")
    hyd = all(k in d and np.all(np.isfinite(d[k])) for k in ("p1", "p2", "q_pump"))
    if hyd and "energy_pump" in d and np.all(np.isfinite(d["energy_pump"])):
        # exact: the solver's quadrature of q (p_a - p_b), not a trapezoid of the samples
        s.add("hydraulic_energy", float(d["energy_pump"][-1] - d["energy_pump"][0]), "J",
              "pump energy")
    elif hyd:
        s.add("hydraulic_energy", metrics.hydraulic_energy(d["t"], d["q_pump"], d["p1"], d["p2"]),
              "J", "pump energy (sampled)")
    peak = getattr(res, "peak_pressure", math.nan)
    if math.isfinite(peak):
        s.add("peak_pressure", peak, "Pa", "peak pressure", 1e-5, "bar")
    for col, largest, _t_max, dur in cavities(d):
        s.add(f"cavity_max_{col}", largest, "m**3", f"cavitation ({col}): largest cavity", 1e6,
              "cm^3")
        s.add(f"cavity_time_{col}", dur, "s", f"cavitation ({col}) time")
    return s

