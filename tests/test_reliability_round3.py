"""Reliability round 3 (issue 23): what a second hostile audit broke. Each test
names the item of the issue it locks in and failed on the code before the fix
(main e13505e).

Known truths used: the circuit file's own text (a rewired pump is another
circuit), the study's digest stored beside its parts, the XML 1.0 character
set, the reserved result columns of the C loop (``EHA_SIM_COLUMNS``)."""

from __future__ import annotations

import json
import shutil
import xml.etree.ElementTree as ET
import zipfile
from importlib import resources
from pathlib import Path

import pytest

import ehalab
from ehalab import studies
from ehalab.cli import main
from ehalab.model.circuit import CircuitError, load_circuit

SHORT = {"sim.duration": "0.1 s"}
PAPER = Path(str(resources.files("ehalab") / "circuits" / "eha-paper.toml")).read_text()


def cli(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return rc, out, err


def _circuit(tmp_path, text=PAPER, name="c.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _scenario(tmp_path, circuit="c.toml"):
    sc = tmp_path / "s.toml"
    sc.write_text(f'name = "s"\ncircuit = "{circuit}"\n[plant.load]\nmass = "100 kg"\n')
    return sc


# ---------------------------------------------------------------------------
# 1. a study's identity covers the circuit, not only the scenario's text
# ---------------------------------------------------------------------------
def test_resume_after_rewiring_the_circuit_is_refused(tmp_path):
    circ = _circuit(tmp_path)
    sc = _scenario(tmp_path)
    out = tmp_path / "r.parquet"
    kw = dict(overrides=SHORT, executor="serial", progress=False, output=out)
    studies.sweep(sc, "pid", ["plant.load.mass=80kg,120kg"], **kw)
    # the same file, the pump's ports swapped: every value the same, another circuit
    circ.write_text(PAPER.replace('[components.pump]\ntype = "pump"\na = "A"\nb = "B"',
                                  '[components.pump]\ntype = "pump"\na = "B"\nb = "A"'))
    assert load_circuit(circ).netlist != load_circuit("eha-paper").netlist
    with pytest.raises(ValueError, match=r"different study.*circuit"):
        studies.sweep(sc, "pid", ["plant.load.mass=80kg,120kg"], resume=True, **kw)
    # the same netlist under another path is the same study
    circ.write_text(PAPER)
    r = studies.sweep(sc, "pid", ["plant.load.mass=80kg,120kg"], resume=True, **kw)
    assert r.new_runs == 0


# ---------------------------------------------------------------------------
# 2. a part belongs to its study
# ---------------------------------------------------------------------------
def test_a_part_copied_from_another_study_is_refused(tmp_path):
    kw = dict(overrides=SHORT, executor="serial", progress=False, batch_size=1)
    a, b = tmp_path / "a.parquet", tmp_path / "b.parquet"
    studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=80kg,120kg"], output=a, **kw)
    studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=90kg,130kg"], output=b, **kw)
    # b's run 1 replaced by a's run 1: a valid part, name and digest intact, of another study
    (pb1,) = [p for p in b.glob("part-0000000001-*.parquet")]
    (pa1,) = [p for p in a.glob("part-0000000001-*.parquet")]
    pb1.unlink()
    shutil.copy(pa1, b / pa1.name)
    with pytest.raises(studies.CorruptPartError, match=r"another study"):
        studies.read_results(b)
    with pytest.raises(studies.CorruptPartError, match=r"another study"):
        studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=90kg,130kg"], output=b,
                      resume=True, **kw)


# ---------------------------------------------------------------------------
# 3. [outputs] aliases may not take the loop's own column names
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("col", ["t", "u", "u_raw", "x_ref", "f_ext", "saturated", "s",
                                 "x_meas", "dx_ref"])
def test_reserved_output_alias_refused(tmp_path, col):
    p = _circuit(tmp_path, PAPER.replace('q_pump = "pump.q"', f'{col} = "pump.q"'))
    with pytest.raises(CircuitError, match=rf"outputs\.{col}.*reserved"):
        load_circuit(p)


def test_measured_aliases_still_allowed():
    cols = load_circuit("eha-paper").columns
    assert cols[:9] == ["t", "x_ref", "x", "v", "p1", "p2", "omega", "u", "f_ext"]


# ---------------------------------------------------------------------------
# 4. one circuit key, one spelling
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("defaults", [
    '"cylinder.stroke" = "200 mm"\n[defaults.cylinder]\nstroke = "100 mm"\n',
    '"cylinder.stroke" = "200 mm"\n"plant.cylinder.stroke" = "100 mm"\n',
    'cylinder.stroke = "200 mm"\n[defaults.plant.cylinder]\nstroke = "100 mm"\n',
])
def test_circuit_defaults_in_two_spellings_refused(tmp_path, defaults):
    p = _circuit(tmp_path, PAPER + "\n[defaults]\n" + defaults)
    with pytest.raises(CircuitError, match=r"cylinder\.stroke.*twice"):
        load_circuit(p)


def test_circuit_defaults_one_spelling_applies(tmp_path):
    p = _circuit(tmp_path, PAPER + '\n[defaults]\n"plant.cylinder.stroke" = "150 mm"\n')
    c = load_circuit(p)
    (row,) = [q for q in c.params if q[0] == "cylinder.stroke"]
    assert row[2] == pytest.approx(0.150)


# ---------------------------------------------------------------------------
# 5. an exported FMU's modelDescription is XML whatever the names hold
# ---------------------------------------------------------------------------
def test_fmu_model_description_valid_with_control_characters(tmp_path):
    from ehalab import fmi

    sc = tmp_path / "s.toml"
    sc.write_text('name = "a\\u0001b\\u001bc"\ndescription = "x\\u0007y"\n')
    out = tmp_path / "p.fmu"
    fmi.export_plant(out, scenario=sc)
    with zipfile.ZipFile(out) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    assert "\x01" not in root.get("description") and "\\x01" in root.get("description")
    fmpy = pytest.importorskip("fmpy")
    fmpy.read_model_description(str(out))


# ---------------------------------------------------------------------------
# 9. unit strings inside circuit files go through the safe unit parser
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("unit", ["m**9**9**9", "1/0", "blorf", "m)", "2**2**2 m"])
def test_hostile_command_unit_refused_fast(tmp_path, unit):
    import time

    p = _circuit(tmp_path, PAPER + f'\n[command]\nunit = "{unit}"\n')
    t0 = time.perf_counter()
    with pytest.raises(CircuitError, match=r"command\.unit"):
        load_circuit(p)
    assert time.perf_counter() - t0 < 5  # a hang bound, not a speed claim


def test_command_unit_of_a_number_refused(tmp_path):
    p = _circuit(tmp_path, PAPER + '\n[command]\nunit = 5\n')
    with pytest.raises(CircuitError, match=r"command\.unit = 5: expected a string"):
        load_circuit(p)


# ---------------------------------------------------------------------------
# 10. circuit files: a size limit and type checks
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("line, msg", [
    ("name = 5", r"name = 5: expected a string"),
    ('name = "' + "n" * 101 + '"', r"name: 101 characters, the limit is 100"),
    ('name = "eha\\n"', r"name = 'eha\\n': control characters"),
    ('name = "a\\u001b[2Jb"', r"control characters"),
    ("description = { a = 1 }", r"description = \{'a': 1\}: expected a string"),
])
def test_circuit_name_and_description_checked(tmp_path, line, msg):
    text = PAPER.replace('name = "eha-paper"', line) if line.startswith("name") else \
        PAPER.replace('description = "the', 'x_old = "the').replace("x_old", "#", 1) \
        .replace('name = "eha-paper"', 'name = "eha-paper"\n' + line)
    p = _circuit(tmp_path, text)
    with pytest.raises(CircuitError, match=msg):
        load_circuit(p)


def test_huge_circuit_file_refused(tmp_path):
    p = _circuit(tmp_path, PAPER + "# " + "x" * 1_100_000 + "\n")
    with pytest.raises(CircuitError, match=r"larger than 1,000,000 bytes"):
        load_circuit(p)


_FIFO_RESUME = """
import os, sys
from ehalab import studies
out = sys.argv[1]
try:
    studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=80kg,120kg"], output=out,
                  overrides={"sim.duration": "0.1 s"}, executor="serial", progress=False,
                  resume=True)
except studies.CorruptPartError as exc:
    print("refused:", exc)
"""


@pytest.mark.parametrize("what", ["fifo", "huge", "list", "null"])
def test_tampered_study_json_read_safely(tmp_path, what):
    import os
    import subprocess
    import sys

    from conftest import subprocess_env

    out = tmp_path / "r.parquet"
    studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=80kg,120kg"], output=out,
                  overrides=SHORT, executor="serial", progress=False)
    meta = out / "_study.json"
    meta.unlink()
    if what == "fifo":
        os.mkfifo(meta)  # opening it for reading would wait for a writer forever
    elif what == "huge":
        with open(meta, "wb") as f:
            f.truncate(17 * 2**20)
    else:
        meta.write_text("[]" if what == "list" else "null")
    p = subprocess.run([sys.executable, "-c", _FIFO_RESUME, str(out)], capture_output=True,
                       text=True, timeout=60, env=subprocess_env())
    assert "Traceback" not in p.stderr, p.stderr
    assert f"refused: {meta}: " in p.stdout, p.stdout
    expect = {"fifo": "not a regular file", "huge": "the limit is 16,777,216",
              "list": "holds list [], not a study's description",
              "null": "holds NoneType null"}[what]
    assert expect in p.stdout


# ---------------------------------------------------------------------------
# 19. unclear errors in circuit files: one line naming the file and the key
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("old, new, msg", [
    ('keys = { initial_pressure = "initial.p1" }', 'keys = "x"',
     r"component line1 \(volume\): keys = 'x': expected a table"),
    ('keys = { initial_pressure = "initial.p1" }', 'keys = ["x"]', r"keys = \['x'\]: expected"),
    ("[components.pump]", "[components." + "p" * 40 + "]",
     r"key plant\.p{40}\.displacement would be 53 characters, the limit is 47: shorten its name"),
    ("[components.tank]", '[components."tank\\n"]', r"component 'tank\\n': a name is a letter"),
    ('keys = { initial_pressure = "initial.p1" }', 'keys = { initial_pressure = "initial.p1\\n" }',
     r"keys\.initial_pressure = 'initial\.p1\\n' is not a key"),
])
def test_circuit_mistakes_named(tmp_path, old, new, msg):
    text = PAPER.replace(old, new, 1)
    if "p" * 40 in new:
        text = text.replace('"pump.', '"' + "p" * 40 + ".")
    p = _circuit(tmp_path, text)
    with pytest.raises(CircuitError, match=msg) as ei:
        load_circuit(p)
    assert str(p) in str(ei.value) and "\n" not in str(ei.value)


def test_circuit_file_with_a_bom_loads(tmp_path):
    p = tmp_path / "c.toml"
    p.write_bytes(b"\xef\xbb\xbf" + PAPER.encode())
    assert load_circuit(p).netlist == load_circuit("eha-paper").netlist


BARE = PAPER.replace("[components.tank]", '[components.extra]\ntype = "volume"\nn = "E"\n'
                     '[components.orf]\ntype = "orifice"\na = "E"\nb = "A"\n[components.tank]')


def test_bare_volume_left_at_zero_is_named(tmp_path, capsys):
    _circuit(tmp_path, BARE)
    rc, _, err = cli(capsys, "circuit", "check", tmp_path / "c.toml")
    assert rc == 2 and 'plant.extra.volume is 0 by default' in err and '"extra.volume"' in err
    sc = _scenario(tmp_path)
    with pytest.raises(ehalab.ScenarioError, match=r"plant\.extra\.volume = 0.*must be > 0"):
        ehalab.load_scenario(sc)
    # given a size, the circuit runs (the node is the volume, charged through the orifice)
    _circuit(tmp_path, BARE + '\n[defaults]\n"extra.volume" = "10 cm**3"\n')
    rc, out, _ = cli(capsys, "circuit", "check", tmp_path / "c.toml")
    assert rc == 0 and ": ok" in out
    r = ehalab.simulate(ehalab.load_scenario(sc), "pid", overrides=SHORT)
    assert len(r.data["t"]) == 11


@pytest.mark.parametrize("old, new, node", [
    ('force = "@f"', 'force = "F0"', "@f"), ('in = "@u"', 'in = "U0"', "@u")])
def test_input_connected_to_nothing_named_by_check(tmp_path, capsys, old, new, node):
    # a servo feeds the orphaned signal from the other input, so only `node` is unused
    other, sig = ("@u" if node == "@f" else "@f"), new.split('"')[1]
    _circuit(tmp_path, PAPER.replace(old, new) + f'\n[components.drv]\ntype = "servo"\n'
             f'in = "{other}"\nout = "{sig}"\n')
    rc, out, _ = cli(capsys, "circuit", "check", tmp_path / "c.toml")
    assert rc == 0 and f"note: no port is connected to {node}" in out
    other_note = f"no port is connected to {other}"
    assert other_note not in out


# ---------------------------------------------------------------------------
# 11. a study's lock file is never followed through a link
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["symlink", "hardlink"])
def test_planted_lock_link_is_refused_and_its_target_kept(tmp_path, kind):
    import os

    from ehalab.studies._lock import StudyLockedError

    out = tmp_path / "r.parquet"
    kw = dict(overrides=SHORT, executor="serial", progress=False)
    studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=80kg,120kg"], output=out, **kw)
    victim = tmp_path / "precious.txt"
    victim.write_text("keep me\n")
    (out / "_lock").unlink()
    (os.symlink if kind == "symlink" else os.link)(victim, out / "_lock")
    with pytest.raises(StudyLockedError, match=r"_lock: cannot use it as the study's lock file"):
        studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=80kg,120kg"], output=out,
                      resume=True, **kw)
    assert victim.read_text() == "keep me\n"


# ---------------------------------------------------------------------------
# 12. a CSV and its units sidecar: both or neither
# ---------------------------------------------------------------------------
def test_csv_and_sidecar_written_as_one(tmp_path, capsys, monkeypatch):
    import errno

    from ehalab import _atomic

    out = tmp_path / "run.csv"
    side = tmp_path / "run.csv-metadata.json"
    assert cli(capsys, "run", "case1-step-100kg", "-s", "sim.duration=0.1 s", "-o", out)[0] == 0
    good = out.read_bytes(), side.read_bytes()
    real = _atomic._fsync_file

    def full_on_sidecar(p):
        if "metadata" in p.name:
            raise OSError(errno.ENOSPC, "No space left on device", str(p))
        return real(p)

    monkeypatch.setattr(_atomic, "_fsync_file", full_on_sidecar)
    rc, _, err = cli(capsys, "run", "case1-step-100kg", "-s", "sim.duration=0.2 s", "-o", out)
    assert rc == 2 and "No space left on device" in err and "nothing was overwritten" in err
    assert (out.read_bytes(), side.read_bytes()) == good
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv", "run.csv-metadata.json"]


def test_failed_second_rename_puts_the_first_back(tmp_path, monkeypatch):
    import os

    from ehalab import _atomic

    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.write_text("old a")
    b.write_text("old b")
    real, calls = os.replace, []

    def fail_second(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(5, "Input/output error", str(dst))
        return real(src, dst)

    monkeypatch.setattr(_atomic.os, "replace", fail_second)
    with pytest.raises(OSError, match="Input/output error"):
        with _atomic.atomic_paths(a, b) as (ta, tb):
            ta.write_text("new a")
            tb.write_text("new b")
    monkeypatch.undo()
    assert (a.read_text(), b.read_text()) == ("old a", "old b")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt"]


# ---------------------------------------------------------------------------
# 13. --overwrite removes only what a study wrote
# ---------------------------------------------------------------------------
def test_overwrite_keeps_files_the_study_did_not_write(tmp_path):
    out = tmp_path / "r.parquet"
    kw = dict(overrides=SHORT, executor="serial", progress=False, series=["t", "x"])
    studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=80kg,120kg"], output=out, **kw)
    (out / "notes.txt").write_text("mine")
    (out / "_series" / "mine.csv").write_text("mine")
    (out / "keep").mkdir()
    r = studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=90kg"], output=out,
                      overwrite=True, **kw)
    assert r.new_runs == 1 and len(studies.read_results(out)) == 1
    assert (out / "notes.txt").read_text() == "mine" and (out / "keep").is_dir()
    assert (out / "_series" / "mine.csv").read_text() == "mine"


# ---------------------------------------------------------------------------
# 14. -o onto a symlink replaces the link, never writes through it
# ---------------------------------------------------------------------------
def test_output_onto_a_symlink_replaces_the_link(tmp_path, capsys):
    victim = tmp_path / "victim.csv"
    victim.write_text("not yours\n")
    link = tmp_path / "out.csv"
    link.symlink_to(victim)
    dangling = tmp_path / "d.parquet"
    dangling.symlink_to(tmp_path / "elsewhere" / "x.parquet")
    assert cli(capsys, "run", "case1-step-100kg", "-s", "sim.duration=0.1 s", "-o", link)[0] == 0
    assert victim.read_text() == "not yours\n"
    assert not link.is_symlink() and link.read_text().startswith("t,")
    assert cli(capsys, "run", "case1-step-100kg", "-s", "sim.duration=0.1 s", "-o",
               dangling)[0] == 0
    assert not dangling.is_symlink() and not (tmp_path / "elsewhere").exists()


# ---------------------------------------------------------------------------
# 18. `ehalab bench` stops on the first Ctrl-C / SIGTERM, keeps what finished, resumes
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_bench_stops_on_first_signal_and_resumes(tmp_path, sig):
    import signal
    import subprocess
    import sys
    import time

    from conftest import subprocess_env

    argv = [sys.executable, "-m", "ehalab", "bench", "--quick", "--cases", "case1-step-100kg",
            "--controllers", "pid", "afsmc-ff", "--mc-runs", "24", "--workers", "1",
            "--no-progress", "--out"]
    out = tmp_path / "b"
    p = subprocess.Popen(argv + [str(out)], stderr=subprocess.PIPE, text=True,
                         env=subprocess_env())
    try:
        deadline = time.monotonic() + 120
        while (not list(out.glob("runs/*/*/*.parquet/part-*")) and p.poll() is None
               and time.monotonic() < deadline):
            time.sleep(0.05)
        assert p.poll() is None, p.stderr.read()
        t0 = time.monotonic()
        p.send_signal(getattr(signal, sig))
        p.wait(timeout=30)
        stopped = time.monotonic() - t0
    finally:
        if p.poll() is None:
            p.kill()
    err = p.stderr.read()
    assert p.returncode == 128 + getattr(signal, sig), err
    assert stopped < 3, stopped  # within 1 s on a quiet machine; a hang bound here
    assert "runs stored in" in err and "--resume" in err and "Traceback" not in err, err
    assert not (out / "league.json").exists()
    kept = len(list(out.glob("runs/*/*/*.parquet/part-*")))
    assert kept >= 1
    if sig == "SIGTERM":  # the resume is the same as after SIGINT: checked once
        return
    # the resume and the clean league in this process (what they compute is the point,
    # not a process of their own: two interpreter start-ups less)
    from ehalab.cli import main

    assert main(argv[3:] + [str(out), "--resume"]) == 0
    clean = tmp_path / "clean"
    assert main(argv[3:] + [str(clean)]) == 0
    got = json.loads((out / "league.json").read_text())
    want = json.loads((clean / "league.json").read_text())
    assert got["cases"] == want["cases"]


# ---------------------------------------------------------------------------
# 16. names printed to a terminal are escaped
# ---------------------------------------------------------------------------
def test_scenario_name_cannot_drive_the_terminal(tmp_path, capsys):
    sc = tmp_path / "s.toml"
    sc.write_text('name = "x\\u001b[2J\\u001b]52;c;ZXZpbA==\\u0007\\u202ey"\n'
                  '[plant.load]\nmass = "100 kg"\n')
    rc, out, _ = cli(capsys, "run", sc, "-s", "sim.duration=0.1 s")
    assert rc == 0 and "\x1b" not in out and "\x07" not in out and "\u202e" not in out
    assert "x\\x1b[2J\\x1b]52;c;ZXZpbA==\\x07\\u202ey" in out
    rc, _, err = cli(capsys, "run", sc, "-s", "plant.load.mass=\x1b[31mred")
    assert rc == 2 and "\x1b" not in err and "\\x1b[31mred" in err


# ---------------------------------------------------------------------------
# 19. the other unclear errors
# ---------------------------------------------------------------------------
def test_plot_without_x_ref_and_plot_errors_name_the_file(tmp_path, capsys):
    run = tmp_path / "r.csv"
    run.write_text("t,x,u\n0,0.01,0\n0.1,0.02,1\n")
    rc, out, _ = cli(capsys, "plot", run, "-o", tmp_path / "r.png")
    assert rc == 0 and (tmp_path / "r.png").stat().st_size > 0
    rc, _, err = cli(capsys, "plot", run, "--signals", "x_ref", "-o", tmp_path / "r2.png")
    assert rc == 2 and str(run) in err and "'x_ref': not a column" in err


@pytest.mark.parametrize("argv, opt", [
    (["run", "case1-step-100kg", "-s", "sim.duration=0.1 s", "--plot"], "figure file"),
    (["linearize", "case1-step-100kg", "--bode"], "figure file"),
    (["tune", "case1-step-100kg", "-c", "pid", "--param", "controller.pid.kp=1:2",
      "--trials", "2", "--write-scenario"], "--write-scenario"),
])
def test_missing_output_folder_found_before_the_work(tmp_path, capsys, monkeypatch, argv, opt):
    import importlib

    st_mod = importlib.import_module("ehalab.studies._tune")

    sim_mod = importlib.import_module("ehalab.sim.simulate")  # ehalab.simulate is the function
    linearize = importlib.import_module("ehalab.analysis.linearize")

    def boom(*a, **k):
        raise AssertionError("the work started before the output was checked")

    monkeypatch.setattr(sim_mod, "simulate", boom)
    monkeypatch.setattr("ehalab.model.scenario.load_scenario", boom)
    monkeypatch.setattr(linearize, "linearize", boom)
    monkeypatch.setattr(st_mod, "tune", boom)
    target = tmp_path / "missing" / ("x.toml" if opt == "--write-scenario" else "x.png")
    rc, _, err = cli(capsys, *argv, target)
    assert rc == 2 and opt in err and "does not exist" in err, err


def test_steps_back_to_the_start_and_steps_after_the_end_are_not_errors(tmp_path, capsys):
    out = tmp_path / "r.csv"
    rc, stdout, err = cli(capsys, "run", "case1-step-100kg", "-s", "reference.values=[10mm]",
                          "-s", "sim.duration=0.3 s", "-o", out)
    assert rc == 0 and "IAE" in stdout, err
    rc, stdout, err = cli(capsys, "run", "case2-multistep", "-s", "sim.duration=1 s", "-o", out)
    assert rc == 0 and "overshoot" in stdout, err


@pytest.mark.parametrize("value", ["0.7", "0.5", "1e-9"])
def test_equilibrium_is_a_switch(value):
    with pytest.raises(ehalab.ScenarioError, match=r"plant\.initial\.equilibrium = .*a switch"):
        ehalab.load_scenario("case1-step-100kg", [f"plant.initial.equilibrium={value}"])


def test_an_empty_folder_is_a_new_study_and_a_racing_one_is_named(tmp_path):
    import subprocess
    import sys

    from conftest import subprocess_env

    out = tmp_path / "r.parquet"
    out.mkdir()
    r = studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=80kg"], output=out,
                      overrides=SHORT, executor="serial", progress=False)
    assert r.new_runs == 1
    # another study created the folder and holds its lock, not yet its _study.json
    race = tmp_path / "race.parquet"
    code = ("import sys, time\nfrom pathlib import Path\nfrom ehalab.studies._lock import "
            "StudyLock\nPath(sys.argv[1]).mkdir()\nl = StudyLock(sys.argv[1])\n"
            "print('held', flush=True)\ntime.sleep(30)\n")
    p = subprocess.Popen([sys.executable, "-c", code, str(race)], stdout=subprocess.PIPE,
                         text=True, env=subprocess_env())
    try:
        assert p.stdout.readline().strip() == "held"
        with pytest.raises(studies.StudyLockedError, match=rf"in use by process {p.pid} "):
            studies.sweep("case1-step-100kg", "pid", ["plant.load.mass=80kg"], output=race,
                          overrides=SHORT, executor="serial", progress=False)
    finally:
        p.kill()
        p.wait()
