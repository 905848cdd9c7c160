"""Frequency domain of the loops (issue 12, point 5): the controller's numerical
linearisation against its exact gains, and the loop's crossover against the
analytic value of the velocity-source model."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("ehalab.analysis.linearize")
pytest.importorskip("control")

from ehalab.analysis import margins  # noqa: E402
from ehalab.model.scenario import load_scenario  # noqa: E402


@pytest.fixture(scope="module")
def vffpi():
    return margins.loop("vffpi", "case3-sine")


def test_controller_jacobian_is_the_pi_law(vffpi):
    sc = load_scenario("case3-sine")
    kp, ki = sc["controller.vffpi.kp"], sc["controller.vffpi.ki"]
    K = vffpi.controller_model
    assert K.nstates == 1                       # the integrator only
    assert float(K.D[0, 0]) == pytest.approx(-kp, rel=1e-6)   # du/dx = -kp
    assert np.allclose(K.D[0, 1:], 0.0)          # reads no v, a, p
    assert float(K.B[0, 0]) == pytest.approx(-ki * 0.01, rel=1e-6)
    assert float(K.A[0, 0]) == pytest.approx(1.0, abs=1e-9)


def test_vffpi_crossover_matches_the_velocity_source_model(vffpi):
    # below the hydraulic mode L(s) = k_v (kp s + ki) / s^2: |L| = 1 at
    # w^2 = (a^2 + sqrt(a^4 + 4 b^2)) / 2 with a = k_v kp, b = k_v ki
    sc = load_scenario("case3-sine")
    kv = sc["controller.vffpi.k_v"]
    a, b = kv * sc["controller.vffpi.kp"], kv * sc["controller.vffpi.ki"]
    w = math.sqrt((a * a + math.sqrt(a ** 4 + 4 * b * b)) / 2)
    assert vffpi.crossover_rad_s == pytest.approx(w, rel=0.05)
    assert vffpi.stable and vffpi.sensitivity_peak >= 1.0


def test_paper_pid_is_close_to_its_stability_limit():
    # the knife edge of c1-130kg-pid-oscillates seen in the frequency domain: at 100 kg the
    # paper's PID keeps only about 1 dB of gain margin at the hydraulic resonance, and at
    # 130 kg (lower resonance, same damping) its linearised loop is unstable
    lp = margins.loop("pid", "case1-step-100kg")
    assert lp.stable and 0.0 < lp.gain_margin_db < 3.0
    lp130 = margins.loop("pid", "case1-step-130kg")
    assert not lp130.stable


def test_table_reports_every_entry():
    from ehalab.bench import league as bench

    t = margins.table([e for e in bench.CONTROLLERS if e.name in ("pid-paper", "asmc-paper",
                                                                  "adrc")])
    rows = {r["controller"]: r for r in t["rows"]}
    assert "not linearisable" in rows["asmc-paper"]["error"]
    assert rows["adrc"]["stable"] and rows["adrc"]["sensitivity_peak"] > 1.0
    assert set(t["bode"]) == {"pid-paper", "adrc"}
