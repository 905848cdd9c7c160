"""Circuits (issue 9): circuit files and their load-time checks, the bundled
circuits against hand calculations (steady speeds and pressures, volume
balance, hydraulic natural frequency), the pilot ratio of the POCV."""

import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ehalab
from conftest import subprocess_env
from ehalab.model import core as _core
from ehalab.model.circuit import CircuitError, list_circuits, load_circuit
from ehalab.model.scenario import ScenarioError, list_scenarios
from ehalab.reference.refmodel import CoreRHS
from ehalab.sim.result import CSV_COLUMNS

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ["eha-accumulator", "eha-double-rod", "eha-drive", "eha-paper", "valve-cylinder",
           "valve-cylinder-fixed-pump"]


def _areas(v):
    ap = math.pi / 4 * v["plant.cylinder.piston_diameter"] ** 2
    return ap, ap - math.pi / 4 * v["plant.cylinder.rod_diameter"] ** 2


def _pump_flow(v, rpm):
    return v["plant.pump.volumetric_efficiency"] * v["plant.pump.displacement"] * rpm / 60


def _outputs(core, y, u, f=0.0):
    """The model's outputs at (y, u, f) by name."""
    out = np.zeros(core.model.n_out)
    inp = np.array([u, f])
    yy = np.ascontiguousarray(y, dtype=float)
    assert _core.lib.eha_model_outputs(core.plant, 0.0, _core.dptr(yy), _core.dptr(inp),
                                       _core.dptr(out)) == 0
    return dict(zip([o[0] for o in core.model.outputs], out))


# ---------------------------------------------------------------- files and checks


def test_bundled_circuits_and_their_openloop_scenarios():
    assert list_circuits() == BUNDLED
    for c in BUNDLED:
        assert f"{c}-openloop" in list_scenarios()
        sc = ehalab.load_scenario(f"{c}-openloop")
        assert sc.circuit.name == c
        for col in CSV_COLUMNS:
            assert col in sc.circuit.columns


def test_c_test_fixture_is_the_paper_circuit():
    text = (ROOT / "core" / "tests" / "eha_paper.h").read_text()
    lines = re.findall(r'^\s+"(.*)\\n"$', text, re.M)
    assert "\n".join(lines) + "\n" == load_circuit("eha-paper").netlist


def test_paper_keys_unchanged_for_eha_paper():
    keys = {f"plant.{k[0]}" for k in load_circuit("eha-paper").params}
    doc = (ROOT / "docs" / "scenario-reference.md").read_text()
    for k in ("plant.load.mass", "plant.fluid.bulk_modulus", "plant.pump.displacement",
              "plant.cylinder.leakage_resistance", "plant.pocv.pilot_ratio",
              "plant.pocv.pilot_pressure", "plant.relief.pressure", "plant.tank.pressure",
              "plant.initial.equilibrium", "plant.initial.p1", "plant.servo.max_speed"):
        assert k in keys and f"`{k}`" in doc


GOOD = """
[components.mass]
type = "mass"
rod = "r"
force = "@f"
[components.a]
type = "volume"
n = "A"
[components.t]
type = "tank"
n = "T"
[components.relief]
type = "relief"
in = "A"
out = "T"
[components.cyl]
type = "cylinder"
a = "A"
b = "B"
rod = "r"
[components.b]
type = "volume"
n = "B"
[components.leak]
type = "orifice"
a = "B"
b = "T"
[outputs]
x = "mass.x"
"""


def _write(tmp_path, text, name="c.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_a_good_file_loads(tmp_path):
    c = load_circuit(_write(tmp_path, GOOD))
    assert "x" in c.columns and "relief_q" in c.columns
    assert {"plant.leak.area", "plant.relief.pressure"} <= {f"plant.{k[0]}" for k in c.params}


@pytest.mark.parametrize("edit,words", [
    (lambda s: s.replace('in = "A"\n', ""), ["relief", "port 'in'", "not connected"]),
    (lambda s: s.replace('[components.b]\ntype = "volume"\nn = "B"\n', ""),
     ["node B", "no volume"]),
    (lambda s: s.replace('rod = "r"\n[components.b]', 'rod = "A"\n[components.b]'),
     ["node A", "cyl.rod", "type mismatch"]),
    (lambda s: s + '[components.relief]\ntype = "relief"\nin = "A"\nout = "T"\n',
     ["duplicate name", "relief"]),
    (lambda s: s + '[defaults]\n"cyl.stroke" = "200 kg"\n', ["cyl.stroke", "kg"]),
    (lambda s: s.replace('type = "orifice"', 'type = "orifise"'), ["leak", "orifise"]),
    (lambda s: s.replace('out = "T"', 'out = "T2"'), ["node T2", "only port relief.out"]),
    (lambda s: s.replace('x = "mass.x"', 'x = "mass.position"'), ["mass", "position"]),
    (lambda s: s.replace('n = "T"', 'n = "T"\nbogus = 1'), ["component t", "bogus"]),
])
def test_each_kind_of_mistake_is_named(tmp_path, edit, words):
    with pytest.raises(CircuitError) as e:
        load_circuit(_write(tmp_path, edit(GOOD)))
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_cli_circuits_and_check(tmp_path):
    def run(*args):
        return subprocess.run([sys.executable, "-m", "ehalab", *args], capture_output=True,
                              text=True, env=subprocess_env(), timeout=120)

    r = run("circuits")
    assert r.returncode == 0 and all(c in r.stdout for c in BUNDLED)
    r = run("circuits", "--components")
    assert r.returncode == 0 and "valve43" in r.stdout and "accumulator" in r.stdout
    r = run("circuit", "check", str(_write(tmp_path, GOOD)))
    assert r.returncode == 0 and "ok" in r.stdout
    r = run("circuit", "check", str(_write(tmp_path, GOOD.replace('in = "A"\n', ""), "bad.toml")))
    assert r.returncode == 2 and "not connected" in r.stderr and "Traceback" not in r.stderr


def test_scenario_names_a_circuit_file_relative_to_itself(tmp_path):
    _write(tmp_path, GOOD, "mine.toml")
    s = _write(tmp_path, 'circuit = "mine.toml"\n[plant]\nleak.area = "1 mm**2"\n'
                         '[sim]\nduration = "0.05 s"\n', "run.toml")
    sc = ehalab.load_scenario(s)
    assert sc["plant.leak.area"] == pytest.approx(1e-6)
    with pytest.raises(ScenarioError, match="plant.pump.displacement"):
        ehalab.load_scenario(s, {"plant.pump.displacement": "24 cc/rev"})
    r = ehalab.simulate(sc, "openloop")
    assert np.all(np.isfinite(r["x"])) and r["omega"].max() == 0.0  # no servo: omega = 0


# ---------------------------------------------------------------- hand calculations


@pytest.fixture(scope="module")
def plateau():
    # +-100 rpm plateaus long enough for the ringing to die out, short enough to
    # stay off the end stops
    ov = {"command.times": ["0.2 s", "0.8 s", "1.0 s", "1.6 s"], "sim.duration": "1.8 s",
          "plant.initial.position": "20 mm"}
    ov2 = dict(ov, **{"command.times": ["0.2 s", "0.6 s", "0.8 s", "1.2 s"],
                      "sim.duration": "1.3 s"})
    return {"eha-accumulator": ehalab.simulate("eha-accumulator-openloop", overrides=ov),
            "eha-double-rod": ehalab.simulate("eha-double-rod-openloop", overrides=ov2)}


@pytest.mark.parametrize("window,sign", [((0.35, 0.6), 1), ((0.95, 1.2), -1)])
def test_double_rod_speed_and_pressures(plateau, window, sign):
    r = plateau["eha-double-rod"]
    v = r.scenario.values
    _, ar = _areas(v)
    m = (r.t >= window[0]) & (r.t < window[1])
    vm = np.mean(r["v"][m])
    assert vm == pytest.approx(sign * _pump_flow(v, 100) / ar, rel=0.01)
    f = v["load.offset"] + v["plant.cylinder.viscous_damping"] * vm
    assert np.mean(r["p1"][m] - r["p2"][m]) == pytest.approx(f / ar, rel=0.03)
    assert r["p1"][0] == pytest.approx(v["load.offset"] / ar, rel=1e-9) and r["p2"][0] == 0.0


@pytest.mark.parametrize("window,sign", [((0.5, 0.8), 1), ((1.3, 1.6), -1)])
def test_accumulator_speed_and_pressures(plateau, window, sign):
    r = plateau["eha-accumulator"]
    v = r.scenario.values
    ap, ar = _areas(v)
    m = (r.t >= window[0]) & (r.t < window[1])
    vm = np.mean(r["v"][m])
    # the cap side carries the load both ways: eta D n / A_p, the rod line at p_acc
    assert vm == pytest.approx(sign * _pump_flow(v, 100) / ap, rel=0.01)
    p2 = np.mean(r["p2"][m])
    assert abs(p2 - np.mean(r["p_acc"][m])) < 1e5
    f = 1000.0 + v["plant.cylinder.viscous_damping"] * vm
    assert np.mean(r["p1"][m]) == pytest.approx((f + ar * p2) / ap, rel=0.03)
    p0 = v["plant.accumulator.initial_pressure"]
    assert r["p_acc"][0] == p0 and r["p2"][0] == p0
    assert r["p1"][0] == pytest.approx((1000.0 + ar * p0) / ap, rel=1e-9)


def test_accumulator_gas_law_and_volume_balance():
    sc = ehalab.load_scenario("eha-accumulator-openloop", {"sim.rtol": 1e-9})
    r = ehalab.simulate(sc)
    v = sc.values
    pa = v["plant.fluid.atmospheric_pressure"]
    p0, v0, n = (v[f"plant.accumulator.{k}"] for k in ("precharge_pressure", "volume",
                                                       "polytropic_index"))
    # p V_g^n = p0 V0^n (absolute pressures), V_oil = V0 - V_g
    vg = v0 * ((p0 + pa) / (r["p_acc"] + pa)) ** (1 / n)
    np.testing.assert_allclose(r["v_acc"], v0 - vg, rtol=1e-12, atol=1e-15)
    # oil that entered = oil held by the gas + the port volume's compression
    pumped = r["vol_pump_abs"][-1]
    assert pumped > 1e-5
    port = v["plant.accumulator.port_volume"] / v["plant.fluid.bulk_modulus"]
    held = (r["v_acc"] - r["v_acc"][0]) + port * (r["p_acc"] - r["p_acc"][0])
    assert np.max(np.abs(held - r["vol_acc"])) < 1e-6 * pumped
    # and what entered is what the POCVs drew and the relief valves returned
    back = -r["vol_pocv1"] - r["vol_pocv2"] + r["vol_relief1"] + r["vol_relief2"]
    assert np.max(np.abs(back - r["vol_acc"])) < 1e-6 * pumped


def test_double_rod_natural_frequency():
    sc = ehalab.load_scenario("eha-double-rod-openloop", {"plant.initial.position": "40 mm"})
    core = CoreRHS(sc)
    y = core.initial_state()
    v = sc.values
    _, ar = _areas(v)
    v1 = v["plant.cylinder.dead_volume_cap"] + ar * y[0]
    v2 = v["plant.cylinder.dead_volume_rod"] + ar * (v["plant.cylinder.stroke"] - y[0])
    beta, m = v["plant.fluid.bulk_modulus"], v["plant.load.mass"]
    wn = math.sqrt(beta * ar ** 2 / m * (1 / v1 + 1 / v2))
    n = 4
    j = np.zeros((n, n))
    for k in range(n):
        h = 1e-7 * (abs(y[k]) + [1e-2, 1e-2, 1e5, 1e5][k])
        d = np.zeros_like(y)
        d[k] = h
        j[:, k] = (core(0.0, y + d, 0.0)[:n] - core(0.0, y - d, 0.0)[:n]) / (2 * h)
    assert np.max(np.abs(np.linalg.eigvals(j).imag)) == pytest.approx(wn, rel=0.02)


def test_valve_cylinder_steady_speed_from_the_valve_equations():
    from scipy.optimize import brentq

    ov = {"command.times": ["0.1 s", "0.4 s"], "command.values": [0.3, 0.0],
          "sim.duration": "0.5 s", "plant.initial.position": "10 mm"}
    r = ehalab.simulate("valve-cylinder-openloop", overrides=ov)
    v = r.scenario.values
    ap, ar = _areas(v)
    ps, f, c = v["plant.supply.pressure"], 1000.0, v["plant.cylinder.viscous_damping"]
    k = 0.3 * v["plant.valve.rated_flow"] / math.sqrt(v["plant.valve.rated_pressure_drop"])

    # P -> A: A_p v = k sqrt(ps - p1); B -> T: A_r v = k sqrt(p2); A_p p1 - A_r p2 = F + c v
    def balance(vel):
        p1 = ps - (ap * vel / k) ** 2
        p2 = (ar * vel / k) ** 2
        return ap * p1 - ar * p2 - f - c * vel

    vel = brentq(balance, 1e-6, 5.0)
    m = (r.t >= 0.3) & (r.t < 0.4)
    assert np.mean(r["v"][m]) == pytest.approx(vel, rel=0.01)
    assert np.mean(r["spool"][m]) == pytest.approx(0.3, rel=1e-3)
    # at rest, critically centred: the chambers hold the load, p1 = F / A_p
    assert r["p1"][0] == pytest.approx(f / ap, rel=1e-9)


def test_pilot_ratio_opens_on_the_pressure_sum():
    # POCV 2 (rod line B, low side the tank, pilot line A):
    # opens on (p_t - p2) + phi (p1 - p_t) > p_crack
    for phi, p1, p2, is_open in [(3.0, 2e5, 10e5, False), (3.0, 5e5, 10e5, True),
                                 (0.0, 2e5, 10e5, False), (0.0, 5e5, 10e5, True),
                                 (0.0, 5e5, 100e5, True), (3.0, 5e5, 100e5, False)]:
        sc = ehalab.load_scenario("openloop-speed-profile", {"plant.pocv.pilot_ratio": phi})
        core = CoreRHS(sc)
        y = core.initial_state()
        y[2], y[3] = p1, p2
        q = _outputs(core, y, 0.0)["q_pocv2"]
        g = sc["plant.pocv.conductance"]
        if is_open:
            assert q == pytest.approx(-g * p2, rel=1e-6)
        else:
            assert abs(q) < 1e-5 * g * p2  # the leak conductance only


@pytest.mark.parametrize("circuit", BUNDLED)
def test_every_circuit_exports_a_valid_fmu(tmp_path, circuit):
    fmpy = pytest.importorskip("fmpy")
    from fmpy.validation import validate_fmu

    from ehalab.fmi import export as fmi

    sc = f"{circuit}-openloop"
    res = ehalab.simulate(sc, overrides={"sim.duration": "0.3 s"})
    f = res.scenario["load.offset"]
    for v in (2, 3):
        p = fmi.export_plant(tmp_path / f"{circuit}{v}.fmu", v, sc)
        assert validate_fmu(str(p)) == []
        out = fmpy.simulate_fmu(str(p), stop_time=0.3, output_interval=0.01,
                                input=np.array([(0.0, 0.0, f), (0.3, 0.0, f)],
                                               dtype=[("time", float), ("u", float),
                                                      ("f_ext", float)]),
                                output=["x", "p1"])
        # no command: the FMU holds its start like the built-in plant before the command
        assert out["x"][0] == pytest.approx(res["x"][0], abs=1e-12)
        assert out["p1"][0] == pytest.approx(res["p1"][0], rel=1e-9)


@pytest.mark.parametrize("scenario", ["eha-accumulator-step", "valve-cylinder-step"])
def test_closed_loop_scenarios_track_the_step(scenario):
    sc = ehalab.load_scenario(scenario)
    assert sc["compare"] == ["pid", "afsmc"]
    for ctrl in sc["compare"]:
        r = ehalab.simulate(sc, ctrl)
        assert abs(r["x_ref"][-1] - r["x"][-1]) < 2e-3, ctrl  # within 2 mm of 50 mm at the end
        assert r["x"].max() < 0.06, ctrl                      # overshoot below 10 mm


def test_studies_take_the_circuit_keys():
    from ehalab import studies

    res = studies.sweep("eha-accumulator-openloop", "openloop",
                        ["plant.accumulator.volume=0.05L,0.2L"], workers=1,
                        series=["p_acc"])
    assert list(res.df["status"]) == ["ok", "ok"]
    # a smaller gas volume is a stiffer accumulator: its pressure swings more
    with pytest.raises(ScenarioError, match="unknown scenario key"):
        studies.sweep("eha-paper-openloop", "openloop", ["plant.accumulator.volume=0.05L"])


@pytest.mark.parametrize("scenario", ["eha-paper-openloop", "eha-accumulator-openloop",
                                      "eha-double-rod-openloop", "valve-cylinder-openloop",
                                      "eha-drive-openloop", "eha-drive-inductance",
                                      "valve-cylinder-fixed-pump-openloop"])
def test_component_transcription_matches_the_c_components(scenario):
    from ehalab.reference.refcircuit import CircuitRHS

    ov = {"plant.fluid.air_fraction": 0.01, "plant.cylinder.coulomb_friction": "50 N",
          "plant.cylinder.static_friction": "80 N"}
    if "paper" in scenario:
        ov.update({"plant.pocv.pilot_ratio": 3.0, "plant.servo.natural_frequency": "200 rad/s"})
    if scenario == "eha-accumulator-openloop":  # the valve laws and references of [M5c]
        ov.update({"plant.pocv.flow_law": 1, "plant.pocv.pilot_clip": 1,
                   "plant.relief.flow_law": 1, "plant.relief.reference": 1})
    if scenario == "eha-double-rod-openloop":
        ov.update({"plant.check.flow_law": 1})
    if "valve-cylinder" in scenario:
        ov.update({"plant.valve.lap": 0.05})
    if "drive" in scenario:  # the limits, the case drain and the fill band all reached
        ov.update({"plant.pump.external_leakage_coefficient": 1e-12,
                   "plant.pump.fill_pressure": "1.2 bar", "plant.motor.current_limit": "12 A",
                   "plant.motor.bus_voltage": "60 V"})
    if scenario == "eha-drive-inductance":
        scenario = "eha-drive-openloop"
        ov.update({"plant.motor.inductance": "10 mH"})
    sc = ehalab.load_scenario(scenario, ov)
    core = CoreRHS(sc)
    py = CircuitRHS(sc.circuit, sc.values)
    # the same layout rule: names agree wherever the circuit gives no alias
    aliases = {o[0] for o in sc.circuit.model.outputs}
    for a, b in zip(core.model.state_names, py.names, strict=True):
        assert a == b or a in aliases, (a, b)
    rng = np.random.default_rng(7)
    y0 = core.initial_state()
    for _ in range(200):
        y = y0.copy()
        for i, (_name, unit, nominal) in enumerate(core.model.states[: core.model.n_dyn]):
            y[i] = y0[i] + nominal * rng.normal(0, 5 if unit == "Pa" else 1)
        y[0] = min(max(y[0], 0.001), 0.099)
        u = rng.normal(0, 0.5 if "valve" in scenario else 60)
        a = core(0.0, y, u)
        b = py(0.0, y, u, core.force(0.0))
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12 * np.abs(a).max())
