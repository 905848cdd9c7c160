"""Studies under faults and bad input (issue 11, the studies classes): design
size refused before anything is generated, one process per study directory,
resume by content, runs and series apart, exact integer keys, one spelling per
key, batch_run settings, verified parts, option checks, and the fault
injection: SIGINT / SIGTERM mid-study (processes and Dask), two resumers at
once, damaged parts, each followed by a resume bitwise equal to a clean run."""

import json
import math
import os
import signal
import subprocess
import sys
import time
import tracemalloc

import numpy as np
import pandas as pd
import pytest

import ehalab
from conftest import subprocess_env
from ehalab import studies
from ehalab.studies import _batch
from ehalab.studies._lock import StudyLock

SHORT = {"sim.duration": "0.2 s"}
SWEEP = ["plant.load.mass=80kg:160kg:4"]


def _sweep(out, **kw):
    kw = {"overrides": SHORT, "executor": "serial", "progress": False, **kw}
    return studies.sweep("case1-step-100kg", "pid", kw.pop("vary", SWEEP), output=out, **kw)


# ---------------------------------------------------------------------------
# 1. design size: refused up front, designs generated lazily
# ---------------------------------------------------------------------------
def test_huge_designs_refused_before_anything_is_generated(tmp_path):
    tracemalloc.start()
    with pytest.raises(ehalab.ScenarioError, match=r"100,000 x 100,000.*limit is 10,000,000"):
        studies.sweep("case1-step-100kg", "pid",
                      ["plant.load.mass=80kg:160kg:100000",
                       "plant.fluid.bulk_modulus=1GPa:2GPa:100000"],
                      output=tmp_path / "big.parquet", progress=False)
    with pytest.raises(ehalab.ScenarioError, match="limit is 10,000,000"):
        studies.montecarlo("case1-step-100kg", "pid", 10**10, output=tmp_path / "mc.parquet",
                           progress=False)
    with pytest.raises(ehalab.ScenarioError, match="limit"):
        studies.parse_vary("plant.load.mass=1:2:1000000000000")
    with pytest.raises(ehalab.ScenarioError, match="limit"):
        studies.tune("case1-step-100kg", "pid", ["controller.pid.kp=1:2"], trials=10**6,
                     dists=["plant.load.mass=uniform(80kg,120kg)"], samples=100,
                     progress=False)
    # an axis within the limit is lazy: 10**7 points cost nothing until their runs exist
    ax = studies.parse_vary("plant.load.mass=80kg:160kg:10000000")
    assert len(ax.values) == 10**7 and ax.values[-1] == 160.0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 20e6, peak  # the refused designs above would need gigabytes
    ref = np.linspace(80, 160, 10**7)
    assert [ax.values[i] for i in (0, 5, 77777, 10**7 - 1)] == ref[[0, 5, 77777, -1]].tolist()
    with pytest.raises(ehalab.ScenarioError, match="--series.*limit is 2,000,000,000"):
        studies.montecarlo("case1-step-100kg", "pid", 10**6, series=["t", "x", "u"],
                           overrides={"sim.duration": "20 s"}, output=tmp_path / "s.parquet",
                           progress=False)
    with pytest.raises(ehalab.ScenarioError, match="int64"):
        studies.sweep("case1-step-100kg", "pid", SWEEP, overrides={"sensor.seed": 2**63},
                      progress=False)
    assert not list(tmp_path.iterdir())  # nothing written


def test_cli_refuses_a_huge_montecarlo(tmp_path, capsys):
    from ehalab.cli import main

    rc = main(["montecarlo", "case1-step-100kg", "-n", "10000000000", "-o",
               str(tmp_path / "m.parquet"), "--no-progress"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "10,000,000,000 runs" in err and "limit is 10,000,000" in err


# ---------------------------------------------------------------------------
# 5. one process per study directory
# ---------------------------------------------------------------------------
def test_directory_lock_names_the_holder(tmp_path):
    out = tmp_path / "s.parquet"
    _sweep(out)
    lock = StudyLock(out)  # as another study of this process holding it
    try:
        with pytest.raises(studies.StudyLockedError, match="in use"):
            _sweep(out, resume=True)
        with pytest.raises(studies.StudyLockedError):
            _sweep(out, overwrite=True)
    finally:
        lock.release()
    # another process holding it is named by pid
    code = ("import sys, time; from ehalab.studies._lock import StudyLock;"
            "StudyLock(sys.argv[1]); print('held', flush=True); time.sleep(60)")
    p = subprocess.Popen([sys.executable, "-c", code, str(out)],
                         env=subprocess_env(), stdout=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == "held"
        with pytest.raises(studies.StudyLockedError, match=f"process {p.pid} on "):
            _sweep(out, resume=True)
    finally:
        p.kill()
        p.wait()
    r = _sweep(out, resume=True)  # the kernel dropped the dead holder's lock
    assert r.new_runs == 0 and len(r.df) == 4


def _mc_cmd(out, *extra):
    # 40 parts of 4 runs; the faults below strike after 3 parts, so >= 37 parts (about a
    # second of runs on a quiet 2-core machine, 50 polls) are still to come: 0.5 s runs
    # (the step response and its peak) keep the study interruptible and cost a quarter of 2 s
    return [sys.executable, "-m", "ehalab", "montecarlo", "case1-step-100kg", "-c", "pid",
            "-n", "160", "--seed", "5", "-d", "plant.load.mass=uniform(80kg,160kg)",
            "-s", "sim.duration=0.5s", "-s", "sim.solver=rk4", "-s", "sim.step=20us",
            "-o", str(out), "--workers", "2", "--batch-size", "4", "--no-progress", *extra]


@pytest.fixture(scope="module")
def clean_mc(tmp_path_factory):
    """The uninterrupted study every interrupted one must equal, bit for bit."""
    out = tmp_path_factory.mktemp("clean") / "c.parquet"
    assert _in_process(_mc_cmd(out, "--series", "t,x,u")) == 0
    return studies.read_results(out), studies.read_results(out, series=True)


def _in_process(cmd: list[str]) -> int:
    """Run a ``python -m ehalab ...`` command line in this process: for the clean study and
    the resumes, what they compute is the point, not a process of their own (an interpreter
    start-up less each); the studies that are interrupted stay subprocesses."""
    from ehalab.cli import main

    assert cmd[:3] == [sys.executable, "-m", "ehalab"]
    return main(cmd[3:])


def _same_as_clean(out, clean):
    df, ts = studies.read_results(out), studies.read_results(out, series=True)
    assert sorted(df["run"]) == list(range(160))
    pd.testing.assert_frame_equal(df, clean[0])
    pd.testing.assert_frame_equal(ts, clean[1])
    assert not list(out.glob(".*partial*")) and not list((out / "_series").glob(".*partial*"))


def _wait_parts(out, k, timeout=120):
    t0 = time.time()
    while time.time() - t0 < timeout and len(list(out.glob("part-*.parquet"))) < k:
        time.sleep(0.02)


def test_two_resumers_at_once(tmp_path, clean_mc):
    out = tmp_path / "two.parquet"
    env = subprocess_env()
    cmd = _mc_cmd(out, "--series", "t,x,u")
    first = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             text=True)
    _wait_parts(out, 2)
    second = subprocess.run(cmd + ["--resume"], env=env, capture_output=True, text=True,
                            timeout=120)
    assert first.wait(timeout=300) == 0, first.stderr.read()
    if second.returncode == 0:  # it started after the first one finished: nothing to do
        assert "0 run now" in second.stdout
    else:
        assert second.returncode == 2
        assert f"in use by process {first.pid} on " in second.stderr, second.stderr
    _same_as_clean(out, clean_mc)


# ---------------------------------------------------------------------------
# fault injection: signals mid-study, then resume == clean run
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("sig,executor", [(signal.SIGINT, "processes"),
                                          (signal.SIGTERM, "processes"),
                                          (signal.SIGINT, "dask")])
def test_signal_mid_study_then_resume_equals_clean(tmp_path, clean_mc, sig, executor):
    out = tmp_path / "sig.parquet"
    env = subprocess_env()
    cmd = _mc_cmd(out, "--series", "t,x,u", "--executor", executor)
    p = subprocess.Popen(cmd, env=env, start_new_session=True, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    _wait_parts(out, 3)
    os.killpg(p.pid, sig)  # as a terminal's Ctrl-C: the study and its workers
    try:
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    if p.returncode == 0:
        pytest.skip("the study finished before the signal (machine too fast)")
    assert p.returncode == 128 + sig, err
    # one line, no worker tracebacks
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert f"interrupted ({signal.Signals(sig).name})" in err and "--resume" in err
    stored = sum(int(f.name.split("-")[3]) for f in out.glob("part-*.parquet"))
    assert f"{stored} of 160 runs stored" in err
    # resumed on another executor: where runs execute is not part of the study
    assert _in_process(_mc_cmd(out, "--series", "t,x,u", "--resume")) == 0
    _same_as_clean(out, clean_mc)


def _running_in_group(pgid: int) -> list[int]:
    """Live (not zombie) processes of a process group, from /proc."""
    out = []
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat") as f:
                st = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(st[2]) == pgid and st[0] not in "ZX":
            out.append(int(d))
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc and PR_SET_PDEATHSIG")
def test_kill_9_then_resume_equals_clean(tmp_path, clean_mc):
    out = tmp_path / "k9.parquet"
    env = subprocess_env()
    cmd = _mc_cmd(out, "--series", "t,x,u")
    p = subprocess.Popen(cmd, env=env, start_new_session=True, stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)
    _wait_parts(out, 3)
    os.kill(p.pid, signal.SIGKILL)  # the study process alone: its workers must not run on
    p.wait()
    t0 = time.time()
    while time.time() - t0 < 20 and _running_in_group(p.pid):
        time.sleep(0.05)
    left = _running_in_group(p.pid)
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, "orphaned workers kept running"
    assert _in_process(cmd + ["--resume"]) == 0  # no stale lock after kill -9
    _same_as_clean(out, clean_mc)


# ---------------------------------------------------------------------------
# 15, 24: damaged parts are named, never read as good data
# ---------------------------------------------------------------------------
def test_every_bit_flip_in_a_part_is_detected(tmp_path):
    out = tmp_path / "flip.parquet"
    clean = _sweep(out, series=["t", "x"], batch_size=2).df
    part = sorted(out.glob("part-*.parquet"))[0]
    good = part.read_bytes()
    rng = np.random.default_rng(0)
    for pos in sorted(set(rng.integers(0, len(good), 60).tolist()) | {0, len(good) - 1}):
        bad = bytearray(good)
        bad[pos] ^= 1 << int(rng.integers(0, 8))
        part.write_bytes(bytes(bad))
        with pytest.raises(studies.CorruptPartError) as e:
            _sweep(out, series=["t", "x"], batch_size=2, resume=True)
        msg = str(e.value)
        assert str(part) in msg and f"rm '{part}'" in msg and "runs 0..1" in msg
        with pytest.raises(studies.CorruptPartError):
            studies.read_results(out)
    # a series part too
    part.write_bytes(good)
    spart = sorted((out / "_series").glob("part-*.parquet"))[1]
    sgood = spart.read_bytes()
    spart.write_bytes(sgood[:100] + bytes([sgood[100] ^ 4]) + sgood[101:])
    with pytest.raises(studies.CorruptPartError, match=str(spart)):
        _sweep(out, series=["t", "x"], batch_size=2, resume=True)
    # the remedy works: delete the part, resume, get the clean result
    spart.unlink()
    part.unlink()
    with pytest.raises(studies.CorruptPartError, match="time series part is missing"):
        _sweep(out, series=["t", "x"], batch_size=2, resume=True)
    sorted(out.glob("part-*.parquet"))[0].unlink()
    r = _sweep(out, series=["t", "x"], batch_size=2, resume=True)
    assert r.new_runs == 4
    pd.testing.assert_frame_equal(r.df, clean)


def test_structurally_corrupt_part_is_named(tmp_path):
    import hashlib

    out = tmp_path / "s.parquet"
    _sweep(out)
    part = sorted(out.glob("part-*.parquet"))[0]
    junk = part.read_bytes()[:50]  # truncated, then renamed to its own digest
    part.unlink()
    name = part.name.rsplit("-", 1)[0] + f"-{hashlib.sha256(junk).hexdigest()[:16]}.parquet"
    (out / name).write_bytes(junk)
    with pytest.raises(studies.CorruptPartError, match="unreadable Parquet") as e:
        _sweep(out, resume=True)
    assert name in str(e.value) and "--resume" in str(e.value)
    # a foreign file among the parts
    (out / name).unlink()
    (out / "part-x.parquet").write_bytes(b"PAR1")
    with pytest.raises(studies.CorruptPartError, match="part-x.parquet"):
        _sweep(out, resume=True)


def test_parts_carry_page_checksums(tmp_path):
    import pyarrow.parquet as pq

    out = tmp_path / "c.parquet"
    _sweep(out, series=["t", "x"])
    for p in [*out.glob("part-*.parquet"), *(out / "_series").glob("part-*.parquet")]:
        # a page whose CRC is wrong fails this read
        pq.read_table(p, page_checksum_verification=True)
        meta = pq.ParquetFile(p).metadata
        assert meta.num_rows > 0


# ---------------------------------------------------------------------------
# 6. resume compares resolved contents, not the path or the spelling
# ---------------------------------------------------------------------------
def test_resume_compares_contents_not_paths(tmp_path):
    sc = tmp_path / "my.toml"
    base = 'name = "my"\n[plant.load]\nmass = "100 kg"\n[load]\noffset = "1 kN"\n'
    sc.write_text(base)
    out = tmp_path / "r.parquet"
    kw = dict(overrides={"sim.duration": "0.2s"}, executor="serial", progress=False,
              output=out)
    studies.sweep(sc, "pid", ["plant.fluid.bulk_modulus=1GPa,2GPa"], **kw)
    # the same value spelled differently is the same study
    kw["overrides"] = {"sim.duration": "0.2 s"}
    r = studies.sweep(sc, "pid", ["plant.fluid.bulk_modulus=1GPa,2GPa"], resume=True, **kw)
    assert r.new_runs == 0
    r = studies.sweep(sc, "pid", ["plant.fluid.bulk_modulus=1e9,2e9"], resume=True, **kw)
    assert r.new_runs == 0
    # the same path with another load is another study
    sc.write_text(base.replace("1 kN", "1.5 kN"))
    with pytest.raises(ValueError, match=r"different study.*load.offset = 1000.0 stored, "
                                         r"1500.0 now"):
        studies.sweep(sc, "pid", ["plant.fluid.bulk_modulus=1GPa,2GPa"], resume=True, **kw)
    meta = json.loads((out / "_study.json").read_text())
    assert meta["identity"]["base"][0]["values"]["load.offset"] == 1000.0
    assert meta["spec"]["scenario"] == str(sc)  # a label, kept, not compared


# ---------------------------------------------------------------------------
# 7. runs and series are separate datasets
# ---------------------------------------------------------------------------
def test_read_parquet_gives_runs_only(tmp_path):
    out = tmp_path / "mc.parquet"
    studies.montecarlo("case1-step-100kg", "pid", 6, ["plant.load.mass=uniform(80kg,120kg)"],
                       overrides=SHORT, executor="serial", progress=False, output=out,
                       series=["t", "x", "u"])
    df = pd.read_parquet(out)
    assert len(df) == 6 and df["status"].notna().all() and set(df["run"]) == set(range(6))
    ts = pd.read_parquet(out / "_series")
    assert len(ts) == 6 * 21 and list(ts.columns) == ["run", "t", "x", "u"]
    assert "status" not in ts
    pd.testing.assert_frame_equal(
        ts.sort_values(["run", "t"], kind="stable").reset_index(drop=True),
        studies.read_results(out, series=True))


# ---------------------------------------------------------------------------
# 11. integer keys keep their type; 12. one spelling per key
# ---------------------------------------------------------------------------
def test_large_integer_keys_are_exact():
    seeds = [2**60 + 1, 2**60 + 3]
    r = studies.sweep("case1-step-100kg", "pid", [f"sensor.seed={seeds[0]},{seeds[1]}"],
                      overrides={**SHORT, "sensor.position_noise": "20 um"},
                      executor="serial", progress=False)
    assert (r.df["status"] == "ok").all(), r.df["error"].tolist()
    assert r.df["sensor.seed"].dtype == np.int64
    assert r.df["sensor.seed"].tolist() == seeds
    for s, itae in zip(seeds, r.df["itae"]):
        sim = ehalab.simulate("case1-step-100kg", "pid",
                              {**SHORT, "sensor.position_noise": "20 um", "sensor.seed": s})
        assert itae == pytest.approx(sim.metrics()["itae"], rel=1e-12)
    assert r.df["itae"].iloc[0] != r.df["itae"].iloc[1]  # the seeds differ in the core too
    a = studies.parse_vary(("sim.max_steps", [9007199254740993, "2_000_000"]))
    assert a.values == (9007199254740993, 2000000)
    with pytest.raises(ehalab.ScenarioError, match="int64"):
        studies.parse_vary(f"sensor.seed={2**63}")
    with pytest.raises(ehalab.ScenarioError, match="integer"):
        studies.parse_vary("sim.max_steps=1.5")


def test_two_spellings_of_one_indexed_key_are_one_axis():
    assert studies.parse_vary("reference.values[ 00 ]=30mm").key == "reference.values[0]"
    for dup in (["reference.values[0]=30mm,40mm", "reference.values[00]=50mm"],
                ["reference.values[0]=30mm", " reference.values[ 0 ] =50mm"]):
        with pytest.raises(ehalab.ScenarioError, match=r"reference.values\[0\] varied twice"):
            studies.sweep("case2-multistep", "pid", dup, overrides=SHORT, progress=False)
    # the worker side too: a Task's changes in two spellings are refused, not overridden
    base = ehalab.load_scenario("case2-multistep", SHORT)
    out = _batch.run_task(_batch.Task(base, "pid", [0, 1], [
        {"reference.values[0]": 0.03, "reference.values[00]": 0.05},
        {"reference.values[ 0 ]": 0.03}]))
    assert out["records"]["status"][0] == "invalid"
    assert "are one key (reference.values[0])" in out["records"]["error"][0]
    assert out["records"]["status"][1] == "ok"
    with pytest.raises(ehalab.ScenarioError, match="two distributions"):
        studies.montecarlo("case1-step-100kg", "pid", 2,
                           ["plant.load.mass=uniform(80kg,90kg)",
                            "plant.load.mass =normal(85kg,1kg)"], progress=False)
    with pytest.raises(ehalab.ScenarioError, match="tuned twice"):
        studies.tune("case1-step-100kg", "pid", ["controller.pid.kp=1:2",
                                                  "controller.pid.kp =1:3"], progress=False)


# ---------------------------------------------------------------------------
# 13. batch_run with different sim.* settings
# ---------------------------------------------------------------------------
def test_batch_run_refuses_mixed_sim_settings():
    a = ehalab.load_scenario("case1-step-100kg", {"sim.duration": "0.5 s"})
    b = ehalab.load_scenario("case1-step-100kg", {"sim.duration": "1 s"})
    with pytest.raises(ehalab.ScenarioError, match=r"scenario 1 has sim.duration = 1\.0"):
        _batch.batch_run([a, b], "pid")
    c = ehalab.load_scenario("case1-step-100kg", {"sim.duration": "0.5 s", "sim.rtol": 1e-8})
    with pytest.raises(ehalab.ScenarioError, match="sim.rtol"):
        _batch.batch_run([a, c], "pid")
    # each on its own (what run_task does) gives each its own settings
    out = _batch.run_task(_batch.Task(a, "pid", [0, 1], [{}, {"sim.duration": 1.0}]))
    for k, sc in enumerate((a, b)):
        assert out["records"]["iae"][k] == pytest.approx(
            ehalab.simulate(sc, "pid").metrics()["iae"], rel=1e-9)


# ---------------------------------------------------------------------------
# 23. option checks, before anything runs
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("t_start", [1e9, math.inf, math.nan, -1.0, 0.2])
def test_metrics_from_checked(tmp_path, t_start):
    with pytest.raises(ehalab.ScenarioError, match="--metrics-from"):
        _sweep(tmp_path / "m.parquet", t_start=t_start)
    assert not (tmp_path / "m.parquet").exists()


@pytest.mark.parametrize("argv,msg", [
    (["--metrics-from", "nan"], "--metrics-from"),
    (["--metrics-from", "inf"], "--metrics-from"),
    (["--trials", "0"], "trials = 0"),
    (["--trials", "-5"], "trials = -5"),
    (["--samples", "-3", "-d", "plant.load.mass=uniform(80kg,90kg)"], "samples = -3"),
    (["--samples", "3"], "needs --dist"),
])
def test_cli_tune_options_checked(tmp_path, capsys, argv, msg):
    from ehalab.cli import main

    rc = main(["tune", "case1-step-100kg", "-p", "controller.pid.kp=1:2", "-s",
               "sim.duration=0.2s", "-o", str(tmp_path / "t.parquet"), "--no-progress", *argv])
    assert rc == 2 and msg in capsys.readouterr().err
    assert not (tmp_path / "t.parquet").exists()


@pytest.mark.parametrize("kw,msg", [({"batch_size": 0}, "batch_size = 0"),
                                    ({"batch_size": -1}, "batch_size = -1"),
                                    ({"runs": 0}, "runs = 0"), ({"runs": 2.5}, "integer"),
                                    ({"runs": True}, "integer"), ({"seed": -1}, "seed")])
def test_montecarlo_options_checked(tmp_path, kw, msg):
    kw = {"runs": 3, **kw}
    with pytest.raises(ehalab.ScenarioError, match=msg):
        studies.montecarlo("case1-step-100kg", "pid", dists=[], overrides=SHORT,
                           output=tmp_path / "o.parquet", progress=False, **kw)
    assert not (tmp_path / "o.parquet").exists()


# ---------------------------------------------------------------------------
# a worker process lost mid-study: the study stops, the runs stay to be resumed
# ---------------------------------------------------------------------------
def _die(task):
    os._exit(3)


def test_lost_worker_stops_the_study_and_resume_runs_its_runs(tmp_path):
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool

    class Dying(ProcessPoolExecutor):
        def submit(self, fn, *args, **kwargs):
            return super().submit(_die, *args, **kwargs)

    out = tmp_path / "lost.parquet"
    with Dying(1) as ex, pytest.raises(BrokenProcessPool):
        _sweep(out, executor=ex)
    assert not list(out.glob("part-*.parquet"))  # nothing recorded as "failed"
    r = _sweep(out, resume=True)
    assert r.new_runs == 4 and (r.df["status"] == "ok").all()


def test_a_run_stored_twice_is_refused(tmp_path):
    import io

    import pyarrow as pa
    import pyarrow.parquet as pq

    from ehalab.studies._store import _sha

    out = tmp_path / "dup.parquet"
    _sweep(out, batch_size=2)
    a, b = sorted(out.glob("part-*.parquet"))
    rows = pa.concat_tables([pq.read_table(a).slice(1), pq.read_table(b).slice(0, 1)])
    buf = io.BytesIO()
    pq.write_table(rows, buf)  # runs 1 and 2, as a second writer would have stored them
    data = buf.getvalue()
    (out / f"part-{1:010d}-{2:010d}-2-{_sha(data)}.parquet").write_bytes(data)
    with pytest.raises(studies.CorruptPartError, match="run 1 is stored twice"):
        _sweep(out, batch_size=2, resume=True)


def test_workers_lost_to_a_group_sigterm_are_the_signal_not_a_crash():
    """A SIGTERM to the whole process group can kill the workers a moment before
    the study process runs its handler: the lost pool must read as the
    interruption (exit 143 and a resume), not as an error (the race that a
    killpg in test_signal_mid_study_then_resume_equals_clean hit once)."""
    import concurrent.futures as cf
    import threading
    from concurrent.futures.process import BrokenProcessPool

    from ehalab.studies import _exec

    class LostPool(cf.Executor):
        def submit(self, fn, *args, **kwargs):
            f = cf.Future()
            f.set_exception(BrokenProcessPool("a worker died"))
            return f

    def on_done(*_):
        raise AssertionError("a lost pool is no finished batch")

    with _exec.interrupts():
        threading.Timer(0.05, os.kill, (os.getpid(), signal.SIGTERM)).start()
        with pytest.raises(_exec.StudyInterrupted) as ei:
            _exec.pump(LostPool(), abs, iter([1]), on_done, 1)
    assert ei.value.signum == signal.SIGTERM
    # with no signal behind it, a lost pool still stops the study as lost
    with _exec.interrupts(), pytest.raises(cf.BrokenExecutor):
        _exec.pump(LostPool(), abs, iter([1]), on_done, 1)
