"""The controller's side of the loop, whatever the plant: :class:`Measurement`, the
:class:`Controller` protocol, loading and building a Python controller, and each sample's
calls checked (a failure names the controller, the time, the state and the user's line)."""

from __future__ import annotations

import importlib.util
import math
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..model.scenario import (
    BUILTIN_CONTROLLERS,
    Scenario,
)
from .result import SimulationError, state_text

__all__ = ["Measurement", "Controller", "load_controller", "make_python_controller",
           "user_frame", "reset_controller", "step_controller", "checked_internals",
           "plant_command"]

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


def load_controller(spec: str):
    """Instantiate a user controller from ``path/to/file.py:ClassName``.

    Parameters
    ----------
    spec : str
        File path and class name separated by a colon.
    """
    if ":" not in spec:
        import difflib

        near = difflib.get_close_matches(spec.lower(), list(BUILTIN_CONTROLLERS), n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise ValueError(f"controller {spec!r}: expected a built-in name "
                         f"({', '.join(BUILTIN_CONTROLLERS)}) or path/to/file.py:ClassName{hint}")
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


def make_python_controller(obj: Any, scenario: Scenario):
    """The controller object of a Python controller given as an instance or a class (a
    class is built with ``from_scenario(scenario)`` if it has one, else with no arguments).

    Parameters
    ----------
    obj : object or type
        The controller, or its class; it must have ``reset()`` and ``step(t, m)``.
    scenario : Scenario
        The scenario a class is built from.
    """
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


_PKG = str(Path(__file__).resolve().parents[1])  # all of ehalab, not only sim/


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
                              f"{user_frame(exc)}: {exc}; state: {state_text(st)} (--debug "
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
                              f"(not a finite float); state: {state_text(st)}", t, st)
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
