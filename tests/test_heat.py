"""The lumped thermal model (issue 20, points 6 and 8; docs/energy.md, "heat"):
hand calculations of the oil node, viscosity by ISO VG grade (Walther, ASTM
D341), leakage scaled by the viscosity ratio, and heat off changing nothing."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ehalab
from ehalab.model.thermal import ISO_VG, viscosity

C, G = 200.0, 20.0  # J/K, W/K: a 10 s time constant


def _blow_off(over=None, duration="80 s"):
    """The pump at a constant 100 rpm against the end stop: after ~1.3 s all its
    flow goes over the relief valve, ~290 W of heat at a constant speed."""
    o = {"command.kind": "const", "command.offset": "100 rpm", "sim.duration": duration,
         "load.offset": "0 N", "plant.thermal.model": "lumped",
         "plant.thermal.heat_capacity": f"{C} J/K", "plant.thermal.convection": f"{G} W/K",
         "plant.thermal.ambient_temperature": "40 degC",
         "plant.thermal.initial_temperature": "40 degC", **(over or {})}
    return ehalab.simulate("eha-paper-openloop", "openloop", o, energy=True)


@pytest.fixture(scope="module")
def blow():
    return _blow_off()


def test_steady_temperature_and_time_constant(blow):
    r = blow
    t, T = r["t"], r["T_oil"]
    led = r.energy()
    # the loss power at the end, from the ledger's own integral over the last 10 s
    rl = _blow_off(duration="70 s").energy()
    p_loss = (led.losses - rl.losses) / 10.0
    t_amb = r.scenario["plant.thermal.ambient_temperature"]
    rise = p_loss / G
    assert 5.0 < rise < 50.0
    assert T[-1] - t_amb == pytest.approx(rise, rel=0.01)  # T_amb + P / (h A)
    # the time constant C / (h A): the log of the distance to the steady value
    # falls linearly, slope -1 / tau, while the relief blows (from 2 s on)
    win = (t > 2.0) & (t < 2.0 + 3 * C / G)
    slope = np.polyfit(t[win], np.log(t_amb + rise - T[win]), 1)[0]
    assert -1.0 / slope == pytest.approx(C / G, rel=0.02)
    # every joule of the losses went into the oil or out through the convection
    heat_out = G * np.trapezoid(T - t_amb, t)
    assert C * (T[-1] - T[0]) + heat_out == pytest.approx(led.losses, rel=0.01)


def test_viscosity_of_the_grades():
    for grade, (nu40, nu100) in ISO_VG.items():
        assert viscosity(grade, 313.15) == pytest.approx(nu40 * 1e-6, rel=0.01)
        assert viscosity(grade, 373.15) == pytest.approx(nu100 * 1e-6, rel=0.01)
    # ASTM D341 by hand for VG 46 at 60 degC: log log (nu + 0.7) linear in log T
    w = [math.log10(math.log10(n + 0.7)) for n in ISO_VG["VG46"]]
    lt = [math.log10(313.15), math.log10(373.15)]
    b = (w[0] - w[1]) / (lt[1] - lt[0])
    nu60 = 10 ** 10 ** (w[0] - b * (math.log10(333.15) - lt[0])) - 0.7
    assert viscosity("VG46", 333.15) == pytest.approx(nu60 * 1e-6, rel=1e-9)
    assert 18e-6 < nu60 * 1e-6 < 24e-6  # a VG 46 oil at 60 degC: ~20 mm^2/s


def test_leakage_scaled_by_the_viscosity_ratio():
    # the oil held at 60 degC (a huge heat capacity): the cylinder's laminar
    # leakage is (p1 - p2) / R_i times nu(40 degC) / nu(60 degC)
    r = _blow_off({"plant.thermal.heat_capacity": "1e9 J/K",
                   "plant.thermal.initial_temperature": "60 degC"}, duration="3 s")
    k = r["t"] > 2.0
    ratio = r["q_leak"][k] * r.scenario["plant.cylinder.leakage_resistance"] / (
        r["p1"][k] - r["p2"][k])
    want = viscosity("VG46", 313.15) / viscosity("VG46", 333.15)
    assert 2.0 < want < 2.6
    np.testing.assert_allclose(ratio, want, rtol=1e-6)
    assert np.allclose(r["T_oil"], 333.15, atol=1e-3)


def test_heat_off_is_todays_model():
    a = ehalab.simulate("case3-sine", "afsmc")
    b = ehalab.simulate("case3-sine", "afsmc", {"plant.thermal.model": "isothermal",
                                                "plant.thermal.heat_capacity": "1 J/K"})
    assert "T_oil" not in a.data and a.columns() == b.columns()
    for c in a.columns():
        np.testing.assert_array_equal(a[c], b[c])
    # lumped from 40 degC in a 20 degC room: the few watts this case loses do not
    # make up the 3 W/K x 20 K the oil gives off, so it cools from its initial value
    c = ehalab.simulate("case3-sine", "afsmc", {"plant.thermal.model": "lumped",
                                                "sim.duration": "0.5 s"})
    assert c["T_oil"][0] == 313.15 and np.all(np.diff(c["T_oil"]) < 0)


def test_bad_thermal_values_name_the_key():
    with pytest.raises(ehalab.ScenarioError, match="plant.thermal.heat_capacity"):
        ehalab.load_scenario("case1-step-100kg", {"plant.thermal.heat_capacity": "-1 J/K"})
    with pytest.raises(ehalab.ScenarioError, match="plant.fluid.viscosity_grade"):
        ehalab.load_scenario("case1-step-100kg", {"plant.fluid.viscosity_grade": "VG47"})


def test_heat_alone_equals_heat_with_the_ledger():
    # the lumped model alone integrates only the losses' sum: the same oil
    # temperature (to rounding) as with every entry of the ledger kept
    o = {"plant.thermal.model": "lumped", "sim.duration": "3 s",
         "plant.thermal.heat_capacity": "20 J/K", "plant.thermal.initial_temperature": "20 degC"}
    a = ehalab.simulate("case1-step-100kg", "asmc", o)
    b = ehalab.simulate("case1-step-100kg", "asmc", o, energy=True)
    np.testing.assert_allclose(a["T_oil"], b["T_oil"], rtol=1e-12)
    assert a["T_oil"][-1] > a["T_oil"][0]  # 20 J/K heats up
    assert a.ledger is None and b.ledger is not None
