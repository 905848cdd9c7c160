"""Scenario files, units and validation (issue 2, point 3)."""

import math
import re
from pathlib import Path

import pytest

import ehalab
from ehalab.model import core as _core
from ehalab.model.scenario import reference_markdown, schema

ROOT = Path(__file__).resolve().parents[1]
DESIGN_KEYS = ["plant.load.mass", "plant.fluid.bulk_modulus", "plant.pump.displacement",
               "plant.cylinder.leakage_resistance", "sim.duration", "sim.sample_time"]


def test_reference_doc_matches_schema():
    doc = (ROOT / "docs" / "scenario-reference.md").read_text()
    assert doc == reference_markdown(), "regenerate: ehalab keys --markdown > docs/..."
    documented = set(re.findall(r"^\| `([^`]+)` \|", doc, flags=re.M))
    from ehalab.model.circuit import list_circuits

    assert documented == set().union(*(schema(c) for c in list_circuits()))


def test_design_keys_exist_and_every_controller_gain_is_a_key():
    sch = schema()
    for k in DESIGN_KEYS:
        assert k in sch
    for name in ("pid", "smc", "asmc", "afsmc"):
        for row in _core.ctrl_table(name):
            assert f"controller.{name}.{row[0]}" in sch


def test_units_are_converted():
    sc = ehalab.load_scenario("case1-step-100kg", {
        "plant.pump.displacement": "24 cc/rev", "plant.fluid.bulk_modulus": "1.5 GPa",
        "plant.load.mass": "130 kg", "plant.cylinder.leakage_resistance": "1e14 Pa*s/m**3",
        "sim.sample_time": "5 ms", "sim.duration": "2 s"})
    assert sc["plant.pump.displacement"] == pytest.approx(24e-6)
    assert sc["plant.fluid.bulk_modulus"] == pytest.approx(1.5e9)
    assert sc["plant.load.mass"] == 130.0
    assert sc["sim.sample_time"] == pytest.approx(0.005)
    # the paper's PID gains read as rpm per mm
    assert sc["controller.pid.kp"] == pytest.approx(0.43 * 2 * math.pi / 60 / 1e-3)


def test_set_strings_like_the_cli():
    sc = ehalab.load_scenario("case1-step-100kg", ["plant.load.mass=130kg", "sim.duration=3",
                                                   "reference.values=[40mm]"])
    assert sc["plant.load.mass"] == 130.0 and sc["sim.duration"] == 3.0
    assert sc["reference.values"] == [pytest.approx(0.04)]


@pytest.mark.parametrize("key,value,match", [
    ("plant.load.mass", "-5 kg", r"plant.load.mass = '-5 kg' \(-5 kg\) is below the minimum"),
    ("plant.load.mass", "5 m", "has units of m but kg is expected"),
    ("plant.cylinder.rod_diameter", "25 mm", "must be smaller than plant.cylinder.piston_diam"),
    ("plant.cylinder.dead_volume_cap", 0, "dead_volume_cap = 0 .* below the minimum"),
    ("plant.fluid.bulk_modulus", float("nan"), "bulk_modulus = nan: must be a finite number"),
    ("sim.step", "3 us", r"sample_time = 0.01 s must be an integer multiple"),
    ("plant.initial.position", "0.2 m", "within the stroke"),
    ("sim.solver", "euler", "must be one of"),
    ("sim.duration", "1.2345 s", "sim.duration = 1.2345 s must be an integer multiple"),
    ("reference.times", ["1 s", "0.5 s"], "strictly increasing"),
    ("plant.load.mas", 5, "unknown key 'plant.load.mas' \\(did you mean 'plant.load.mass'"),
])
def test_bad_values_are_rejected_with_key_value_and_limit(key, value, match):
    ov = {key: value}
    if key == "sim.step":
        ov["sim.solver"] = "rk4"
    if key == "reference.times":
        ov["reference.values"] = ["1 mm", "2 mm"]
    with pytest.raises(ehalab.ScenarioError, match=match):
        ehalab.load_scenario("case1-step-100kg", ov)


def test_toml_file_and_bad_toml(tmp_path):
    p = tmp_path / "mine.toml"
    p.write_text('[plant]\nload.mass = "80 kg"\n[sim]\nduration = "0.5 s"\n')
    sc = ehalab.load_scenario(p)
    assert sc.name == "mine" and sc["plant.load.mass"] == 80.0
    r = ehalab.simulate(p)
    assert len(r.t) == 51
    p.write_text("[plant\n")
    with pytest.raises(ehalab.ScenarioError, match="invalid TOML"):
        ehalab.load_scenario(p)
    with pytest.raises(ehalab.ScenarioError, match="neither a bundled name"):
        ehalab.load_scenario("no-such-case")


def test_bundled_scenarios():
    names = ehalab.list_scenarios()
    for n in ["openloop-speed-profile", "case1-step-100kg", "case1-step-130kg",
              "case2-multistep", "case3-sine", "case4-afsmc-vs-asmc"]:
        assert n in names
        sc = ehalab.load_scenario(n)
        assert sc.name == n and sc["description"]


def test_openloop_scenario_is_the_issue_profile():
    sc = ehalab.load_scenario("openloop-speed-profile")
    rpm = 2 * math.pi / 60
    assert sc["command.times"] == pytest.approx([0.2, 0.5, 0.7, 1.0])
    assert sc["command.values"] == pytest.approx([100 * rpm, 0, -100 * rpm, 0])
    assert sc["sim.duration"] == pytest.approx(1.2)
    assert sc["plant.initial.position"] == pytest.approx(0.03)
    assert sc["load.offset"] == 1000.0 and sc["plant.load.mass"] == 100.0
