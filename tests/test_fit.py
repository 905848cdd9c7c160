"""Identification (issue 21): data in, replay, and fits against a known truth.

The truth tests fit synthetic experiments made by ehalab at chosen parameter
values (ehalab.analysis.fit_demo: 5 um / 0.05 bar noise, 1 um quantisation, a known
sampling rate); a fit starts from the scenario's values, never from the truth.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

import ehalab
from conftest import subprocess_env
from ehalab.analysis.fit import fit
from ehalab.analysis.fit_demo import NOISE, PARAMS, TRUTH, experiment, write_csv
from ehalab.model.datafile import DataError, read_data
from ehalab.model.scenario import ScenarioError

SC = "eha-paper-openloop"
OVER = {"plant.initial.position": "50 mm"}
SD = {"x": "5 um", "p1": "0.05 bar", "p2": "0.05 bar"}
#: the truth's values of the keys a fit of fewer parameters holds fixed
KNOWN = {k: v for k, v in TRUTH.items() if k in ("plant.cylinder.coulomb_friction",
                                                 "plant.cylinder.viscous_damping")}


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "ehalab", *args], capture_output=True,
                          text=True, env=subprocess_env(), cwd=cwd, timeout=600)


@pytest.fixture(scope="module")
def two_runs():
    """Two 2 s experiments at 1 kHz with different commands (fit and held out)."""
    return experiment(11, 2.0, cmd_seed=0)[0], experiment(12, 2.0, cmd_seed=1)[0]


@pytest.fixture(scope="module")
def truth_fit(two_runs):
    return fit(SC, [two_runs[0]], PARAMS, weights=SD, validate=[two_runs[1]], overrides=OVER)


# ---------------------------------------------------------------- replay ---
def test_replay_of_a_recorded_command_is_the_run_itself():
    sc = ehalab.load_scenario(SC, {"command.kind": "sine", "command.amplitude": "80 rpm",
                                   "command.frequency": "1 Hz", "sim.sample_time": "1 ms",
                                   "sim.duration": "2 s"})
    r = ehalab.simulate(sc)
    again = ehalab.simulate(sc.with_table("command", r["t"], r["u"]))  # zero-order hold
    assert np.array_equal(again["u"], r["u"])
    assert np.array_equal(again["x"], r["x"])  # the same doubles held over the same samples


def test_linear_table_interpolates_and_hold_holds():
    t = np.arange(200) * 0.01  # 200 points: beyond the 64 a struct holds inline
    v = np.sin(t)
    sc = ehalab.load_scenario(SC, {"sim.sample_time": "5 ms", "sim.duration": "1.5 s"})
    lin = ehalab.simulate(sc.with_table("command", t, v, interp="linear"))
    hold = ehalab.simulate(sc.with_table("command", t, v, interp="hold"))
    ts = lin["t"]
    assert np.allclose(lin["u"], np.interp(ts, t, v), rtol=0, atol=1e-12)
    idx = np.floor(ts / 0.01 + 1e-7).astype(int)
    assert np.array_equal(hold["u"], v[idx])


def test_command_from_a_file_and_run_replay(tmp_path):
    base = ["--set", "command.kind=sine", "--set", "command.amplitude=60rpm", "--set",
            "command.frequency=2Hz", "--set", "sim.sample_time=1ms", "--set", "sim.duration=1s"]
    assert _cli("run", SC, *base, "-o", "a.csv", cwd=tmp_path).returncode == 0
    p = _cli("run", SC, "--replay", "a.csv", "-o", "b.csv", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    a = read_data(tmp_path / "a.csv")
    b = read_data(tmp_path / "b.csv")
    assert np.allclose(a.signals["x"], b.signals["x"], atol=1e-9)  # CSV rounding only
    (tmp_path / "s.toml").write_text(
        'circuit = "eha-paper"\ndefault_controller = "openloop"\n[plant]\n'
        'initial.position = "0 mm"\n[sim]\nsample_time = "1 ms"\nduration = "1 s"\n'
        '[command]\nkind = "table"\ninterp = "hold"\nfile = "a.csv"\n')
    sc = ehalab.load_scenario(tmp_path / "s.toml")
    assert np.array_equal(sc.tables["command"][1], a.signals["u"])
    r = ehalab.simulate(sc)
    assert np.allclose(r["u"], a.signals["u"], rtol=0, atol=0)


# ------------------------------------------------------------------ data in ---
def test_foreign_file_with_map_units_and_time_offset(tmp_path):
    d, _ = experiment(1, 0.5)
    import pandas as pd

    pd.DataFrame({"time_ms": d.t * 1e3 + 2500.0, "pos_mm": d.signals["x"] * 1e3,
                  "pA": d.signals["p1"] / 1e5, "cmd": d.signals["u"] * 60 / (2 * math.pi),
                  "other": 1.0}).to_csv(tmp_path / "rig.csv", index=False)
    got = read_data(tmp_path / "rig.csv", ["time_ms=t[ms]", "pos_mm=x[mm]", "pA=p1[bar]",
                                           "cmd=u[rpm]"])
    assert got.t0 == pytest.approx(2.5)
    assert np.allclose(got.t, d.t, atol=1e-12)
    for s in ("x", "p1", "u"):
        assert np.allclose(got.signals[s], d.signals[s], rtol=1e-12, atol=1e-12)
    assert any("other" in n for n in got.notes)


def test_units_from_ehalab_metadata(tmp_path):
    r = ehalab.simulate(SC)
    r.to_csv(tmp_path / "r.csv")
    r.to_parquet(tmp_path / "r.parquet")
    for f in ("r.csv", "r.parquet"):
        d = read_data(tmp_path / f)
        assert d.units["p1"] == "Pa" and np.allclose(d.signals["p1"], r["p1"], rtol=1e-9)


@pytest.mark.parametrize("rows, maps, match", [
    ("t,u,x\n0,1,0\n0.001,1,nan\n0.001,1,0\n", [], r"column 't', row 3: time 0.001 s does not "
                                                   r"increase"),
    ("t,u,x\n0,1,0\n0.001,,0\n0.002,1,0\n", [], r"column 'u', row 2: nan \(u is replayed"),
    ("time,u,x\n0,1,0\n0.001,1,0\n", [], r"no time column 't'"),
    ("t,u,x\n0,1,0\n0.001,1,0\n", ["pos=x[mm]"], r"no column 'pos'"),
    ("t,u,pos\n0,1,0\n0.001,1,0\n", ["pos=x[bar]"], r"column 'pos': unit 'bar' is not"),
    ("t,u,x\n0,1,0\n", [], r"1 data row"),
    ("t,u,x\n0,1,0\nabc,1,0\n", [], r"column 't', row 2: 'abc' is not a number"),
])
def test_bad_data_gets_one_line_naming_file_column_row(tmp_path, rows, maps, match):
    f = tmp_path / "bad.csv"
    f.write_text(rows)
    with pytest.raises(DataError, match=match) as exc:
        read_data(f, maps)
    assert str(f) in str(exc.value) and "\n" not in str(exc.value)


@pytest.mark.parametrize("param, match", [
    ("plant.fluid.bulk_modul=1GPa:2GPa", r"not a plant parameter .*did you mean "
                                         r"'plant.fluid.bulk_modulus'"),
    ("plant.fluid.bulk_modulus=2GPa:1GPa", r"lower bound 2e\+09 Pa must be below the upper"),
    ("plant.fluid.bulk_modulus=1bar:2GPa:log", r"leave the key's limits"),
    ("plant.cylinder.coulomb_friction=0:100:log", r"a :log range needs a lower bound above 0"),
    ("plant.fluid.bulk_modulus=1kg:2kg", r"has units of kg but Pa is expected"),
    ("plant.fluid.bulk_modulus", r"expected KEY=LOW:HIGH"),
])
def test_bad_parameters_get_one_clear_line(two_runs, param, match):
    with pytest.raises(ScenarioError, match=match):
        fit(SC, [two_runs[0]], [param], overrides=OVER)


def test_data_without_overlap_or_signals_is_refused(tmp_path, two_runs):
    d = two_runs[0]
    f = tmp_path / "nox.csv"
    f.write_text("t,u,x\n" + "".join(f"{t},{u},\n" for t, u in zip(d.t[:50], d.signals["u"])))
    with pytest.raises(ScenarioError, match=r"nox.csv: no finite sample of x"):
        fit(SC, [f], PARAMS[:1], overrides=OVER)
    with pytest.raises(ScenarioError, match=r"--signals v: .* has no 'v'"):
        fit(SC, [d], PARAMS[:1], signals=["v"], overrides=OVER)


# ------------------------------------------------------------ known truth ---
def test_fit_from_the_defaults_recovers_the_truth(truth_fit):
    res = truth_fit
    assert res.cost < 1e-3 * res.cost_start  # from the scenario's values, far from the truth
    for key, true in TRUTH.items():
        v, (lo, hi) = res.value(key), res.ci95[res.names.index(key)]
        assert abs(v - true) <= 0.05 * abs(true), key
        assert lo <= true <= hi, (key, v, lo, hi)
    assert 0.9 < math.sqrt(2 * res.cost / (sum(e.n_residuals for e in res.experiments))) < 1.1
    for s, sd in NOISE.items():  # at the truth the residual is the noise, held out too
        assert res.rmse[s] == pytest.approx(sd, rel=0.1)
        assert res.validation[s] == pytest.approx(sd, rel=0.1)
    assert res.rank == 4 and not res.unidentifiable
    assert res.names[:4] == [p.split("=")[0] for p in PARAMS]
    assert {n.split("@")[0] for n in res.names[4:]} == {"plant.initial.position",
                                                        "plant.initial.p1", "plant.initial.p2"}


def test_fit_json_report_and_fitted_scenario(truth_fit, tmp_path):
    from ehalab.analysis.fit_report import write_outputs

    write_outputs(truth_fit, tmp_path / "out", tmp_path / "fitted.toml")
    doc = json.loads((tmp_path / "out" / "fit.json").read_text())
    key = "plant.fluid.bulk_modulus"
    assert doc["params"][key]["unit"] == "Pa"
    assert doc["params"][key]["ci95"][0] < doc["params"][key]["value"] < doc["params"][key]["ci95"][1]
    assert doc["correlation"]["keys"] == truth_fit.names
    assert set(doc["rmse"]) == {"x", "p1", "p2"} and set(doc["validation"]) == {"x", "p1", "p2"}
    assert doc["evaluations"] == truth_fit.evaluations and doc["seconds"] > 0
    assert (tmp_path / "out" / "report.html").read_text().count("<img") == 2
    sc = ehalab.load_scenario(tmp_path / "fitted.toml")
    assert sc[key] == pytest.approx(truth_fit.value(key), rel=1e-9)


def test_sensitivity_ranking_matches_the_jacobian(truth_fit):
    names = [k for k, _ in truth_fit.sensitivity]
    assert sorted(names) == sorted(truth_fit.names[:4])
    vals = [v for _, v in truth_fit.sensitivity]
    assert vals == sorted(vals, reverse=True) and vals[-1] > 0


def test_a_pair_the_data_cannot_tell_apart_is_flagged(two_runs):
    # the pump delivers eta_v D n: efficiency and displacement enter only as a product
    res = fit(SC, [two_runs[0]], ["plant.pump.volumetric_efficiency=0.7:1",
                                  "plant.pump.displacement=15cc/rev:35cc/rev"],
              weights=SD, overrides={**OVER, **KNOWN, "plant.fluid.bulk_modulus": 1.2e9})
    text = " ".join(res.unidentifiable)
    assert "plant.pump.volumetric_efficiency" in text and "plant.pump.displacement" in text
    assert res.rank < 2 or abs(res.correlation[0, 1]) > 0.99


def test_per_experiment_parameter(two_runs):
    d2, _ = experiment(13, 2.0, cmd_seed=1, truth={**TRUTH, "plant.load.mass": 400.0})
    res = fit(SC, [two_runs[0], d2], ["plant.pump.volumetric_efficiency=0.7:1",
                                      "plant.load.mass=20kg:1000kg:log:each"],
              weights=SD, overrides={**OVER, **KNOWN, "plant.fluid.bulk_modulus": 1.2e9})
    assert res.names[:3] == ["plant.pump.volumetric_efficiency", "plant.load.mass@1",
                             "plant.load.mass@2"]
    for name, true in (("plant.load.mass@1", 100.0), ("plant.load.mass@2", 400.0)):
        # within 3.3 standard errors (the 99.9 % interval): with this seed the 400 kg one
        # is 2.6 sd off; four other seeds gave -1.0 to +1.0 sd (the coverage test below
        # is the statistical check; this one is that each experiment gets its own value)
        i = res.names.index(name)
        assert abs(res.values[i] - true) < 3.3 * res.stderr[i]
        assert abs(res.value(name) - true) < 0.05 * true


@pytest.mark.skipif(not os.environ.get("EHALAB_SLOW_TESTS"),
                    reason="50 fits (about a minute on 2 cores): EHALAB_SLOW_TESTS=1, run by .ci/run")
def test_intervals_cover_the_truth_85_to_99_percent_of_the_time():
    """50 noise seeds, two parameters: the 100 intervals together cover the truth
    85-99 % of the time (one parameter alone covering 50 of 50 has a 8 % chance
    even for exact intervals, so the upper limit is on the pooled count), each
    parameter at least 85 %, and the errors / stderr have a spread near 1."""
    params = ["plant.fluid.bulk_modulus=0.3GPa:3GPa:log", "plant.pump.volumetric_efficiency=0.7:1"]
    keys = [p.split("=")[0] for p in params]
    hits, z, n = np.zeros(2), [], 50
    for seed in range(n):
        d, _ = experiment(1000 + seed, 1.0, ts=2e-3)
        res = fit(SC, [d], params, weights=SD, overrides={**OVER, **KNOWN})
        for i, key in enumerate(keys):
            lo, hi = res.ci95[i]
            hits[i] += lo <= TRUTH[key] <= hi
        z.append([(res.values[i] - TRUTH[k]) / res.stderr[i] for i, k in enumerate(keys)])
    assert 0.85 <= hits.sum() / (2 * n) <= 0.99, hits / n
    assert np.all(hits / n >= 0.85), hits / n
    assert np.all((0.7 < np.std(z, axis=0)) & (np.std(z, axis=0) < 1.3)), np.std(z, axis=0)


def test_cli_fit_writes_its_outputs(tmp_path, two_runs):
    write_csv(two_runs[0], tmp_path / "d1.csv")
    known = [a for k, v in TRUTH.items() if "efficiency" not in k for a in ("--set", f"{k}={v}")]
    p = _cli("fit", SC, "--data", "d1.csv", "--set", "plant.initial.position=50mm", *known,
             "-p", "plant.pump.volumetric_efficiency=0.7:1", "--weights", "x=5um,p1=0.05bar,"
             "p2=0.05bar", "-o", "out", "--write-scenario", "fitted.toml", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    doc = json.loads((tmp_path / "out" / "fit.json").read_text())
    eta = doc["params"]["plant.pump.volumetric_efficiency"]
    assert eta["ci95"][0] <= 0.9 <= eta["ci95"][1]
    assert "plant.pump.volumetric_efficiency" in (tmp_path / "fitted.toml").read_text()
    bad = _cli("fit", SC, "--data", "d1.csv", "-p", "plant.nope=1:2", cwd=tmp_path)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "plant.nope" in bad.stderr


# ------------------------------------------------- an independent model ---
def _scipy_rig(seed: int, cmd_seed: int, duration: float = 2.0, ts: float = 1e-3):
    """A small EHA written here with scipy, not ehalab: cap chamber of bulk modulus
    beta fed by the pump (eta D omega / 2 pi, ideal servo, command held per sample)
    and drained by the internal leakage p1 / R_i (R_i = 1e14 Pa s/m^3) and the
    closed POCV and relief valve (1e-15 m^3/(s Pa) each, docs/model.md), the rod side
    held at tank pressure (the pilot-opened check valve, whose drop at these flows
    is about 0.01 bar, is left out), m v' = A1 p1 - F - c v - Fc tanh(v / 1 mm/s).
    Returns Data with 5 um / 0.05 bar noise."""
    from scipy.integrate import solve_ivp

    from ehalab.analysis.fit_demo import command
    from ehalab.model.datafile import Data

    beta, eta, c, fc = 1.2e9, 0.9, 1500.0, 150.0
    a1, m, f, disp, v0 = math.pi / 4 * 0.02**2, 100.0, 1000.0, 24e-6, 5e-5
    t = np.arange(int(round(duration / ts)) + 1) * ts
    u = command(t, cmd_seed)
    y = np.array([0.05, 0.0, f / a1])
    out = [y]
    for k in range(t.size - 1):
        def rhs(_, s, w=u[k]):
            x, v, p1 = s
            return [v, (a1 * p1 - f - c * v - fc * math.tanh(v / 1e-3)) / m,
                    beta / (v0 + a1 * x) * (eta * disp * w / (2 * math.pi) - a1 * v
                                            - p1 / 1e14 - 2e-15 * p1)]
        y = solve_ivp(rhs, (t[k], t[k + 1]), y, rtol=1e-9, atol=[1e-12, 1e-12, 1e-3]).y[:, -1]
        out.append(y)
    out = np.array(out)
    rng = np.random.default_rng(seed)
    sig = {"u": u, "x": out[:, 0] + rng.normal(0, 5e-6, t.size),
           "p1": out[:, 2] + rng.normal(0, 5e3, t.size)}
    return Data(f"scipy-rig-{seed}", t, sig, {"u": "rad/s", "x": "m", "p1": "Pa"})


def test_fit_to_an_independent_scipy_model_predicts_held_out_data():
    fitted, held = _scipy_rig(1, 0), _scipy_rig(2, 1)
    res = fit(SC, [fitted], PARAMS, signals=["x", "p1"], weights=SD, validate=[held],
              overrides=OVER)
    assert res.cost < 1e-3 * res.cost_start
    truth = {"plant.fluid.bulk_modulus": 1.2e9, "plant.cylinder.coulomb_friction": 150.0,
             "plant.cylinder.viscous_damping": 1500.0, "plant.pump.volumetric_efficiency": 0.9}
    for k, v in truth.items():  # the same physics, written apart: the same values
        assert res.value(k) == pytest.approx(v, rel=0.05), k
    for s in ("x", "p1"):  # and it predicts the run it has not seen to the noise level
        assert res.validation[s] < 1.5 * NOISE[s], (s, res.validation[s])


def test_ctrl_c_keeps_the_best_point_so_far(two_runs):
    seen = []

    def progress(n, cost):
        seen.append(cost)
        if n >= 40:
            raise KeyboardInterrupt

    res = fit(SC, [two_runs[0]], PARAMS, weights=SD, overrides=OVER, progress=progress)
    assert res.interrupted and "interrupted" in res.summary()
    assert res.evaluations >= 40 and res.cost < res.cost_start
    for i, p in enumerate(res.params):  # a point inside the bounds, with its statistics
        assert p.lo <= res.values[i] <= p.hi and np.isfinite(res.stderr[i])


def test_global_stage_finds_the_same_optimum_from_sobol_starts():
    d, _ = experiment(7, 1.0, ts=2e-3)
    params = ["plant.fluid.bulk_modulus=0.3GPa:3GPa:log", "plant.pump.volumetric_efficiency=0.7:1"]
    one = fit(SC, [d], params, weights=SD, overrides={**OVER, **KNOWN})
    many = fit(SC, [d], params, weights=SD, overrides={**OVER, **KNOWN}, starts=3)
    assert many.cost <= one.cost * (1 + 1e-6)
    assert np.allclose(many.values[:2], one.values[:2], rtol=1e-4)
    assert many.evaluations > 2 * one.evaluations  # three searches were run


def test_nan_samples_and_a_time_offset_are_handled(tmp_path, two_runs):
    d = two_runs[0]
    rng = np.random.default_rng(3)
    sig = {k: v.copy() for k, v in d.signals.items()}
    for s in ("x", "p1"):  # a logger that lost a fifth of the samples of two channels
        sig[s][rng.random(d.t.size) < 0.2] = np.nan
    sig["x"][0] = np.nan  # the first one too: the initial position from the next finite one
    import pandas as pd

    pd.DataFrame({"t": d.t + 12.3, **sig}).to_csv(tmp_path / "holes.csv", index=False)
    res = fit(SC, [tmp_path / "holes.csv"], ["plant.pump.volumetric_efficiency=0.7:1"],
              weights=SD, overrides={**OVER, **KNOWN, "plant.fluid.bulk_modulus": 1.2e9})
    n = sum(e.n_residuals for e in res.experiments)
    assert n == np.isfinite(sig["x"]).sum() + np.isfinite(sig["p1"]).sum() + d.t.size
    lo, hi = res.ci95[0]
    assert lo <= 0.9 <= hi


def test_profile_intervals_match_wald_on_a_quadratic_cost_and_cover_the_truth():
    # near the truth this cost is a clean quadratic bowl (the measurement): the
    # profile-likelihood interval is then the Wald one
    d, _ = experiment(8, 1.0, ts=2e-3)
    params = ["plant.fluid.bulk_modulus=0.3GPa:3GPa:log", "plant.pump.volumetric_efficiency=0.7:1"]
    over = {**OVER, **KNOWN}
    wald = fit(SC, [d], params, weights=SD, overrides=over)
    prof = fit(SC, [d], params, weights=SD, overrides=over, profile=True)
    assert prof.interval == "profile" and wald.interval == "wald"
    for i, key in enumerate(p.split("=")[0] for p in params):
        lo, hi = prof.ci95[i]
        assert lo < prof.values[i] < hi and lo <= TRUTH[key] <= hi, key
        width_w, width_p = np.diff(wald.ci95[i])[0], hi - lo
        assert width_p == pytest.approx(width_w, rel=0.15), key
