"""FMI export and import (issue 5): the plant and controller FMUs validate,
load and run in FMPy (simulate_fmu and a manual FMU2Slave / FMU3Slave loop),
match the in-process simulation to 1e-9 of each signal's range, refuse misuse
with an error status and a log message, and ehalab's controllers drive a plant
FMU (also one with renamed variables) through ``simulate(..., plant=...)``."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
import zipfile

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")

import ehalab  # noqa: E402
from conftest import subprocess_env  # noqa: E402
from ehalab.fmi import export as fmi  # noqa: E402
from ehalab.sim.controllers import PID  # noqa: E402

try:
    fmi.binary_path("plant", 2)
except FileNotFoundError as exc:  # pragma: no cover - a core-only build
    pytest.skip(f"FMU binaries not built: {exc}", allow_module_level=True)

from fmpy import read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.fmi3 import FMU3Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

TOL = 1e-9
CLOSED = ("case1-step-100kg", {"sim.duration": "1.5 s"})
COMPARED = ["x", "v", "a", "p1", "p2", "omega", "q_pump", "q_pocv1", "q_pocv2", "q_relief1",
            "q_relief2", "q_leak", "vol_pump", "energy_pump"]


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    return tmp_path_factory.mktemp("fmu")


@pytest.fixture(scope="module")
def plants(out):
    """Plant FMUs exported with the open-loop scenario (start values differ from the defaults)."""
    return {v: fmi.export_plant(out / f"plant{v}.fmu", v, "openloop-speed-profile") for v in (2, 3)}


@pytest.fixture(scope="module")
def controllers(out):
    sc = ehalab.load_scenario(*CLOSED)
    return {(name, v): fmi.export_controller(name, out / f"{name}{v}.fmu", v, sc)
            for name in ("pid", "asmc", "afsmc", "arc", "mpc") for v in (2, 3)}


def _assert_close(ref: dict, got: dict, cols, n=None):
    for c in cols:
        a, b = np.asarray(ref[c])[:n], np.asarray(got[c])[:n]
        assert a.shape == b.shape, c
        scale = max(float(np.ptp(a)), 1e-300)
        err = float(np.max(np.abs(a - b))) / scale
        assert err <= TOL, f"{c}: max error {err:.3g} of its range"


class Logged:
    """Collects an FMU's log messages."""

    def __init__(self):
        self.messages: list[str] = []

    def add(self, msg):
        self.messages.append(msg.decode() if isinstance(msg, bytes) else str(msg))


def _open(path, logged: Logged | None = None):
    """A manual FMU2Slave / FMU3Slave with our logger; returns (fmu, md, vr, fmi3)."""
    md = read_model_description(str(path))
    unzip = fmpy.extract(str(path))
    kw = dict(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="t")
    logged = logged or Logged()
    if md.fmiVersion.startswith("3"):
        f = FMU3Slave(**kw)
        f.instantiate(logMessage=lambda env, st, cat, msg: logged.add(msg))
    else:
        from fmpy.fmi2 import (
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(lambda env, inst, st, cat, msg: logged.add(msg))
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        f = FMU2Slave(**kw)
        f._test_cb = cb  # keep alive
        f.instantiate(callbacks=cb)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return f, md, vr, md.fmiVersion.startswith("3")


def _get(f, fmi3, vrs):
    return (f.getFloat64 if fmi3 else f.getReal)(vrs)


def _set(f, fmi3, vrs, vals):
    (f.setFloat64 if fmi3 else f.setReal)(vrs, vals)


def _init(f, fmi3, stop=None, inputs=()):
    if fmi3:
        f.enterInitializationMode(startTime=0.0, stopTime=stop)
    else:
        f.setupExperiment(startTime=0.0, stopTime=stop)
        f.enterInitializationMode()
    for vrs, vals in inputs:
        _set(f, fmi3, vrs, vals)
    f.exitInitializationMode()


# ---------------------------------------------------------------- validation


def test_every_fmu_validates(plants, controllers):
    for p in [*plants.values(), *controllers.values()]:
        assert validate_fmu(str(p)) == [], p.name
        md = read_model_description(str(p), validate=True)
        assert md.coSimulation is not None and md.modelExchange is None
        if md.fmiVersion.startswith("3"):
            from fmpy.model_description import read_build_description

            (bc,) = read_build_description(str(p), validate=True)
            assert bc.modelIdentifier == md.coSimulation.modelIdentifier
        else:
            assert md.buildConfigurations[0].sourceFileSets[0].sourceFiles


def test_plant_description_has_every_parameter_with_unit(plants):

    sc = ehalab.load_scenario("openloop-speed-profile")
    for v, p in plants.items():
        md = read_model_description(str(p))
        units = {u.name for u in md.unitDefinitions}
        by_name = {x.name: x for x in md.modelVariables}
        for key, unit, *_ in sc.circuit.params:
            var = by_name[key]
            assert var.causality == "parameter"
            assert float(var.start) == sc[f"plant.{key}"]
            if unit:
                assert var.unit == fmi.fmi_unit(unit) and var.unit in units
        for name in ("u", "f_ext"):
            assert by_name[name].causality == "input"
        for name in ("x", "v", "p1", "p2", "omega", "q_pump", "q_leak", "q_relief1"):
            assert by_name[name].causality == "output"
        assert by_name["solver.method"].type == "Enumeration"
        with zipfile.ZipFile(p) as z:
            names = z.namelist()
        plat = "binaries/linux64/" if v == 2 else "binaries/x86_64-linux/"
        assert any(n.startswith(plat) for n in names)
        assert "sources/core/eha_model.c" in names and "sources/eha/eha_model.h" in names
        assert "sources/components/pump.c" in names and "resources/circuit.net" in names


def test_only_fmi_symbols_exported():
    nm = shutil.which("nm")
    if not nm:
        pytest.skip("nm not available")
    for v in (2, 3):
        for model in ("plant", "pid"):
            out = subprocess.run([nm, "-D", "--defined-only", str(fmi.binary_path(model, v))],
                                 capture_output=True, text=True, check=True).stdout
            syms = [ln.split()[-1] for ln in out.splitlines() if ln.strip()]
            syms = [s for s in syms if not s.startswith("_")]  # _init/_fini of some toolchains
            assert syms and all(s.startswith(f"fmi{v}") for s in syms), syms[:10]
            assert f"fmi{v}DoStep" in syms


# ---------------------------------------------------------------- running in FMPy


def test_fmpy_simulate_fmu_plant(plants):
    inp = np.array([(0.0, 0.0, 1000.0), (0.1, 0.0, 1000.0), (0.1, 10.0, 1000.0), (0.5, 10.0, 1000.0)],
                   dtype=[("time", float), ("u", float), ("f_ext", float)])
    for p in plants.values():
        res = fmpy.simulate_fmu(str(p), stop_time=0.5, output_interval=0.01, input=inp,
                                output=["x", "v", "p1", "omega"])
        assert len(res) == 51 and np.all(np.isfinite(res["x"]))
        assert res["x"][0] == pytest.approx(0.03)  # initial.position of the export scenario
        assert res["x"][-1] > res["x"][0] + 1e-4  # pumping at 10 rad/s extends
        assert res["p1"][0] == pytest.approx(1000.0 / (math.pi * 0.01**2), rel=1e-9)


def test_fmpy_simulate_fmu_controllers(controllers):
    for (name, v), p in controllers.items():
        inp = np.array([(0.0, 0.05, 0.01), (0.2, 0.05, 0.01)],
                       dtype=[("time", float), ("x_ref", float), ("x", float)])
        res = fmpy.simulate_fmu(str(p), stop_time=0.2, output_interval=0.01, input=inp,
                                output=["u"])
        assert np.all(np.isfinite(res["u"])) and res["u"][0] > 0.0, (name, v)


def _openloop_manual(path):
    """Drive the plant FMU with the open-loop scenario's command, as eha_sim does."""
    sc = ehalab.load_scenario("openloop-speed-profile")
    ts, n = sc["sim.sample_time"], int(round(sc["sim.duration"] / sc["sim.sample_time"])) + 1
    cmd = sc.signal("command")
    from ehalab.model import core as _core

    f, md, vr, fmi3 = _open(path)
    _init(f, fmi3, stop=(n - 1) * ts, inputs=[([vr["f_ext"]], [1000.0])])
    rows = {c: [] for c in COMPARED}
    for k in range(n):
        t = k * ts
        r = np.zeros(4)
        _core.lib.eha_signal_eval(C_byref(cmd), t, _core.dptr(r))
        u = min(max(r[0], -sc["plant.servo.max_speed"]), sc["plant.servo.max_speed"])
        _set(f, fmi3, [vr["u"]], [u])
        vals = _get(f, fmi3, [vr[c] for c in COMPARED])
        for c, x in zip(COMPARED, vals):
            rows[c].append(x)
        if k + 1 < n:
            f.doStep(currentCommunicationPoint=t, communicationStepSize=(k + 1) * ts - t)
    f.terminate()
    f.freeInstance()
    return rows


def C_byref(x):
    import ctypes

    return ctypes.byref(x)


@pytest.mark.parametrize("v", [2, 3])
def test_manual_loop_open_loop_matches_simulate(plants, v):
    ref = ehalab.simulate("openloop-speed-profile", "openloop")
    got = _openloop_manual(plants[v])
    _assert_close(ref.data, got, COMPARED)


@pytest.mark.parametrize("v", [2, 3])
def test_manual_loop_closed_loop_python_pid_matches_simulate(plants, v):
    sc = ehalab.load_scenario(*CLOSED)
    ref = ehalab.simulate(sc, "pid")
    ts, n = sc["sim.sample_time"], len(ref.t)
    f, md, vr, fmi3 = _open(plants[v])
    # the export was for another scenario: set this one's plant parameters
    pv = [(vr[k], sc[f"plant.{k}"]) for k in (v_.name for v_ in md.modelVariables)
          if f"plant.{k}" in sc.values]
    _set(f, fmi3, [a for a, _ in pv], [b for _, b in pv])
    _init(f, fmi3, inputs=[([vr["f_ext"]], [1000.0])])
    pid = PID.from_scenario(sc)
    pid.reset()
    xs, us = [], []
    from ehalab.sim.control import Measurement

    for k in range(n):
        t = k * ts
        x, vel, a, p1, p2, om = _get(f, fmi3, [vr[c] for c in ("x", "v", "a", "p1", "p2", "omega")])
        m = Measurement(t, x, vel, a, p1, p2, om, ref["x_ref"][k], 0.0, 0.0, 0.0, 0.0)
        u = pid.step(t, m)
        _set(f, fmi3, [vr["u"]], [u])  # set before doStep: u_k held over [t_k, t_k+1]
        xs.append(x)
        us.append(u)
        if k + 1 < n:
            f.doStep(currentCommunicationPoint=t, communicationStepSize=(k + 1) * ts - t)
    f.terminate()
    f.freeInstance()
    _assert_close(ref.data, {"x": xs, "u": us}, ["x", "u"])


@pytest.mark.parametrize("name", ["pid", "afsmc", "arc", "mpc"])
@pytest.mark.parametrize("v", [2, 3])
def test_plant_and_controller_fmus_cosimulate_like_simulate(plants, controllers, name, v):
    sc = ehalab.load_scenario(*CLOSED)
    ref = ehalab.simulate(sc, name)
    ts, n = sc["sim.sample_time"], len(ref.t)
    pf, pmd, pvr, fmi3 = _open(plants[v])
    cf, cmd, cvr, _ = _open(controllers[(name, v)])
    pv = [(pvr[k.name], sc[f"plant.{k.name}"]) for k in pmd.modelVariables
          if f"plant.{k.name}" in sc.values]
    _set(pf, fmi3, [a for a, _ in pv], [b for _, b in pv])
    _init(pf, fmi3, inputs=[([pvr["f_ext"]], [1000.0])])
    _init(cf, fmi3)
    meas = ["x", "v", "a", "p1", "p2", "omega"]
    xs, us = [], []
    for k in range(n):
        t = k * ts
        y = _get(pf, fmi3, [pvr[c] for c in meas])
        refs = [ref[c][k] for c in ("x_ref", "dx_ref", "ddx_ref", "dddx_ref")]
        _set(cf, fmi3, [cvr[c] for c in ("x_ref", "dx_ref", "ddx_ref", "dddx_ref", *meas)],
             [*refs, *y])
        (u,) = _get(cf, fmi3, [cvr["u"]])
        _set(pf, fmi3, [pvr["u"]], [u])
        xs.append(y[0])
        us.append(u)
        if k + 1 < n:
            h = (k + 1) * ts - t
            cf.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            pf.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    for f in (pf, cf):
        f.terminate()
        f.freeInstance()
    _assert_close(ref.data, {"x": xs, "u": us}, ["x", "u"])


@pytest.mark.parametrize("v", [2, 3])
def test_step_not_matching_internal_step_lands_exactly(plants, v):
    f, md, vr, fmi3 = _open(plants[v])
    _set(f, fmi3, [vr["solver.step"]], [3e-5])
    if fmi3:
        f.setInt64([vr["solver.method"]], [0])  # rk4
    else:
        f.setInteger([vr["solver.method"]], [0])
    _init(f, fmi3, inputs=[([vr["f_ext"], vr["u"]], [1000.0, 20.0])])
    f.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.0137)
    assert _get(f, fmi3, [vr["time"]])[0] == 0.0137
    f.doStep(currentCommunicationPoint=0.0137, communicationStepSize=1e-7)
    assert _get(f, fmi3, [vr["time"]])[0] == 0.0137 + 1e-7
    f.terminate()
    f.freeInstance()


def test_fmu_state_roundtrip(plants):
    for p in plants.values():
        f, md, vr, fmi3 = _open(p)
        _init(f, fmi3, inputs=[([vr["f_ext"], vr["u"]], [1000.0, 30.0])])
        f.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.05)
        s = f.getFMUState() if fmi3 else f.getFMUstate()
        f.doStep(currentCommunicationPoint=0.05, communicationStepSize=0.05)
        x1 = _get(f, fmi3, [vr["x"]])[0]
        if fmi3:
            f.setFMUState(s)
        else:
            f.setFMUstate(s)
        f.doStep(currentCommunicationPoint=0.05, communicationStepSize=0.05)
        assert _get(f, fmi3, [vr["x"]])[0] == x1
        (f.freeFMUState if fmi3 else f.freeFMUstate)(s)
        f.terminate()
        f.freeInstance()


# ---------------------------------------------------------------- misuse


def _expect_error(logged: Logged, call, *args, word: str = ""):
    before = len(logged.messages)
    with pytest.raises(FMICallException):
        call(*args)
    assert len(logged.messages) > before, "no log message"
    if word:
        assert word in logged.messages[-1], logged.messages[-1]


@pytest.mark.parametrize("v", [2, 3])
def test_misuse_returns_error_with_log(plants, v):
    lg = Logged()
    f, md, vr, fmi3 = _open(plants[v], lg)
    # doStep before initialisation
    _expect_error(lg, f.doStep, 0.0, 0.01, word="ExitInitializationMode")
    # unknown value reference
    _expect_error(lg, _get, f, fmi3, [424242], word="unknown value reference")
    _expect_error(lg, _set, f, fmi3, [424242], [1.0], word="unknown value reference")
    # out-of-range parameter
    _expect_error(lg, _set, f, fmi3, [vr["load.mass"]], [-5.0], word="load.mass")
    _init(f, fmi3, stop=0.1, inputs=[([vr["f_ext"]], [1000.0])])
    # NaN input
    _expect_error(lg, _set, f, fmi3, [vr["u"]], [float("nan")], word="finite")
    # zero and negative step
    _expect_error(lg, f.doStep, 0.0, 0.0, word="positive")
    _expect_error(lg, f.doStep, 0.0, -0.01, word="positive")
    # a step past the stop time
    _expect_error(lg, f.doStep, 0.0, 0.2, word="stop time")
    # parameters are fixed after initialisation
    _expect_error(lg, _set, f, fmi3, [vr["load.mass"]], [120.0], word="fixed")
    # the instance still works after refused calls
    f.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.1)
    f.terminate()
    # free twice, then NULL: logged / ignored, no crash
    free = f.fmi3FreeInstance if fmi3 else f.fmi2FreeInstance
    comp = f.component
    free(comp)
    n = len(lg.messages)
    free(comp)
    assert len(lg.messages) == n + 1 and "already freed" in lg.messages[-1]
    free(None)
    # a call on the freed instance and on NULL
    if fmi3:
        _expect_error(lg, f.fmi3Terminate, comp, word="freed")
        with pytest.raises(FMICallException):
            f.fmi3Terminate(None)
    else:
        _expect_error(lg, f.fmi2Terminate, comp, word="freed")
        with pytest.raises(FMICallException):
            f.fmi2Terminate(None)
    f.freeLibrary()


def test_wrong_guid_refused(plants, out):
    p = plants[2]
    bad = out / "badguid.fmu"
    with zipfile.ZipFile(p) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.replace(b"{ehalab-plant-fmu-1-", b"{ehalab-plant-fmu-9-")
            zout.writestr(item, data)
    with pytest.raises(Exception, match="instantiate"):  # fmpy: "Failed to instantiate model"
        fmpy.simulate_fmu(str(bad), stop_time=0.05, output_interval=0.01)


def test_solver_failure_reported(plants):
    lg = Logged()
    f, md, vr, fmi3 = _open(plants[2], lg)
    f.setInteger([vr["solver.max_steps"]], [1])
    f.setInteger([vr["solver.method"]], [1])  # dopri5, one step allowed
    _init(f, False, inputs=[([vr["f_ext"], vr["u"]], [1000.0, 100.0])])
    _expect_error(lg, f.doStep, 0.0, 0.5, word="plant failed")
    f.freeInstance()


# ---------------------------------------------------------------- import


@pytest.mark.parametrize("v", [2, 3])
@pytest.mark.parametrize("ctrl", ["pid", "afsmc"])
def test_simulate_with_plant_fmu_matches_builtin(plants, v, ctrl):
    sc = ehalab.load_scenario(*CLOSED)
    ref = ehalab.simulate(sc, ctrl)
    got = ehalab.simulate(sc, ctrl, plant=str(plants[v]))
    _assert_close(ref.data, got.data, ["x", "u", "x_ref", *COMPARED])
    assert list(got.to_dataframe().columns[:9]) == ehalab.simulate.__globals__["CSV_COLUMNS"]


def test_plant_fmu_with_the_prototype_sensors(plants):
    """sensor.signals = x,p1,p2 through a plant FMU: the same NaN gate and the same
    pressure-sensor stream as the C plant (docs/sensing.md)."""
    from ehalab.sim.controllers import PROTOTYPE_SENSORS, sensing_overrides

    sc = ehalab.load_scenario(*CLOSED).with_overrides(
        {**PROTOTYPE_SENSORS, **sensing_overrides("arc", "x,p1,p2")})
    ref = ehalab.simulate(sc, "arc")
    got = ehalab.simulate(sc, "arc", plant=str(plants[3]))
    _assert_close(ref.data, got.data, ["x", "u", *COMPARED])
    with pytest.raises(ehalab.SimulationError, match="t = 0 s"):
        ehalab.simulate(sc.with_overrides({"controller.arc.sensing": 0}), "arc",
                        plant=str(plants[3]))


def test_simulate_openloop_and_python_controller_with_plant_fmu(plants):
    ref = ehalab.simulate("openloop-speed-profile", "openloop")
    got = ehalab.simulate("openloop-speed-profile", "openloop", plant=str(plants[3]))
    _assert_close(ref.data, got.data, COMPARED)
    sc = ehalab.load_scenario(*CLOSED)
    ref = ehalab.simulate(sc, "pid")
    got = ehalab.simulate(sc, PID.from_scenario(sc), plant=str(plants[2]))
    _assert_close(ref.data, got.data, ["x", "u"])


@pytest.mark.parametrize("v", [2, 3])
def test_renamed_fmu_with_mapping(out, v):
    sc = ehalab.load_scenario(*CLOSED)
    names = {"u": "pump.speed_cmd", "f_ext": "load.force", "x": "rod.position",
             "load.mass": "Mass"}
    p = fmi.export_plant(out / f"renamed{v}.fmu", v, sc, names=names, prefix="eha_")
    md = read_model_description(str(p))
    have = {x.name for x in md.modelVariables}
    assert {"pump.speed_cmd", "rod.position", "eha_v", "eha_p1", "Mass"} <= have
    assert "u" not in have and "x" not in have
    assert validate_fmu(str(p)) == []
    mapping = {"u": "pump.speed_cmd", "f_ext": "load.force", "x": "rod.position",
               "v": "eha_v", "a": "eha_a", "p1": "eha_p1", "p2": "eha_p2*1.0",
               "omega": ("eha_omega", 1.0), "q_pump": "eha_q_pump", "plant.load.mass": "Mass"}
    ref = ehalab.simulate(sc, "pid")
    got = ehalab.simulate(sc, "pid", plant=str(p), mapping=mapping)
    _assert_close(ref.data, got.data, ["x", "v", "p1", "p2", "u", "q_pump"])
    # the mapped mass parameter is really written
    heavy = ehalab.simulate(sc.with_overrides({"plant.load.mass": "130 kg"}), "pid", plant=str(p),
                            mapping=mapping)
    ref130 = ehalab.simulate(sc.with_overrides({"plant.load.mass": "130 kg"}), "pid")
    _assert_close(ref130.data, heavy.data, ["x", "u"])
    # without a mapping the renamed FMU has no 'u' input
    with pytest.raises(ValueError, match="'u'"):
        ehalab.simulate(sc, "pid", plant=str(p))
    with pytest.raises(ValueError, match="no variable"):
        ehalab.simulate(sc, "pid", plant=str(p), mapping={**mapping, "x": "nonexistent"})


def test_fmu_plant_failure_is_simulation_error(plants):
    sc = ehalab.load_scenario(*CLOSED).with_overrides({"sim.max_steps": 1, "sim.solver": "dopri5"})
    with pytest.raises(ehalab.SimulationError, match="plant FMU"):
        ehalab.simulate(sc, "pid", plant=str(plants[2]))


# ---------------------------------------------------------------- CLI and sources


def test_cli_export_and_run(out):
    from ehalab.cli import main

    p = out / "cli3.fmu"
    assert main(["fmu", "export", "plant", "--fmi", "3", "-o", str(p), "--scenario",
                 "case1-step-100kg", "--set", "plant.load.mass=130kg"]) == 0
    md = read_model_description(str(p))
    assert float({x.name: x for x in md.modelVariables}["load.mass"].start) == 130.0
    c = out / "cli_afsmc2.fmu"
    assert main(["fmu", "export", "controller", "afsmc", "--fmi", "2", "-o", str(c)]) == 0
    assert validate_fmu(str(c)) == []
    assert main(["fmu", "export", "controller", "--fmi", "2", "-o", str(c)]) == 2
    csv = out / "run.csv"
    r = subprocess.run([sys.executable, "-m", "ehalab", "run", "case1-step-100kg", "--set",
                        "sim.duration=0.5s", "--plant-fmu", str(p), "--map", "u=u", "-o", str(csv)],
                       capture_output=True, text=True, env=subprocess_env())
    assert r.returncode == 0, r.stderr
    import pandas as pd

    df = pd.read_csv(csv)
    ref = ehalab.simulate("case1-step-100kg", "pid", {"sim.duration": 0.5})
    assert np.max(np.abs(df["x"].to_numpy() - ref["x"])) <= 1e-9 * np.ptp(ref["x"]) + 1e-12


@pytest.mark.skipif(not (shutil.which("cmake") and (shutil.which("cc") or shutil.which("gcc"))),
                    reason="needs cmake and a C compiler")
@pytest.mark.parametrize("v", [2, 3])
def test_fmpy_compile_rebuilds_from_sources(plants, out, v):
    p = out / f"rebuilt{v}.fmu"
    shutil.copy(plants[v], p)
    # the Debug configuration (-g, no optimisation): this test checks that the shipped
    # sources rebuild into a binary that behaves like ours (to 1e-9 of each signal's range),
    # not its speed; fmpy's default, Release (-O3), costs 14.5 s of CPU per compile here
    # against 3.7 s
    r = subprocess.run([sys.executable, "-m", "fmpy", "compile", "--configuration", "Debug",
                        str(p)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    a = _openloop_manual(plants[v])
    b = _openloop_manual(p)
    _assert_close(a, b, COMPARED)
