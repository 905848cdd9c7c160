"""Closed-loop simulation: :func:`simulate` runs a scenario with a built-in
controller (the whole loop in C) or with a Python controller (the plant is
advanced one control period at a time, as an FMI co-simulation master does)."""

from __future__ import annotations

import ctypes as C
import importlib.util
import math
import threading
import time
import traceback
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from . import _core
from ._atomic import atomic_path, check_writable
from .scenario import (
    BUILTIN_CONTROLLERS,
    SOLVERS,
    Scenario,
    ScenarioError,
    load_scenario,
    start_warnings,
)

__all__ = ["simulate", "Result", "SimulationError", "SimulationInterrupted", "Controller",
           "Measurement", "CSV_COLUMNS", "load_controller", "Plant", "check_output_path",
           "plant_command", "step_controller", "reset_controller", "checked_internals",
           "user_frame", "interrupted"]

#: most control samples in one run (each row holds every output column in float64)
MAX_SAMPLES = 2_000_000

#: the columns every result starts with (SI units, pressures gauge)
CSV_COLUMNS = ["t", "x_ref", "x", "v", "p1", "p2", "omega", "u", "f_ext"]


class SimulationInterrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT) during a run. The run stops at the next control sample;
    ``partial`` holds the rows computed before, ``t`` the last recorded time.

    Parameters
    ----------
    message : str
        What was interrupted.
    t : float
        Last recorded time [s].
    partial : Result, optional
        The rows computed before.
    """

    def __init__(self, message: str, t: float = math.nan, partial: Result | None = None):
        super().__init__(message)
        self.t = t
        self.partial = partial


class SimulationError(RuntimeError):
    """A run diverged or left the physical range. ``t`` and ``state`` say where.

    Parameters
    ----------
    message : str
        What failed, with the time and the state.
    t : float
        Time of the failure [s].
    state : dict, optional
        Dynamic states at the failure (SI units).
    partial : Result, optional
        The rows computed before the failure.
    """

    def __init__(self, message: str, t: float = math.nan, state: dict | None = None,
                 partial: Result | None = None):
        super().__init__(message)
        self.t = t
        self.state = state or {}
        self.partial = partial


@dataclass(frozen=True)
class Measurement:
    """What a controller sees at a sample (SI units; ideal sensors except x,
    which carries the scenario's sensor noise and quantisation).

    Attributes
    ----------
    t : float
        Sample time [s].
    x, v, a : float
        Piston position [m], velocity [m/s] and acceleration [m/s^2].
    p1, p2 : float
        Cap-side and rod-side pressures, gauge [Pa].
    omega : float
        Pump shaft speed [rad/s].
    x_ref, dx_ref, ddx_ref, dddx_ref : float
        Reference and its first three derivatives [m, m/s, m/s^2, m/s^3].
    cmd : float
        Open-loop command at this sample [rad/s].
    """

    t: float
    x: float
    v: float
    a: float
    p1: float
    p2: float
    omega: float
    x_ref: float
    dx_ref: float
    ddx_ref: float
    dddx_ref: float
    cmd: float


@runtime_checkable
class Controller(Protocol):
    """The protocol of a user's controller.

    ``reset()`` is called once before a run; ``step(t, measurement)`` once per
    control sample and returns the commanded pump speed u [rad/s] (saturated
    to the servo limit by the plant). An optional attribute ``internals``
    (dict of floats, keys among ``s, u_eq, u_hit, r_hat, f_hat``) is recorded.
    """

    def reset(self) -> None: ...

    def step(self, t: float, measurement: Measurement) -> float:
        """One control sample.

        Parameters
        ----------
        t : float
            Sample time [s].
        measurement : Measurement
            What the sensors give at ``t``.

        Returns
        -------
        float
            Commanded pump speed u [rad/s], held until the next sample.
        """
        ...


def check_output_path(path: str | Path) -> Path:
    """Check, before a run, that ``path`` can take a result: a known extension
    (``.csv``, ``.parquet``, ``.mat``) and a file that can be created in its
    directory (a symlink is followed).

    Parameters
    ----------
    path : str or Path
        The output file.
    """
    p = Path(path)
    exts = (".csv", ".parquet", ".mat")
    if p.suffix.lower() not in exts:
        raise ValueError(f"output file {str(path)!r}: extension {p.suffix!r} is not one of "
                         f"{', '.join(exts)}")
    check_writable(p)
    return p


@dataclass
class Result:
    """Time series of one run, one row per control sample.

    Attributes
    ----------
    data : dict of str to ndarray
        Columns (see :data:`CSV_COLUMNS` first, then internals and flows).
    scenario : Scenario
        The scenario that was run.
    controller : str
        Controller label.
    stats : dict
        Solver statistics (steps, rejected, rhs_evals, jac_evals, stiff_hits).
    """

    data: dict[str, np.ndarray]
    scenario: Scenario
    controller: str
    stats: dict[str, int] = field(default_factory=dict)

    def __getitem__(self, key: str) -> np.ndarray:
        return self.data[key]

    @property
    def t(self) -> np.ndarray:
        """Sample times [s]."""
        return self.data["t"]

    def columns(self) -> list[str]:
        """Column names, the contract columns first."""
        return CSV_COLUMNS + [c for c in self.data if c not in CSV_COLUMNS]

    def to_dataframe(self):
        """The result as a pandas DataFrame (columns as :meth:`columns`)."""
        import pandas as pd

        return pd.DataFrame({c: self.data[c] for c in self.columns()})

    def to_csv(self, path: str | Path) -> Path:
        """Write a CSV file (SI units, pressures gauge), atomically: a header row of column
        names, then one row per sample, ``%.10g``, NaN as an empty field (the
        text pandas writes with ``float_format="%.10g"``, without importing it),
        and its units sidecar ``<file>.csv-metadata.json`` (docs/results.md).

        Parameters
        ----------
        path : str or Path
            The ``.csv`` file.
        """
        from .runfile import write_csv_text

        cols = self.columns()
        table = np.column_stack([np.asarray(self.data[c], dtype=float) for c in cols])
        row = ",".join(["%.10g"] * len(cols))
        lines = [",".join(cols)]
        lines += [row % tuple(r) for r in table.tolist()]
        text = "\n".join(lines) + "\n"
        if not np.isfinite(table).all():
            text = _blank_nan(text)
        return write_csv_text(path, text, cols, f"{self.scenario.name} / {self.controller}",
                              self.scenario.circuit)

    def to_parquet(self, path: str | Path) -> Path:
        """Write a Parquet file, each column's unit in the schema metadata (docs/results.md).

        Parameters
        ----------
        path : str or Path
            The ``.parquet`` file.
        """
        from .runfile import write_parquet

        return write_parquet(self.to_dataframe(), path, f"{self.scenario.name} / {self.controller}",
                             self.scenario.circuit)

    def to_mat(self, path: str | Path) -> Path:
        """Write a MATLAB ``.mat`` file with one variable per column.

        Parameters
        ----------
        path : str or Path
            The ``.mat`` file.
        """
        from scipy.io import savemat

        with atomic_path(path) as tmp:
            savemat(tmp, {c: self.data[c] for c in self.columns()})
        return Path(path)

    def save(self, path: str | Path) -> Path:
        """Write by extension: ``.csv``, ``.parquet`` or ``.mat``.

        Parameters
        ----------
        path : str or Path
            The output file.
        """
        check_output_path(path)
        writers = {".csv": self.to_csv, ".parquet": self.to_parquet, ".mat": self.to_mat}
        return writers[Path(path).suffix.lower()](path)

    def metrics(self, t_start: float | None = None) -> dict[str, float]:
        """Standard metrics of :mod:`ehalab.metrics` for this run (the same keys
        for every scenario, as the studies tabulate them; :meth:`summary` has
        the figures that fit the scenario: overshoot and settling of a step ...).

        Parameters
        ----------
        t_start : float, optional
            Start of the evaluation window [s].
        """
        from . import metrics

        d = self.data
        # the hydraulic energy needs pressures and pump flow (a third-party plant FMU
        # may not provide them: those columns are NaN, and the energy is left out)
        hyd = all(k in d and np.all(np.isfinite(d[k])) for k in ("p1", "p2", "q_pump"))
        return metrics.summary(d["t"], d["x_ref"], d["x"], d["u"], t_start=t_start,
                               p1=d["p1"] if hyd else None, p2=d["p2"] if hyd else None,
                               q_pump=d["q_pump"] if hyd else None)

    def summary(self):
        """The summary that fits the scenario, with units (:mod:`ehalab.summary`):
        step: overshoot, settling and rise time, steady error; sine: steady
        max ``|e|`` and RMSE; open loop: speeds and pressures. ``print(res.summary())``;
        ``.values()`` gives the figures in SI units, ``.steps`` each step's."""
        from .summary import summarize

        return summarize(self)

    def plot(self, signals: list[str] | None = None, path: str | Path | None = None):
        """Position against reference, tracking error, pump speed and pressures
        (or the named ``signals``), units on every axis.

        Parameters
        ----------
        signals : list of str, optional
            Columns to draw (``e`` = tracking error), default
            :data:`ehalab.runplot.DEFAULT_SIGNALS`.
        path : str or Path, optional
            Also write the figure there (``.png``, ``.pdf`` or ``.svg``).

        Returns
        -------
        matplotlib.figure.Figure
            The figure (shown inline in a notebook).
        """
        from .columns import units_of
        from .runplot import figure, save_figure

        fig = figure(self.data, signals, units_of(list(self.data), self.scenario.circuit),
                     title=f"{self.scenario.name} / {self.controller}")
        if path is not None:
            save_figure(fig, path)
        return fig


def _blank_nan(text: str) -> str:
    """Empty fields for NaN in CSV text made with ``%g`` (pandas' ``na_rep``)."""
    import re

    return re.sub(r"(?<![^,\n])nan(?![^,\n])", "", text)


def _failure_message(rc: int, t: float, y: np.ndarray, names: list[str],
                     sc: Scenario | None = None) -> str:
    """The message of a failed run: time, cause, the dynamic state ``y`` (``names``)."""
    hint = ""
    if rc == 5 and sc is not None:
        hint = " (" + _step_hint(sc) + ")"
    return (f"simulation failed at t = {t:.6g} s: {_core.status_name(rc)}{hint}; "
            f"state: {_state_text(dict(zip(names, y)))}")


def _step_hint(sc: Scenario) -> str:
    """What to change when the integrator ran out of steps: the limit, the step,
    and other solvers than the one that failed."""
    v = sc.values
    solver, h, ms, ts = v["sim.solver"], v["sim.step"], int(v["sim.max_steps"]), v["sim.sample_time"]
    if solver == "rk4":
        need = ts / h
        return (f"rk4 with sim.step = {h:g} s takes {need:.6g} steps per sample of {ts:g} s, "
                f"and sim.max_steps = {ms} allows at most {ms}: raise sim.max_steps, use a "
                "larger sim.step, or an adaptive solver (sim.solver = extrapolation)")
    others = {"dopri5": "extrapolation (stiff)", "extrapolation": "dopri5 or rk4"}[solver]
    return (f"{solver} needed more than sim.max_steps = {ms} steps in one sample, or its step "
            f"fell below the minimum: raise sim.max_steps, loosen sim.rtol = {v['sim.rtol']:g}, "
            f"try sim.solver = {others}, or check the model for a divergence (sim.step = {h:g} s "
            "is only the first step)")


class Plant:
    """The C plant with its solver, signals and sensor: a thin, stateful
    wrapper over ``eha_sim`` advanced one control period at a time.

    Parameters
    ----------
    scenario : Scenario
        Validated scenario (plant, signals, sim and sensor keys are used).
    """

    def __init__(self, scenario: Scenario):
        v = scenario.values
        self.scenario = scenario
        self.model = scenario.circuit.model
        #: result columns of this circuit
        self.columns = self.model.columns
        #: names of the dynamic states (the order of the core's state vector)
        self.state_names = self.model.state_names[: self.model.n_dyn]
        self._plant = self.model.instance(scenario.plant_vector())
        self._solver = _core.buffer(1)
        rc = _core.lib.eha_solver_init(self._solver, SOLVERS[v["sim.solver"]], v["sim.step"],
                                       v["sim.rtol"])
        if rc:
            raise ValueError(f"sim.solver/sim.step/sim.rtol: {_core.status_name(rc)}")
        _core.lib.eha_solver_set_limits(self._solver, 1e-13, 0.0, int(v["sim.max_steps"]))
        self._sigs = [scenario.signal(p) for p in ("reference", "load", "command")]
        self._sim = _core.buffer(4)
        self.ts = v["sim.sample_time"]
        rc = _core.lib.eha_sim_init(self._sim, self._plant, self._solver,
                                    *[C.byref(s) for s in self._sigs], 0.0, self.ts)
        if rc:
            raise ValueError(f"reference/load/command signal: {_core.status_name(rc)}")
        _core.lib.eha_sim_set_sensor(self._sim, v["sensor.position_noise"],
                                     v["sensor.position_quantum"], int(v["sensor.seed"]))
        self.n_samples = int(round(v["sim.duration"] / self.ts)) + 1
        self._meas = _core.Meas()

    @property
    def sim(self):
        """The raw ``eha_sim`` buffer (for the C loop)."""
        return self._sim

    def state(self) -> np.ndarray:
        """Full state vector (dynamic states then quadratures)."""
        y = np.zeros(self.model.n_state)
        _core.lib.eha_sim_state(self._sim, _core.dptr(y), self.model.n_state)
        return y

    def time(self) -> float:
        """Time of the current sample [s]."""
        return _core.lib.eha_sim_time(self._sim)

    def measure(self) -> Measurement:
        """Measurement at the current sample."""
        m = self._meas
        rc = _core.lib.eha_sim_measure(self._sim, C.byref(m))
        if rc:
            self._raise(rc)
        return Measurement(m.t, m.x, m.v, m.a, m.p1, m.p2, m.omega, m.r[0], m.r[1], m.r[2],
                           m.r[3], m.cmd)

    def record(self, u: float, row: np.ndarray, internals: dict | None = None) -> None:
        """Fill one output row for command ``u`` at the current sample.

        Parameters
        ----------
        u : float
            Command [rad/s].
        row : ndarray
            The row to fill (``len(self.columns)`` floats).
        internals : dict, optional
            The controller's internals to record.
        """
        out = None
        if internals:
            o = _core.CtrlOut()
            for k, val in internals.items():
                setattr(o, k, val)
            out = C.byref(o)
        rc = _core.lib.eha_sim_record(self._sim, float(u), out, _core.dptr(row))
        if rc:
            self._raise(rc)

    def advance(self, u: float) -> None:
        """Hold ``u`` and integrate to the next sample.

        Parameters
        ----------
        u : float
            Command held over the sample period [rad/s].
        """
        rc = _core.lib.eha_sim_apply(self._sim, float(u))
        if rc:
            self._raise(rc)

    def stats(self) -> dict[str, int]:
        """Solver statistics so far."""
        st = (C.c_long * 5)()
        _core.lib.eha_sim_stats(self._sim, st)
        return dict(zip(["steps", "rejected", "rhs_evals", "jac_evals", "stiff_hits"], st))

    def failure(self) -> tuple[int, float, np.ndarray]:
        """(status, time, dynamic state) of the last failure."""
        t = C.c_double()
        y = np.zeros(self.model.n_dyn)
        rc = _core.lib.eha_sim_failure(self._sim, C.byref(t), _core.dptr(y), self.model.n_dyn)
        return rc, t.value, y

    def _raise(self, rc: int, partial: Result | None = None) -> None:
        frc, t, y = self.failure()
        if not frc:
            t, y = self.time(), self.state()[: self.model.n_dyn]
        raise SimulationError(_failure_message(rc, t, y, self.state_names, self.scenario), t,
                              dict(zip(self.state_names, y)), partial)


def load_controller(spec: str):
    """Instantiate a user controller from ``path/to/file.py:ClassName``.

    Parameters
    ----------
    spec : str
        File path and class name separated by a colon.
    """
    if ":" not in spec:
        raise ValueError(f"controller {spec!r}: expected a built-in name "
                         f"({', '.join(BUILTIN_CONTROLLERS)}) or path/to/file.py:ClassName")
    path, cls = spec.rsplit(":", 1)
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"controller {spec!r}: file {path!r} does not exist")
    modspec = importlib.util.spec_from_file_location(p.stem, p)
    if modspec is None or modspec.loader is None:
        raise ValueError(f"controller {spec!r}: {path!r} is not a Python file")
    mod = importlib.util.module_from_spec(modspec)
    try:
        modspec.loader.exec_module(mod)
    except Exception as exc:
        raise ValueError(f"controller {spec!r}: importing {path!r} failed{user_frame(exc)}: "
                         f"{type(exc).__name__}: {exc}") from exc
    if not hasattr(mod, cls):
        raise ValueError(f"controller {spec!r}: {path!r} has no class {cls!r}")
    return getattr(mod, cls)


def _make_python_controller(obj: Any, scenario: Scenario):
    if isinstance(obj, type):
        # a class: built from the scenario if it knows how, else with no arguments
        try:
            obj = obj.from_scenario(scenario) if hasattr(obj, "from_scenario") else obj()
        except Exception as exc:
            raise ValueError(
                f"controller class {obj.__name__}: could not be built{user_frame(exc)} "
                f"({type(exc).__name__}: {exc}); give it a from_scenario(scenario) classmethod "
                "or defaults for every constructor argument, or pass an instance") from exc
    if not (hasattr(obj, "reset") and hasattr(obj, "step")):
        raise TypeError(f"controller {obj!r}: needs reset() and step(t, measurement) -> u")
    return obj




def _state_dict(pl: Plant) -> dict[str, float]:
    return dict(zip(pl.state_names, pl.state()[: pl.model.n_dyn]))


def _state_text(state: dict[str, float]) -> str:
    units = {"x": "m", "v": "m/s", "a": "m/s^2", "p1": "Pa", "p2": "Pa", "omega": "rad/s",
             "omega_dot": "rad/s^2"}
    return ", ".join(f"{k} = {v:.6g} {units.get(k, '')}".rstrip() for k, v in state.items())


_PKG = str(Path(__file__).resolve().parent)


def user_frame(exc: BaseException) -> str:
    """Where a user's code raised: `` in step() at my_controller.py:42`` (the
    deepest frame outside ehalab; for a syntax error its file and line), or ``""``.

    Parameters
    ----------
    exc : BaseException
        The exception, with its traceback.
    """
    if isinstance(exc, SyntaxError) and exc.filename:
        return f" at {exc.filename}:{exc.lineno}"
    frames = [f for f in traceback.extract_tb(exc.__traceback__)
              if not str(Path(f.filename).resolve()).startswith(_PKG)]
    if not frames:
        return ""
    f = frames[-1]
    return f" in {f.name}() at {f.filename}:{f.lineno}"


def reset_controller(ctrl: Any, label: str) -> None:
    """``ctrl.reset()``, a failure reported as :class:`SimulationError` naming the user's line.

    Parameters
    ----------
    ctrl : object
        The controller.
    label : str
        Its name in messages.
    """
    try:
        ctrl.reset()
    except SimulationError:
        raise
    except Exception as exc:
        raise SimulationError(f"controller {label}: reset() raised {type(exc).__name__}"
                              f"{user_frame(exc)}: {exc}", 0.0) from exc


def step_controller(ctrl: Any, label: str, t: float, m: Measurement,
                    state: Callable[[], dict[str, float]]) -> float:
    """One controller sample, checked: the command as a finite float, or a
    :class:`SimulationError` naming the controller, the time and the plant state
    (``state()`` gives it, evaluated only on failure).

    Parameters
    ----------
    ctrl : object
        The controller (``step(t, m)``).
    label : str
        Its name in messages.
    t : float
        Sample time [s].
    m : Measurement
        The measurement.
    state : callable
        Returns the plant state (for the message).
    """
    try:
        raw = ctrl.step(t, m)
    except SimulationError:
        raise
    except Exception as exc:
        st = state()
        raise SimulationError(f"controller {label} raised {type(exc).__name__} at t = {t:.6g} s"
                              f"{user_frame(exc)}: {exc}; state: {_state_text(st)} (--debug "
                              "shows the traceback)", t, st) from exc
    if isinstance(raw, np.ndarray) and raw.size == 1:
        raw = raw.reshape(()).item()
    if isinstance(raw, (bool, np.bool_)) or not isinstance(raw, (int, float, np.integer,
                                                                   np.floating)):
        raise SimulationError(f"controller {label} returned {raw!r} ({type(raw).__name__}) at "
                              f"t = {t:.6g} s: step() must return a number, the pump speed "
                              "command in rad/s", t, state())
    try:
        u = float(raw)
    except OverflowError:  # an int beyond the float range, e.g. 10**400
        u = math.inf if raw > 0 else -math.inf
    if not math.isfinite(u):
        st = state()
        raise SimulationError(f"controller {label} returned u = {_short(raw)} at t = {t:.6g} s "
                              f"(not a finite float); state: {_state_text(st)}", t, st)
    return u


def _short(x: Any) -> str:
    text = repr(x)
    return text if len(text) <= 40 else f"{text[:20]}...({len(text)} digits)"


_INTERNALS = ("s", "u_eq", "u_hit", "r_hat", "f_hat", "u_raw", "saturated")


def checked_internals(obj: Any, label: str, t: float) -> dict | None:
    """A Python controller's ``internals`` dict, checked: known keys, finite numbers
    (``saturated`` 0 or 1); anything else is a :class:`SimulationError` naming
    the controller, the key and the time.

    Parameters
    ----------
    obj : object
        The controller.
    label : str
        Its name in messages.
    t : float
        Sample time [s].
    """
    try:
        internals = getattr(obj, "internals", None)
    except Exception as exc:
        raise SimulationError(f"controller {label}: reading its internals at t = {t:.6g} s "
                              f"raised {type(exc).__name__}: {exc}", t) from exc
    if internals is None:
        return None
    if not isinstance(internals, dict):
        raise SimulationError(f"controller {label}: internals at t = {t:.6g} s is a "
                              f"{type(internals).__name__}, not a dict of numbers (keys among "
                              f"{', '.join(_INTERNALS)})", t)
    out = {}
    for k, v in internals.items():
        if k not in _INTERNALS:
            raise SimulationError(f"controller {label}: internals key {k!r} at t = {t:.6g} s is "
                                  f"not one of {', '.join(_INTERNALS)}", t)
        v = v.reshape(()).item() if isinstance(v, np.ndarray) and v.size == 1 else v
        if isinstance(v, (str, bytes)) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise SimulationError(f"controller {label}: internals[{k!r}] = {_short(v)} at t = "
                                  f"{t:.6g} s is not a number", t)
        try:
            x = float(v)
        except OverflowError:
            x = math.inf
        if not math.isfinite(x):
            raise SimulationError(f"controller {label}: internals[{k!r}] = {_short(v)} at t = "
                                  f"{t:.6g} s (the recorded internals must be finite floats)", t)
        if k == "saturated":
            if x not in (0.0, 1.0):
                raise SimulationError(f"controller {label}: internals['saturated'] = {_short(v)} "
                                      f"at t = {t:.6g} s must be 0 or 1", t)
            x = int(x)
        out[k] = x
    return out


def plant_command(u: float, u_max: float, internals: dict | None) -> tuple[float, dict]:
    """What the plant receives from a Python controller's command ``u``: the
    servo's speed limit applied. Returns ``(u_applied, internals)`` with
    ``u_raw`` (the controller's own, if it gave one, else ``u``) and
    ``saturated`` (1 if the controller said so or the limit cut ``u``).

    Parameters
    ----------
    u : float
        The controller's command [rad/s].
    u_max : float
        The servo's speed limit [rad/s].
    internals : dict or None
        The controller's checked internals.
    """
    out = dict(internals or {})
    applied = min(max(u, -u_max), u_max)
    out.setdefault("u_raw", u)
    out["saturated"] = int(out.get("saturated", 0) or applied != u)
    return applied, out


def _warn_stiff(sc: Scenario, stats: dict[str, int]) -> None:
    if sc["sim.solver"] == "dopri5" and stats["stiff_hits"] > 0.2 * max(stats["steps"], 1):
        warnings.warn(
            f"the explicit dopri5 solver was stability-limited in {stats['stiff_hits']} of "
            f"{stats['steps']} steps: the model is stiff here (open valves); "
            "sim.solver = extrapolation is faster", RuntimeWarning, stacklevel=3)


def _columns(out: np.ndarray, n: int, names: list[str]) -> dict[str, np.ndarray]:
    return {name: out[:n, i].copy() for i, name in enumerate(names)}


def simulate(scenario: str | Path | Scenario | dict, controller: Any = None,
             overrides: dict[str, Any] | list[str] | None = None, plant: str | None = None,
             mapping: dict[str, str] | None = None) -> Result:
    """Run a scenario in closed loop.

    Parameters
    ----------
    scenario : str, Path, Scenario or dict
        Bundled name, TOML path, scenario or dict (see :func:`ehalab.load_scenario`).
    controller : str or object, optional
        A built-in name (``openloop``, ``pid``, ``smc``, ``asmc``, ``afsmc``), a
        ``path/to/file.py:ClassName`` spec, or an object (or class) with the
        :class:`Controller` protocol. Default: the scenario's
        ``default_controller`` key.
    overrides : dict or list of str, optional
        Dotted-key overrides with units, e.g. ``{"plant.load.mass": "130 kg"}``.
    plant : str, optional
        Path to a plant FMU to drive instead of the built-in C plant
        (see ``docs/fmi.md``).
    mapping : dict, optional
        FMU variable names for ehalab's signals, with ``plant``.

    Returns
    -------
    Result
        One row per control sample, from t = 0 to ``sim.duration``.

    Raises
    ------
    SimulationError
        If the run diverges or leaves the physical range (names the time and state;
        ``partial`` holds the rows computed before).
    ScenarioError
        For invalid scenario keys or values.
    """
    sc = load_scenario(scenario, overrides)
    if controller is None:
        controller = sc["default_controller"]
    n = int(round(sc["sim.duration"] / sc["sim.sample_time"])) + 1
    if n > MAX_SAMPLES:
        raise ScenarioError(
            f"sim.duration = {sc['sim.duration']:g} s with sim.sample_time = "
            f"{sc['sim.sample_time']:g} s gives {n} samples; the limit is {MAX_SAMPLES} "
            f"({MAX_SAMPLES * len(sc.circuit.columns) * 8 / 1e9:.1f} GB of results): shorten the run or "
            "sample less often")
    if plant is not None:
        from .fmi import simulate_fmu_plant

        return simulate_fmu_plant(sc, controller, plant, mapping)
    pl = Plant(sc)
    for msg in start_warnings(sc):
        warnings.warn(msg, RuntimeWarning, stacklevel=2)
    out = np.zeros((n, len(pl.columns)))
    if isinstance(controller, str) and controller in BUILTIN_CONTROLLERS:
        from .controllers import Builtin

        ctrl = Builtin(controller, sc)  # validates the gains (key, value, limit)
        rc, done = _run_chunked(pl, ctrl, n, out)
        res = Result(_columns(out, done, pl.columns), sc, controller, pl.stats())
        if rc:
            pl._raise(rc, res)
        _warn_stiff(sc, res.stats)
        return res
    if isinstance(controller, str):
        controller = load_controller(controller)
    obj = _make_python_controller(controller, sc)
    label = getattr(obj, "name", type(obj).__name__)
    # the pump-speed limit; a circuit without a servo limits its command itself
    u_max = sc.values.get("plant.servo.max_speed", math.inf)
    done = 0
    try:
        reset_controller(obj, label)
        for j in range(n):
            m = pl.measure()
            u = step_controller(obj, label, m.t, m, lambda: _state_dict(pl))
            u, internals = plant_command(u, u_max, checked_internals(obj, label, m.t))
            pl.record(u, out[j], internals)
            done = j + 1
            if j + 1 < n:
                pl.advance(u)
    except SimulationError as exc:
        exc.partial = Result(_columns(out, done, pl.columns), sc, label, pl.stats())
        raise
    except KeyboardInterrupt:
        interrupted(Result(_columns(out, done, pl.columns), sc, label, pl.stats()))
    res = Result(_columns(out, n, pl.columns), sc, label, pl.stats())
    _warn_stiff(sc, res.stats)
    return res


#: wall time one call into the C loop aims at
_CHUNK_SECONDS = 0.02


def _run_chunked(pl: Plant, ctrl, n: int, out: np.ndarray) -> tuple[int, int]:
    """``eha_sim_run`` in chunks of samples sized to ~20 ms of wall time, with a
    stop check between chunks. The chunks give bitwise the rows of one call: each
    chunk records its samples, then the plant is advanced past the last one with
    the command just recorded, exactly as the single loop does.

    Called from the main thread, the chunks run in a worker thread while the main
    thread waits, so Ctrl-C (SIGINT) is seen at once even inside a long C call:
    the run stops, :class:`SimulationInterrupted` carries the rows complete so
    far, and the worker ends after its current chunk. Returns (status, rows)."""
    st = {"j": 0, "rc": 0, "stop": False, "exc": None}
    from ._cancel import current

    cancel = current()  # the caller's check (a studio request's deadline), between chunks

    def work() -> None:
        done = C.c_long(0)
        chunk = 1
        try:
            while st["j"] < n and not st["stop"]:
                if cancel is not None:
                    cancel()
                j = st["j"]
                m = min(chunk, n - j)
                t0 = time.perf_counter()
                rc = _core.lib.eha_sim_run(pl.sim, ctrl.buffer, m, _core.dptr(out[j:]),
                                           C.byref(done))
                j += done.value
                if not rc and j < n:
                    rc = _core.lib.eha_sim_apply(pl.sim, float(out[j - 1, _U]))  # u
                st["j"], st["rc"] = j, rc
                if rc:
                    return
                dt = time.perf_counter() - t0
                grow = 2 * chunk if dt <= 0 else int(chunk * _CHUNK_SECONDS / dt)
                chunk = max(1, min(grow, 2 * chunk, 1 << 16))
        except BaseException as exc:  # pragma: no cover - reported to the caller
            st["exc"] = exc

    if threading.current_thread() is not threading.main_thread():
        work()  # signals go to the main thread anyway
    else:
        th = threading.Thread(target=work, name="ehalab-sim", daemon=True)
        th.start()
        try:
            while th.is_alive():
                th.join(0.1)
        except BaseException as exc:
            st["stop"] = True
            if isinstance(exc, KeyboardInterrupt):
                interrupted(Result(_columns(out, st["j"], pl.columns), pl.scenario, ctrl.name,
                                   pl.stats()))
            raise
    if st["exc"] is not None:  # pragma: no cover
        raise st["exc"]
    return st["rc"], st["j"]


#: column of u in every row (the sim's columns lead each row, eha_sim.h)
_U = CSV_COLUMNS.index("u")


def interrupted(partial: Result) -> None:
    """Raise :class:`SimulationInterrupted` for Ctrl-C, with ``partial``.

    Parameters
    ----------
    partial : Result
        The rows computed before the interruption.
    """
    t = float(partial.t[-1]) if len(partial.t) else 0.0
    raise SimulationInterrupted(
        f"interrupted at t = {t:.6g} s of {partial.scenario['sim.duration']:g} s "
        f"({len(partial.t)} samples done)", t, partial) from None
