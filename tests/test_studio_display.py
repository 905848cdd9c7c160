"""The studio's key, unit and metric metadata (issue 24, point 1): display units
with their factors against hand values, widgets by kind, human metric names,
which groups a drawn component opens."""

import math

import pytest

import ehalab
from ehalab.model.scenario import schema

display = pytest.importorskip("ehalab.studio.display")

RPM = 2 * math.pi / 60  # rad/s per rpm


@pytest.mark.parametrize("key, unit, factor", [
    ("plant.cylinder.stroke", "mm", 1e-3),
    ("plant.relief.pressure", "bar", 1e5),
    ("plant.fluid.bulk_modulus", "GPa", 1e9),
    ("plant.servo.max_speed", "rpm", RPM),
    ("plant.pump.displacement", "cm**3/rev", 1e-6),
    ("plant.cylinder.dead_volume_cap", "cm**3", 1e-6),
    ("plant.pump.leakage_coefficient", "L/min/bar", 1e-3 / 60 / 1e5),
    ("controller.pid.kp", "rpm/mm", RPM / 1e-3),
    ("controller.pid.ki", "rpm/(mm*s)", RPM / 1e-3),
    ("controller.afsmc.observer_bandwidth", "rad/s", 1.0),  # a frequency stays in rad/s
    ("plant.load.mass", "kg", 1.0),
    ("controller.afsmc.lambda", "1/s", 1.0),
])
def test_display_units_and_factors(key, unit, factor):
    k = schema()[key]
    meta = display.key_meta(k, key.rsplit(".", 1)[0])
    assert meta["dunit"] == unit
    assert meta["factor"] == pytest.approx(factor, rel=1e-12)


def test_pretty_units_and_labels():
    assert display.pretty_unit("cm**3/rev") == "cm³/rev"
    assert display.pretty_unit("N*s/m") == "N·s/m"
    assert display.label("plant.pump.volumetric_efficiency", "plant.pump") == "volumetric efficiency"
    assert display.label("controller.afsmc.g_n", "controller.afsmc") == "g_n"
    assert display.label("controller.afsmc.u_max", "controller.afsmc") == "u_max"


def test_widgets_by_kind():
    sch = schema()
    w = {k: display.widget(sch[k]) for k in sch}
    assert w["controller.afsmc.freeze_on_saturation"] == "switch"
    assert w["plant.initial.equilibrium"] == "switch"
    assert w["sim.max_steps"] == "stepper" and w["sensor.seed"] == "stepper"
    assert w["controller.afsmc.harmonics"] == "stepper" and w["controller.mpc.horizon"] == "stepper"
    assert w["controller.mpc.preview"] == "stepper"
    assert w["plant.pocv.pilot_ratio"] == "number"  # whole-numbered default, not a count
    assert w["sim.solver"] == "menu" and w["reference.kind"] == "menu"
    assert w["reference.values"] == "list"
    assert w["plant.fluid.air_fraction"] == "number"  # a fraction on [0, 1], not a flag
    assert w["plant.load.mass"] == "number"
    # every switch is a 0/1 key whose description says what 0 and 1 mean
    for k, kind in w.items():
        if kind == "switch":
            assert sch[k].lo == 0 and sch[k].hi == 1 and sch[k].unit == ""


def test_metric_names_in_display_units():
    pump = display.metric_display("rad/s")
    assert pump["max_abs_error"] == {"label": "max |e| [mm]", "unit": "mm", "scale": 1e3}
    assert pump["total_variation_u"]["label"] == "TV(u) [rpm]"
    assert pump["total_variation_u"]["scale"] == pytest.approx(1 / RPM)
    assert pump["iae"]["label"] == "IAE [mm·s]" and pump["max_pressure"]["scale"] == 1e-5
    valve = display.metric_display("")
    assert valve["total_variation_u"] == {"label": "TV(u) [-]", "unit": "-", "scale": 1.0}
    res = ehalab.simulate("case1-step-100kg", overrides={"sim.duration": "0.5 s"})
    assert set(res.metrics()) <= set(pump)  # every metric of a run has a human name


def test_component_groups_follow_the_netlist():
    from ehalab.studio.api import form_schema, page_view

    sc = ehalab.load_scenario("case3-sine")
    view = page_view(sc, form_schema(sc)["keys"])
    cg = view["comp_groups"]
    assert cg["pump"] == ["plant.pump"] and cg["pocv1"] == cg["pocv2"] == ["plant.pocv"]
    assert cg["mass"] == ["plant.load"]  # group = "load" in the circuit file
    assert "plant.initial" in cg["line1"]  # its initial pressure is plant.initial.p1
    assert view["titles"]["controller.afsmc"] == "AFSMC gains"
    assert view["metric_display"]["total_variation_u"]["label"] == "TV(u) [rpm]"
    if view["drawing"] is not None:
        assert all(f'data-component="{c}"' in view["drawing"] for c in cg)
    else:
        assert "graphviz" in view["drawing_note"]
