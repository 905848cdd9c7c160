"""The modern baselines (issue 12, point 3): ADRC, ARC, velocity feed-forward
+ PI, and the PID options, closed loop on the C plant. Known truths: integral
action / the ESO / the adaptation reject a constant load; the ESO's estimate
of the total disturbance and ARC's estimate of the load converge to the values
the statics give; the paper's 1 mm band on case 3."""

from __future__ import annotations

import numpy as np
import pytest

import ehalab
from ehalab.bench import league as bench
from ehalab.sim.controllers import PID

STEP = {"sim.duration": "8 s"}


@pytest.mark.parametrize("ctrl", ["adrc", "arc", "vffpi"])
def test_case3_within_the_papers_1mm(ctrl):
    r = ehalab.simulate("case3-sine", ctrl)
    e = np.abs(r["x_ref"] - r["x"])[r.t >= 10.0]
    assert np.all(np.isfinite(r["u"]))
    assert e.max() <= 1e-3, f"{ctrl}: {e.max() * 1e3:.2f} mm"


@pytest.mark.parametrize("ctrl", ["adrc", "arc", "vffpi", "pid"])
def test_constant_load_step_has_no_steady_error(ctrl):
    # the bench's settings (for pid: derivative on measurement, filter, tuned gains)
    entry = next(e for e in bench.CONTROLLERS if e.name == ctrl)
    ov = {**STEP, **entry.gains, f"controller.{ctrl}.prefilter_tau": "0.3 s"}
    r = ehalab.simulate("case1-step-100kg", ctrl, overrides=ov)
    e_end = abs(r["x_ref"][-1] - r["x"][-1])
    assert e_end < 0.02e-3, f"{ctrl}: {e_end * 1e3} mm"


def test_adrc_eso_estimates_the_total_disturbance():
    # at rest on the set point x' = 0 = b0 u + f, so the ESO's f must equal -b0 u
    r = ehalab.simulate("case1-step-100kg", "adrc", overrides=STEP)
    b0 = r.scenario["controller.adrc.b0"]
    k = r.t >= 6.0
    np.testing.assert_allclose(r["f_hat"][k], -b0 * r["u"][k], atol=2e-6)
    assert np.max(np.abs(r["v"][k])) < 1e-4


def test_arc_learns_the_load_force():
    # at rest the load force is what the pressures hold: F_h = A_p p1 - A_r p2 = F_L
    r = ehalab.simulate("case1-step-130kg", "arc",
                        overrides={**STEP, "controller.arc.f0_measured": 0,
                                   "controller.arc.f0": 0.0})
    assert r["f_hat"][0] == 0.0
    assert r["f_hat"][-1] == pytest.approx(1000.0, rel=0.05)


def test_position_only_baselines_track_with_noise():
    ov = {"sensor.position_noise": "5 um", "sensor.position_quantum": "1 um"}
    for ctrl in ("adrc", "vffpi"):
        r = ehalab.simulate("case3-sine", ctrl, overrides=ov)
        e = np.abs(r["x_ref"] - r["x"])[r.t >= 10.0]
        assert np.all(np.isfinite(r["u"])) and e.max() < 2e-3, ctrl


def test_python_pid_with_prefilter_equals_c_pid():
    sc = ehalab.load_scenario("case1-step-100kg", {"sim.duration": "3 s",
                                                   "controller.pid.prefilter_tau": "0.3 s",
                                                   "controller.pid.derivative_filter": "20 ms"})
    a = ehalab.simulate(sc, "pid")
    b = ehalab.simulate(sc, PID.from_scenario(sc))
    for col in ("x", "p1", "u"):
        np.testing.assert_array_equal(a[col], b[col])
    # and the prefilter really acts: no derivative kick, the command starts small
    raw = ehalab.simulate(sc, "pid", overrides={"controller.pid.prefilter_tau": 0})
    assert abs(a["u"][0]) < 0.01 * abs(raw["u"][0])


def test_bad_gain_is_a_clear_error():
    with pytest.raises(ValueError, match=r"controller\.arc\.m0 = 300 kg.*range"):
        ehalab.simulate("case1-step-100kg", "arc", overrides={"controller.arc.m0": "300 kg"})
