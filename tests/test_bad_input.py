"""Bad input, from the input-robustness audit: every row of the audit that was
fixed is asserted with its correct behaviour (so a regression of the fix fails
here), and the behaviours the audit found already right are locked in.

The API raises ScenarioError (bad scenario values), ValueError (loading
problems) or SimulationError (runtime failures: time, state and partial
result); the CLI turns each into ``ehalab: error: ...`` on stderr and exit
status 2, never a traceback."""

from __future__ import annotations

import importlib
import json
import math
import subprocess
import sys
import textwrap
import time
import zipfile

import numpy as np
import pytest

import ehalab
from conftest import subprocess_env
from ehalab.analysis import metrics
from ehalab.cli import main
from ehalab.model.scenario import ScenarioError
from ehalab.model.units import to_si
from ehalab.sim.controllers import Builtin
from ehalab.sim.result import Result, SimulationError
from ehalab.studies import _spec

SC = "case1-step-100kg"
SHORT = {"sim.duration": "0.1 s"}
SHORT_SET = ["-s", "sim.duration=0.1 s"]
STATE_KEYS = {"x", "v", "p1", "p2", "omega"}

sim_module = importlib.import_module("ehalab.sim.simulate")  # ehalab.simulate is the function


def cli(capsys, *argv):
    """Run the CLI in-process: (exit status, stdout, stderr). It must not raise."""
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def assert_cli_error(capsys, *argv, fragments=()):
    rc, out, err = cli(capsys, *argv)
    assert rc == 2, (rc, out, err)
    assert "ehalab: error:" in err, err
    assert "Traceback" not in err + out
    for f in fragments:
        assert f in err, (f, err)
    return err


def write_controller(tmp_path, body: str, name: str = "ctrl.py") -> str:
    p = tmp_path / name
    p.write_text(textwrap.dedent(body))
    return str(p)


def assert_runtime_failure(exc: SimulationError, label: str):
    msg = str(exc)
    assert label in msg, msg
    assert "t = " in msg, msg
    assert math.isfinite(exc.t)
    assert STATE_KEYS <= set(exc.state), exc.state
    assert all(math.isfinite(v) for v in exc.state.values()), exc.state
    assert isinstance(exc.partial, Result)


# ---------------------------------------------------------------------------
# plant FMUs shared by the FMU rows
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def fmu_dir(tmp_path_factory):
    pytest.importorskip("fmpy")
    from ehalab.fmi import export as fmi

    try:
        fmi.binary_path("plant", 2)
    except FileNotFoundError as exc:  # pragma: no cover - a core-only build
        pytest.skip(f"FMU binaries not built: {exc}")
    return tmp_path_factory.mktemp("fmu")


@pytest.fixture(scope="module")
def plant_fmu(fmu_dir):
    from ehalab.fmi import export as fmi

    return fmi.export_plant(fmu_dir / "plant.fmu", 2, with_sources=False)


@pytest.fixture(scope="module")
def renamed_fmu(fmu_dir):
    from ehalab.fmi import export as fmi

    return fmi.export_plant(fmu_dir / "renamed.fmu", 2, names={"p1": "P_cap", "q_pump": "QP"},
                            with_sources=False)


# ---------------------------------------------------------------------------
# 1. studies --overwrite deletes only a study directory
# ---------------------------------------------------------------------------
SWEEP = ["sweep", SC, *SHORT_SET, "-v", "plant.load.mass=100kg", "--executor", "serial",
         "--no-progress"]


def test_overwrite_refuses_a_directory_that_is_not_a_study(tmp_path, capsys):
    d = tmp_path / "precious"
    d.mkdir()
    (d / "data.txt").write_text("keep me")
    assert_cli_error(capsys, *SWEEP, "-o", d, "--overwrite", fragments=["_study.json"])
    assert (d / "data.txt").read_text() == "keep me"
    assert sorted(p.name for p in d.iterdir()) == ["data.txt"]


def test_overwrite_refuses_a_file(tmp_path, capsys):
    f = tmp_path / "results.parquet"
    f.write_text("not a study")
    assert_cli_error(capsys, *SWEEP, "-o", f, "--overwrite", fragments=["_study.json"])
    assert f.is_file() and f.read_text() == "not a study"
    with pytest.raises(ValueError, match="_study.json"):
        ehalab.studies.sweep(SC, "pid", ["plant.load.mass=100kg"], overrides=SHORT, output=f,
                             overwrite=True, executor="serial", progress=False)
    assert f.read_text() == "not a study"


def test_overwrite_still_replaces_a_study(tmp_path, capsys):
    out = tmp_path / "study.parquet"
    assert cli(capsys, *SWEEP, "-o", out)[0] == 0
    assert (out / "_study.json").is_file()
    (out / "stale.txt").write_text("from before")
    old_parts = sorted(out.glob("part-*.parquet"))
    rc, stdout, err = cli(capsys, *SWEEP, "-o", out, "--overwrite")
    assert rc == 0, err
    # issue 23 item 13: --overwrite removes what the study wrote, and only that
    assert (out / "stale.txt").read_text() == "from before"
    assert not any(p.exists() for p in old_parts if p not in set(out.glob("part-*.parquet")))
    assert json.loads((out / "_study.json").read_text())["spec"]["kind"] == "sweep"


# ---------------------------------------------------------------------------
# 2. rk4 respects sim.max_steps
# ---------------------------------------------------------------------------
def test_rk4_tiny_step_hits_max_steps_quickly():
    # in a subprocess with a timeout: before the fix this looped for 1e9 steps
    code = textwrap.dedent("""
        import json, time, ehalab
        t0 = time.perf_counter()
        try:
            ehalab.simulate("case1-step-100kg", "pid", {"sim.solver": "rk4", "sim.step": "1e-9 s",
                            "sim.sample_time": "1 s", "sim.duration": "2 s",
                            "sim.max_steps": 1000})
        except ehalab.SimulationError as exc:
            print(json.dumps({"msg": str(exc), "t": exc.t, "state": sorted(exc.state),
                              "partial": exc.partial is not None,
                              "elapsed": time.perf_counter() - t0}))
        else:
            print(json.dumps({"msg": "no error"}))
    """)
    p = subprocess.run([sys.executable, "-c", code], env=subprocess_env(), capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    got = json.loads(p.stdout.strip().splitlines()[-1])
    assert "too many steps" in got["msg"], got
    assert got["t"] == 0.0 and "x" in got["state"] and got["partial"]
    assert got["elapsed"] < 5.0, got  # 1000 steps, not 1e9


# ---------------------------------------------------------------------------
# 3. Python controllers that fail
# ---------------------------------------------------------------------------
RAISES_LATE = """
    class Late:
        def reset(self):
            pass

        def step(self, t, m):
            if t >= 0.045:
                raise RuntimeError("boom from the controller")
            return 0.0
"""


def test_controller_raising_is_a_simulation_error_with_partial(tmp_path):
    spec = write_controller(tmp_path, RAISES_LATE) + ":Late"
    with pytest.raises(SimulationError) as ei:
        ehalab.simulate(SC, spec, SHORT)
    exc = ei.value
    assert_runtime_failure(exc, "Late")
    assert "RuntimeError" in str(exc) and "boom from the controller" in str(exc)
    assert "state" in str(exc)
    assert exc.t == pytest.approx(0.05)
    part = exc.partial
    assert len(part.t) == 5  # t = 0 ... 0.04 were completed
    np.testing.assert_allclose(part.t, np.arange(5) * 0.01, atol=1e-12)
    assert np.all(np.isfinite(part["x"]))


def test_controller_raising_object_and_class():
    class Boom:
        def reset(self):
            pass

        def step(self, t, m):
            raise ZeroDivisionError("nope")

    for ctrl in (Boom, Boom()):
        with pytest.raises(SimulationError) as ei:
            ehalab.simulate(SC, ctrl, SHORT)
        assert_runtime_failure(ei.value, "Boom")
        assert ei.value.t == 0.0
        assert len(ei.value.partial.t) == 0


def test_controller_returning_none(tmp_path):
    spec = write_controller(tmp_path, """
        class NoneCtrl:
            def reset(self):
                pass

            def step(self, t, m):
                return None
    """) + ":NoneCtrl"
    with pytest.raises(SimulationError) as ei:
        ehalab.simulate(SC, spec, SHORT)
    assert_runtime_failure(ei.value, "NoneCtrl")
    assert "None" in str(ei.value)


def test_controller_class_needing_arguments(tmp_path):
    spec = write_controller(tmp_path, """
        class NeedsArgs:
            def __init__(self, gain):
                self.gain = gain

            def reset(self):
                pass

            def step(self, t, m):
                return self.gain
    """) + ":NeedsArgs"
    with pytest.raises(ValueError, match="NeedsArgs") as ei:
        ehalab.simulate(SC, spec, SHORT)
    assert not isinstance(ei.value, SimulationError)


@pytest.mark.parametrize("body, fragment", [
    ("class Bad(:\n    pass\n", "SyntaxError"),
    ("import ehalab_module_that_does_not_exist\n\nclass X:\n    pass\n", "ModuleNotFoundError"),
])
def test_controller_file_that_cannot_be_imported(tmp_path, capsys, body, fragment):
    spec = write_controller(tmp_path, body, "broken.py") + ":X"
    with pytest.raises(ValueError, match=fragment):
        ehalab.simulate(SC, spec, SHORT)
    assert_cli_error(capsys, "run", SC, *SHORT_SET, "-c", spec, fragments=["broken.py"])


def test_controller_spec_naming_a_directory(tmp_path, capsys):
    d = tmp_path / "ctrls"
    d.mkdir()
    with pytest.raises(ValueError, match="controller"):
        ehalab.simulate(SC, f"{d}/:X", SHORT)
    assert_cli_error(capsys, "run", SC, *SHORT_SET, "-c", f"{d}/:X")


def test_controller_failures_on_the_cli(tmp_path, capsys):
    raising = write_controller(tmp_path, RAISES_LATE, "late.py") + ":Late"
    err = assert_cli_error(capsys, "run", SC, *SHORT_SET, "-c", raising,
                           fragments=["Late", "t = "])
    assert "x = " in err  # the state
    needs = write_controller(tmp_path, """
        class NeedsArgs:
            def __init__(self, gain):
                pass
    """, "needs.py") + ":NeedsArgs"
    assert_cli_error(capsys, "run", SC, *SHORT_SET, "-c", needs, fragments=["NeedsArgs"])


# ---------------------------------------------------------------------------
# 4, 5. -o is checked before the run
# ---------------------------------------------------------------------------
@pytest.fixture
def no_simulation(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("simulate() was called although -o is unusable")

    monkeypatch.setattr(sim_module, "simulate", boom)


@pytest.mark.parametrize("ext", [".csv", ".parquet", ".mat"])
def test_output_in_missing_directory_fails_before_running(tmp_path, capsys, no_simulation, ext):
    missing = tmp_path / "missing_dir"
    err = assert_cli_error(capsys, "run", SC, *SHORT_SET, "-o", missing / f"out{ext}",
                           fragments=["missing_dir", "does not exist"])
    assert "AssertionError" not in err
    assert not missing.exists()


def test_output_with_unknown_extension(tmp_path, capsys, no_simulation):
    out = tmp_path / "out.txt"
    err = assert_cli_error(capsys, "run", SC, *SHORT_SET, "-o", out, fragments=[".txt"])
    assert ".csv" in err
    assert not out.exists()


def test_output_still_written_when_fine(tmp_path, capsys):
    out = tmp_path / "out.csv"
    rc, stdout, err = cli(capsys, "run", SC, *SHORT_SET, "-o", out)
    assert rc == 0, err
    assert out.is_file() and "11 rows" in stdout


# ---------------------------------------------------------------------------
# 6, 7, 27, 30. plant FMUs
# ---------------------------------------------------------------------------
def test_plant_fmu_with_renamed_outputs_runs_without_energy(renamed_fmu, capsys):
    rc, out, err = cli(capsys, "run", SC, *SHORT_SET, "-c", "pid", "--plant-fmu", renamed_fmu)
    assert rc == 0, err
    assert "IAE = " in out and "overshoot = " in out and "pump energy" not in out
    res = ehalab.simulate(SC, "pid", SHORT, plant=str(renamed_fmu))
    assert np.all(np.isnan(res["p1"])) and np.all(np.isnan(res["q_pump"]))
    m = res.metrics()
    assert "hydraulic_energy" not in m
    assert all(math.isfinite(v) for v in m.values()), m


def test_plant_fmu_renamed_outputs_mapped_gives_energy(renamed_fmu):
    res = ehalab.simulate(SC, "pid", SHORT, plant=str(renamed_fmu),
                          mapping={"p1": "P_cap", "q_pump": "QP"})
    m = res.metrics()
    assert math.isfinite(m["hydraulic_energy"])


def test_plant_fmu_that_is_not_a_zip(tmp_path, capsys, fmu_dir):
    bad = tmp_path / "fake.fmu"
    bad.write_text("this is not a zip archive")
    assert_cli_error(capsys, "run", SC, *SHORT_SET, "--plant-fmu", bad,
                     fragments=["is not an FMU"])
    with pytest.raises(ValueError, match="is not an FMU"):
        ehalab.simulate(SC, "pid", SHORT, plant=str(bad))


def test_plant_fmu_zip_without_model_description(tmp_path, capsys, fmu_dir):
    bad = tmp_path / "empty.fmu"
    with zipfile.ZipFile(bad, "w") as z:
        z.writestr("readme.txt", "no model description here")
    assert_cli_error(capsys, "run", SC, *SHORT_SET, "--plant-fmu", bad,
                     fragments=["is not an FMU", "modelDescription.xml"])


def test_map_without_equals(plant_fmu, capsys):
    assert_cli_error(capsys, "run", SC, *SHORT_SET, "--plant-fmu", plant_fmu, "--map", "u",
                     fragments=["SIGNAL=FMUVAR"])


def test_map_with_zero_factor(plant_fmu, capsys):
    assert_cli_error(capsys, "run", SC, *SHORT_SET, "--plant-fmu", plant_fmu,
                     "--map", "u=u*0", fragments=["non-zero"])
    with pytest.raises(ValueError, match="non-zero"):
        ehalab.simulate(SC, "pid", SHORT, plant=str(plant_fmu), mapping={"u": "u*0"})
    with pytest.raises(ValueError, match="finite"):
        ehalab.simulate(SC, "pid", SHORT, plant=str(plant_fmu), mapping={"x": ("x", math.inf)})


# ---------------------------------------------------------------------------
# 8. 64-point limit for every signal kind
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["sine", "const", "steps", "table"])
def test_signal_with_65_times(kind):
    times = [f"{i} s" for i in range(65)]
    over = {"reference.kind": kind, "reference.times": times,
            "reference.values": ["10 mm"] * 65}
    with pytest.raises(ScenarioError, match="reference.times has 65 entries, the limit is 64"):
        ehalab.load_scenario(SC, over)


def test_signal_with_64_points_is_fine():
    over = {"reference.kind": "table", "reference.times": [i * 0.001 for i in range(64)],
            "reference.values": [0.01] * 64}
    assert len(ehalab.load_scenario(SC, over)["reference.times"]) == 64


# ---------------------------------------------------------------------------
# 9, 10. bare numbers are SI; angle units must match
# ---------------------------------------------------------------------------
def test_bare_numbers_in_strings_are_si(tmp_path):
    sc = ehalab.load_scenario(SC, ["reference.values=[0.03]"])
    assert sc["reference.values"] == [0.03]
    toml = tmp_path / "bare.toml"
    toml.write_text('[sim]\nduration = "5"\nsample_time = "0.01"\n[plant]\nload.mass = "120"\n')
    sc = ehalab.load_scenario(toml)
    assert sc["sim.duration"] == 5.0
    assert sc["sim.sample_time"] == 0.01
    assert sc["plant.load.mass"] == 120.0
    assert to_si("0.03", "m") == 0.03
    assert to_si(" 1e3 ", "Pa") == 1000.0


@pytest.mark.parametrize("key, value, fragment", [
    ("plant.pump.displacement", "24 cc", "angle"),
    ("plant.servo.max_speed", "10 Hz", "angle"),
    ("reference.frequency", "1 rad/s", "angle"),
])
def test_angle_unit_mismatch(key, value, fragment):
    with pytest.raises(ScenarioError, match=fragment) as ei:
        ehalab.load_scenario(SC, {key: value})
    assert key in str(ei.value)


@pytest.mark.parametrize("key, value, si", [
    ("plant.pump.displacement", "24 cc/rev", 24e-6),
    ("plant.servo.max_speed", "1000 rpm", 1000 * 2 * math.pi / 60),
    ("reference.frequency", "0.1 Hz", 0.1),
    ("reference.phase", "90 deg", math.pi / 2),
])
def test_angle_units_accepted(key, value, si):
    assert ehalab.load_scenario(SC, {key: value})[key] == pytest.approx(si, rel=1e-12)


# ---------------------------------------------------------------------------
# 11. sample-count limit
# ---------------------------------------------------------------------------
HUGE = {"sim.duration": "1e7 s", "sim.sample_time": "1e-6 s"}


def test_sample_count_limit_builtin_and_python_controller():
    limit = str(sim_module.MAX_SAMPLES)
    for ctrl in ("pid", ehalab.sim.controllers.PID):
        t0 = time.perf_counter()
        with pytest.raises(ScenarioError, match="limit") as ei:
            ehalab.simulate(SC, ctrl, HUGE)
        assert limit in str(ei.value) and "samples" in str(ei.value)
        assert time.perf_counter() - t0 < 5


def test_sample_count_limit_with_plant_fmu(plant_fmu):
    with pytest.raises(ScenarioError, match="limit") as ei:
        ehalab.simulate(SC, "pid", HUGE, plant=str(plant_fmu))
    assert str(sim_module.MAX_SAMPLES) in str(ei.value)


def test_sample_count_limit_on_the_cli(capsys):
    assert_cli_error(capsys, "run", SC, "-s", "sim.duration=1e7 s", "-s", "sim.sample_time=1e-6 s",
                     fragments=["samples", "limit"])


# ---------------------------------------------------------------------------
# 12. FMU export of a plant or controller the core rejects
# ---------------------------------------------------------------------------
def test_export_plant_with_vapour_above_tank(fmu_dir, capsys):
    from ehalab.fmi import export as fmi

    path = fmu_dir / "bad_plant.fmu"
    over = {"plant.fluid.vapour_pressure": 9e4, "plant.tank.pressure": -9e4}
    with pytest.raises(ScenarioError, match="plant.tank.pressure"):
        fmi.export_plant(path, 2, overrides=over)
    assert not path.exists()
    assert_cli_error(capsys, "fmu", "export", "plant", "-o", path,
                     "-s", "plant.fluid.vapour_pressure=9e4", "-s", "plant.tank.pressure=-9e4",
                     fragments=["vapour_pressure"])
    assert not path.exists()


def test_export_afsmc_with_crossed_membership_bounds(fmu_dir, capsys):
    from ehalab.fmi import export as fmi

    path = fmu_dir / "bad_afsmc.fmu"
    over = {"controller.afsmc.mf_b1": 0.7, "controller.afsmc.mf_b2": 0.5}
    with pytest.raises(ValueError, match="mf_b1"):
        fmi.export_controller("afsmc", path, 2, overrides=over)
    assert not path.exists()
    assert_cli_error(capsys, "fmu", "export", "controller", "afsmc", "-o", path,
                     "-s", "controller.afsmc.mf_b1=0.7", "-s", "controller.afsmc.mf_b2=0.5",
                     fragments=["mf_b1"])
    assert not path.exists()


# ---------------------------------------------------------------------------
# 13/14. study specs must be finite; 15. workers; 31. seed
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("spec", [
    "plant.load.mass=uniform(100kg,inf kg)",
    "plant.load.mass=normal(nan kg,1kg)",
    "plant.load.mass=normal(100kg,inf kg)",
    "plant.load.mass=uniform(nan,100)",
    "plant.load.mass=normal(100,inf)",
])
def test_dist_must_be_finite(spec):
    with pytest.raises(ScenarioError, match="finite"):
        _spec.parse_dist(spec)


@pytest.mark.parametrize("spec", [
    "plant.load.mass=nan:100:3",
    "plant.load.mass=100:inf:3",
    "plant.load.mass=100kg:inf kg:3",
    "plant.load.mass=100,nan",
])
def test_vary_must_be_finite(spec):
    with pytest.raises(ScenarioError, match="finite"):
        _spec.parse_vary(spec)


@pytest.mark.parametrize("spec", ["controller.pid.kp=0:inf", "controller.pid.kp=nan:1",
                                  "controller.pid.kp=-inf:1"])
def test_param_must_be_finite(spec):
    with pytest.raises(ScenarioError, match="finite"):
        _spec.parse_param(spec)


def test_non_finite_specs_on_the_cli_create_nothing(tmp_path, capsys):
    out = tmp_path / "mc.parquet"
    assert_cli_error(capsys, "montecarlo", SC, *SHORT_SET, "-n", "2", "--executor", "serial",
                     "-d", "plant.load.mass=uniform(100kg,inf kg)", "-o", out, "--no-progress",
                     fragments=["finite"])
    assert_cli_error(capsys, "sweep", SC, *SHORT_SET, "--executor", "serial",
                     "-v", "plant.load.mass=nan:100:3", "-o", out, "--no-progress",
                     fragments=["finite"])
    assert not out.exists()


def test_workers_zero_creates_no_output(tmp_path, capsys):
    out = tmp_path / "w0.parquet"
    assert_cli_error(capsys, "sweep", SC, *SHORT_SET, "-v", "plant.load.mass=100kg",
                     "-o", out, "--workers", "0", "--no-progress", fragments=["workers"])
    assert not out.exists()
    for w in (0, -1):
        with pytest.raises(ValueError, match="workers"):
            ehalab.studies.montecarlo(SC, "pid", 2, ["plant.load.mass=normal(100kg,1kg)"],
                                      overrides=SHORT, output=out, workers=w, progress=False)
        assert not out.exists()


def test_montecarlo_negative_seed(tmp_path, capsys):
    out = tmp_path / "seed.parquet"
    assert_cli_error(capsys, "montecarlo", SC, *SHORT_SET, "-n", "1", "--seed", "-1",
                     "-d", "plant.load.mass=normal(100kg,1kg)", "-o", out, "--no-progress",
                     fragments=["seed"])
    assert not out.exists()
    with pytest.raises(ValueError, match="seed"):
        ehalab.studies.montecarlo(SC, "pid", 1, ["plant.load.mass=normal(100kg,1kg)"],
                                  seed=-1, overrides=SHORT, progress=False)


# ---------------------------------------------------------------------------
# 16, 17, 18. bad controller outputs
# ---------------------------------------------------------------------------
class Const:
    def __init__(self, value=0.0, internals=None):
        self.value = value
        self.internals = internals or {}

    def reset(self):
        pass

    def step(self, t, m):
        return self.value


def test_controller_returning_nan_has_state():
    with pytest.raises(SimulationError) as ei:
        ehalab.simulate(SC, Const(math.nan), SHORT)
    exc = ei.value
    assert_runtime_failure(exc, "Const")
    assert "x" in exc.state and exc.state["x"] == pytest.approx(0.01)
    assert "nan" in str(exc)


@pytest.mark.parametrize("value", ["abc", "5.0", True, np.bool_(True), [1.0], math.inf])
def test_controller_returning_a_non_number(value):
    with pytest.raises(SimulationError) as ei:
        ehalab.simulate(SC, Const(value), SHORT)
    assert_runtime_failure(ei.value, "Const")
    assert ei.value.t == 0.0


def test_controller_returning_numpy_scalars_is_fine():
    for value in (np.float32(1.0), np.int64(1), np.array([1.0]), 1):
        res = ehalab.simulate(SC, Const(value), SHORT)
        assert np.all(res["u"] == 1.0)


@pytest.mark.parametrize("internals", [{"s": math.nan}, {"u_eq": math.inf}, {"s": "abc"},
                                       {"bogus": 1.0}])
def test_controller_bad_internals(internals):
    with pytest.raises(SimulationError) as ei:
        ehalab.simulate(SC, Const(0.0, internals), SHORT)
    msg = str(ei.value)
    assert "Const" in msg and "internals" in msg and "t = " in msg
    assert isinstance(ei.value.partial, Result)


def test_controller_finite_internals_are_recorded():
    res = ehalab.simulate(SC, Const(0.0, {"s": 0.5}), SHORT)
    assert np.all(res["s"] == 0.5)


class Boom:
    def reset(self):
        pass

    def step(self, t, m):
        raise RuntimeError("boom from the controller")


@pytest.mark.parametrize("ctrl", [Const(math.nan), Const("abc"), Const("5.0"), Const(True),
                                  Const(None), Const(0.0, {"s": math.nan}), Boom()],
                         ids=["nan", "abc", "str-5.0", "True", "None", "nan-internals", "raises"])
def test_bad_controller_against_a_plant_fmu(plant_fmu, ctrl):
    # the same contract as with the built-in plant (rows 3, 16, 17, 18)
    with pytest.raises(SimulationError) as ei:
        ehalab.simulate(SC, ctrl, SHORT, plant=str(plant_fmu))
    msg = str(ei.value)
    assert type(ctrl).__name__ in msg and "t = " in msg, msg
    assert isinstance(ei.value.partial, Result)


def test_nan_controller_against_a_plant_fmu_reports_state(plant_fmu):
    with pytest.raises(SimulationError) as ei:
        ehalab.simulate(SC, Const(math.nan), SHORT, plant=str(plant_fmu))
    assert "x" in ei.value.state, ei.value.state


# ---------------------------------------------------------------------------
# 19. integer-multiple checks on the ratio
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("over, fragment", [
    ({"sim.solver": "rk4", "sim.step": "1.5e-6 s", "sim.sample_time": "1 s",
      "sim.duration": "1 s"}, "sim.step"),
    ({"sim.duration": "10000.005 s", "sim.sample_time": "0.01 s"}, "sim.duration"),
])
def test_integer_multiple_checks(over, fragment):
    with pytest.raises(ScenarioError, match="integer multiple") as ei:
        ehalab.load_scenario(SC, over)
    assert fragment in str(ei.value)


def test_integer_multiples_still_accepted():
    sc = ehalab.load_scenario(SC, {"sim.solver": "rk4", "sim.step": "1e-6 s",
                                   "sim.sample_time": "1 s", "sim.duration": "10000 s"})
    assert sc["sim.duration"] == 10000.0
    ehalab.load_scenario(SC, {"sim.duration": "10000.01 s", "sim.sample_time": "0.01 s"})


# ---------------------------------------------------------------------------
# 20, 21, 22. cross-checks
# ---------------------------------------------------------------------------
def test_vapour_pressure_above_tank_pressure():
    over = {"plant.fluid.vapour_pressure": 9e4, "plant.tank.pressure": -9e4}
    with pytest.raises(ScenarioError, match="plant.tank.pressure") as ei:
        ehalab.load_scenario(SC, over)
    assert "plant.fluid.vapour_pressure" in str(ei.value)


def test_afsmc_membership_bounds_crossed():
    sc = ehalab.load_scenario(SC, {"controller.afsmc.mf_b1": 0.7, "controller.afsmc.mf_b2": 0.5})
    with pytest.raises(ValueError, match="mf_b1"):
        Builtin("afsmc", sc)
    with pytest.raises(ValueError, match="mf_b1"):
        ehalab.simulate(sc, "afsmc", SHORT)
    with pytest.raises(ValueError, match="mf_b1"):
        Builtin("afsmc", params={"mf_b1": 0.7, "mf_b2": 0.5})


def test_asmc_harmonics_above_nyquist():
    sc = ehalab.load_scenario(SC, {"sim.sample_time": "10 s", "sim.duration": "20 s",
                                   "controller.asmc.harmonics": 1})
    with pytest.raises(ValueError, match="sample_time"):
        Builtin("asmc", sc)
    with pytest.raises(ValueError, match="sample_time"):
        ehalab.simulate(sc, "asmc")


@pytest.mark.parametrize("dt", [0, 0.0, -0.01, math.nan, math.inf])
def test_builtin_bad_dt(dt):
    with pytest.raises(ValueError, match="dt"):
        Builtin("pid", dt=dt)


# ---------------------------------------------------------------------------
# 23, 24, 25, 26, 28
# ---------------------------------------------------------------------------
def test_integer_too_large_for_a_float():
    with pytest.raises(ScenarioError, match="plant.load.mass"):
        ehalab.load_scenario(SC, {"plant.load.mass": 10**400})
    with pytest.raises(ScenarioError, match="sim.max_steps"):
        ehalab.load_scenario(SC, {"sim.max_steps": 10**400})


def test_seed_beyond_2_53_kept_exactly():
    seed = 2**53 + 1
    sc = ehalab.load_scenario(SC, {"sensor.seed": seed})
    assert sc["sensor.seed"] == seed and type(sc["sensor.seed"]) is int
    assert ehalab.load_scenario(SC, {"sensor.seed": 2**63})["sensor.seed"] == 2**63
    with pytest.raises(ScenarioError, match="sensor.seed"):
        ehalab.load_scenario(SC, {"sensor.seed": 2**64})


def test_non_utf8_toml(tmp_path, capsys):
    p = tmp_path / "latin1.toml"
    p.write_bytes('description = "Mühle"\n[sim]\nduration = "1 s"\n'.encode("latin-1"))
    with pytest.raises(ScenarioError, match="latin1.toml"):
        ehalab.load_scenario(p)
    assert_cli_error(capsys, "run", p, fragments=["latin1.toml"])


def test_run_a_directory(tmp_path, capsys):
    d = tmp_path / "scen.toml"
    d.mkdir()
    assert_cli_error(capsys, "run", d, fragments=["scen.toml"])
    with pytest.raises(ScenarioError):
        ehalab.load_scenario(d)


def test_fmu_export_to_an_existing_directory(tmp_path, capsys, fmu_dir):
    d = tmp_path / "out.fmu"
    d.mkdir()
    assert_cli_error(capsys, "fmu", "export", "plant", "-o", d)
    assert d.is_dir() and not any(d.iterdir())


def test_reproduce_out_is_a_file(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("keep")
    t0 = time.perf_counter()
    assert_cli_error(capsys, "reproduce", "--out", f, "--cases", "case1-step-100kg",
                     "--no-progress")
    assert time.perf_counter() - t0 < 5  # refused before running the cases
    assert f.read_text() == "keep"


# ---------------------------------------------------------------------------
# already right: scalar keys
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("value, fragments", [
    (math.nan, ["finite"]),
    (math.inf, ["finite"]),
    (-math.inf, ["finite"]),
    ("nan kg", ["finite"]),
    ([100.0], ["[100.0]"]),
    (True, ["True", "bool"]),
    (None, ["None"]),
    ("lots", ["lots"]),
    ("100 m", ["100 m", "kg"]),
    ("0 kg", ["minimum", "0.001"]),
    (1e7, ["maximum", "1e+06"]),
])
def test_bad_scalar_values_name_key_value_limit(value, fragments):
    with pytest.raises(ScenarioError) as ei:
        ehalab.load_scenario(SC, {"plant.load.mass": value})
    msg = str(ei.value)
    assert "plant.load.mass" in msg, msg
    for f in fragments:
        assert f in msg, (f, msg)


def test_bad_scalar_on_the_cli(capsys):
    assert_cli_error(capsys, "run", SC, "-s", "plant.load.mass=-5 kg",
                     fragments=["plant.load.mass", "minimum"])
    assert_cli_error(capsys, "run", SC, "-s", "sim.solver=euler",
                     fragments=["sim.solver", "rk4"])
    assert_cli_error(capsys, "run", SC, "-s", "plant.load.mass",
                     fragments=["KEY=VALUE"])


def test_duplicate_toml_key(tmp_path):
    p = tmp_path / "dup.toml"
    p.write_text('[plant]\nload.mass = "100 kg"\nload.mass = "120 kg"\n')
    with pytest.raises(ScenarioError, match="invalid TOML"):
        ehalab.load_scenario(p)


def test_unknown_table_with_suggestion(tmp_path):
    p = tmp_path / "typo.toml"
    p.write_text('[plnt]\nload.mass = "100 kg"\n')
    with pytest.raises(ScenarioError, match="unknown key") as ei:
        ehalab.load_scenario(p)
    assert "did you mean 'plant.load.mass'" in str(ei.value)
    with pytest.raises(ScenarioError, match="did you mean"):
        ehalab.load_scenario(SC, {"plant.load.mas": "100 kg"})


# ---------------------------------------------------------------------------
# already right: failing runs carry time, state and partial result
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("over", [
    {"sim.solver": "rk4", "sim.step": "10 ms"},
    {"sim.max_steps": 1},
    {"load.kind": "steps", "load.times": [0.05], "load.values": [1e12]},
])
def test_failing_runs_report_time_state_partial(over):
    with pytest.raises(SimulationError) as ei:
        ehalab.simulate(SC, "pid", {**SHORT, **over})
    exc = ei.value
    assert "t = " in str(exc) and "state" in str(exc)
    assert math.isfinite(exc.t) and 0.0 <= exc.t <= 0.1
    assert STATE_KEYS <= set(exc.state)
    assert isinstance(exc.partial, Result)
    assert len(exc.partial.t) >= 1 and exc.partial.t[-1] <= exc.t


# ---------------------------------------------------------------------------
# already right: extreme but valid scenarios run without NaN
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("over", [
    {**SHORT, "plant.load.mass": "1 g"},
    {**SHORT, "plant.fluid.bulk_modulus": "100 GPa", "plant.cylinder.dead_volume_cap": 1e-9,
     "plant.cylinder.dead_volume_rod": 1e-9},
    {"sim.sample_time": "1 us", "sim.duration": "2 ms"},
    {"sim.sample_time": "10 s", "sim.duration": "20 s"},
    {"sim.sample_time": "10 ms", "sim.duration": "10 ms"},
])
def test_extreme_valid_scenarios_run_finite(over):
    res = ehalab.simulate(SC, "pid", over)
    n = int(round(res.scenario["sim.duration"] / res.scenario["sim.sample_time"])) + 1
    assert len(res.t) == n
    for c in ("t", "x", "v", "p1", "p2", "omega", "u"):
        assert np.all(np.isfinite(res[c])), c


# ---------------------------------------------------------------------------
# already right: metrics validate their arguments
# ---------------------------------------------------------------------------
T = np.linspace(0.0, 1.0, 11)
R = np.full(11, 0.05)
X = np.linspace(0.0, 0.05, 11)


@pytest.mark.parametrize("args, name", [
    (([], [], []), "t"),
    ((T, R, X[:-1]), "x"),
    ((T, R[:5], X), "x_ref"),
    ((T, np.where(np.arange(11) == 3, np.nan, R), X), "x_ref"),
    ((T, R, np.where(np.arange(11) == 7, np.inf, X)), "x"),
    ((T[::-1], R, X), "t"),
    ((np.r_[T[:5], T[4], T[6:]], R, X), "t"),
])
def test_metrics_reject_bad_arrays(args, name):
    for f in (metrics.iae, metrics.ise, metrics.rmse):
        with pytest.raises(ValueError) as ei:
            f(*args)
        assert str(ei.value).startswith(name + " "), str(ei.value)


def test_metrics_summary_checks_u_and_energy_arguments():
    with pytest.raises(ValueError, match="^u "):
        metrics.summary(T, R, X, np.zeros(10))
    with pytest.raises(ValueError, match="missing"):
        metrics.summary(T, R, X, np.zeros(11), p1=np.zeros(11))
    with pytest.raises(ValueError, match="^q_pump "):
        metrics.summary(T, R, X, np.zeros(11), p1=np.zeros(11), p2=np.zeros(11),
                        q_pump=np.full(11, np.nan))
