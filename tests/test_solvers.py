"""The core's integrators against scipy's Radau at rtol 1e-10 on the same
right-hand side (issue 2, point 4), and failure reporting. The closed PID loop's
reference is scipy's LSODA at rtol 1e-11 (ODEPACK, independent of the core as Radau
is): it agrees with Radau at rtol 1e-10 there to 1.6e-8 of each signal's range (x, p1,
p2; measured 2026-12-22), four decades below the 1e-4 asserted, and costs 1.0 s of CPU
where Radau costs 10.7 s."""

import numpy as np
import pytest

import ehalab
from ehalab.reference.refmodel import simulate_scipy
from ehalab.sim.controllers import PID

SOLVERS = [("rk4", {}), ("dopri5", {}), ("extrapolation", {})]


@pytest.fixture(scope="module")
def references():
    openloop = ehalab.load_scenario("openloop-speed-profile")
    closed = ehalab.load_scenario("case1-step-100kg", {"sim.duration": "1 s"})
    return {
        "openloop": (openloop, simulate_scipy(openloop, None, "Radau", 1e-10, u_sequence=(
            ehalab.simulate(openloop)["u"]))),
        "pid": (closed, simulate_scipy(closed, PID.from_scenario(closed), "LSODA", 1e-11)),
    }


@pytest.mark.filterwarnings("ignore:the explicit dopri5 solver:RuntimeWarning")
@pytest.mark.parametrize("case", ["openloop", "pid"])
@pytest.mark.parametrize("solver,extra", SOLVERS)
def test_solver_matches_radau(references, case, solver, extra):
    sc, ref = references[case]
    r = ehalab.simulate(sc, "openloop" if case == "openloop" else "pid",
                        overrides={"sim.solver": solver, **extra})
    for col in ("x", "p1", "p2"):
        dev = np.max(np.abs(r[col] - ref[col])) / np.ptp(ref[col])
        assert dev <= 1e-4, f"{solver} {case} {col}: {dev:.3g}"


def test_lsoda_agrees_too(references):
    sc, ref = references["openloop"]
    other = simulate_scipy(sc, None, "LSODA", 1e-9, u_sequence=ehalab.simulate(sc)["u"])
    for col in ("x", "p1"):
        assert np.max(np.abs(other[col] - ref[col])) / np.ptp(ref[col]) < 1e-5


def test_divergence_names_time_and_state():
    ov = {"command.kind": "const", "command.offset": "1000 rpm",
          "plant.cylinder.end_stop_stiffness": 1, "plant.cylinder.end_stop_damping": 0,
          "plant.relief.pressure": "10000 bar"}
    with pytest.raises(ehalab.SimulationError) as ei:
        ehalab.simulate("openloop-speed-profile", overrides=ov)
    err = ei.value
    msg = str(err)
    assert "t = " in msg and "x = " in msg and "p1 = " in msg
    assert 0 < err.t < 1.2
    assert err.state["x"] > 0.1
    assert err.partial is not None and len(err.partial.t) > 5
    assert np.all(np.isfinite(err.partial["x"]))


def test_stiffness_of_explicit_solver_is_reported():
    with pytest.warns(RuntimeWarning, match="stiff"):
        ehalab.simulate("openloop-speed-profile", overrides={"sim.solver": "dopri5"})


def test_too_many_steps_is_an_error_not_garbage():
    with pytest.raises(ehalab.SimulationError, match="too many steps"):
        ehalab.simulate("openloop-speed-profile",
                        overrides={"sim.solver": "dopri5", "sim.max_steps": 10})


def test_samples_land_on_the_grid():
    r = ehalab.simulate("case1-step-100kg", overrides={"sim.duration": "0.5 s"})
    np.testing.assert_array_equal(r.t, np.arange(51) * 0.01)


def test_removed_rosenbrock_is_one_clear_line():
    """``rosenbrock`` (ode23s) was wrong at its default tolerance and is gone:
    naming it says so and names the alternatives."""
    with pytest.raises(ehalab.ScenarioError, match=r"sim.solver = 'rosenbrock' was removed: .*"
                       r"use extrapolation \(stiff, the default\), dopri5 or rk4"):
        ehalab.load_scenario("case1-step-100kg", {"sim.solver": "rosenbrock"})
