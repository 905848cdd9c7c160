"""Linearisation (issue 13, point 7): the hydraulic mode against the hand value
omega_h = sqrt(beta A^2 / (m V)) at the operating position, the input matrix
against the model's equations, the operating points against the simulated run."""

import math
import subprocess
import sys

import numpy as np
import pytest

import ehalab
from conftest import subprocess_env


def _hand(sc, x, sealed):
    v = sc.values
    ap = math.pi / 4 * v["plant.cylinder.piston_diameter"] ** 2
    ar = ap - math.pi / 4 * v["plant.cylinder.rod_diameter"] ** 2
    v1 = v["plant.cylinder.dead_volume_cap"] + ap * x
    v2 = v["plant.cylinder.dead_volume_rod"] + ar * (v["plant.cylinder.stroke"] - x)
    beta, m = v["plant.fluid.bulk_modulus"], v["plant.load.mass"]
    w2 = beta * ap ** 2 / (m * v1) + (beta * ar ** 2 / (m * v2) if sealed else 0.0)
    return math.sqrt(w2), ap, v1


@pytest.mark.parametrize("x_mm", [5, 30, 50, 90])
def test_hydraulic_mode_rod_line_at_tank(x_mm):
    # 1 kN opposing extension: the cap side carries the load, the rod line's POCV is
    # pilot-opened, so only the cap chamber's oil column is a spring
    sys_ = ehalab.linearize("case1-step-100kg", at=f"x={x_mm}mm")
    sc = ehalab.load_scenario("case1-step-100kg")
    wh, _, _ = _hand(sc, x_mm * 1e-3, sealed=False)
    assert sys_.hydraulic_mode.natural_frequency == pytest.approx(wh, rel=0.01)
    valves = {v.name: v.status for v in sys_.operating_point.valves}
    assert valves["pocv2"] == "open" and valves["pocv1"] == "closed"
    assert sys_.operating_point.state["x"] == pytest.approx(x_mm * 1e-3)


def test_hydraulic_mode_both_lines_sealed():
    # no load and the POCVs' pilot set high: both chambers are sealed springs in parallel
    sc = ehalab.load_scenario("case1-step-100kg", {"load.offset": "0 N",
                                                    "plant.pocv.pilot_pressure": "100 bar"})
    sys_ = ehalab.linearize(sc, at="x=40mm")
    wh, _, _ = _hand(sc, 0.04, sealed=True)
    assert sys_.hydraulic_mode.natural_frequency == pytest.approx(wh, rel=0.01)
    assert all(v.status == "closed" for v in sys_.operating_point.valves)


def test_damping_from_viscous_friction():
    # a mass on an oil spring with viscous damping c: zeta = c / (2 m omega_h)
    for c in (0.0, 1000.0, 3000.0):
        sc = ehalab.load_scenario("case1-step-100kg", {"plant.cylinder.viscous_damping": c})
        mode = ehalab.linearize(sc, at="x=50mm").hydraulic_mode
        zeta = c / (2 * sc["plant.load.mass"] * mode.natural_frequency)
        assert mode.damping_ratio == pytest.approx(zeta, rel=0.1, abs=3e-3)


def test_input_matrix_is_the_model():
    sc = ehalab.load_scenario("case1-step-100kg")
    sys_ = ehalab.linearize(sc, at="x=50mm")
    _, ap, v1 = _hand(sc, 0.05, sealed=False)
    v = sc.values
    b = sys_.B
    iv, ip1 = sys_.state_labels.index("v"), sys_.state_labels.index("p1")
    # dp1/dt per rad/s of pump speed: beta eta_v D / (2 pi V1)  [M3, M6]
    dp1_du = v["plant.fluid.bulk_modulus"] * v["plant.pump.volumetric_efficiency"] \
        * v["plant.pump.displacement"] / (2 * math.pi) / v1
    assert b[ip1, 0] == pytest.approx(dp1_du, rel=1e-6)
    assert b[iv, 1] == pytest.approx(-1 / v["plant.load.mass"], rel=1e-6)  # [M9]
    assert sys_.input_labels == ["u", "f_ext"]
    assert sys_.output_labels == ["x", "v", "p1", "p2"]
    assert sys_.units["p1"] == "Pa" and sys_.units["u"] == "rad/s"
    # the low-frequency gain from pump speed to velocity is eta_v D / (2 pi A_p)
    g = sys_[1, 0](1j * 1e-2)
    assert abs(g) == pytest.approx(v["plant.pump.volumetric_efficiency"]
                                   * v["plant.pump.displacement"] / (2 * math.pi * ap), rel=0.01)


def test_operating_point_at_time_is_the_run():
    res = ehalab.simulate("case1-step-100kg", "pid", overrides={"sim.duration": "3 s"})
    op = ehalab.operating_point("case1-step-100kg", at="t=2s", controller="pid")
    k = int(np.argmin(np.abs(res.t - 2.0)))
    assert op.t == pytest.approx(2.0)
    for name in ("x", "v", "p1", "p2"):
        assert op.state[name] == pytest.approx(res[name][k], rel=1e-9, abs=1e-12)
    assert op.u == pytest.approx(res["u"][k], rel=1e-12)
    assert op.f_ext == pytest.approx(1000.0)


def test_servo_dynamics_add_states():
    sys_ = ehalab.linearize("case1-step-100kg", at="x=50mm",
                            overrides={"plant.servo.time_constant": "20 ms"})
    assert sys_.state_labels == ["x", "v", "p1", "p2", "omega"]
    assert np.min(np.abs(sys_.poles() + 50.0)) < 1e-6  # the servo lag, -1/tau
    assert sys_.B[4, 0] == pytest.approx(50.0)
    sys2 = ehalab.linearize("case1-step-100kg", at="x=50mm",
                            overrides={"plant.servo.natural_frequency": "300 rad/s"})
    assert sys2.state_labels[-2:] == ["omega", "servo_omega_dot"]


@pytest.mark.parametrize("at,match", [("x=200mm", "stroke"), ("t=99s", "sim.duration"),
                                      ("y=3", "t=TIME"), ("3 kg", "expected a time"),
                                      ({"t": 1, "x": 2}, "expected")])
def test_bad_operating_point(at, match):
    with pytest.raises(ValueError, match=match):
        ehalab.linearize("case1-step-100kg", at=at)


def test_cli_linearize_and_bode(tmp_path):
    fig = tmp_path / "bode.png"
    p = subprocess.run([sys.executable, "-m", "ehalab", "linearize", "case1-step-100kg", "--at",
                        "x=50mm", "--bode", str(fig)], capture_output=True, text=True,
                       env=subprocess_env())
    assert p.returncode == 0, p.stderr
    wh, _, _ = _hand(ehalab.load_scenario("case1-step-100kg"), 0.05, sealed=False)
    assert f"omega_h = {wh:.5g}"[:-1] in p.stdout  # the hand value, printed to 5 digits
    assert "hand value sqrt(beta A_p^2/(m V1)), rod line at tank" in p.stdout
    assert "pocv2 open" in p.stdout and "damping ratio" in p.stdout
    from matplotlib.image import imread

    img = imread(fig)
    assert img.shape[0] > 500 and img.shape[1] > 1000  # 150 dpi, two columns
    assert np.std(img[..., :3]) > 0.05  # not blank


def test_hydraulic_mode_cap_line_at_tank():
    # a 1 kN pull (load assisting extension): the rod side carries it and POCV 1 is
    # pilot-opened, so the rod chamber's oil column is the spring
    sc = ehalab.load_scenario("case1-step-100kg", {"load.offset": "-1 kN"})
    sys_ = ehalab.linearize(sc, at="x=50mm")
    v = sc.values
    ap = math.pi / 4 * v["plant.cylinder.piston_diameter"] ** 2
    ar = ap - math.pi / 4 * v["plant.cylinder.rod_diameter"] ** 2
    v2 = v["plant.cylinder.dead_volume_rod"] + ar * (v["plant.cylinder.stroke"] - 0.05)
    wh = math.sqrt(v["plant.fluid.bulk_modulus"] * ar ** 2 / (v["plant.load.mass"] * v2))
    assert sys_.hydraulic_mode.natural_frequency == pytest.approx(wh, rel=0.01)
    assert sys_.operating_point.state["p2"] == pytest.approx(1000 / ar, rel=1e-6)
    from ehalab.analysis.linearize import hand_frequency

    assert hand_frequency(sc, sys_.operating_point)[0] == pytest.approx(wh, rel=1e-12)


@pytest.mark.parametrize("circuit", ["eha-paper", "eha-accumulator", "eha-double-rod",
                                     "valve-cylinder"])
def test_every_bundled_circuit_linearises(circuit):
    from ehalab.analysis.linearize import hand_frequency

    sys_ = ehalab.linearize(f"{circuit}-openloop", at="x=50mm")
    assert sys_.output_labels == ["x", "v", "p1", "p2"]
    assert np.all(np.isfinite(sys_.A)) and np.all(np.isfinite(sys_.B))
    mode = sys_.hydraulic_mode
    assert 50 < mode.natural_frequency < 1000 and 0 < mode.damping_ratio < 0.2
    sc = ehalab.load_scenario(f"{circuit}-openloop")
    wh, _ = hand_frequency(sc.with_overrides({"plant.initial.position": 0.05}),
                           sys_.operating_point)
    if circuit in ("eha-paper", "eha-accumulator"):  # pump-fed single rod: the hand value
        assert mode.natural_frequency == pytest.approx(wh, rel=0.01)
    assert sys_.units["u"] == sc.circuit.command[0]
