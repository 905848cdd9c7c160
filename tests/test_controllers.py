"""Closed-loop behaviour of the built-in controllers (issue 3, point 5) and the
user-controller protocol (point 7)."""

import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ehalab
from conftest import subprocess_env
from ehalab.analysis import metrics
from ehalab.model import core as _core
from ehalab.sim.controllers import PID, Builtin

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def case1():
    sc = ehalab.load_scenario("case1-step-100kg")
    return {c: ehalab.simulate(sc, c) for c in ("pid", "afsmc")}


def test_afsmc_step_no_overshoot_and_faster_than_pid(case1):
    info = {c: metrics.step_info(r.t, r["x"], 0.0, 0.01, 0.05) for c, r in case1.items()}
    assert info["afsmc"].overshoot <= 2.0
    assert info["pid"].overshoot >= 10.0
    assert info["afsmc"].settling_time * 3 <= info["pid"].settling_time


def test_case4_asmc_chatters(tmp_path):
    sc = ehalab.load_scenario("case4-afsmc-vs-asmc", {"sim.duration": "12 s"})
    tv = {c: metrics.total_variation(ehalab.simulate(sc, c)["u"]) for c in ("asmc", "afsmc")}
    assert tv["asmc"] >= 3 * tv["afsmc"]


def test_internals_are_recorded(case1):
    r = case1["afsmc"]
    for col in ("s", "u_eq", "u_hit", "r_hat", "f_hat", "saturated"):
        assert col in r.data
    assert np.all(r["r_hat"] > 0)
    # u = sat(u_eq + u_hit)
    raw = r["u_eq"] + r["u_hit"]
    np.testing.assert_allclose(r["u_raw"], raw, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(r["u"], np.clip(raw, -104.72, 104.72), atol=1e-3)


def test_r_hat_never_decreases_without_leakage():
    r = ehalab.simulate("case3-sine", "afsmc", overrides={"sim.duration": "8 s",
                                                          "controller.afsmc.r_max": 10})
    assert np.all(np.diff(r["r_hat"]) >= 0)
    r2 = ehalab.simulate("case3-sine", "afsmc", overrides={
        "sim.duration": "8 s", "controller.afsmc.r_max": 10, "controller.afsmc.sigma_r": 0.5})
    assert np.any(np.diff(r2["r_hat"]) < 0)


def test_projection_bounds_r_hat():
    r = ehalab.simulate("case4-afsmc-vs-asmc", "afsmc", overrides={"sim.duration": "6 s"})
    assert r["r_hat"].max() <= r.scenario["controller.afsmc.r_max"] + 1e-15


@pytest.mark.parametrize("scenario,ctrl", [("case1-step-100kg", "pid"),
                                           ("case1-step-100kg", "afsmc"),
                                           ("case4-afsmc-vs-asmc", "asmc"),
                                           ("case3-sine", "smc")])
def test_python_driven_loop_equals_c_loop(scenario, ctrl):
    sc = ehalab.load_scenario(scenario, {"sim.duration": "2 s"})
    a = ehalab.simulate(sc, ctrl)
    b = ehalab.simulate(sc, Builtin(ctrl, sc))
    for col in ("x", "v", "p1", "p2", "u", "s", "r_hat", "f_hat"):
        np.testing.assert_array_equal(a[col], b[col])


def test_python_pid_equals_c_pid():
    sc = ehalab.load_scenario("case1-step-130kg", {"sim.duration": "5 s"})
    a = ehalab.simulate(sc, "pid")
    b = ehalab.simulate(sc, PID.from_scenario(sc))
    for col in ("x", "p1", "p2", "u"):
        assert np.max(np.abs(a[col] - b[col])) <= 1e-12 * max(1.0, np.ptp(a[col]))


def test_position_only_sensing_with_noise_still_tracks():
    ov = {"controller.afsmc.sensing": 1, "sensor.position_noise": "5 um",
          "sensor.position_quantum": "1 um", "sim.duration": "20 s"}
    r = ehalab.simulate("case3-sine", "afsmc", overrides=ov)
    assert np.all(np.isfinite(r["u"]))
    e = np.abs(r["x_ref"] - r["x"])[r.t >= 10]
    assert e.max() < 3e-3
    # the controller saw the noisy, quantised position
    q = r["x_meas"] / 1e-6
    np.testing.assert_allclose(q, np.round(q), atol=1e-6)
    assert np.std(r["x_meas"] - r["x"]) > 1e-6


def test_bad_controller_parameter_names_key():
    with pytest.raises(ehalab.ScenarioError, match="controller.afsmc.lambda"):
        ehalab.simulate("case3-sine", "afsmc", overrides={"controller.afsmc.lambda": -1})
    with pytest.raises(ValueError, match="mf_b"):
        ehalab.simulate("case3-sine", "afsmc", overrides={"controller.afsmc.mf_b1": 0.8,
                                                          "controller.afsmc.mf_b2": 0.7})


def test_user_controller_from_file_via_cli(tmp_path):
    # the example as a user gets it from the installed package
    src = tmp_path / "my_controller.py"
    p = subprocess.run([sys.executable, "-m", "ehalab", "example", "custom_controller"],
                       capture_output=True, text=True, env=subprocess_env())
    assert p.returncode == 0, p.stderr
    src.write_text(p.stdout)
    out = tmp_path / "r.csv"
    cmd = [sys.executable, "-m", "ehalab", "run", "case3-sine", "--controller",
           f"{src}:FeedforwardPI", "--set", "sim.duration=6s", "-o", str(out)]
    p = subprocess.run(cmd, capture_output=True, text=True, env=subprocess_env())
    assert p.returncode == 0, p.stderr
    import pandas as pd

    df = pd.read_csv(out)
    assert len(df) == 601
    assert np.abs(df["x_ref"] - df["x"]).iloc[300:].max() < 5e-3


def _feedforward_pi():
    from ehalab.example import example_path

    spec = importlib.util.spec_from_file_location("custom_controller", example_path("custom_controller"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.FeedforwardPI


def test_user_controller_object_via_api():
    ffpi = _feedforward_pi()
    sc = ehalab.load_scenario("case3-sine", {"sim.duration": "4 s"})
    r = ehalab.simulate(sc, controller=ffpi.from_scenario(sc, kp=800.0))
    assert r.controller == "feedforward-pi"
    assert np.all(np.isfinite(r["x"]))


def test_feedforward_reads_the_geometry_from_the_scenario():
    # a larger piston needs proportionally more pump speed for the same piston speed:
    # with the feed-forward from the scenario, tracking stays as good
    ffpi = _feedforward_pi()
    errs = []
    for d in ("20 mm", "28 mm"):
        sc = ehalab.load_scenario("case3-sine", {"plant.cylinder.piston_diameter": d,
                                                 "sim.duration": "10 s"})
        c = ffpi.from_scenario(sc, ki=0.0)
        ap = math.pi / 4 * sc["plant.cylinder.piston_diameter"] ** 2
        assert c.k_v == pytest.approx(0.95 * 24e-6 / (2 * math.pi) / ap)
        r = ehalab.simulate(sc, controller=c)
        errs.append(np.max(np.abs(r["x_ref"] - r["x"])[r.t > 5]))
    assert errs[1] < 1.5 * errs[0]


def _embedded_vector(k):
    # the formulas of examples/embedded/main.c, evaluated with the same libm
    w = 2.0 * 3.14159265358979323846 * 0.5
    t = k * 0.01
    sn, cs = math.sin(w * t), math.cos(w * t)
    sl, cl = math.sin(w * t - 0.15), math.cos(w * t - 0.15)
    sh, ch = math.sin(23.0 * t), math.cos(23.0 * t)
    m = _core.Meas()
    m.t = t
    m.r[0] = 0.05 + 0.02 * sn + (0.01 if k >= 200 else 0.0)
    m.r[1] = 0.02 * w * cs
    m.r[2] = -0.02 * w * w * sn
    m.r[3] = -0.02 * w * w * w * cs
    m.x = 0.05 + 0.019 * sl + 2e-4 * sh
    m.v = 0.019 * w * cl + 2e-4 * 23.0 * ch
    m.a = -0.019 * w * w * sl - 2e-4 * 23.0 * 23.0 * sh
    m.p1 = 3.18e6 + 1e5 * math.sin(3.0 * t)
    return m


def test_embedded_build_matches_package_bitwise(tmp_path):
    build = tmp_path / "emb"
    p = subprocess.run(["make", "-s", "-C", str(ROOT / "examples" / "embedded"),
                        f"BUILD={build}", "run"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    lines = [ln.split() for ln in p.stdout.splitlines() if ln.strip()]
    names = ("pid", "asmc", "afsmc", "adrc", "arc", "vffpi", "mpc")
    assert len(lines) == 400 * len(names)
    for name in names:
        ctrl = Builtin(name, dt=0.01)
        ctrl.reset()
        mine = [ctrl.step_raw(_embedded_vector(k)) for k in range(400)]
        theirs = [float(v) for n, _, v in lines if n == name]
        assert mine == theirs, name
    p = subprocess.run(["make", "-s", "-C", str(ROOT / "examples" / "embedded"),
                        f"BUILD={build}", "run-float"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
