"""A plant FMU (FMI 2 or 3 Co-Simulation, opened with FMPy) in the closed loop:
``simulate(scenario, controller, plant="plant.fmu")`` (docs/fmi.md)."""

from __future__ import annotations

import ctypes as C
import math
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from ..model import core as _core
from ..model.scenario import BUILTIN_CONTROLLERS, SOLVERS, Scenario, load_scenario
from .control import (
    Measurement,
    checked_internals,
    load_controller,
    make_python_controller,
    reset_controller,
    step_controller,
)
from .controllers import Builtin
from .result import Result, SimulationError, interrupted

__all__ = ["simulate_fmu_plant", "FMUPlant", "PLANT_SIGNALS"]

#: ehalab signals an imported plant FMU can provide (outputs) or take (inputs): the
#: measured signals and the paper circuit's flows
PLANT_SIGNALS = {"inputs": ["u", "f_ext"],
                 "outputs": ["x", "v", "a", "p1", "p2", "omega", "q_pump", "q_pocv1", "q_pocv2",
                             "q_relief1", "q_relief2", "q_leak", "v1", "v2", "vol_pump",
                             "vol_pump_abs", "vol_pocv1", "vol_pocv2", "vol_relief1",
                             "vol_relief2", "vol_leak", "energy_pump", "vol_ref1", "vol_ref2"]}

def _parse_map_entry(value) -> tuple[str, float]:
    """``"name"``, ``"name*factor"`` or ``(name, factor)``: SI value = factor * FMU value."""
    if isinstance(value, (tuple, list)):
        name, factor = str(value[0]), float(value[1])
    else:
        name, factor = str(value).strip(), 1.0
        if "*" in name:
            head, tail = name.rsplit("*", 1)
            try:
                name, factor = head.strip(), float(tail)
            except ValueError:
                pass
    if not (math.isfinite(factor) and factor != 0.0):
        raise ValueError(f"mapping {value!r}: the scale factor must be finite and non-zero")
    return name, factor


class _SensorModel:
    """The position sensor of ``eha_sim`` (the core's ``eha_sensor_sample``)."""

    def __init__(self, sc: Scenario):
        v = sc.values
        self.sd = float(v["sensor.position_noise"])
        self.q = float(v["sensor.position_quantum"])
        seed = int(v["sensor.seed"])
        self.state = C.c_ulonglong(seed if seed else 0x9E3779B97F4A7C15)

    def __call__(self, x: float) -> float:
        return _core.lib.eha_sensor_sample(C.byref(self.state), self.sd, self.q, float(x))


class FMUPlant:
    """A plant FMU (FMI 2 or 3 Co-Simulation) opened with FMPy.

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file.
    mapping : dict, optional
        ehalab signal -> FMU variable (see :func:`simulate_fmu_plant`).
    sc : Scenario
        Its ``plant.*`` / ``sim.*`` values go to same-named (or mapped) FMU parameters.
    """

    def __init__(self, path: str | Path, mapping: dict[str, Any] | None, sc: Scenario):
        try:
            import fmpy
            from fmpy import read_model_description
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError('driving a plant FMU needs FMPy: pip install "ehalab[fmi]"') from exc
        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"plant FMU {str(path)!r} does not exist")
        if not zipfile.is_zipfile(self.path):
            raise ValueError(f"plant FMU {str(path)!r} is not an FMU (not a zip archive)")
        with zipfile.ZipFile(self.path) as z:
            if "modelDescription.xml" not in z.namelist():
                raise ValueError(f"plant FMU {str(path)!r} is not an FMU "
                                 "(no modelDescription.xml)")
        try:
            md = read_model_description(str(self.path))
        except Exception as exc:
            raise ValueError(f"plant FMU {str(path)!r}: unreadable model description "
                             f"({type(exc).__name__}: {exc})") from exc
        if md.coSimulation is None:
            raise ValueError(f"{path}: not a Co-Simulation FMU")
        self.md = md
        self.fmi3 = md.fmiVersion.startswith("3")
        self.vars = {v.name: v for v in md.modelVariables}
        if not isinstance(mapping, (dict, type(None))):
            raise ValueError(f"mapping = {mapping!r}: expected a dict {{ehalab signal: FMU "
                             "variable}, e.g. {'x': 'piston.x'}")
        mapping = dict(mapping or {})
        signals = PLANT_SIGNALS["inputs"] + PLANT_SIGNALS["outputs"]
        for k in mapping:
            if k not in signals and not k.startswith(("plant.", "sim.")):
                raise ValueError(f"mapping: {k!r} is not an ehalab signal ({', '.join(signals)}) "
                                 "nor a plant.* / sim.* scenario key")
        self.map: dict[str, tuple[str, float]] = {}
        for sig in signals:
            if sig in mapping:
                name, fac = _parse_map_entry(mapping[sig])
                if name not in self.vars:
                    raise ValueError(f"mapping {sig}={name}: the FMU {self.path.name} has no "
                                     f"variable {name!r}")
                self.map[sig] = (name, fac)
            elif sig in self.vars:
                self.map[sig] = (sig, 1.0)
        for need, what in (("u", "input (pump speed command)"), ("x", "output (position)")):
            if need not in self.map:
                raise ValueError(f"plant FMU {self.path.name}: no variable for ehalab's {need!r} "
                                 f"{what}; give --map {need}=FMUVAR")
        for sig in ("u", "f_ext"):
            if sig in self.map and self.vars[self.map[sig][0]].causality != "input":
                raise ValueError(f"mapping {sig}={self.map[sig][0]}: not an input of the FMU")
        # scenario values for same-named (or mapped) FMU parameters
        self.params: list[tuple[Any, float]] = []
        v = sc.values
        plant_keys = {f"plant.{k[0]}": k[0] for k in sc.circuit.params}
        sim_keys = {"sim.solver": "solver.method", "sim.step": "solver.step",
                    "sim.rtol": "solver.rtol", "sim.max_steps": "solver.max_steps"}
        for key, default_name in {**plant_keys, **sim_keys}.items():
            name, fac = _parse_map_entry(mapping[key]) if key in mapping else (default_name, 1.0)
            var = self.vars.get(name)
            if var is None or var.causality != "parameter":
                if key in mapping:
                    raise ValueError(f"mapping {key}={name}: the FMU has no parameter {name!r}")
                continue
            val = v[key]
            if key == "sim.solver":
                val = SOLVERS[val]
            self.params.append((var, val / fac if isinstance(val, float) else val))
        self.messages: list[str] = []
        self.unzipdir = tempfile.mkdtemp(prefix="ehalab-fmu-")
        try:
            fmpy.extract(str(self.path), self.unzipdir)
            self._open()
        except BaseException as exc:  # no unpacked FMU left behind, whatever failed
            import shutil

            shutil.rmtree(self.unzipdir, ignore_errors=True)
            if not isinstance(exc, Exception):
                raise
            raise ValueError(f"plant FMU {self.path.name}: could not be instantiated: "
                             f"{_fmu_reason(exc, self)}") from None

    def _log(self, status: int, msg) -> None:
        if isinstance(msg, bytes):
            msg = msg.decode(errors="replace")
        self.messages.append(str(msg))

    def _open(self) -> None:
        md = self.md
        kw = dict(guid=md.guid, unzipDirectory=self.unzipdir,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="ehalab_plant")
        if self.fmi3:
            from fmpy.fmi3 import FMU3Slave

            self.fmu = FMU3Slave(**kw)
            self.fmu.instantiate(logMessage=lambda env, st, cat, msg: self._log(st, msg))
        else:
            from fmpy import calloc, free
            from fmpy.fmi2 import (
                FMU2Slave,
                fmi2CallbackAllocateMemoryTYPE,
                fmi2CallbackFreeMemoryTYPE,
                fmi2CallbackFunctions,
                fmi2CallbackLoggerTYPE,
            )

            cb = fmi2CallbackFunctions()
            cb.logger = fmi2CallbackLoggerTYPE(lambda env, inst, st, cat, msg: self._log(st, msg))
            cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            # No fmpy.logging.addLoggerProxy here: it keeps the logger in one global
            # of FMPy's native library, which would dangle once this plant is closed
            # and crash the next FMU that logs through FMPy's default callbacks.
            # ehalab's FMUs send formatted messages; another FMU's printf-style
            # arguments are then logged unformatted.
            self._cb = cb
            self.fmu = FMU2Slave(**kw)
            self.fmu.instantiate(callbacks=cb)

    def _set(self, pairs: list[tuple[Any, Any]]) -> None:
        f = self.fmu
        for var, val in pairs:
            t = var.type
            if t in ("Real", "Float64"):
                (f.setFloat64 if self.fmi3 else f.setReal)([var.valueReference], [float(val)])
            elif t in ("Integer", "Enumeration", "Int64", "Int32"):
                if self.fmi3:
                    (f.setInt32 if t == "Int32" else f.setInt64)([var.valueReference], [int(val)])
                else:
                    f.setInteger([var.valueReference], [int(val)])
            elif t == "Boolean":
                f.setBoolean([var.valueReference], [bool(val)])
            else:
                raise ValueError(f"FMU variable {var.name}: type {t} is not supported here")

    def setup(self, t0: float, t_end: float, u0: float, f0: float) -> None:
        """Parameters in, initialisation mode with the first inputs, out.

        Parameters
        ----------
        t0, t_end : float
            Start and stop time of the experiment [s].
        u0, f0 : float
            Command [rad/s] and load [N] at ``t0``.
        """
        f = self.fmu
        self._set(self.params)
        if self.fmi3:
            f.enterInitializationMode(startTime=t0, stopTime=t_end)
        else:
            f.setupExperiment(startTime=t0, stopTime=t_end)
            f.enterInitializationMode()
        self.set_inputs(u0, f0)
        f.exitInitializationMode()
        self._out_names = [s for s in PLANT_SIGNALS["outputs"] if s in self.map]
        self._out_vr = [self.vars[self.map[s][0]].valueReference for s in self._out_names]
        self._out_fac = np.array([self.map[s][1] for s in self._out_names])
        self._u_var = self.vars[self.map["u"][0]]
        self._f_var = self.vars[self.map["f_ext"][0]] if "f_ext" in self.map else None

    def set_inputs(self, u: float | None, f_ext: float | None) -> None:
        """Set the command and / or the load (``None``: leave it).

        Parameters
        ----------
        u : float or None
            Command [rad/s] (SI; the mapping's factor applied).
        f_ext : float or None
            External force [N].
        """
        pairs = []
        if u is not None:
            pairs.append((self.vars[self.map["u"][0]], u / self.map["u"][1]))
        if f_ext is not None and "f_ext" in self.map:
            pairs.append((self.vars[self.map["f_ext"][0]], f_ext / self.map["f_ext"][1]))
        self._set(pairs)

    def outputs(self) -> dict[str, float]:
        """The mapped outputs now, in SI."""
        f = self.fmu
        vals = (f.getFloat64 if self.fmi3 else f.getReal)(self._out_vr)
        return dict(zip(self._out_names, (np.asarray(vals) * self._out_fac).tolist()))

    def step(self, t: float, h: float) -> None:
        """One communication step.

        Parameters
        ----------
        t : float
            Current communication point [s].
        h : float
            Step size [s].
        """
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def close(self) -> None:
        """Terminate and free the instance; remove the unpacked FMU."""
        import shutil

        try:
            try:
                self.fmu.terminate()
            except Exception:  # noqa: BLE001 - terminate after an error may be refused
                pass
            self.fmu.freeInstance()
        finally:
            shutil.rmtree(self.unzipdir, ignore_errors=True)


def simulate_fmu_plant(scenario: Any, controller: Any, plant_path: str | Path,
                       mapping: dict[str, Any] | None = None):
    """Run ``scenario`` with ``controller`` against a plant FMU.

    The loop is the one of :func:`ehalab.simulate`: at each sample t_k = k ts
    the load f_ext(t_k) is set, the outputs are read into a
    :class:`~ehalab.Measurement`, the controller returns u_k, u_k is set (and
    held over [t_k, t_k+1]) and the FMU does one step of ts. Inputs are set
    before ``doStep``, so co-simulation adds no delay beyond the zero-order
    hold that the built-in plant has too.

    Parameters
    ----------
    scenario : str, Path, Scenario or dict
        Reference, load, command, sensor and ``sim.*`` keys are used; every
        ``plant.*`` value (and ``sim.solver`` / ``sim.step`` / ``sim.rtol`` /
        ``sim.max_steps``) is written to an FMU parameter of the same name
        (``load.mass``, ``solver.method``, ...) if the FMU has one.
    controller : str or object
        Built-in name, ``path/file.py:Class`` or a controller object / class.
    plant_path : str or Path
        The plant FMU (FMI 2 or 3, Co-Simulation).
    mapping : dict, optional
        ehalab signal -> FMU variable: ``{"u": "pump.speed", "x": "cyl.x"}``;
        a value ``"name*factor"`` or ``(name, factor)`` gives SI = factor x FMU
        value (``"p1": "P_cap*1e5"`` for an FMU in bar). Signals: inputs
        ``u`` (required), ``f_ext``; outputs ``x`` (required), ``v``, ``a``,
        ``p1``, ``p2``, ``omega`` and the flows. Keys ``plant.<key>`` map
        scenario parameters to FMU parameters. Unmapped signals with the same
        name as an FMU variable are used as they are.

    Returns
    -------
    Result
        As :func:`ehalab.simulate`; columns the FMU does not provide are NaN
        (``v`` and ``a`` are then estimated by backward differences for the
        controller, ``p1``, ``p2``, ``omega`` given as 0).
    """
    sc = load_scenario(scenario)
    v = sc.values
    ts = float(v["sim.sample_time"])
    n = int(round(v["sim.duration"] / ts)) + 1
    if isinstance(controller, str) and controller in BUILTIN_CONTROLLERS:
        ctrl: Any = Builtin(controller, sc)
        label = controller
    else:
        if isinstance(controller, str):
            controller = load_controller(controller)
        ctrl = make_python_controller(controller, sc)
        label = getattr(ctrl, "name", type(ctrl).__name__)
    ref, load, cmd = (sc.signal(p) for p in ("reference", "load", "command"))
    r = np.zeros(4)
    sensor = _SensorModel(sc)
    cols = {name: np.full(n, np.nan) for name in sc.circuit.columns}
    plant = FMUPlant(plant_path, mapping, sc)
    done = 0
    prev_x = prev_v = None
    t = 0.0
    try:
        reset_controller(ctrl, label)
        try:
            plant.setup(0.0, (n - 1) * ts, 0.0, _core_value(load, 0.0))
        except Exception as exc:
            raise SimulationError(f"plant FMU {plant.path.name}: initialisation failed: "
                                  f"{_fmu_reason(exc, plant)}", 0.0) from None
        for j in range(n):
            t = j * ts
            fe = _core_value(load, t)
            plant.set_inputs(None, fe)
            y = plant.outputs()
            _core.lib.eha_signal_eval(C.byref(ref), t, _core.dptr(r))
            x = y["x"]
            vel = y.get("v")
            if vel is None:
                vel = 0.0 if prev_x is None else (x - prev_x) / ts
            acc = y.get("a")
            if acc is None:
                acc = 0.0 if prev_v is None else (vel - prev_v) / ts
            prev_x, prev_v = x, vel
            xm = sensor(x)
            m = Measurement(t, xm, vel, acc, y.get("p1", 0.0), y.get("p2", 0.0),
                            y.get("omega", 0.0), float(r[0]), float(r[1]), float(r[2]),
                            float(r[3]), _core_value(cmd, t))
            u = step_controller(ctrl, label, t, m, lambda y=y: dict(y))
            internals = checked_internals(ctrl, label, t) or {}
            plant.set_inputs(u, None)
            yr = plant.outputs()  # flows and omega with the command just decided
            cols["t"][j] = t
            for k, name in enumerate(("x_ref", "dx_ref", "ddx_ref", "dddx_ref")):
                cols[name][j] = r[k]
            for name, val in yr.items():
                cols[name][j] = val
            cols["u"][j] = u
            cols["f_ext"][j] = fe
            cols["x_meas"][j] = xm
            cols["u_raw"][j] = internals.get("u_raw", u)
            for name in ("s", "u_eq", "u_hit", "r_hat", "f_hat", "saturated"):
                cols[name][j] = internals.get(name, 0.0)
            done = j + 1
            if j + 1 < n:
                try:
                    # h = t_{k+1} - t_k is exact (Sterbenz), so the FMU lands on
                    # t_{k+1} = (k + 1) ts bit for bit, as the built-in loop does
                    plant.step(t, (j + 1) * ts - t)
                except Exception as exc:
                    raise SimulationError(f"plant FMU {plant.path.name}: step from t = {t:.6g} s "
                                          f"failed: {_fmu_reason(exc, plant)}", t) from None
    except SimulationError as exc:
        exc.partial = Result({k: c[:done].copy() for k, c in cols.items()}, sc, label, {})
        raise
    except KeyboardInterrupt:
        interrupted(Result({k: c[:done].copy() for k, c in cols.items()}, sc, label, {}))
    finally:
        plant.close()
    return Result(cols, sc, label, {})


def _core_value(sig, t: float) -> float:
    return float(_core.lib.eha_signal_value(C.byref(sig), float(t)))


def _fmu_reason(exc: Exception, plant: FMUPlant) -> str:
    msgs = "; ".join(m.strip() for m in plant.messages[-3:] if m.strip())
    return f"{exc}" + (f" (the FMU logged: {msgs})" if msgs else " (the FMU logged nothing)")
