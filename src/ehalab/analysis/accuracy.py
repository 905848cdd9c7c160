"""Accuracy of the core's solvers against a converged reference, per bundled
scenario and controller: the table of benchmarks/README.md and the check of
tests/test_accuracy.py come from these functions.

The reference is ``dopri5`` at ``rtol = 1e-10`` (stability-limited, so its
steps are far below what that tolerance asks). Its convergence is checked
against ``dopri5`` at ``rtol = 1e-11``: the comparison covers the samples up to
the first one where the two references differ by more than
:data:`CONVERGED_X` in position or :data:`CONVERGED_P` in a pressure. A caller that
already has a dopri5 run at a looser tolerance may pass it (:func:`reference`'s
``looser``): where it agrees with the reference at every sample, that is the check and
the rtol 1e-11 run is not made (tests/test_accuracy.py, on 17 of its 40 cases).

Some runs are chaotic: the sliding-mode ASMC switches its discontinuous
hitting term on the sign of s at every sample, and on the step cases and
case 3, once it chatters about the target, a perturbation at the level of
rounding grows to the chattering amplitude (dopri5 at rtol 1e-10 and 1e-11
end 0.7 mm apart on case1-step-100kg), so no solver error survives there
unamplified. A run is *chaotic* when its two references part by more than
:data:`CONVERGED_X` / :data:`CONVERGED_P`; it is then compared over its first
:data:`APPROACH_S` seconds (the approach, where the references agree) and, over
the whole run, by the relative difference of its tracking RMSE, the figure a
user reads from such a run. Every other run is compared over its whole duration.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..model.scenario import list_scenarios, load_scenario
from ..sim.simulate import simulate

__all__ = ["CONVERGED_P", "CONVERGED_X", "APPROACH_S", "Accuracy", "bundled_cases", "reference", "compare",
           "markdown", "run"]

CONVERGED_X = 1e-8  # m: the two references agree to 0.01 um ...
CONVERGED_P = 10.0  # Pa: ... and 1e-4 bar up to the horizon
APPROACH_S = 2.0  # s: compared span of a chaotic run
LONG_S = 100.0  # s: scenarios longer than this (eha-duty-cycle-30min: case3-sine's motion for
#                 30 min) are left out; a dopri5 rtol 1e-10 reference of them takes minutes


def bundled_cases() -> list[tuple[str, str]]:
    """Every bundled scenario with each controller it is meant for: an open-loop
    scenario with ``openloop``, the paper's closed-loop cases with PID, ASMC and
    AFSMC, another circuit's closed-loop scenario with the controllers it
    compares."""
    cases = []
    for name in list_scenarios():
        sc = load_scenario(name)
        if sc["sim.duration"] > LONG_S:  # a long duty cycle: its motion's 20 s case stands in
            continue
        if sc["default_controller"] == "openloop":
            ctrls = ["openloop"]
        elif sc.circuit.name == "eha-paper":
            ctrls = ["pid", "asmc", "afsmc"]
        else:
            ctrls = list(sc["compare"]) or [sc["default_controller"]]
        cases += [(name, c) for c in ctrls]
    return cases


@dataclass(frozen=True)
class Reference:
    """A converged reference run and the sample count over which it is."""

    x: np.ndarray
    p1: np.ndarray
    p2: np.ndarray
    t: np.ndarray
    horizon: int  # number of leading samples compared
    chaotic: bool  # the references part within the run (see the module text)
    rmse: float  # RMSE of the tracking error x - x_ref over the run [m]


@dataclass(frozen=True)
class Accuracy:
    """One solver on one scenario and controller, against the reference."""

    scenario: str
    controller: str
    solver: str
    dx_um: float  # max |x - x_ref| [um] over the converged horizon
    dp_bar: float  # max |p - p_ref| [bar] over both chambers and the horizon
    horizon_s: float  # end of the compared span [s]
    duration_s: float
    rmse_rel: float  # relative difference of the tracking RMSE over the whole run


def _run(scenario: str, controller: str, solver: str, rtol: float | None = None):
    over = {"sim.solver": solver}
    if rtol is not None:
        over["sim.rtol"] = rtol
    with warnings.catch_warnings():  # dopri5 reports its stiffness limit: expected here
        warnings.simplefilter("ignore", RuntimeWarning)
        return simulate(load_scenario(scenario, over), controller)


def run(scenario: str, controller: str, solver: str):
    """One run of ``solver`` at its default settings (what :func:`compare` compares).

    Parameters
    ----------
    scenario : str
        Bundled scenario name.
    controller : str
        Controller name.
    solver : str
        One of :data:`ehalab.model.scenario.SOLVERS`.

    Returns
    -------
    SimResult
        The run.
    """
    return _run(scenario, controller, solver)


def _parted(a, b) -> np.ndarray:
    """Per sample: do runs ``a`` and ``b`` differ by more than the convergence limits?"""
    return ((np.abs(a["x"] - b["x"]) > CONVERGED_X) | (np.abs(a["p1"] - b["p1"]) > CONVERGED_P)
            | (np.abs(a["p2"] - b["p2"]) > CONVERGED_P))


def reference(scenario: str, controller: str, looser=None) -> Reference:
    """The converged reference run (dopri5, rtol 1e-10) and its horizon.

    Parameters
    ----------
    scenario : str
        Bundled scenario name.
    controller : str
        Controller name.
    looser : SimResult, optional
        A dopri5 run of the same case at a looser tolerance (tests/test_accuracy.py
        passes its run at the default rtol 1e-6). Where it agrees with the rtol 1e-10
        run to :data:`CONVERGED_X` / :data:`CONVERGED_P` at every sample, four decades
        of tolerance change nothing at that level, which shows the reference converged
        over the whole run as the rtol 1e-11 run does, and that run is not made.
        Anywhere else the rtol 1e-11 run decides, as without ``looser``.

    Returns
    -------
    Reference
        The reference and its compared span.
    """
    a = _run(scenario, controller, "dopri5", 1e-10)
    if looser is not None and not _parted(a, looser).any():
        return Reference(a["x"], a["p1"], a["p2"], a["t"], len(a["t"]), False, _rmse(a))
    b = _run(scenario, controller, "dopri5", 1e-11)
    off = _parted(a, b)
    chaotic = bool(off.any())
    horizon = int(np.searchsorted(a["t"], APPROACH_S, side="right")) if chaotic else len(off)
    if chaotic and off[:horizon].any():
        raise RuntimeError(f"{scenario}/{controller}: the references part within the first "
                           f"{APPROACH_S:g} s; no converged span to compare")
    return Reference(a["x"], a["p1"], a["p2"], a["t"], horizon, chaotic, _rmse(a))


def _rmse(r) -> float:
    return float(np.sqrt(np.mean((r["x"] - r["x_ref"]) ** 2)))


def compare(scenario: str, controller: str, solver: str, ref: Reference, result=None) -> Accuracy:
    """Run ``solver`` at its default settings and compare it with ``ref``.

    Parameters
    ----------
    scenario : str
        Bundled scenario name.
    controller : str
        Controller name.
    solver : str
        One of :data:`ehalab.model.scenario.SOLVERS`.
    ref : Reference
        The case's reference (:func:`reference`).
    result : SimResult, optional
        The run of :func:`run` for this case and solver, where it was already made.

    Returns
    -------
    Accuracy
        The errors over the compared span.
    """
    r = _run(scenario, controller, solver) if result is None else result
    n = max(ref.horizon, 1)
    dx = float(np.max(np.abs(r["x"][:n] - ref.x[:n])))
    dp = float(max(np.max(np.abs(r["p1"][:n] - ref.p1[:n])), np.max(np.abs(r["p2"][:n] - ref.p2[:n]))))
    return Accuracy(scenario, controller, solver, dx * 1e6, dp / 1e5, float(ref.t[n - 1]),
                    float(ref.t[-1]), abs(_rmse(r) / ref.rmse - 1.0) if ref.rmse > 0 else 0.0)


def markdown(rows: list[Accuracy], solvers: list[str]) -> str:
    """The table: one line per scenario and controller, max ``|dx|`` [um] / max ``|dp|``
    [bar] per solver (and, for a chaotic run, the RMSE difference), and the
    compared span."""
    head = "| scenario | controller | " + " | ".join(f"{s} dx um / dp bar" for s in solvers) + \
        " | compared |"
    lines = [head, "|" + "---|" * (len(solvers) + 3)]
    by = {(a.scenario, a.controller, a.solver): a for a in rows}
    for sc, ctrl in dict.fromkeys((a.scenario, a.controller) for a in rows):
        cells = []
        for s in solvers:
            a = by.get((sc, ctrl, s))
            cell = f"{a.dx_um:.3g} / {a.dp_bar:.2g}" if a else "-"
            if a and a.horizon_s < a.duration_s:
                cell += f", RMSE {a.rmse_rel:.1%} off"
            cells.append(cell)
        a0 = next(a for a in rows if (a.scenario, a.controller) == (sc, ctrl))
        span = "all" if a0.horizon_s >= a0.duration_s else \
            f"0-{a0.horizon_s:g} s, chaotic after (RMSE: whole run)"
        lines.append(f"| {sc} | {ctrl} | " + " | ".join(cells) + f" | {span} |")
    return "\n".join(lines) + "\n"
