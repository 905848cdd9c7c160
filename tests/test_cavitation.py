"""Cavitation and the accumulator's oil (issue 19, points 3 and 4): an emptied
accumulator starves the pump, the line holds a vapour cavity that conserves its
oil (docs/model.md [K1]), the run says so; the accumulator's oil balance holds
through its fade band ([A1])."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import ehalab
from ehalab.analysis.summary import summarize
from ehalab.sim.runwarnings import run_warnings

#: eha-accumulator, 100 rpm open loop from 30 mm under 1 kN, the accumulator at 5.3 bar
#: (pre-charge 5 bar): it holds 3.4 cm^3, 44 mm of the rod's volume, and empties at
#: about 74 mm, well before the end of the stroke
STARVED = {"plant.accumulator.initial_pressure": "5.3 bar", "command.kind": "const",
           "command.offset": "100 rpm", "command.times": [], "command.values": [],
           "sim.duration": "0.6 s", "sim.rtol": 1e-10}  # the balances to well under 1e-6


@pytest.fixture(scope="module")
def starved():
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        res = ehalab.simulate("eha-accumulator-openloop", overrides=STARVED)
    return res, [str(x.message) for x in w]


def _oil_held(sc, p):
    """V0 S((p - p0)/band) (1 - (p0_abs / p_abs)^(1/n)) of [A1], by hand."""
    v = sc.values
    p0, patm = v["plant.accumulator.precharge_pressure"], v["plant.fluid.atmospheric_pressure"]
    z = np.clip((p - p0) / v["plant.accumulator.transition_pressure"], 0, 1)
    s = z ** 3 * (z * (6 * z - 15) + 10)
    ratio = np.minimum((p0 + patm) / (p + patm), 1.0)
    return s * v["plant.accumulator.volume"] * (1 - ratio ** (1 / v["plant.accumulator.polytropic_index"]))


def test_the_starved_pump_slows_the_piston_and_the_run_says_so(starved):
    res, msgs = starved
    d, sc = res.to_dataframe(), res.scenario
    # the accumulator empties, line 2 reaches the vapour pressure and holds a cavity
    assert d["accumulator_empty"].max() == 1
    assert d["p2"].min() < sc["plant.fluid.vapour_pressure"] - sc["plant.fluid.atmospheric_pressure"] + 5e3
    assert d["cav2"].max() > 1e-8
    # the pump delivers only what its inlet fills: the piston stops short of the stroke
    ideal = sc["plant.pump.volumetric_efficiency"] * sc["plant.pump.displacement"] * 100 / 60 \
        / (math.pi / 4 * sc["plant.cylinder.piston_diameter"] ** 2)
    late = d[d["t"] >= 0.45]  # the load rings on the cap chamber: its mean speed
    mean_v = (late["x"].iloc[-1] - late["x"].iloc[0]) / (late["t"].iloc[-1] - late["t"].iloc[0])
    assert abs(mean_v) < 0.1 * ideal and d["x"].iloc[-1] < 0.08
    assert d["q_pump"].iloc[-1] < 1e-3 * d["q_pump"].iloc[0]
    # said in the warnings and the summary: which line, for how long, the largest cavity
    cav = [m for m in msgs if m.startswith("cavitation")]
    assert len(cav) == 1 and "cav2" in cav[0] and "cm^3" in cav[0] and " s," in cav[0]
    assert any("accumulator ran empty" in m for m in msgs)
    assert run_warnings(res) == [m for m in msgs if "cavitation" in m or "accumulator" in m]
    text = str(summarize(res))
    assert "cavitation (cav2): largest cavity" in text and "cavitation (cav2) time" in text


def test_cavity_volume_conserves_the_oil_of_each_line(starved):
    res, _ = starved
    d, sc = res.to_dataframe(), res.scenario
    beta = sc["plant.fluid.bulk_modulus"]
    pumped = d["vol_pump_abs"].iloc[-1]
    for k in ("1", "2"):
        # oil at reference density in the line: exp(p/beta) (V_line + V_chamber - V_cavity),
        # changed by exactly what entered through the ports (int exp(p/beta) Q dt)
        held = np.exp(d[f"p{k}"] / beta) * (sc[f"plant.line{k}.volume"] + d[f"v{k}"] - d[f"cav{k}"])
        gap = (held - held.iloc[0]) - d[f"vol_ref{k}"]
        assert np.abs(gap).max() < 1e-6 * pumped, (k, np.abs(gap).max() / pumped)


def test_accumulator_oil_balance_through_the_fade_band(starved):
    res, _ = starved
    d, sc = res.to_dataframe(), res.scenario
    held = _oil_held(sc, d["p_acc"].to_numpy())
    assert d["v_acc"].to_numpy() == pytest.approx(held, abs=1e-12)
    # what entered = the oil held + the port's compression, through the band (the issue
    # measured a gap of V0 band / (2 n p0_abs) = 1.17 cm^3 before)
    port = sc["plant.accumulator.port_volume"] / sc["plant.fluid.bulk_modulus"]
    gap = d["vol_acc"] - (held - held[0] + port * (d["p_acc"] - d["p_acc"].iloc[0]))
    assert np.abs(gap).max() < 1e-6 * d["vol_pump_abs"].iloc[-1]
    # it did pass through the band: from 5.3 bar to below the pre-charge
    assert d["p_acc"].min() < sc["plant.accumulator.precharge_pressure"]


def test_no_cavitation_no_warning():
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        res = ehalab.simulate("eha-accumulator-openloop")
    assert not [x for x in w if "cavitat" in str(x.message)]
    assert "cavitation" not in str(summarize(res))
    assert res.to_dataframe()["cav1"].max() < 1e-9
