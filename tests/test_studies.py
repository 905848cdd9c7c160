"""Studies at scale (issue 6): the C batch runner against simulate() and
ehalab.metrics, sweeps, Monte Carlo, tuning, executors (serial, processes,
a two-worker Dask LocalCluster, a user's executor), failed runs recorded,
resume after kill -9, robustness over the parameter table's bounds."""

import collections
import json
import math
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pandas as pd
import pytest

import ehalab
from conftest import subprocess_env
from ehalab import studies
from ehalab.studies import _batch

SHORT = {"sim.duration": "1 s"}
COMPARED = ["iae", "ise", "itae", "rmse", "max_abs_error", "total_variation_u", "integral_u2",
            "hydraulic_energy", "u_hf_rms"]


def _close(a, b, rtol=1e-9):
    return abs(a - b) <= rtol * max(abs(a), abs(b), 1e-300)


# ---------------------------------------------------------------------------
# C batch runner == simulate() + ehalab.metrics
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("controller", ["pid", "afsmc"])
@pytest.mark.parametrize("t_start", [None, 0.35])
def test_batch_metrics_equal_metrics_summary(controller, t_start):
    over = {"sim.duration": "2 s", "sensor.position_noise": "5 um"}
    scs = [ehalab.load_scenario("case1-step-100kg", {**over, "plant.load.mass": m})
           for m in ("100 kg", "140 kg")]
    out = _batch.batch_run(scs, controller, t_start, series=True)
    assert list(out["status"]) == [0, 0]
    for j, sc in enumerate(scs):
        res = ehalab.simulate(sc, controller)
        ref = res.metrics(t_start)
        got = dict(zip(studies.METRICS, out["metrics"][j], strict=True))
        for k in COMPARED:
            assert _close(got[k], ref[k]), (k, got[k], ref[k])
        # the time series is the one simulate() returns, bit for bit
        for c, name in enumerate(sc.circuit.columns):
            np.testing.assert_array_equal(out["series"][j, :, c], res[name])
        # the exact quadrature energy agrees with the trapezoid to a few percent
        assert abs(got["energy_pump"] - got["hydraulic_energy"]) <= \
            0.05 * abs(got["hydraulic_energy"]) + 1e-3
        assert got["final_error"] == pytest.approx(res["x_ref"][-1] - res["x"][-1], abs=0)
        win = res["t"] >= (t_start or 0.0)
        assert got["saturated_fraction"] == np.mean(res["saturated"][win] != 0)


def test_study_rows_equal_simulate():
    r = studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=90kg,120kg"], overrides=SHORT,
                      executor="serial", progress=False)
    for _, row in r.df.iterrows():
        sim = ehalab.simulate("case1-step-100kg", "pid",
                              {**SHORT, "plant.load.mass": row["plant.load.mass"]})
        for k, v in sim.metrics().items():
            assert _close(row[k], v), k


# ---------------------------------------------------------------------------
# specifications
# ---------------------------------------------------------------------------
def test_parse_specs():
    a = studies.parse_vary("plant.load.mass=80kg:160kg:9")
    assert a.values[0] == 80 and a.values[-1] == 160 and len(a.values) == 9
    a = studies.parse_vary("plant.fluid.bulk_modulus=1GPa:4GPa:3:log")
    assert a.values == pytest.approx((1e9, 2e9, 4e9))
    assert studies.parse_vary("plant.pump.displacement=20cc/rev,24cc/rev").values == \
        pytest.approx((20e-6, 24e-6))
    assert studies.parse_vary("sim.solver=rk4,extrapolation").values == ("rk4", "extrapolation")
    assert studies.parse_vary("reference.values[0]=30mm:50mm:3").values == \
        pytest.approx((0.03, 0.04, 0.05))
    d = studies.parse_dist("plant.fluid.bulk_modulus=normal(1.5GPa,10%)")
    assert (d.kind, d.a, d.b) == ("normal", 1.5e9, pytest.approx(1.5e8))
    d = studies.parse_dist("plant.load.mass=uniform(100kg,20%)")
    assert (d.a, d.b) == (pytest.approx(80), pytest.approx(120))
    assert studies.parse_dist("plant.cylinder.viscous_damping=normal(0,2000)").b == 2000
    p = studies.parse_param("controller.pid.kp=0.1rpm/mm:10rpm/mm:log")
    assert p.log and p.lo == pytest.approx(0.1 * 2 * math.pi / 60 / 1e-3)
    with pytest.raises(ehalab.ScenarioError, match="did you mean"):
        studies.parse_vary("plant.load.mas=1:2:3")
    with pytest.raises(ehalab.ScenarioError, match="kg"):
        studies.parse_vary("plant.load.mass=1m:2m:3")
    with pytest.raises(ehalab.ScenarioError, match="normal"):
        studies.parse_dist("plant.load.mass=gauss(1,2)")


# ---------------------------------------------------------------------------
# sweep / Monte Carlo / executors
# ---------------------------------------------------------------------------
def test_sweep_grid_order_units_and_report(tmp_path):
    r = studies.sweep("case1-step-100kg", "pid",
                      ["plant.load.mass=80kg:160kg:3", "plant.fluid.bulk_modulus=1GPa,2GPa"],
                      overrides=SHORT, output=tmp_path / "s.parquet", executor="serial",
                      progress=False, report=tmp_path / "rep")
    df = r.df
    assert list(df["run"]) == list(range(6))
    assert list(df["plant.load.mass"]) == [80, 80, 120, 120, 160, 160]
    assert list(df["plant.fluid.bulk_modulus"]) == [1e9, 2e9] * 3
    assert (df["status"] == "ok").all() and df["itae"].nunique() == 6
    assert (tmp_path / "rep" / "report.html").exists()
    assert (tmp_path / "rep" / "sweep_heatmap_itae.png").exists()
    assert pd.read_parquet(tmp_path / "s.parquet").shape[0] == 6
    meta = json.loads((tmp_path / "s.parquet" / "_study.json").read_text())
    assert meta["spec"]["kind"] == "sweep"
    with pytest.raises(studies.StudyExistsError):
        studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=80kg:160kg:3"],
                      overrides=SHORT, output=tmp_path / "s.parquet", progress=False)


def test_montecarlo_reproducible_across_executors_and_batching(tmp_path):
    dists = ["plant.fluid.bulk_modulus=normal(1.5GPa,10%)", "plant.load.mass=uniform(100kg,30%)"]
    kw = dict(runs=24, dists=dists, seed=7, overrides=SHORT, progress=False)
    a = studies.montecarlo("case1-step-100kg", "pid", executor="serial", batch_size=5, **kw)
    b = studies.montecarlo("case1-step-100kg", "pid", executor="processes", workers=2,
                           batch_size=7, output=tmp_path / "mc.parquet",
                           report=tmp_path / "rep", **kw)
    with ThreadPoolExecutor(2) as ex:
        c = studies.montecarlo("case1-step-100kg", "pid", executor=ex, **kw)
    for other in (b, c):
        pd.testing.assert_frame_equal(a.df, other.df)
    # each run on its own: the draws of run 13 come from its seed alone
    rs = studies.run_seed(7, 13)
    assert a.df.loc[13, "seed"] == rs
    d = studies.draw([studies.parse_dist(s) for s in dists], rs)
    assert a.df.loc[13, "plant.load.mass"] == d["plant.load.mass"]
    assert a.df["plant.load.mass"].between(70, 130).all()
    assert (tmp_path / "rep" / "mc_sensitivity.png").exists()


def test_dask_local_cluster_two_workers():
    from dask.distributed import Client, LocalCluster

    ref = studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=80kg:160kg:8"],
                        overrides=SHORT, executor="serial", progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        got = studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=80kg:160kg:8"],
                            overrides=SHORT, executor=client, batch_size=3, progress=False)
        assert sum(client.nthreads().values()) == 2
        # the same cluster by its scheduler address (as --scheduler ADDR)
        by_addr = studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=80kg:160kg:8"],
                                overrides=SHORT, scheduler=cluster.scheduler_address,
                                batch_size=2, progress=False)
    pd.testing.assert_frame_equal(ref.df, got.df)
    pd.testing.assert_frame_equal(ref.df, by_addr.df)


def test_failed_runs_are_recorded_not_fatal(tmp_path):
    r = studies.sweep("case1-step-100kg", "pid",
                      ["plant.cylinder.rod_diameter=5mm,25mm", "sim.max_steps=1,1000000"],
                      overrides=SHORT, output=tmp_path / "f.parquet", executor="processes",
                      workers=2, progress=False)
    df = r.df.set_index("run")
    assert list(df["status"]) == ["failed", "ok", "invalid", "invalid"]
    assert df.loc[0, "error"].startswith("simulation failed at t = ")
    assert "step size underflow or too many steps" in df.loc[0, "error"]
    assert math.isfinite(df.loc[0, "fail_t"]) and df.loc[0, "code"] == 5
    assert "plant.cylinder.rod_diameter" in df.loc[2, "error"]
    assert np.isnan(df.loc[0, "iae"]) and np.isfinite(df.loc[1, "iae"])
    # an invalid Monte Carlo draw is a row too
    m = studies.montecarlo("case1-step-100kg", "pid", 20,
                           ["plant.cylinder.viscous_damping=normal(0,1000)"], overrides=SHORT,
                           executor="serial", progress=False)
    bad = m.df[m.df["status"] == "invalid"]
    assert len(bad) and len(m.df) == 20
    assert bad["error"].str.contains("plant.cylinder.viscous_damping").all()
    assert (m.df.loc[m.df["status"] == "ok", "plant.cylinder.viscous_damping"] >= 0).all()


def test_worker_crash_is_recorded():
    class Broken(ThreadPoolExecutor):
        def submit(self, fn, *args, **kwargs):
            def boom(task):
                raise RuntimeError("worker lost")
            return super().submit(boom, *args, **kwargs)

    with Broken(1) as ex:
        r = studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=80kg:160kg:3"],
                          overrides=SHORT, executor=ex, progress=False)
    assert (r.df["status"] == "failed").all()
    assert r.df["error"].str.contains("worker lost").all()


def test_series_on_request(tmp_path):
    r = studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=80kg,120kg"],
                      overrides=SHORT, output=tmp_path / "ts.parquet", executor="serial",
                      series=["t", "x", "u"], progress=False)
    ts = studies.read_results(r.path, series=True)
    assert list(ts.columns) == ["run", "t", "x", "u"]
    assert len(ts) == 2 * 101
    sim = ehalab.simulate("case1-step-100kg", "pid", {**SHORT, "plant.load.mass": "120 kg"})
    np.testing.assert_array_equal(ts[ts["run"] == 1]["x"].to_numpy(), sim["x"])


# ---------------------------------------------------------------------------
# resume after kill -9
# ---------------------------------------------------------------------------
def _mc_cmd(out):
    # 60 parts of 4 runs, killed after 3: 0.5 s runs (about 1.5 s of study left on a quiet
    # 2-core machine, 75 polls) keep the kill mid-study at a quarter of the cost of 2 s
    return [sys.executable, "-m", "ehalab", "montecarlo", "case1-step-100kg", "-c", "pid",
            "-n", "240", "--seed", "5", "-d", "plant.load.mass=uniform(80kg,160kg)",
            "-s", "sim.duration=0.5s", "-s", "sim.solver=rk4", "-s", "sim.step=20us",
            "-o", str(out), "--workers", "2", "--batch-size", "4", "--no-progress"]


def test_resume_after_kill_9(tmp_path, capsys):
    out = tmp_path / "k.parquet"
    env = subprocess_env()
    p = subprocess.Popen(_mc_cmd(out), env=env, start_new_session=True,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    while time.time() - t0 < 60 and len(list(out.glob("part-*.parquet"))) < 3:
        time.sleep(0.02)
    os.killpg(p.pid, signal.SIGKILL)  # the study and its workers, mid-study
    p.wait()
    parts_before = len(list(out.glob("part-*.parquet")))
    assert 3 <= parts_before < 60, parts_before
    # the resumes in this process (what they do is the point; the killed study is a process)
    from ehalab.cli import main

    assert _mc_cmd(out)[:3] == [sys.executable, "-m", "ehalab"]
    assert main(_mc_cmd(out)[3:] + ["--resume"]) == 0
    df = studies.read_results(out)
    assert sorted(df["run"]) == list(range(240))          # every run exactly once
    assert not list(out.glob(".*partial*"))  # no temporary left (ehalab._atomic names)
    assert (df["status"] == "ok").all()
    # identical to an uninterrupted study (first 8 runs, same seeds)
    ref = studies.montecarlo("case1-step-100kg", "pid", 8,
                             ["plant.load.mass=uniform(80kg,160kg)"], seed=5,
                             overrides={"sim.duration": "0.5s", "sim.solver": "rk4",
                                        "sim.step": "20us"}, executor="serial", progress=False)
    pd.testing.assert_frame_equal(df.head(8).reset_index(drop=True), ref.df)
    # a resume with another specification is refused
    bad = _mc_cmd(out) + ["--resume"]
    bad[bad.index("5")] = "6"
    capsys.readouterr()
    assert main(bad[3:]) == 2 and "different study" in capsys.readouterr().err


# ---------------------------------------------------------------------------
# tune
# ---------------------------------------------------------------------------
def test_tune_resumable_and_robust(tmp_path):
    out = tmp_path / "t.parquet"
    kw = dict(params=["controller.pid.kp=0.1rpm/mm:20rpm/mm:log",
                      "controller.pid.kd=0:0.5rpm/(mm/s)"],
              objective="itae", seed=1, dists=["plant.load.mass=uniform(80kg,160kg)"],
              samples=3, aggregate="max", overrides={"sim.duration": "2 s"}, output=out,
              executor="processes", workers=2, progress=False)
    a = studies.tune("case1-step-100kg", "pid", trials=6, **kw)
    assert len(a.df) == 6 * 3 and a.df["trial"].nunique() == 6
    assert (tmp_path / "t.db").exists()
    b = studies.tune("case1-step-100kg", "pid", trials=10, resume=True,
                     report=tmp_path / "rep", **kw)
    assert len(b.df) == 10 * 3 and sorted(b.df["run"]) == list(range(30))
    assert len(b.study.trials) == 10
    # the trial objective is the max over the three sampled loads
    for _, g in b.df.groupby("trial"):
        assert g["objective"].iloc[0] == pytest.approx(g["itae"].max())
    assert b.best_value == pytest.approx(b.df["objective"].min())
    assert set(b.best_params) == {"controller.pid.kp", "controller.pid.kd"}
    for f in ("tune_history.png", "tune_importance.png", "report.html"):
        assert (tmp_path / "rep" / f).exists()


# ---------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------
def test_cli_sweep_and_montecarlo(tmp_path, capsys):
    from ehalab.cli import main

    rc = main(["sweep", "case1-step-100kg", "-c", "pid", "--vary",
               "plant.load.mass=80kg:160kg:3", "-s", "sim.duration=1s", "-o",
               str(tmp_path / "a.parquet"), "--executor", "serial", "--no-progress"])
    assert rc == 0 and "3 runs (3 ok" in capsys.readouterr().out
    rc = main(["montecarlo", "case1-step-100kg", "-n", "5", "-d",
               "plant.fluid.bulk_modulus=normal(1.5GPa,10%)", "-s", "sim.duration=1s",
               "-o", str(tmp_path / "b.parquet"), "--executor", "serial", "--no-progress"])
    assert rc == 0
    rc = main(["sweep", "case1-step-100kg", "--vary", "plant.load.mass=80kg:160kg:3",
               "-o", str(tmp_path / "a.parquet"), "--no-progress"])
    assert rc == 2 and "--resume" in capsys.readouterr().err


# ---------------------------------------------------------------------------
# robustness (issue 6, point 6)
# ---------------------------------------------------------------------------
def _random_changes(n, seed):
    rng = np.random.default_rng(seed)
    tab = [t for t in ehalab.load_scenario("case1-step-100kg").circuit.params if t[3] < t[4]]
    out = []
    for _ in range(n):
        ch = {}
        for j in rng.choice(len(tab), size=int(rng.integers(1, 6)), replace=False):
            key, _, _, lo, hi, _ = tab[j]
            if lo > 0 and hi / lo > 100:
                v = math.exp(rng.uniform(math.log(lo), math.log(hi)))
            else:
                v = rng.uniform(lo, hi)
            ch[f"plant.{key}"] = float(v)
        out.append(ch)
    return out


@pytest.mark.parametrize("solver", [{"sim.solver": "rk4", "sim.step": "20 us"},
                                    {"sim.solver": "extrapolation", "sim.max_steps": 2000}])
def test_robustness_1000_random_parameter_sets(solver):
    """1000 runs, each with 1 to 5 plant parameters drawn across their documented
    bounds (log-uniform over ranges spanning decades): every run completes with
    finite results or reports a clear error naming a key or the time and state."""
    base = ehalab.load_scenario("case1-step-100kg", {"sim.duration": "0.2 s", **solver})
    cols = ["t", "x", "v", "p1", "p2", "omega", "u"]
    task = _batch.Task(base, "pid", list(range(1000)), _random_changes(1000, 2024), None, cols)
    out = _batch.run_task(task)
    rec = pd.DataFrame(out["records"])
    counts = collections.Counter(rec["status"])
    assert counts["ok"] >= 300, counts  # a real mix, not everything rejected
    ok = rec[rec["status"] == "ok"]
    assert np.isfinite(ok[studies.METRICS].to_numpy()).all()
    ser = pd.DataFrame(out["series"])
    ser_ok = ser[ser["run"].isin(ok["run"])]
    assert len(ser_ok) == 21 * len(ok)
    assert np.isfinite(ser_ok[cols].to_numpy()).all()
    for _, r in rec[rec["status"] != "ok"].iterrows():
        e = r["error"]
        if r["status"] == "failed":
            assert e.startswith("simulation failed at t = ") and "state: x = " in e, e
        else:
            assert e.startswith(("plant.", "controller.", "sim.")), e
