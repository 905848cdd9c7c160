"""The accuracy table of benchmarks/README.md as a test: every solver offered,
at its default settings, on every bundled scenario and controller, against the
converged reference (dopri5, rtol 1e-10; ehalab.accuracy), within tolerances
on the position and both chamber pressures (accuracy only, no timing)."""

from __future__ import annotations

from functools import cache

import pytest

from ehalab.analysis import accuracy as A
from ehalab.model.scenario import SOLVERS

# max |dx| [um], max |dp| [bar] over the compared span, per solver at its defaults
TOLERANCE = {"extrapolation": (20.0, 0.5), "dopri5": (2.0, 0.1), "rk4": (5.0, 0.1)}
# a chaotic run (ASMC chattering): relative difference of its tracking RMSE over
# the whole run; the chattering phase is not predictable, its statistics are,
# to about 15 % on case3-sine (rk4 13 %, dopri5 at rtol 1e-6 3 %)
RMSE_TOLERANCE = 0.2


@cache
def _dopri5(scenario: str, controller: str):
    return A.run(scenario, controller, "dopri5")


@cache
def _reference(scenario: str, controller: str) -> A.Reference:
    # the dopri5 run at its default rtol 1e-6, which this module compares anyway, is the
    # convergence check where it agrees with the rtol 1e-10 reference to 0.01 um and 1e-4
    # bar at every sample; elsewhere the rtol 1e-11 run decides, as before. On every case
    # the reference, its compared span and its chaotic flag are those of the rtol 1e-11
    # check (verified on all 40 cases, 2026-12-22: 17 take the shortcut, the other 23
    # make the rtol 1e-11 run; the reference arrays are the same run either way)
    return A.reference(scenario, controller, looser=_dopri5(scenario, controller))


def test_every_solver_offered_has_a_tolerance():
    assert set(TOLERANCE) == set(SOLVERS)


@pytest.mark.parametrize("solver", sorted(TOLERANCE))
@pytest.mark.parametrize(("scenario", "controller"), A.bundled_cases())
def test_solver_accuracy_against_converged_reference(scenario, controller, solver):
    ref = _reference(scenario, controller)
    # only the sliding-mode ASMC is chaotic (it chatters about the target)
    assert not ref.chaotic or controller == "asmc"
    run = _dopri5(scenario, controller) if solver == "dopri5" else None  # made once
    a = A.compare(scenario, controller, solver, ref, run)
    dx, dp = TOLERANCE[solver]
    assert a.dx_um <= dx and a.dp_bar <= dp, (
        f"{solver} on {scenario}/{controller}: max |dx| = {a.dx_um:.3g} um (<= {dx}), "
        f"max |dp| = {a.dp_bar:.3g} bar (<= {dp}) over 0-{a.horizon_s:g} s")
    if ref.chaotic:
        assert a.rmse_rel <= RMSE_TOLERANCE, (
            f"{solver} on {scenario}/{controller}: RMSE off by {a.rmse_rel:.1%}")


def test_reference_converged_on_the_smooth_cases():
    """Where nothing is chaotic the reference is converged over the whole run
    (dopri5 at 1e-10 and 1e-11 agree to 0.01 um and 1e-4 bar)."""
    ref = _reference("case4-afsmc-vs-asmc", "afsmc")
    assert ref.horizon == len(ref.t)
