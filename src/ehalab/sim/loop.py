"""The closed loop, written once, over any plant with the :class:`LoopPlant` protocol
(the C plant :class:`~ehalab.sim.plant.Plant`, a plant FMU
:class:`~ehalab.sim.fmu_plant.FMULoopPlant`).

At sample k (t_k = t0 + k T_s) the plant is measured, the controller computes u_k, the
plant applies its command limit, row k is recorded, then the plant advances to t_{k+1}
with u_k held. This is ``eha_sim_run``'s sequence in ``core/src/eha_sim.c``, which runs
the same loop in C for a built-in controller on the C plant (bitwise the same rows,
``tests/test_controllers.py``); every Python-side loop (:func:`ehalab.simulate` with a
Python controller or a plant FMU, :func:`ehalab.linearize`'s run to the operating point)
is :class:`Loop`.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..model.scenario import BUILTIN_CONTROLLERS, Scenario
from .control import (
    Measurement,
    checked_internals,
    load_controller,
    make_python_controller,
    reset_controller,
    step_controller,
)
from .result import Result, SimulationError, interrupted

__all__ = ["LoopPlant", "Loop", "controller_for", "columns_of"]


@runtime_checkable
class LoopPlant(Protocol):
    """What :class:`Loop` needs of a plant. Every call that fails raises
    :class:`~ehalab.SimulationError` naming the time (and the state where known)."""

    #: the result columns, the order of a recorded row
    columns: list[str]

    def start(self) -> None:
        """Initialise for the first sample (called once, after the controller's reset)."""

    def measure(self) -> Measurement:
        """The measurement at the current sample."""

    def command(self, u: float, internals: dict | None) -> tuple[float, dict | None]:
        """The command the plant applies for the controller's ``u`` (its limit) and the
        internals to record (``u_raw``, ``saturated``).

        Parameters
        ----------
        u : float
            The controller's command.
        internals : dict or None
            The controller's checked internals.
        """

    def record(self, u: float, row: np.ndarray, internals: dict | None) -> None:
        """Fill the result row of the current sample for the applied command ``u``.

        Parameters
        ----------
        u : float
            The applied command.
        row : ndarray
            ``len(columns)`` floats.
        internals : dict or None
            What :meth:`command` returned.
        """

    def advance(self, u: float) -> None:
        """Hold ``u`` and go to the next sample.

        Parameters
        ----------
        u : float
            The applied command.
        """

    def state_dict(self) -> dict[str, float]:
        """The plant state now, for an error message."""

    def stats(self) -> dict[str, int]:
        """Solver statistics so far (empty where the plant keeps none)."""


def controller_for(controller: Any, scenario: Scenario) -> tuple[Any, str]:
    """The controller object for ``controller`` and its name in messages and results.

    Parameters
    ----------
    controller : str or object
        A built-in name (a :class:`~ehalab.sim.controllers.Builtin` is made, its gains
        from ``scenario``), a ``path/to/file.py:ClassName`` spec, or a controller object
        or class.
    scenario : Scenario
        The scenario (gains, ``from_scenario``).
    """
    if isinstance(controller, str) and controller in BUILTIN_CONTROLLERS:
        from .controllers import Builtin

        return Builtin(controller, scenario), controller
    if isinstance(controller, str):
        controller = load_controller(controller)
    obj = make_python_controller(controller, scenario)
    return obj, getattr(obj, "name", type(obj).__name__)


def columns_of(out: np.ndarray, n: int, names: list[str]) -> dict[str, np.ndarray]:
    """The first ``n`` rows of ``out`` as named columns (copies).

    Parameters
    ----------
    out : ndarray
        Rows x columns.
    n : int
        Rows to keep.
    names : list of str
        The columns' names.
    """
    return {name: out[:n, i].copy() for i, name in enumerate(names)}


class Loop:
    """A controller in closed loop with a plant.

    Parameters
    ----------
    plant : LoopPlant
        The plant.
    ctrl : object
        The controller (``reset()``, ``step(t, m)``, optionally ``internals``).
    label : str
        Its name in messages and in the result.
    """

    def __init__(self, plant: LoopPlant, ctrl: Any, label: str):
        self.plant, self.ctrl, self.label = plant, ctrl, label

    def start(self) -> None:
        """Reset the controller, then start the plant."""
        reset_controller(self.ctrl, self.label)
        self.plant.start()

    def sample(self, row: np.ndarray) -> float:
        """One sample: measure, control, limit, record into ``row``; the applied command.

        Parameters
        ----------
        row : ndarray
            The result row to fill.
        """
        pl, ctrl, label = self.plant, self.ctrl, self.label
        m = pl.measure()
        u = step_controller(ctrl, label, m.t, m, pl.state_dict)
        u, internals = pl.command(u, checked_internals(ctrl, label, m.t))
        pl.record(u, row, internals)
        return u

    def run(self, n: int, out: np.ndarray, scenario: Scenario) -> Result:
        """``n`` samples into ``out`` (n rows), the plant advanced between them.

        A :class:`~ehalab.SimulationError` carries the rows done before it as
        ``partial``; Ctrl-C raises :class:`~ehalab.SimulationInterrupted` with them.

        Parameters
        ----------
        n : int
            Samples.
        out : ndarray
            ``n`` x ``len(plant.columns)`` floats, filled row by row.
        scenario : Scenario
            The scenario (kept in the result).
        """
        done = 0
        try:
            self.start()
            for j in range(n):
                u = self.sample(out[j])
                done = j + 1
                if j + 1 < n:
                    self.plant.advance(u)
        except SimulationError as exc:
            exc.partial = self._result(out, done, scenario)
            raise
        except KeyboardInterrupt:
            interrupted(self._result(out, done, scenario))
        return self._result(out, n, scenario)

    def _result(self, out: np.ndarray, n: int, scenario: Scenario) -> Result:
        make = getattr(self.plant, "result", None)  # the C plant: its peak and ledger too
        if make is not None:
            return make(out, n, self.label)
        return Result(columns_of(out, n, self.plant.columns), scenario, self.label,
                      self.plant.stats())
