"""The bench's one tuning procedure (issue 22, point 2): training cases held apart from
the test cases, one procedure and budget for every entry, the gains stored with their
provenance, the reference-period class rule; and the studies' function objective."""

from __future__ import annotations

import json
import math

import pytest

from ehalab import studies
from ehalab.bench import entries, score, tuning
from ehalab.bench import league as bench
from ehalab.model.scenario import load_scenario

REF = ("kind", "offset", "amplitude", "frequency", "phase", "times", "values")


def _signal(sc, prefix):
    return tuple(tuple(v) if isinstance(v, list) else v
                 for v in (sc[f"{prefix}.{k}"] for k in REF))


def test_no_training_case_is_a_test_case():
    train = [load_scenario(c["base"], c["overrides"]) for c in entries.TRAINING]
    assert 4 <= len(train) <= 6
    for case in entries.CASES:
        t = load_scenario(case)
        for c, s in zip(entries.TRAINING, train):
            assert s.circuit.name == "eha-paper"
            assert s["plant.load.mass"] != t["plant.load.mass"], (c["name"], case)
            assert _signal(s, "reference") != _signal(t, "reference"), (c["name"], case)
            assert _signal(s, "load") != _signal(t, "load"), (c["name"], case)
    # short: the whole training set is a few tens of simulated seconds per trial
    assert sum(s["sim.duration"] for s in train) <= 40.0


@pytest.fixture(scope="module")
def one_run_per_case():
    """Every training case once with the paper's AFSMC (knows the period) under the
    tuning's sensing, through the studies' batch runner with the tuning's windows."""
    e = tuning.entry("afsmc-paper")
    out = []
    for c in entries.TRAINING:
        sc = tuning.training_scenario(c, e)
        r = studies.sweep(sc, e.builtin, [f"sensor.seed={sc['sensor.seed']}"],
                          t_start=tuning.training_window(sc),
                          executor="serial", progress=False)
        out.append((c, sc, r.df.iloc[0]))
    return out


def test_training_cases_run(one_run_per_case):
    for c, sc, row in one_run_per_case:
        assert row["status"] == "ok", (c["name"], row["error"])
        crit = tuning.criteria(row.to_dict(), sc["reference.kind"] == "steps")
        # tracking within the stroke's scale, every nominal criterion measured
        assert 0 < crit["rmse"] < 0.02, c["name"]
        assert {"rmse", "max_steady_error", "tv_u", "u_hf_rms", "peak_pressure",
                "energy"} == set(crit)


def test_training_scenario_sensing_period_and_step_keys(one_run_per_case):
    for c, sc, _ in one_run_per_case:
        assert sc.name == c["name"]
        # the prototype's sensors, each entry with its own observer (sense's switches)
        assert sc["sensor.signals"] == "x,p1,p2"
        assert sc["sensor.position_noise"] == 5e-6 and sc["sensor.position_quantum"] == 1e-6
        assert sc["sensor.pressure_noise"] > 0 and sc["sensor.pressure_quantum"] > 0
        assert sc["controller.afsmc.sensing"] == 1.0
        if sc["reference.kind"] == "sine":  # the entry knows the period: the sine's
            assert sc["controller.afsmc.period"] == pytest.approx(1 / sc["reference.frequency"])
            assert sc["controller.afsmc.prefilter_tau"] == 0.0
            assert tuning.training_window(sc) == pytest.approx(sc["sim.duration"] / 2)
        else:
            assert sc["controller.afsmc.period"] == sc["sim.duration"]
            assert tuning.training_window(sc) is None
    # an entry that does not know the period keeps the scenario's (unused at harmonics 0)
    const = tuning.entry("afsmc-const")
    sc = tuning.training_scenario(entries.TRAINING[1], const)
    assert sc["controller.afsmc.harmonics"] == 0


def test_criteria_map_the_batch_metrics():
    m = {"rmse": 1e-3, "final_error": -2e-6, "max_abs_error": 3e-3, "total_variation_u": 50.0,
         "max_pressure": 4e6, "hydraulic_energy": math.nan, "energy_pump": 12.0}
    step = tuning.criteria(m, True)
    assert step == {"rmse": 1e-3, "max_steady_error": 2e-6, "tv_u": 50.0,
                    "peak_pressure": 4e6, "energy": 12.0}
    assert tuning.criteria(m, False)["max_steady_error"] == 3e-3
    f = tuning.training_objective([True, False])
    runs = [{**m, "scenario": 0}, {**m, "scenario": 1}, None]
    assert f(runs) == pytest.approx(score.objective([step, tuning.criteria(m, False), None]))


def test_function_objective_windows_and_applies():
    """studies.tune with a function of the runs, a window per scenario and a key tuned on
    some scenarios only: the function sees every run with its scenario index, the stored
    objective is its value, the key's column says what each run had."""
    seen = []

    def f(runs):
        seen.append([(r["scenario"], r["rmse"]) for r in runs])
        return sum(r["rmse"] for r in runs)

    step = load_scenario("case1-step-100kg", {"sim.duration": "2 s"})
    sine = load_scenario("case3-sine", {"sim.duration": "2 s"})
    r = studies.tune([sine, step], "pid", ["controller.pid.kp=50:5000:log",
                                           "controller.pid.prefilter_tau=0.1:1"],
                     objective=f, trials=2, t_start=[1.0, None],
                     applies={"controller.pid.prefilter_tau": [1]}, executor="serial",
                     progress=False)
    assert len(seen) == 2 and all([s for s, _ in t] == [0, 1] for t in seen)
    df = r.df.sort_values(["trial", "case"])
    for (_trial, g), vals in zip(df.groupby("trial"), seen):
        assert g["objective"].iloc[0] == pytest.approx(sum(v for _, v in vals))
    on_sine = df[df["scenario"] == "case3-sine"]["controller.pid.prefilter_tau"]
    on_step = df[df["scenario"] == "case1-step-100kg"]["controller.pid.prefilter_tau"]
    assert (on_sine == 0.0).all() and (on_step >= 0.1).all()
    assert r.spec["objective_function"].endswith("f") and r.spec["t_start"] == [1.0, None]
    with pytest.raises(Exception, match="applies names"):
        studies.tune(step, "pid", ["controller.pid.kp=50:500"], objective=f, trials=1,
                     applies={"controller.pid.ki": [0]}, executor="serial", progress=False)
    with pytest.raises(Exception, match="one per scenario"):
        studies.tune([step, sine], "pid", ["controller.pid.kp=50:500"], trials=1,
                     t_start=[None], executor="serial", progress=False)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A 2-trial tuning of one entry on one short training case, written to tuned.json."""
    out = tmp_path_factory.mktemp("tune")
    got = tuning.tune_gains(["pid"], trials=2, training=["step-load-step-90kg"],
                            executor="serial", progress=False, out=out)
    return out, got


def test_tiny_tuning_records_its_provenance(tiny):
    out, got = tiny
    doc = json.loads((out / "tuned.json").read_text())
    rec = doc["entries"]["pid"]
    assert rec == json.loads(json.dumps(got["pid"]))
    assert rec["trials"] == 2 and rec["seed"] == entries.TUNING["seed"]
    assert rec["sampler"] == entries.TUNING["sampler"]
    assert [c["name"] for c in rec["training_cases"]] == ["step-load-step-90kg"]
    assert rec["training_cases"][0]["overrides"] == entries.TRAINING[3]["overrides"]
    assert set(rec["gains"]) == {"kp", "ki", "kd"} and set(rec["step_gains"]) == {"prefilter_tau"}
    assert rec["sensing"].startswith("x,p1,p2") and rec["date"] and rec["ehalab_version"]
    assert math.isfinite(rec["objective"]) and rec["objective"] > 0


def test_tune_gains_keeps_the_entries_already_in_the_file(tiny, tmp_path):
    out, got = tiny
    (tmp_path / "tuned.json").write_text((out / "tuned.json").read_text())
    doc = json.loads((tmp_path / "tuned.json").read_text())
    doc["entries"]["vffpi"] = {"trials": 1}
    tuning.write_tuned(doc["entries"], tmp_path)
    again = tuning.tune_gains(["pid"], trials=2, training=["step-load-step-90kg"],
                              executor="serial", progress=False, out=tmp_path)
    assert set(json.loads((tmp_path / "tuned.json").read_text())["entries"]) == {"pid", "vffpi"}
    # serial: the same seed gives the same gains (the package's file is tuned serially)
    assert again["pid"]["gains"] == got["pid"]["gains"]
    assert again["pid"]["objective"] == got["pid"]["objective"]


def test_cli_tune_gains_writes_tuned_json(tmp_path, monkeypatch, capsys):
    from ehalab.cli import main

    monkeypatch.setitem(entries.TUNING, "trials", 2)       # one trial for each search
    monkeypatch.setitem(entries.TUNING, "training", ["sine-1Hz-8mm-140kg-servo150"])
    assert main(["bench", "--tune-gains", "--controllers", "vffpi", "--out", str(tmp_path),
                 "--no-progress", "--executor", "serial"]) == 0
    assert str(tmp_path / "tuned.json") in capsys.readouterr().out
    assert json.loads((tmp_path / "tuned.json").read_text())["entries"]["vffpi"]["trials"] == 2


def test_interrupted_tuning_keeps_the_finished_entries(tmp_path, monkeypatch, capsys):
    import signal

    from ehalab.cli import main

    def fake(name, *a, **kw):  # the second entry is interrupted
        if name == "adrc":
            raise studies.StudyInterrupted(signal.SIGINT)
        return {"trials": 1, "objective": 1.0, "elapsed_s": 0.0, "gains": {}, "step_gains": {}}

    monkeypatch.setattr(tuning, "tune_entry", fake)
    rc = main(["bench", "--tune-gains", "--controllers", "vffpi", "adrc", "--out", str(tmp_path),
               "--no-progress"])
    assert rc == 128 + signal.SIGINT
    assert "interrupted" in capsys.readouterr().err
    assert set(json.loads((tmp_path / "tuned.json").read_text())["entries"]) == {"vffpi"}


def test_every_entry_has_a_search_space_with_its_step_shaping():
    assert set(entries.TUNING["params"]) == {e.name for e in entries.CONTROLLERS}
    for e in entries.CONTROLLERS:
        keys = [p.split("=")[0] for p in entries.TUNING["params"][e.name]]
        assert "prefilter_tau" in keys, e.name
        if tuning.sensing(e)[1].get(f"controller.{e.builtin}.sensing") or e.builtin == "adrc":
            # it runs an observer on x, p1, p2: its bandwidth is searched
            assert {"observer_bandwidth", "omega_o"} & set(keys), e.name
        if e.builtin == "mpc":  # and MPC's velocity observer besides its disturbance one
            assert "velocity_observer_bandwidth" in keys


def test_the_package_file_covers_every_entry_with_one_budget():
    assert set(entries.TUNED) == {e.name for e in entries.CONTROLLERS}
    for name, rec in entries.TUNED.items():
        assert rec["trials"] == entries.TUNING["trials"], name
        assert rec["seed"] == entries.TUNING["seed"] and rec["sampler"] == entries.TUNING["sampler"]
        e = tuning.entry(name)
        assert rec["start_point"] == {k[len(f"controller.{e.builtin}."):]: v
                                      for k, v in tuning.start_point(e).items()}
        assert [{k: r[k] for k in ("sampler", "trials", "start")} for r in rec["runs"]] == \
            entries.TUNING["searches"], name
        assert rec["objective"] == min(r["objective"] for r in rec["runs"]), name
        assert [c["name"] for c in rec["training_cases"]] == entries.TUNING["training"], name
        assert rec["search"] == entries.TUNING["params"][name], name
        assert tuning.provenance(name) == {"tuning_trials": rec["trials"],
                                           "training_cases": entries.TUNING["training"]}
        for k, v in rec["gains"].items():
            assert e.gains[f"controller.{e.builtin}.{k}"] == v
        for k, v in rec["step_gains"].items():
            assert e.step_gains[f"controller.{e.builtin}.{k}"] == v


def test_reference_period_class_rule():
    for e in entries.CONTROLLERS:
        harm = e.gains.get(f"controller.{e.builtin}.harmonics", 1.0)
        fourier = e.builtin in ("asmc", "afsmc") and harm > 0
        assert e.knows_period == fourier, e.name
        assert e.cls == (entries.CLASS_PERIODIC if fourier else entries.CLASS_FEEDBACK)
    const = tuning.entry("afsmc-const")
    assert const.cls == entries.CLASS_FEEDBACK and const.builtin == "afsmc"
    # on every sine test case a periodic entry's basis has the reference period: the
    # knowledge its class is named for
    for case in entries.CASES:
        sc = load_scenario(case)
        if sc["reference.kind"] != "sine":
            continue
        for e in entries.CONTROLLERS:
            if e.knows_period and not bench.not_applicable(e.name, case):
                run = sc.with_overrides(bench._case_overrides(case, e, quick=False)[0])
                assert run[f"controller.{e.builtin}.period"] == pytest.approx(
                    1 / sc["reference.frequency"]), (e.name, case)


def test_step_cases_get_each_entrys_own_prefilter():
    for e in entries.CONTROLLERS:
        key = f"controller.{e.builtin}.prefilter_tau"
        ov, t0 = bench._case_overrides("case1-step-100kg", e, quick=False)
        assert ov[key] == e.step_gains.get(key, 0.0) and t0 is None
        ov, t0 = bench._case_overrides("case3-sine", e, quick=False)
        assert key not in ov and t0 == bench.T_STEADY


def test_docs_tables_are_the_data():
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "controllers.md").read_text()
    assert tuning.training_markdown() in doc
    assert tuning.tuned_markdown() in doc


def _pid_case():
    e = tuning.entry("pid")
    return tuning.training_scenario(tuning._training("step-load-step-90kg"), e)


PID_SPACE = ["controller.pid.kp=50:5000:log", "controller.pid.ki=1:1e5:log"]


def test_tune_evaluates_the_start_point_first():
    start = {"controller.pid.kp": 700.0, "controller.pid.ki": 3000.0}
    r = studies.tune(_pid_case(), "pid", PID_SPACE, objective="rmse", trials=2, start=[start],
                     executor="serial", progress=False, sampler="tpe-explore")
    t0 = r.study.trials[0]
    assert t0.params == start
    first = r.df[r.df["trial"] == 0].iloc[0]
    assert (first["controller.pid.kp"], first["controller.pid.ki"]) == (700.0, 3000.0)
    assert r.spec["start"] == [start] and r.spec["sampler"] == "tpe-explore"
    assert r.study.trials[1].params != start        # then the sampler's own


@pytest.mark.parametrize("start, msg", [
    ({"controller.pid.kp": 10.0, "controller.pid.ki": 3000.0},
     "controller.pid.kp = 10.0 is outside its range 50..5000"),
    ({"controller.pid.kp": 700.0}, "give a value for every tuned key"),
    ({"controller.pid.kp": 700.0, "controller.pid.ki": math.nan}, "controller.pid.ki = nan"),
])
def test_tune_rejects_a_bad_start_point(start, msg):
    from ehalab.model.scenario import ScenarioError

    with pytest.raises(ScenarioError, match=msg.replace(".", r"\.")):
        studies.tune(_pid_case(), "pid", PID_SPACE, trials=1, start=[start],
                     executor="serial", progress=False)


def test_tune_rejects_an_unknown_sampler():
    from ehalab.model.scenario import ScenarioError

    with pytest.raises(ScenarioError, match="sampler 'cma': must be one of tpe, tpe-explore"):
        studies.tune(_pid_case(), "pid", PID_SPACE, trials=1, sampler="cma",
                     executor="serial", progress=False)


def test_the_searches_share_the_trials_and_the_best_is_kept(monkeypatch):
    calls = []

    def best(v):
        return {"controller.pid.kp": v, "controller.pid.ki": 1.0, "controller.pid.kd": 0.0,
                "controller.pid.prefilter_tau": 0.1}

    class R:
        def __init__(self, v):
            self.best_value, self.best_params = v, best(v)

    def fake(*a, trials, seed, start, sampler, **kw):
        calls.append((trials, seed, sampler, start))
        return R({"tpe": 9.0, "tpe-explore": 7.0}[sampler])

    monkeypatch.setattr(studies, "tune", fake)
    untuned = tuning.start_point(tuning.entry("pid"))
    rec = tuning.tune_entry("pid", progress=False)       # the package's procedure
    assert calls == [(150, 0, "tpe", []), (150, 0, "tpe-explore", [untuned])]
    assert rec["trials"] == entries.TUNING["trials"] == 300
    assert rec["objective"] == 7.0 and rec["gains"]["kp"] == 7.0   # the best of both
    assert [(r["sampler"], r["start"], r["objective"]) for r in rec["runs"]] == [
        ("tpe", "none", 9.0), ("tpe-explore", "untuned", 7.0)]
    assert rec["start_point"] == {"kp": 50.0, "ki": pytest.approx(9.948376736367678),
                                  "kd": pytest.approx(6.283185307179585), "prefilter_tau": 0.0}
    calls.clear()
    tuning.tune_entry("pid", trials=5, progress=False)   # a short test budget, split
    assert [c[0] for c in calls] == [3, 2]
    with pytest.raises(ValueError, match="1 trials for 2 searches"):
        tuning.tune_entry("pid", trials=1, progress=False)
