"""Reliability audit (issue 11), input and result classes: each test names the
class it locks in (the number of the issue's list) and failed before the fix.

Known truths used: pint's own conversion of the accepted strings, the 4 pi^2
factor a rev in the numerator would have slipped in, the relief valve's
holding force A_p p_set - A_r p_t, the servo limit the plant applies."""

from __future__ import annotations

import glob
import math
import re
import sys
import tempfile
import time
import zipfile

import numpy as np
import pytest

import ehalab
from ehalab.cli import main
from ehalab.fmi import export as fmi
from ehalab.model.scenario import ScenarioError, relief_hold, start_warnings
from ehalab.model.units import MAX_POWER, UnitError, to_si
from ehalab.sim.result import SimulationError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SC = "case1-step-100kg"
SHORT = {"sim.duration": "0.1 s"}


def cli(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return rc, out, err


# ---------------------------------------------------------------------------
# 2. values are a number and a unit, never an expression
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("text", [
    "2**2**2**2**2 kg", "9**9**9 kg", "1 kg**99999999", "1 m**13", "(((m**9)**9)**9) ",
    "1 (((m**9)**9)**9)", "1+1 kg", "2*3 kg", "1 kg - 2 kg", "1e3 kg ** 1e3", "1 m^1000",
    "1 " + "(" * 50 + "m" + ")" * 50, "1 " + "m*" * 200 + "m",
])
def test_expressions_and_huge_powers_refused_fast(text):
    t0 = time.perf_counter()
    with pytest.raises(UnitError) as ei:
        to_si(text, "kg", "plant.load.mass")
    assert time.perf_counter() - t0 < 5.0  # a hang bound, not a speed claim
    assert "plant.load.mass" in str(ei.value)


def test_expression_message_says_what_is_read():
    with pytest.raises(ScenarioError, match="no arithmetic"):
        ehalab.load_scenario(SC, ["plant.load.mass=2**2**2**2**2 kg"])
    with pytest.raises(ScenarioError, match=f"at most {MAX_POWER}"):
        ehalab.load_scenario(SC, ["plant.load.mass=1 kg**99999999"])


@pytest.mark.parametrize("text, unit", [
    ("24 cc/rev", "m**3/rev"), ("1000 rpm", "rad/s"), ("130kg", "kg"), ("1.5 GPa", "Pa"),
    ("2.7e-9 m^3/(s*Pa)", "m**3/(s*Pa)"), ("0.06 rpm/(mm/s)", "rad/s/(m/s)"), ("90 deg", "rad"),
    ("24 L/min", "m**3/s"), ("3 N m", "N*m"), ("5 /s", "1/s"), ("5 1/s", "1/s"),
    ("-1e5 Pa", "Pa"), ("+3 mm", "m"), (".5 bar", "Pa"), ("2 m**(-1)", "1/m"),
    ("1 kg*m**2", "kg*m**2"), ("0.43 rpm/mm", "rad/s/m"), ("5 µm", "m"),
])
def test_number_with_unit_matches_pint(text, unit):
    assert to_si(text, unit) == pytest.approx(ehalab.model.units.ureg.Quantity(text).to(unit).magnitude,
                                              rel=1e-12)


# ---------------------------------------------------------------------------
# 8. the full dimension, powers of angles included
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("key, value", [
    ("plant.pump.displacement", "24 cc*rev"),      # would be 4 pi^2 ~ 39.5x too large
    ("plant.pump.displacement", "24 cc/rev**2"),
    ("reference.phase", "90 deg**2"),               # would be taken as rad
    ("plant.servo.max_speed", "1000 rev**2/min"),
    ("plant.servo.max_speed", "10 Hz"),
    ("reference.frequency", "1 rad/s"),
    ("plant.load.mass", "100 kg*rad"),
    ("plant.cylinder.stroke", "10 cm**2"),
])
def test_wrong_power_of_a_dimension_refused(key, value):
    with pytest.raises(ScenarioError, match=re.escape(key)):
        ehalab.load_scenario(SC, {key: value})


def test_rev_in_numerator_no_longer_40x():
    good = ehalab.load_scenario(SC, {"plant.pump.displacement": "24 cc/rev"})
    assert good["plant.pump.displacement"] == pytest.approx(24e-6)  # the key's unit is m**3/rev
    with pytest.raises(ScenarioError, match="to the power 1 but m.*3/rev needs the power -1"):
        ehalab.load_scenario(SC, {"plant.pump.displacement": "24 cc*rev"})


# ---------------------------------------------------------------------------
# 9. one key in two spellings
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("text", [
    '"plant.load.mass" = "100 kg"\n[plant]\nload.mass = "120 kg"\n',
    '[plant]\nload.mass = "120 kg"\n"load.mass" = 130\n',
    'plant.load.mass = 1\n"plant.load.mass" = 2\n',
    '"plant".load."mass" = 1\n"plant.load.mass" = 2\n',
])
def test_same_key_two_spellings_refused(tmp_path, text):
    p = tmp_path / "twice.toml"
    p.write_text(text)
    with pytest.raises(ScenarioError, match="plant.load.mass.*twice"):
        ehalab.load_scenario(p)


def test_same_key_two_spellings_in_a_dict():
    with pytest.raises(ScenarioError, match="twice"):
        ehalab.load_scenario({"plant.load.mass": 1.0, "plant": {"load": {"mass": 2.0}}})


# ---------------------------------------------------------------------------
# 10. impossible starting states refused, pinned ones warned
# ---------------------------------------------------------------------------
def test_relief_hold_is_ap_pset_minus_ar_ptank():
    v = ehalab.load_scenario(SC).values
    ap = math.pi * 0.02 ** 2 / 4
    ar = ap - math.pi * 0.01 ** 2 / 4
    push, pull = relief_hold(v)
    assert push == pytest.approx(ap * 50e5) and pull == pytest.approx(ar * 50e5)


@pytest.mark.parametrize("over, fragment", [
    (["load.offset=1e5"], "1571 N pushing"),
    (["load.offset=-1e5"], "1178 N pulling"),
    (["load.kind=steps", "load.times=[0]", "load.values=[3 kN]"], "load at t = 0 is 3000 N"),
    (["plant.relief.pressure=10 bar"], "plant.relief.pressure"),
    (["plant.initial.equilibrium=0", "plant.initial.p1=-1e5"], "vapour pressure"),
    (["plant.initial.equilibrium=0", "plant.initial.p2=100 bar"], "full opening"),
])
def test_impossible_start_refused_with_limit(over, fragment):
    with pytest.raises(ScenarioError) as ei:
        ehalab.load_scenario(SC, over)
    assert fragment in str(ei.value), ei.value


def test_relief_limit_is_the_line():
    v = ehalab.load_scenario(SC).values
    full = relief_hold(v, full_open=True)[0]
    ehalab.load_scenario(SC, {"load.offset": 0.999 * full})
    with pytest.raises(ScenarioError):
        ehalab.load_scenario(SC, {"load.offset": 1.001 * full})


def test_pinned_load_warns_and_bundled_do_not():
    for name in ehalab.list_scenarios():
        assert start_warnings(ehalab.load_scenario(name)) == [], name
    sc = ehalab.load_scenario(SC, ["load.kind=steps", "load.times=[0.05]", "load.values=[2 kN]",
                                   "sim.duration=0.1s"])
    (msg,) = start_warnings(sc)
    assert "2000 N at t = 0.05 s" in msg and "end stop" in msg
    with pytest.warns(RuntimeWarning, match="end stop"):
        ehalab.simulate(sc, "pid")


def test_pinned_warning_on_cli_is_one_line(capsys):
    rc, out, err = cli(capsys, "run", SC, "-s", "sim.duration=0.1 s", "-s", "load.offset=1.6 kN")
    assert rc == 0
    assert "ehalab: warning: the load reaches 1600 N" in err


# ---------------------------------------------------------------------------
# 14, 17. a Python controller: what the plant received, no raw exceptions
# ---------------------------------------------------------------------------
class Const:
    def __init__(self, u, internals=None):
        self.u, self._int = u, internals

    def reset(self):
        pass

    def step(self, t, m):
        return self.u

    @property
    def internals(self):
        return self._int


@pytest.mark.parametrize("u", [1e300, -1e300, 5000.0])
def test_saturated_command_recorded_as_applied(u):
    sc = ehalab.load_scenario(SC, SHORT)
    umax = sc["plant.servo.max_speed"]
    res = ehalab.simulate(sc, Const(u))
    assert np.all(res["u"] == math.copysign(umax, u))
    assert np.all(res["u_raw"] == u) and np.all(res["saturated"] == 1)
    m = res.metrics()
    assert all(math.isfinite(x) for x in m.values() if isinstance(x, float)), m


def test_saturated_python_run_equals_run_at_the_limit():
    sc = ehalab.load_scenario(SC, SHORT)
    a = ehalab.simulate(sc, Const(1e300))
    b = ehalab.simulate(sc, Const(sc["plant.servo.max_speed"]))
    for c in ("x", "v", "p1", "p2", "omega", "u"):
        assert np.array_equal(a[c], b[c]), c
    assert np.all(b["saturated"] == 0)


class Raises:
    def __init__(self, where):
        self.where = where

    def reset(self):
        if self.where == "reset":
            raise RuntimeError("reset broke")

    def step(self, t, m):
        return 10 ** 400 if self.where == "step" else 0.0

    @property
    def internals(self):
        if self.where == "prop":
            raise KeyError("no internals")
        if self.where == "notdict":
            return [1, 2]
        if self.where == "big":
            return {"s": 10 ** 400}
        if self.where == "huge":
            return {"s": 1e300, "saturated": 1e300}
        return None


@pytest.mark.parametrize("where, fragment", [
    ("reset", "reset() raised RuntimeError"), ("step", "not a finite float"),
    ("prop", "reading its internals"), ("notdict", "not a dict"), ("big", "internals['s']"),
    ("huge", "must be 0 or 1"),
])
def test_controller_faults_are_simulation_errors_with_partial(where, fragment):
    with pytest.raises(SimulationError) as ei:
        ehalab.simulate(SC, Raises(where), SHORT)
    assert fragment in str(ei.value), ei.value
    assert ei.value.partial is not None and len(ei.value.partial.t) == 0


def test_finite_internals_stored_exactly():
    res = ehalab.simulate(SC, Const(0.0, {"s": 1e300, "r_hat": -2.5}), SHORT)
    assert np.all(res["s"] == 1e300) and np.all(res["r_hat"] == -2.5)


# ---------------------------------------------------------------------------
# 16. TOML through tomli-w
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", ['a "quoted" name', "back\\slash", "tab\tand\nnewline", "ü ✓"])
def test_to_toml_valid_for_any_string(tmp_path, name):
    sc = ehalab.load_scenario(SC, {"name": name, "description": name + "'"})
    text = sc.to_toml()
    assert tomllib.loads(text)["name"] == name
    p = tmp_path / "s.toml"
    p.write_text(text, encoding="utf-8")
    back = ehalab.load_scenario(p)
    assert back.values == sc.values


# ---------------------------------------------------------------------------
# 18. numpy values
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("val", [np.float64(120.0), np.float32(120.0), np.int64(120),
                                 np.array(120.0), np.array([120.0])[0]])
def test_numpy_scalars_accepted(val):
    sc = ehalab.load_scenario(SC, {"plant.load.mass": val})
    assert sc["plant.load.mass"] == 120.0
    assert tomllib.loads(sc.to_toml())["plant.load.mass"] == 120


def test_numpy_arrays_accepted_for_lists():
    sc = ehalab.load_scenario(SC, {"reference.times": np.array([0.0, 1.0]),
                                   "reference.values": np.array([0.01, 0.02])})
    assert sc["reference.values"] == [0.01, 0.02]
    with pytest.raises(ScenarioError, match="2-d array"):
        ehalab.load_scenario(SC, {"reference.values": np.zeros((2, 2))})
    with pytest.raises(ScenarioError, match="sensor.seed"):
        ehalab.load_scenario(SC, {"sensor.seed": np.bool_(True)})


# ---------------------------------------------------------------------------
# 19. say what was expected
# ---------------------------------------------------------------------------
def test_overrides_as_a_string_explained():
    with pytest.raises(ScenarioError, match=r"expected a dict .* or a list .*\['plant.load.mass"):
        ehalab.simulate(SC, "pid", "plant.load.mass=120kg")
    with pytest.raises(ScenarioError, match="expected a dict"):
        ehalab.load_scenario(SC, 42)


def test_fmu_mapping_as_a_string_explained(tmp_path):
    pytest.importorskip("fmpy")
    fmu = fmi.export_plant(tmp_path / "p.fmu", 2, SC)
    with pytest.raises(ValueError, match="mapping = 'x=x': expected a dict"):
        ehalab.simulate(SC, "pid", SHORT, plant=str(fmu), mapping="x=x")
    with pytest.raises(ValueError, match="names = 'u': expected a dict"):
        fmi.export_plant(tmp_path / "q.fmu", 2, SC, names="u")


def test_fmu_name_without_equals_explained(capsys, tmp_path):
    rc, _, err = cli(capsys, "fmu", "export", "plant", "--name", "u", "-o", tmp_path / "p.fmu")
    assert rc == 2 and "--name 'u': expected VAR=NEWNAME" in err


# ---------------------------------------------------------------------------
# 20. plant FMU instantiate failure: the FMU's log, no temp dir left
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("fmi_version", [2, 3])
@pytest.mark.parametrize("fault, logged", [("guid", "{not-this-one}"),
                                           ("start", "start_values.txt line 2")])
def test_fmu_instantiate_failure_reports_log_and_cleans(tmp_path, monkeypatch, fmi_version, fault,
                                                        logged):
    pytest.importorskip("fmpy")
    # a temporary folder of this test's own, so that other processes' FMUs
    # (parallel test runs on one machine) do not show up in the listing
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    good = fmi.export_plant(tmp_path / "p.fmu", fmi_version, SC)
    bad = tmp_path / "bad.fmu"
    with zipfile.ZipFile(good) as z, zipfile.ZipFile(bad, "w") as o:
        for n in z.namelist():
            data = z.read(n)
            if fault == "guid" and n == "modelDescription.xml":
                data = re.sub(rb'(guid|instantiationToken)="[^"]*"', rb'\1="{not-this-one}"', data)
            if fault == "start" and n == "resources/start_values.txt":
                head, first, *rest = data.split(b"\n")
                data = b"\n".join([head, first.split()[0] + b" -5", *rest])
            o.writestr(n, data)
    pattern = tempfile.gettempdir() + "/ehalab-fmu-*"
    before = set(glob.glob(pattern))
    with pytest.raises(ValueError) as ei:
        ehalab.simulate(SC, "pid", SHORT, plant=str(bad))
    assert "could not be instantiated" in str(ei.value)
    assert logged in str(ei.value)  # what the FMU logged
    assert set(glob.glob(pattern)) == before


# ---------------------------------------------------------------------------
# 22. reproduce options before any work
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("dpi", ["0", "-1", "nan", "1e5", "inf"])
def test_reproduce_dpi_checked_before_runs(capsys, tmp_path, monkeypatch, dpi):
    from ehalab.paper import reproduce

    def boom(*a, **k):
        raise AssertionError("a run started before the options were checked")

    monkeypatch.setattr(reproduce, "run_cases", boom)
    rc, _, err = cli(capsys, "reproduce", "--out", tmp_path / "o", "--dpi", dpi, "--no-progress")
    assert rc == 2 and "--dpi" in err and "[10, 1200]" in err


def test_reproduce_bad_case_and_format_checked_first(tmp_path, monkeypatch):
    from ehalab.paper import reproduce

    monkeypatch.setattr(reproduce, "run_cases", lambda *a, **k: pytest.fail("ran"))
    with pytest.raises(ValueError, match="case 'nope'"):
        reproduce.reproduce(tmp_path, ["nope"], progress=False)
    with pytest.raises(ValueError, match="figure format 'bmp'"):
        reproduce.reproduce(tmp_path, ["case1"], progress=False, formats=("bmp",))


# ---------------------------------------------------------------------------
# 25. too many steps: name sim.max_steps and sim.step, never the failing solver
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("solver", ["rk4", "dopri5", "extrapolation"])
def test_max_steps_message(solver):
    over = {**SHORT, "sim.solver": solver, "sim.max_steps": 1}
    with pytest.raises(SimulationError) as ei:
        ehalab.simulate(SC, "pid", over)
    msg = str(ei.value)
    assert "sim.max_steps = 1" in msg and "sim.step" in msg, msg
    assert f"try sim.solver = {solver}" not in msg and f"or {solver}" not in msg, msg


# ---------------------------------------------------------------------------
# 26. pipes, byte-order marks, huge arrays
# ---------------------------------------------------------------------------
def test_scenarios_into_a_closed_pipe():
    import subprocess

    from conftest import subprocess_env

    p = subprocess.run(f"{sys.executable} -m ehalab scenarios | head -1", shell=True,
                       capture_output=True, text=True, env=subprocess_env(), timeout=120)
    assert "BrokenPipe" not in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert p.stdout.count("\n") == 1


def test_utf8_bom_accepted(tmp_path):
    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xef\xbb\xbf" + b'[plant]\nload.mass = "120 kg"\n')
    assert ehalab.load_scenario(p)["plant.load.mass"] == 120.0


def test_huge_array_refused_before_conversion(monkeypatch):
    from ehalab.model import scenario

    calls = []
    real = scenario.to_si
    monkeypatch.setattr(scenario, "to_si", lambda v, u, k: calls.append(k) or real(v, u, k))
    base = ehalab.load_scenario(SC)
    big = list(range(12_000_000))
    t0 = time.perf_counter()
    with pytest.raises(ScenarioError, match="12000000 entries, the limit is 64"):
        base.with_overrides({"reference.values": big})
    with pytest.raises(ScenarioError, match="entries, the limit is 64"):
        base.with_overrides(["reference.values=[" + ",".join(["1"] * 100_000) + "]"])
    calls = [k for k in calls if k.startswith("reference.values[") and k != "reference.values[0]"]
    assert not [k for k in calls if k.startswith("reference.values")]
    assert time.perf_counter() - t0 < 20.0


def test_huge_scenario_file_refused_unparsed(tmp_path, monkeypatch):
    from ehalab.model import scenario

    p = tmp_path / "big.toml"
    p.write_text("[reference]\nvalues = [" + ",".join(["1"] * 600_000) + "]\n")
    monkeypatch.setattr(scenario.tomllib, "loads", lambda *a: pytest.fail("parsed"))
    with pytest.raises(ScenarioError, match="MB; the limit is 1 MB"):
        ehalab.load_scenario(p)


# ---------------------------------------------------------------------------
# 27. FMU names follow FMI's rules
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("args", [["--name", "u=a b"], ["--name", "u=1x"], ["--prefix", '"<&>'],
                                  ["--prefix", "a b"], ["--name", "x=x."]])
def test_fmu_names_checked(capsys, tmp_path, args):
    out = tmp_path / "p.fmu"
    rc, _, err = cli(capsys, "fmu", "export", "plant", *args, "-o", out)
    assert rc == 2 and "not a valid FMI variable name" in err, err
    assert not out.exists()


def test_fmu_valid_names_validate(tmp_path):
    validation = pytest.importorskip("fmpy.validation")
    p = fmi.export_plant(tmp_path / "p.fmu", 2, None, None, {"u": "pump_speed"}, "eha.")
    assert validation.validate_fmu(str(p)) == []


def test_fmu_plant_loop_controller_faults_and_ctrl_c(tmp_path):
    """The FMU-plant loop shares the checks: reset() raising is a SimulationError,
    Ctrl-C a SimulationInterrupted with the rows done, and no unpacked FMU is left."""
    pytest.importorskip("fmpy")
    import os
    import signal

    from ehalab.sim.result import SimulationInterrupted

    fmu = fmi.export_plant(tmp_path / "p.fmu", 2, SC)
    pattern = tempfile.gettempdir() + "/ehalab-fmu-*"
    before = set(glob.glob(pattern))
    with pytest.raises(SimulationError, match="reset"):
        ehalab.simulate(SC, Raises("reset"), SHORT, plant=str(fmu))

    class CtrlC(Const):
        k = 0

        def step(self, t, m):
            self.k += 1
            if self.k == 4:
                os.kill(os.getpid(), signal.SIGINT)
            return 0.0

    with pytest.raises(SimulationInterrupted) as ei:
        ehalab.simulate(SC, CtrlC(0.0), SHORT, plant=str(fmu))
    assert 3 <= len(ei.value.partial.t) <= 5
    assert set(glob.glob(pattern)) == before


def test_load_beyond_relief_legal_on_the_end_stop_and_warned():
    """2 kN against the 50 bar relief: impossible as a free equilibrium (refused, the
    message says where it is legal), legal resting on the end stop, and then pinned:
    PID and AFSMC give the same trajectory, which the warning says."""
    over = {"load.offset": "2 kN", "sim.duration": "0.5 s"}
    with pytest.raises(ScenarioError, match=r"plant.initial.position = 0 m"):
        ehalab.load_scenario(SC, over)
    sc = ehalab.load_scenario(SC, {**over, "plant.initial.position": 0.0})
    with pytest.warns(RuntimeWarning, match="held on"):
        a = ehalab.simulate(sc, "pid")
    with pytest.warns(RuntimeWarning, match="held on"):
        b = ehalab.simulate(sc, "afsmc")
    assert np.max(np.abs(a["x"])) < 1e-3 and np.max(np.abs(b["x"])) < 1e-3  # on the stop
