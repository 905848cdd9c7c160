"""Closed-loop simulation: :func:`simulate` runs a scenario with a built-in
controller (the whole loop in C) or with a Python controller (the plant is
advanced one control period at a time, as an FMI co-simulation master does)."""

from __future__ import annotations

import ctypes as C
import threading
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..model import core as _core
from ..model.scenario import (
    BUILTIN_CONTROLLERS,
    Scenario,
    ScenarioError,
    load_scenario,
    start_warnings,
)
from .loop import Loop, controller_for
from .plant import Plant
from .result import CSV_COLUMNS, Result, interrupted
from .runwarnings import run_warnings

__all__ = ["simulate", "MAX_SAMPLES"]

#: most control samples in one run (each row holds every output column in float64)
MAX_SAMPLES = 2_000_000


def _warn_run(res: Result) -> None:
    for msg in run_warnings(res):  # cavitation, an accumulator empty or full
        warnings.warn(msg, RuntimeWarning, stacklevel=3)


def _warn_stiff(sc: Scenario, stats: dict[str, int]) -> None:
    if sc["sim.solver"] == "dopri5" and stats["stiff_hits"] > 0.2 * max(stats["steps"], 1):
        warnings.warn(
            f"the explicit dopri5 solver was stability-limited in {stats['stiff_hits']} of "
            f"{stats['steps']} steps: the model is stiff here (open valves); "
            "sim.solver = extrapolation is faster", RuntimeWarning, stacklevel=3)


def simulate(scenario: str | Path | Scenario | dict, controller: Any = None,
             overrides: dict[str, Any] | list[str] | None = None, plant: str | None = None,
             mapping: dict[str, str] | None = None, energy: bool = False) -> Result:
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
    energy : bool, optional
        Keep the energy ledger (:meth:`Result.energy`): every component's powers
        integrated by the solver beside the plant (the trajectory is bitwise the
        same; the run costs a little more).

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
        from .fmu_plant import simulate_fmu_plant

        return simulate_fmu_plant(sc, controller, plant, mapping)
    pl = Plant(sc, energy)
    for msg in start_warnings(sc):
        warnings.warn(msg, RuntimeWarning, stacklevel=2)
    out = np.zeros((n, len(pl.columns)))
    if isinstance(controller, str) and controller in BUILTIN_CONTROLLERS:
        from .controllers import Builtin

        ctrl = Builtin(controller, sc)  # validates the gains (key, value, limit)
        rc, done = _run_chunked(pl, ctrl, n, out)
        res = pl.result(out, done, controller)
        if rc:
            pl.raise_failure(rc, res)
        _warn_run(res)
        _warn_stiff(sc, res.stats)
        return res
    ctrl, label = controller_for(controller, sc)
    res = Loop(pl, ctrl, label).run(n, out, sc)
    _warn_run(res)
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
    from .._cancel import current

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
                interrupted(pl.result(out, st["j"], ctrl.name))
            raise
    if st["exc"] is not None:  # pragma: no cover
        raise st["exc"]
    return st["rc"], st["j"]


#: column of u in every row (the sim's columns lead each row, eha_sim.h)
_U = CSV_COLUMNS.index("u")
