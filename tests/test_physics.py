"""Physics of the plant against known truths (issue 2, point 8)."""

import math

import numpy as np
import pytest

import ehalab
from ehalab.model import core as _core
from ehalab.reference.refmodel import PAPER_STATES, CoreRHS, python_rhs

RPM = 2 * math.pi / 60


def _geometry(sc):
    v = sc.values
    ap = math.pi / 4 * v["plant.cylinder.piston_diameter"] ** 2
    ar = ap - math.pi / 4 * v["plant.cylinder.rod_diameter"] ** 2
    return ap, ar


@pytest.fixture(scope="module")
def plateau_run():
    # +-100 rpm plateaus long enough for the hydraulic ringing to die out
    ov = {"plant.initial.position": "20 mm", "command.times": ["0.2 s", "0.8 s", "1.0 s", "1.6 s"],
          "sim.duration": "1.8 s"}
    return ehalab.simulate("openloop-speed-profile", overrides=ov)


@pytest.mark.parametrize("window,sign", [((0.5, 0.8), 1), ((1.3, 1.6), -1)])
def test_speed_pressures_under_opposing_load(plateau_run, window, sign):
    r = plateau_run
    sc = r.scenario
    ap, ar = _geometry(sc)
    v = sc.values
    m = (r.t >= window[0]) & (r.t < window[1])
    v_mean = np.mean(r["v"][m])
    expected = v["plant.pump.volumetric_efficiency"] * v["plant.pump.displacement"] * 100 / 60 / ap
    assert v_mean == pytest.approx(sign * expected, rel=0.01)
    p2 = np.mean(r["p2"][m])
    assert abs(p2 - v["plant.tank.pressure"]) < 1e5
    f = 1000.0 + v["plant.cylinder.viscous_damping"] * v_mean
    assert np.mean(r["p1"][m]) == pytest.approx(f / ap + ar * p2 / ap, rel=0.03)


def test_steady_p1_matches_paper_force_balance(plateau_run):
    # 1 kN on the 20 mm piston: 31.8 bar at rest (the paper reports 31.5 bar)
    r = plateau_run
    assert r["p1"][0] == pytest.approx(1000 / (math.pi * 0.01 ** 2), rel=1e-9)
    assert r["p1"][0] / 1e5 == pytest.approx(31.5, abs=0.5)


# the hydraulic natural frequency of the linear model against its hand values:
# tests/test_linearize.py (one Jacobian, ehalab.linearize)


def test_ringing_frequency_matches_linear_model():
    # friction off: the pressure ringing after a speed step has the hydraulic frequency
    sc = ehalab.load_scenario("openloop-speed-profile", {
        "plant.cylinder.viscous_damping": 0, "plant.initial.position": "30 mm",
        "sim.sample_time": "0.5 ms", "sim.duration": "0.35 s"})
    r = ehalab.simulate(sc)
    m = (r.t > 0.21) & (r.t < 0.35)
    p = r["p1"][m] - np.mean(r["p1"][m])
    t = r.t[m]
    zc = t[1:][np.diff(np.sign(p)) != 0]
    period = 2 * np.mean(np.diff(zc))
    ap, _ = _geometry(sc)
    x = np.mean(r["x"][m])
    v1 = 50e-6 + ap * x
    wn = math.sqrt(1.5e9 * ap ** 2 / (100 * v1))
    assert 2 * math.pi / period == pytest.approx(wn, rel=0.03)


def test_volume_balance_closes():
    # fluid delivered into each chamber (at reference density) equals the change
    # of V exp(p / beta): the pressure equations conserve mass exactly
    sc = ehalab.load_scenario("openloop-speed-profile",
                              {"sim.rtol": 1e-9, "plant.pump.leakage_coefficient": 1e-12,
                               "plant.cylinder.leakage_resistance": 1e12})
    r = ehalab.simulate(sc)
    beta = sc["plant.fluid.bulk_modulus"]
    pumped = r["vol_pump_abs"][-1]
    assert pumped > 1e-5
    for i in (1, 2):
        stored = r[f"v{i}"] * np.exp(r[f"p{i}"] / beta)
        delivered = r[f"vol_ref{i}"]
        assert abs((stored[-1] - stored[0]) - delivered[-1]) < 1e-6 * pumped
    # and the individual flows add up (chamber 1): pump + pocv1 - relief1 - leak
    # (to within the liquid's compressibility, exp(p / beta) - 1 < 0.5 %)
    q = r["vol_pump"] + r["vol_pocv1"] - r["vol_relief1"] - r["vol_leak"]
    assert abs(q[-1] - r["vol_ref1"][-1]) < 5e-3 * pumped
    q2 = -r["vol_pump"] + r["vol_pocv2"] - r["vol_relief2"] + r["vol_leak"]
    assert abs(q2[-1] - r["vol_ref2"][-1]) < 5e-3 * pumped


@pytest.mark.parametrize("speed", ["1000 rpm", "-1000 rpm"])
def test_end_stops_hold_at_full_speed(speed):
    r = ehalab.simulate("openloop-speed-profile", overrides={
        "command.kind": "const", "command.offset": speed, "sim.duration": "0.5 s"})
    L = r.scenario["plant.cylinder.stroke"]
    assert r["x"].max() <= L + 1e-3
    assert r["x"].min() >= -1e-3
    # the relief valve caps the pressure near its setting
    assert max(r["p1"].max(), r["p2"].max()) < 55e5


def test_no_pressure_below_vapour_pressure():
    # a make-up valve that cannot open: the suction line cavitates
    sc = ehalab.load_scenario("openloop-speed-profile", {
        "command.kind": "const", "command.offset": "300 rpm", "sim.duration": "0.3 s",
        "plant.pocv.cracking_pressure": "5 bar", "load.offset": "0 N",
        "plant.initial.position": "20 mm"})
    r = ehalab.simulate(sc)
    pv = sc["plant.fluid.vapour_pressure"] - sc["plant.fluid.atmospheric_pressure"]
    assert r["p2"].min() < pv + 0.05e5  # it did reach the vapour region
    assert r["p2"].min() >= pv - 100.0  # ...and never went below (100 Pa numerical margin)


def test_python_transcription_matches_core_rhs():
    sc = ehalab.load_scenario("case1-step-100kg", {
        "plant.fluid.air_fraction": 0.01, "plant.cylinder.coulomb_friction": "50 N",
        "plant.cylinder.static_friction": "80 N", "plant.pump.leakage_coefficient": 1e-12,
        "load.kind": "sine", "load.amplitude": "1 kN", "load.frequency": "0.5 Hz"})
    core = CoreRHS(sc)
    p = {k[0]: sc.values[f"plant.{k[0]}"] for k in sc.circuit.params}
    rng = np.random.default_rng(1)
    # the transcription's state order, by the circuit's state names
    idx = [core.model.state_names.index(n) for n in PAPER_STATES]
    for _ in range(200):
        y = np.zeros(core.model.n_state)
        y[:4] = [rng.uniform(-0.002, 0.102), rng.normal(0, 0.2), rng.uniform(-0.99e5, 60e5),
                 rng.uniform(-0.99e5, 60e5)]
        u = rng.normal(0, 80)
        t = rng.uniform(0, 5)
        a = core(t, y, u)[idx]
        b = python_rhs(p, t, y[idx], u, core.force(t))
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(a).max())


def test_entrained_air_softens_the_fluid():
    sc = ehalab.load_scenario("case1-step-100kg", {"plant.fluid.air_fraction": 0.01})
    core = CoreRHS(sc)
    v = sc.values

    def b(p):
        return _core.lib.eha_bulk_modulus(
            p, *(v[f"plant.fluid.{k}"] for k in ("bulk_modulus", "air_fraction", "polytropic_index",
                                                   "atmospheric_pressure", "vapour_pressure",
                                                   "cavitation_transition")))

    lo, hi = b(1e5), b(100e5)
    del core
    assert lo < 0.3 * 1.5e9 < hi < 1.5e9
