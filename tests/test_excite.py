"""Excitation design (issue 21, point 5): the proposed commands keep the limits,
are ranked by log det of the Fisher information, and the standard errors the
design expects are the ones a fit to that experiment then reports."""

from __future__ import annotations

import numpy as np
import pytest

import ehalab
from conftest import subprocess_env
from ehalab.analysis.excite import design
from ehalab.analysis.fit import fit
from ehalab.model.datafile import Data

SC = "eha-paper-openloop"
OVER = {"plant.initial.position": "50 mm", "plant.cylinder.coulomb_friction": "150 N"}
PARAMS = ["plant.fluid.bulk_modulus=0.3GPa:3GPa:log", "plant.pump.volumetric_efficiency=0.7:1"]


@pytest.fixture(scope="module")
def ranked():
    return design(SC, PARAMS, duration=2.0, sample_time=2e-3, families=["multisine", "chirp"],
                  overrides=OVER)


def test_candidates_keep_the_limits_and_are_ranked(ranked):
    assert len(ranked) >= 2
    assert [c.logdet for c in ranked] == sorted((c.logdet for c in ranked), reverse=True)
    sc = ehalab.load_scenario(SC, {**OVER, "sim.duration": 2.0, "sim.sample_time": 2e-3})
    umax = sc["plant.servo.max_speed"]
    for c in ranked:
        assert np.max(np.abs(c.u)) <= 0.5 * umax + 1e-12
        r = ehalab.simulate(sc.with_table("command", c.t, c.u), "openloop")
        assert 0.05 * 0.1 <= r["x"].min() and r["x"].max() <= 0.95 * 0.1
        assert max(r["p1"].max(), r["p2"].max()) < 0.9 * sc["plant.relief.pressure"]


def test_expected_standard_errors_are_what_a_fit_then_gets(ranked):
    best = ranked[0]
    sc = ehalab.load_scenario(SC, {**OVER, "sim.duration": 2.0, "sim.sample_time": 2e-3})
    r = ehalab.simulate(sc.with_table("command", best.t, best.u), "openloop")
    rng = np.random.default_rng(5)
    sig = {"u": best.u, "x": r["x"] + rng.normal(0, 5e-6, best.t.size),
           "p1": r["p1"] + rng.normal(0, 5e3, best.t.size),
           "p2": r["p2"] + rng.normal(0, 5e3, best.t.size)}
    res = fit(SC, [Data("designed", best.t, sig, {})], PARAMS,
              weights={"x": "5 um", "p1": "0.05 bar", "p2": "0.05 bar"}, overrides=OVER)
    # both estimate the initial state with the parameters; the fit's Jacobian is taken
    # at its estimate (not the truth) and its residual variance from the noise drawn
    ratio = res.stderr[:2] / best.stderr
    assert np.all((0.75 < ratio) & (ratio < 1.33)), ratio


def test_cli_writes_a_scenario_that_runs(tmp_path):
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "-m", "ehalab", "excite", SC, "-p", PARAMS[1],
                        "--duration", "1s", "--sample-time", "2ms", "--families", "chirp",
                        "--set", "plant.initial.position=50mm", "-o", "excite.toml"],
                       capture_output=True, text=True, env=subprocess_env(), cwd=tmp_path,
                       timeout=600)
    assert p.returncode == 0, p.stderr
    sc = ehalab.load_scenario(tmp_path / "excite.toml")
    assert sc["command.kind"] == "table" and sc["command.interp"] == "hold"
    assert sc.tables["command"][0].size == 501
    r = ehalab.simulate(sc)
    assert np.array_equal(r["u"], sc.tables["command"][1])
