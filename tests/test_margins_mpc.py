"""The MPC's linearised loop (issue 22, residual 1): its linear model K must be the C
controller's small-signal response, and the loop's stability must agree with the
nonlinear plant's.

Two faults made the MPC look unstable under load (|z| = 1.13-1.18 at +-1 kN): the
Jacobian covered only the first 96 state slots, while the MPC keeps its warm-start plan and
its velocity observer (sensing = 1) after its QP data (slots 1 990 and 2 030), so K froze
the observer; and FISTA's stop at ``tol`` makes the running command non-differentiable at
the scale of central differences, so the law is linearised with its QP converged
(``margins.EXACT_LAW``)."""

from __future__ import annotations

import ctypes as C

import numpy as np
import pytest

pytest.importorskip("ehalab.analysis.linearize")
control = pytest.importorskip("control")

from ehalab.analysis import margins  # noqa: E402
from ehalab.model.scenario import load_scenario  # noqa: E402

PLUS, MINUS = margins.OPERATING_POINTS[0], margins.OPERATING_POINTS[1]


@pytest.fixture(scope="module")
def mpc_gains():
    from ehalab.bench.entries import CONTROLLERS

    e = next(c for c in CONTROLLERS if c.name == "mpc")
    g = {k.rsplit(".", 1)[1]: v for k, v in e.gains.items()}
    g["sensing"] = 1.0          # the headline sensing: v from the pressure-aided observer
    return g


def _settled(gains: dict, pt):
    """The C MPC with the linearisation's settings, settled at rest at ``pt``; its
    measurement vector and the K of margins.controller_ss there."""
    from ehalab.sim.controllers import Builtin

    sc = load_scenario(margins.OPERATING_SCENARIO, pt.overrides())
    dt = sc["sim.sample_time"]
    _, pc = margins._plant(sc, dt)
    K = margins.controller_ss("mpc", sc, pc.operating_point, dt, gains)
    y = np.asarray(pc.operating_point.y, float)
    meas = np.array([y[0], y[1], 0.0, y[2], y[3]])
    ctrl = Builtin("mpc", sc, {**margins.EXACT_LAW["mpc"], **gains}, dt)
    ctrl.reset()

    def step(ym):
        m = ctrl._m
        m.t, m.x, m.v, m.a, m.p1, m.p2, m.omega = 0.0, *ym, 0.0
        m.r[0], m.r[1], m.r[2], m.r[3] = y[0], 0.0, 0.0, 0.0
        m.cmd = 0.0
        return ctrl.step_raw(m)

    for _ in range(400):
        u0 = step(meas)
    return ctrl, step, meas, u0, K, dt


def test_mpc_model_is_the_c_controllers_small_signal_response(mpc_gains):
    # drive the C controller from its settled state with a small random measurement
    # sequence (1 um of x, 1 kPa of p1, p2: v and a are not read) and K with the same: the
    # responses agree to 1e-4 of their size (7e-6 measured). With the observer frozen (the first 96 slots
    # only) they differed by as much as the response itself.
    ctrl, step, meas, u0, K, dt = _settled(mpc_gains, PLUS)
    base = bytes(ctrl.buffer)
    n = 60
    dy = np.random.default_rng(1).standard_normal((n, 5)) * np.array([1e-6, 0, 0, 1e3, 1e3])
    free = np.array([step(meas) for _ in range(n)]) - u0      # settled: stays (1e-15)
    C.memmove(ctrl.buffer, base, len(base))
    du = np.array([step(meas + d) for d in dy]) - u0 - free
    lin = control.forced_response(K, T=np.arange(n) * dt, U=dy.T).outputs
    assert np.max(np.abs(free)) < 1e-9
    assert np.max(np.abs(du)) > 1e-4                          # a response to compare
    assert np.max(np.abs(du - lin)) < 1e-4 * np.max(np.abs(du))
    assert K.nstates > 20       # the warm-start plan and the observer are in it


def _kicked_hold(gains: dict, pt, kick: float = 1e-5) -> tuple[float, float]:
    """The nonlinear plant holding at ``pt`` under the MPC (x, p1, p2 without noise), its
    reference stepped by ``kick``: |mean error| and the position's peak to peak over the
    last second of 3 s [m]."""
    import ehalab

    ov = {f"controller.mpc.{k}": v for k, v in gains.items()}
    ov.update(pt.overrides())
    ov.update({"reference.kind": "const", "reference.offset": pt.position + kick,
               "sim.duration": 3.0, "sensor.signals": "x,p1,p2"})
    r = ehalab.simulate(margins.OPERATING_SCENARIO, controller="mpc", overrides=ov)
    w = r.t >= 2.0
    return abs(float(np.mean(r["x"][w] - r["x_ref"][w]))), float(np.ptp(r["x"][w]))


@pytest.mark.parametrize("pt", [PLUS, MINUS], ids=["+1kN", "-1kN"])
def test_mpc_loop_stability_agrees_with_the_nonlinear_hold(mpc_gains, pt):
    lp = margins.loop("mpc", margins.OPERATING_SCENARIO, mpc_gains, pt.overrides())
    err, ptp = _kicked_hold(mpc_gains, pt)
    still = err < 1e-6 and ptp < 1e-6
    assert lp.stable == still, (lp.stable, err, ptp)
    assert lp.stable            # both: the tuned MPC holds a pushing and a pulling load
    assert 1.0 < lp.sensitivity_peak < 3.0 and lp.gain_margin_db > 3.0
