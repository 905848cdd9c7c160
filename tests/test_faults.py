"""Fault injection (issue 11, classes 3, 4, 21): a full disk, SIGTERM / SIGINT
in the middle of a write or a run, two writers on one file, an interrupted FMU
export, an unwritable -o. Each test asserts that nothing is lost: an earlier
good output is intact byte for byte, no temporary file is left, and nothing
half-written looks whole.

A full disk is injected two ways: ``os.fsync`` failing with ENOSPC (always) and
a real 128 kB tmpfs (where the test may mount one: root with CAP_SYS_ADMIN;
skipped otherwise). Signals are sent to a subprocess at a moment it announces
itself (a patched hook prints a line and waits), so no test depends on timing."""

from __future__ import annotations

import errno
import importlib
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
import uuid
import zipfile
from pathlib import Path

import numpy as np
import pytest

import ehalab
from conftest import subprocess_env
from ehalab import _atomic
from ehalab.cli import main
from ehalab.fmi import export as fmi
from ehalab.sim.result import SimulationInterrupted

SC = "case1-step-100kg"
SHORT = {"sim.duration": "0.2 s"}
FORMATS = (".csv", ".parquet", ".mat")


@pytest.fixture(scope="module")
def res():
    return ehalab.simulate(SC, "pid", SHORT)


@pytest.fixture(scope="module")
def other():
    return ehalab.simulate(SC, "pid", {**SHORT, "plant.load.mass": "130 kg"})


def leftovers(d: Path) -> list[str]:
    return sorted(p.name for p in Path(d).iterdir() if _atomic.PARTIAL_MARK in p.name)


def read_back(path: Path) -> dict:
    """A result file read with the standard readers (pandas, scipy)."""
    import pandas as pd

    if path.suffix == ".csv":
        return {k: v.to_numpy() for k, v in pd.read_csv(path).items()}
    if path.suffix == ".parquet":
        return {k: v.to_numpy() for k, v in pd.read_parquet(path).items()}
    from scipy.io import loadmat

    return {k: np.ravel(v) for k, v in loadmat(path).items() if not k.startswith("__")}


def enospc(*a, **k):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


# ---------------------------------------------------------------------------
# full disk
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("ext", FORMATS)
def test_enospc_keeps_the_good_file(tmp_path, monkeypatch, res, other, ext):
    path = tmp_path / f"run{ext}"
    res.save(path)
    good = path.read_bytes()
    monkeypatch.setattr(_atomic.os, "fsync", enospc)
    with pytest.raises(OSError) as ei:
        other.save(path)
    assert ei.value.errno == errno.ENOSPC
    assert path.read_bytes() == good
    assert leftovers(tmp_path) == []


def test_enospc_on_cli_is_a_clear_error(tmp_path, monkeypatch, capsys, res):
    path = tmp_path / "run.csv"
    res.save(path)
    good = path.read_bytes()
    monkeypatch.setattr(_atomic.os, "fsync", enospc)
    rc = main(["run", SC, "-s", "sim.duration=0.1 s", "-o", str(path)])
    err = capsys.readouterr().err
    assert rc == 2 and f"No space left on device: {path}" in err and "Traceback" not in err
    assert path.read_bytes() == good and leftovers(tmp_path) == []


def test_enospc_mid_stream_keeps_the_good_file(tmp_path, monkeypatch, res, other):
    """The writer itself fails half way (the disk fills during write())."""
    path = tmp_path / "run.csv"
    res.save(path)
    good = path.read_bytes()

    class HalfFull:
        def __init__(self, f):
            self.f = f

        def write(self, data):
            self.f.write(data[: len(data) // 2])
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.f.close()

    monkeypatch.setattr(_atomic, "open", lambda p, mode: HalfFull(open(p, mode)), raising=False)
    with pytest.raises(OSError):
        other.save(path)
    assert path.read_bytes() == good and leftovers(tmp_path) == []


def _mount_tmpfs(where: Path, size: str, ro: bool = False) -> bool:
    if sys.platform != "linux" or os.geteuid() != 0:
        return False
    where.mkdir(exist_ok=True)
    opts = f"size={size}" + (",ro" if ro else "")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(where)],
                       capture_output=True)
    return r.returncode == 0


@pytest.fixture
# 192 kB: the plant FMU without sources is 135 kB since the drive and energy merges (it no
# longer fits 128 kB); with sources it is 262 kB and a 20 s result ~0.7 MB, so both still fill it
def small_disk(tmp_path):
    d = tmp_path / "disk"
    if not _mount_tmpfs(d, "192k"):
        pytest.skip("cannot mount a tmpfs here (needs root with CAP_SYS_ADMIN)")
    yield d
    subprocess.run(["umount", str(d)], check=False)


@pytest.mark.parametrize("ext", FORMATS)
def test_real_full_disk_keeps_the_good_file(small_disk, res, ext):
    path = small_disk / f"run{ext}"
    res.save(path)
    good = path.read_bytes()
    big = ehalab.simulate(SC, "pid", {"sim.duration": "20 s"})  # >= 4x the disk
    with pytest.raises(OSError) as ei:
        big.save(path)
    assert ei.value.errno == errno.ENOSPC
    assert path.read_bytes() == good
    assert leftovers(small_disk) == []
    assert set(read_back(path)) >= {"t", "x", "u"}


def test_real_full_disk_fmu_export(small_disk, tmp_path):
    ok = fmi.export_plant(small_disk / "p.fmu", 2, SC, with_sources=False)
    good = ok.read_bytes()
    with pytest.raises(OSError):
        fmi.export_plant(small_disk / "p.fmu", 2, SC)  # with sources: too big
    assert ok.read_bytes() == good and leftovers(small_disk) == []
    assert zipfile.ZipFile(ok).testzip() is None


# ---------------------------------------------------------------------------
# signals in the middle of a write: the subprocess announces the moment
# ---------------------------------------------------------------------------
DRIVER = textwrap.dedent("""
    import sys, time
    from ehalab import _atomic
    real = _atomic._fsync_file
    def slow(path):  # the temporary file is complete, not yet renamed
        print("WRITING", flush=True)
        time.sleep(60)
        real(path)
    _atomic._fsync_file = slow
    from ehalab.cli import main
    sys.exit(main(sys.argv[1:]))
""")


def _signal_at_write(tmp_path: Path, sig: int, argv: list[str]) -> subprocess.CompletedProcess:
    p = subprocess.Popen([sys.executable, "-c", DRIVER, *argv], cwd=tmp_path, env=subprocess_env(),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = ""
    for line in p.stdout:
        if "WRITING" in line:
            break
    assert "WRITING" in line, p.stderr.read()
    p.send_signal(sig)
    out, err = p.communicate(timeout=60)
    return subprocess.CompletedProcess(p.args, p.returncode, out, err)


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
@pytest.mark.parametrize("ext", FORMATS)
def test_signal_mid_write_keeps_the_good_file(tmp_path, res, sig, code, ext):
    path = tmp_path / f"run{ext}"
    res.save(path)
    good = path.read_bytes()
    r = _signal_at_write(tmp_path, sig, ["run", SC, "-s", "sim.duration=0.3 s", "-o", path.name])
    assert r.returncode == code, r.stderr
    assert "Traceback" not in r.stderr
    assert path.read_bytes() == good
    assert leftovers(tmp_path) == []


def test_sigterm_mid_fmu_export_keeps_the_good_fmu(tmp_path):
    path = fmi.export_plant(tmp_path / "plant.fmu", 2, SC)
    good = path.read_bytes()
    r = _signal_at_write(tmp_path, signal.SIGTERM,
                         ["fmu", "export", "plant", "--fmi", "3", "-o", path.name])
    assert r.returncode == 143, r.stderr
    assert path.read_bytes() == good and leftovers(tmp_path) == []
    fmpy = pytest.importorskip("fmpy")
    assert fmpy.read_model_description(str(path)).fmiVersion == "2.0"


def test_sigterm_mid_reproduce_write_leaves_no_partial(tmp_path):
    out = tmp_path / "paper"
    r = _signal_at_write(tmp_path, signal.SIGTERM,
                         ["reproduce", "--out", "paper", "--cases", "case1-step-100kg",
                          "--no-progress"])
    assert r.returncode == 143, r.stderr
    partial = [p for p in out.rglob("*") if _atomic.PARTIAL_MARK in p.name]
    assert partial == []


# ---------------------------------------------------------------------------
# signals in the middle of a run
# ---------------------------------------------------------------------------
SLOW = {"sim.duration": "10 s", "plant.servo.natural_frequency": 1e6,
        "plant.servo.damping_ratio": 0.01}


def test_sigint_mid_run_stops_and_keeps_the_partial_result():
    """SIGINT inside the C loop: the run stops (long before its end) with the rows
    computed so far, and those rows are bitwise the first rows of a clean run."""
    timer = threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT))
    t0 = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(SimulationInterrupted) as ei:
            ehalab.simulate(SC, "pid", SLOW)
        stopped = time.perf_counter() - t0
    finally:
        timer.cancel()
    part = ei.value.partial
    k = len(part.t)
    assert 0 < k < 1001 and ei.value.t == part.t[-1]
    assert stopped < 60.0  # a hang bound: the full run takes minutes on a loaded machine
    ref = ehalab.simulate(SC, "pid", {**SLOW, "sim.duration": float(part.t[-1])})
    for c in ("t", "x", "v", "p1", "p2", "omega", "u"):
        assert np.array_equal(part[c], ref[c][:k]), c


def test_sigint_mid_python_controller_run_keeps_the_partial_result():
    class Slow:
        def reset(self):
            self.k = 0

        def step(self, t, m):
            self.k += 1
            if self.k == 5:
                os.kill(os.getpid(), signal.SIGINT)
            return 0.0

    with pytest.raises(SimulationInterrupted) as ei:
        ehalab.simulate(SC, Slow(), SHORT)
    assert 4 <= len(ei.value.partial.t) <= 6


RUN_DRIVER = textwrap.dedent("""
    import importlib, sys
    s = importlib.import_module("ehalab.sim.simulate")
    real = s._run_chunked
    def announce(*a):
        print("RUNNING", flush=True)
        return real(*a)
    s._run_chunked = announce
    from ehalab.cli import main
    sys.exit(main(sys.argv[1:]))
""")


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_mid_run_on_cli(tmp_path, res, sig, code):
    path = tmp_path / "run.csv"
    res.save(path)
    good = path.read_bytes()
    sets = [a for k, v in SLOW.items() for a in ("-s", f"{k}={v}")]
    p = subprocess.Popen([sys.executable, "-c", RUN_DRIVER, "run", SC, *sets, "-o", path.name],
                         cwd=tmp_path, env=subprocess_env(), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    assert "RUNNING" in p.stdout.readline()
    time.sleep(0.5)
    p.send_signal(sig)
    _, err = p.communicate(timeout=120)
    assert p.returncode == code, err
    assert "Traceback" not in err
    assert path.read_bytes() == good and leftovers(tmp_path) == []
    kept = tmp_path / "run.interrupted.csv"
    if sig == signal.SIGINT:
        assert "samples done" in err and str(kept.name) in err
        part = read_back(kept)
        assert 0 < len(part["t"]) < 1001 and np.all(np.diff(part["t"]) > 0)
    else:
        assert not kept.exists()


# ---------------------------------------------------------------------------
# two writers on one file; re-running -o over a good file
# ---------------------------------------------------------------------------
def test_concurrent_writers_leave_one_whole_file(tmp_path, res, other):
    path = tmp_path / "both.parquet"
    errors = []

    def write(r):
        try:
            for _ in range(5):
                r.to_parquet(path)
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    th = [threading.Thread(target=write, args=(r,)) for r in (res, other) * 3]
    for t in th:
        t.start()
    for t in th:
        t.join()
    assert errors == []
    got = read_back(path)
    assert any(np.array_equal(got["x"], r["x"]) for r in (res, other))
    assert leftovers(tmp_path) == []


def test_concurrent_processes_on_one_file(tmp_path):
    path = tmp_path / "same.parquet"
    procs = [subprocess.Popen([sys.executable, "-m", "ehalab", "run", SC, "-s",
                               "sim.duration=0.2 s", "-s", f"plant.load.mass={m} kg", "-o",
                               path.name], cwd=tmp_path, env=subprocess_env(),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE)
             for m in (100, 110, 120)]
    for p in procs:
        _, err = p.communicate(timeout=180)
        assert p.returncode == 0, err
    got = read_back(path)
    assert len(got["t"]) == 21 and leftovers(tmp_path) == []


def test_rerun_over_a_good_file_that_fails_keeps_it(tmp_path, capsys, res):
    path = tmp_path / "run.csv"
    res.save(path)
    good = path.read_bytes()
    rc = main(["run", SC, "-s", "sim.duration=0.2 s", "-s", "sim.max_steps=1", "-o", str(path)])
    assert rc == 2 and "sim.max_steps" in capsys.readouterr().err
    assert path.read_bytes() == good


def test_symlinked_output_replaces_the_link_not_its_target(tmp_path, res, other):
    # issue 23 item 14: a link at -o is never written through (the file it names stays)
    real = tmp_path / "real.csv"
    res.save(real)
    good = real.read_bytes()
    link = tmp_path / "link.csv"
    link.symlink_to(real)
    other.save(link)
    assert not link.is_symlink() and real.read_bytes() == good
    assert link.read_bytes() == other.save(tmp_path / "new.csv").read_bytes()


# ---------------------------------------------------------------------------
# 21. an unwritable -o is found before the run
# ---------------------------------------------------------------------------
@pytest.fixture
def no_run(monkeypatch):
    sim_module = importlib.import_module("ehalab.sim.simulate")  # ehalab.simulate is the function

    def boom(*a, **k):
        raise AssertionError("the run started before -o was checked")

    monkeypatch.setattr(sim_module, "simulate", boom)
    monkeypatch.setattr("ehalab.model.scenario.load_scenario", boom)


def test_missing_directory_behind_a_link_found_first(tmp_path, capsys, no_run):
    d = tmp_path / "d"
    d.symlink_to(tmp_path / "missing" / uuid.uuid4().hex)
    rc = main(["run", SC, "-o", str(d / "out.csv")])
    err = capsys.readouterr().err
    assert rc == 2 and "does not exist" in err


def test_read_only_directory_found_first(tmp_path, capsys, no_run):
    d = tmp_path / "ro"
    if not _mount_tmpfs(d, "64k", ro=True):
        pytest.skip("cannot mount a read-only tmpfs here (needs root with CAP_SYS_ADMIN)")
    try:
        rc = main(["run", SC, "-o", str(d / "out.csv")])
        err = capsys.readouterr().err
        assert rc == 2 and "cannot write in" in err and "Read-only file system" in err
    finally:
        subprocess.run(["umount", str(d)], check=False)


def test_unwritable_fmu_and_reproduce_targets_found_first(tmp_path, capsys, monkeypatch):
    from ehalab.paper import reproduce

    monkeypatch.setattr(reproduce, "run_cases", lambda *a, **k: pytest.fail("ran"))
    blocker = tmp_path / "file"
    blocker.write_text("")
    rc = main(["reproduce", "--out", str(blocker / "sub"), "--no-progress"])
    assert rc == 2 and "--out" in capsys.readouterr().err
    rc = main(["fmu", "export", "plant", "-o", str(tmp_path / "nodir" / "p.fmu")])
    assert rc == 2 and "does not exist" in capsys.readouterr().err


@pytest.mark.parametrize("chunk_seconds", [0.0, 1e-9, 0.02, 1e9])
@pytest.mark.parametrize("name, ctrl", [("case1-step-100kg", "pid"), ("case3-sine", "afsmc"),
                                        ("case4-afsmc-vs-asmc", "asmc"),
                                        ("openloop-speed-profile", "openloop")])
def test_chunked_loop_is_bitwise_one_call(monkeypatch, name, ctrl, chunk_seconds):
    """Whatever the chunk sizes (1 sample each, growing, one chunk), the rows are
    bitwise those of a single eha_sim_run call over the run."""
    import ctypes as C

    from ehalab.model import core as _core
    from ehalab.sim.controllers import Builtin

    sim_module = importlib.import_module("ehalab.sim.simulate")
    sc = ehalab.load_scenario(name, {"sim.duration": "1 s"})

    def rows(chunked: bool):
        pl = sim_module.Plant(sc)
        c = Builtin(ctrl, sc)
        out = np.zeros((pl.n_samples, len(pl.columns)))
        if chunked:
            monkeypatch.setattr(sim_module, "_CHUNK_SECONDS", chunk_seconds)
            rc, done = sim_module._run_chunked(pl, c, pl.n_samples, out)
        else:
            d = C.c_long(0)
            rc = _core.lib.eha_sim_run(pl.sim, c.buffer, pl.n_samples, _core.dptr(out), C.byref(d))
            done = d.value
        assert rc == 0 and done == pl.n_samples
        return out

    assert np.array_equal(rows(False), rows(True))
