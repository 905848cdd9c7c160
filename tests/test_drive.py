"""The drive (issue 19): the servo motor and the pump on its shaft against hand
calculations (docs/model.md [D1]-[D4], [P2]-[P4]): steady current = load torque
/ k_t, pump torque = D dp / (2 pi eta_hm) + friction, the pressure-driven slip,
the speed under the current limit and under the bus voltage, the speed-loop
bandwidth; the eha-drive scenarios and columns of DESIGN.md's interfaces."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ehalab

TWO_PI = 2 * math.pi


def _v(sc, key):
    return sc.values[key]


def _run(name, over=None, ctl=None):
    sc = ehalab.load_scenario(name, over or {})
    return sc, ehalab.simulate(sc, ctl).to_dataframe()


def _at(df, t):
    return df.iloc[int(np.argmin(np.abs(df["t"].to_numpy() - t)))]


def test_eha_drive_interface():
    sc = ehalab.load_scenario("eha-drive-openloop")
    assert sc.circuit.name == "eha-drive"
    for col in ("t", "x_ref", "x", "v", "p1", "p2", "omega", "u", "f_ext", "i_m", "tau_m", "p_el"):
        assert col in sc.circuit.columns
    for k in ("torque_constant", "resistance", "inductance", "inertia", "current_limit",
              "bus_voltage", "speed_bandwidth"):
        assert f"plant.motor.{k}" in sc.values
    assert "plant.pump.hydromechanical_efficiency" in sc.values
    from ehalab.model.scenario import list_scenarios

    names = list_scenarios()
    assert {"eha-drive-openloop", "eha-drive-step", "eha-drive-sine"} <= set(names)


def _pump_torque(sc, dp, w):
    d = _v(sc, "plant.pump.displacement") / TWO_PI
    th = math.tanh(w / _v(sc, "plant.pump.friction_smoothing_speed"))
    eta = _v(sc, "plant.pump.hydromechanical_efficiency")
    return d * (dp + (1 / eta - 1) * abs(dp) * th) + _v(sc, "plant.pump.viscous_friction") * w \
        + _v(sc, "plant.pump.coulomb_friction") * th


def _motor_friction(sc, w):
    return _v(sc, "plant.motor.viscous_friction") * w + _v(sc, "plant.motor.coulomb_friction") \
        * math.tanh(w / _v(sc, "plant.motor.friction_smoothing_speed"))


def test_steady_current_is_load_torque_over_kt_and_pump_torque_by_hand():
    sc, df = _run("eha-drive-openloop")
    r = _at(df, 0.45)  # 100 rpm held since 0.2 s: steady
    w, dp = r["omega"], r["p1"] - r["p2"]
    assert w == pytest.approx(100 * TWO_PI / 60, rel=1e-4)  # the PI holds the command
    # pumping (w > 0, dp > 0): D dp / (2 pi eta_hm) + b w + tau_c
    d = _v(sc, "plant.pump.displacement") / TWO_PI
    tau_hand = d * dp / _v(sc, "plant.pump.hydromechanical_efficiency") \
        + _v(sc, "plant.pump.viscous_friction") * w + _v(sc, "plant.pump.coulomb_friction")
    assert r["tau_pump"] == pytest.approx(tau_hand, rel=1e-6)
    load = tau_hand + _motor_friction(sc, w)
    assert r["i_m"] == pytest.approx(load / _v(sc, "plant.motor.torque_constant"), rel=1e-4)
    assert r["tau_m"] == pytest.approx(load, rel=1e-4)
    # electrical power: back-EMF power plus copper loss
    kt, res = _v(sc, "plant.motor.torque_constant"), _v(sc, "plant.motor.resistance")
    assert r["p_el"] == pytest.approx(kt * w * r["i_m"] + res * r["i_m"] ** 2, rel=1e-9)


def test_the_motor_holds_the_load_from_t0_and_slip_follows_pressure():
    sc, df = _run("eha-drive-openloop")
    r0 = df.iloc[0]
    # at rest in equilibrium the drive already holds the pump's torque D dp / 2 pi
    d = _v(sc, "plant.pump.displacement") / TWO_PI
    assert r0["i_m"] * _v(sc, "plant.motor.torque_constant") == pytest.approx(
        d * (r0["p1"] - r0["p2"]), rel=1e-9)
    # speed held at 0: the load sinks through the pump's pressure-driven slip and the
    # cylinder's leakage, A_p v = -(C_s + 1 / R_l) dp (steady p1: no compression)
    r = _at(df, 0.15)
    ap = math.pi / 4 * _v(sc, "plant.cylinder.piston_diameter") ** 2
    dp = r["p1"] - r["p2"]
    leak = _v(sc, "plant.pump.leakage_coefficient") + 1 / _v(sc, "plant.cylinder.leakage_resistance")
    assert abs(r["omega"]) < 1e-3
    assert r["v"] * ap == pytest.approx(-leak * dp, rel=2e-3)
    # overrunning (-100 rpm, load pushing): the slip adds to the retraction,
    # faster than ideal D n / A_p (the speed-factor pump made it slower)
    r = _at(df, 0.9)
    ideal = _v(sc, "plant.pump.displacement") * 100 / 60
    dp = r["p1"] - r["p2"]
    assert -r["v"] * ap > ideal
    assert -r["v"] * ap == pytest.approx(ideal + leak * dp, rel=5e-3)


def _bare_motor(over):
    """eha-drive with a vanishing pump (no hydraulic torque) and no load."""
    base = {"plant.pump.displacement": 1e-9, "plant.pump.leakage_coefficient": 0.0,
            "load.offset": 0.0, "plant.motor.tuning_inertia": 0.0, "command.kind": "const",
            "command.times": [], "command.values": []}
    base.update(over)
    return base


def test_speed_under_the_current_limit():
    # a step to 1000 rpm: the PI asks for far more than 2 A, the shaft accelerates at
    # (k_t I_max - friction) / J until the speed loop takes over
    sc, df = _run("eha-drive-openloop", _bare_motor({"command.offset": "1000 rpm",
                                                     "plant.motor.current_limit": "2 A",
                                                     "sim.duration": "0.3 s"}))
    kt, j = _v(sc, "plant.motor.torque_constant"), _v(sc, "plant.motor.inertia")
    lim = df[(df["motor_i_lim"] == 1) & (df["t"] > 0.005)]
    assert len(lim) > 5 and np.allclose(lim["i_m"], 2.0, rtol=1e-12, atol=0)
    t0, t1 = lim["t"].iloc[0], lim["t"].iloc[-1]
    w0, w1 = lim["omega"].iloc[0], lim["omega"].iloc[-1]
    # integrate dw/dt = (k_t I - b w - tau_c - pump friction) / J between the two rows
    b = _v(sc, "plant.motor.viscous_friction") + _v(sc, "plant.pump.viscous_friction")
    tc = _v(sc, "plant.motor.coulomb_friction") + _v(sc, "plant.pump.coulomb_friction")
    w_inf = (kt * 2.0 - tc) / b
    hand = w_inf + (w0 - w_inf) * math.exp(-b / j * (t1 - t0))
    assert w1 == pytest.approx(hand, rel=1e-4)
    assert df["omega"].iloc[-1] == pytest.approx(1000 * TWO_PI / 60, rel=1e-3)


def test_speed_under_the_bus_voltage():
    # 60 V bus: no more than (V - R i) / k_e, i the friction's current
    sc, df = _run("eha-drive-openloop", _bare_motor({"command.offset": "1000 rpm",
                                                     "plant.motor.bus_voltage": "60 V",
                                                     "sim.duration": "0.5 s"}))
    kt, res = _v(sc, "plant.motor.torque_constant"), _v(sc, "plant.motor.resistance")
    w = df["omega"].iloc[-1]
    fr = _motor_friction(sc, w) + _pump_torque(sc, 0.0, w)
    assert df["motor_v_lim"].iloc[-1] == 1
    assert w == pytest.approx((60.0 - res * fr / kt) / kt, rel=1e-6)
    assert w < 1000 * TWO_PI / 60


def test_speed_loop_bandwidth_from_the_linearised_drive():
    control = pytest.importorskip("control")
    # unloaded and without Coulomb friction (at rest its tanh acts as a large viscous term)
    sc = ehalab.load_scenario("eha-drive-openloop", _bare_motor({
        "plant.motor.coulomb_friction": 0.0, "plant.pump.coulomb_friction": 0.0}))
    sys = ehalab.linearize(sc)
    assert {"omega", "motor_z"} <= set(sys.state_labels)  # the drive's states are in it
    k = sys.state_labels.index("omega")
    c = np.zeros((1, sys.nstates))
    c[0, k] = 1.0
    t = control.ss(sys.A, sys.B[:, :1], c, 0)
    wb = _v(sc, "plant.motor.speed_bandwidth")
    mag = abs(complex(t(1j * wb)[0, 0]) if np.ndim(t(1j * wb)) else t(1j * wb))
    # the friction's viscous part and the vanishing pump shift it by well under 1 %
    assert mag == pytest.approx(1 / math.sqrt(2), rel=1e-2)
    assert abs(complex(np.squeeze(t(1j * 1e-3)))) == pytest.approx(1.0, rel=1e-3)


def test_inductance_gives_the_current_loop_and_the_same_steady_state():
    sc, df = _run("eha-drive-openloop", {"plant.motor.inductance": "10 mH"})
    _, d0 = _run("eha-drive-openloop")
    r, r0 = _at(df, 0.45), _at(d0, 0.45)
    assert r["i_m"] == pytest.approx(r0["i_m"], rel=1e-4)
    assert r["omega"] == pytest.approx(r0["omega"], rel=1e-5)


@pytest.mark.parametrize("scenario", ["eha-drive-step", "eha-drive-sine"])
def test_controllers_run_on_eha_drive_unchanged(scenario):
    sc = ehalab.load_scenario(scenario)
    for ctrl in sc["compare"]:
        df = ehalab.simulate(sc, ctrl).to_dataframe()
        assert np.isfinite(df[["x", "omega", "i_m", "p_el"]].to_numpy()).all()
        # omega is the measured shaft speed, not the command
        assert not np.allclose(df["omega"], df["u"])
    if scenario == "eha-drive-step":  # AFSMC within 1 mm of the 50 mm step at the end
        df = ehalab.simulate(sc, "afsmc").to_dataframe()
        assert abs(df["x"].iloc[-1] - 0.05) < 1e-3
