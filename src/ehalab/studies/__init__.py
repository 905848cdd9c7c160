"""Studies at scale: parameter sweeps, Monte Carlo robustness and controller
auto-tuning, on all cores, on Dask or on any ``concurrent.futures`` executor,
with resumable Parquet results.

Runs are batched: each task carries many runs that ONE call of the C batch
runner (``eha_batch_run``) executes, metrics included, without returning to
Python per run. Results are written incrementally (one part file per finished
batch), so an interrupted study continues with ``resume=True``.

>>> from ehalab import studies
>>> res = studies.sweep("case1-step-100kg", "pid",
...                     vary=["plant.load.mass=80kg:160kg:9"],
...                     output="mass.parquet")             # doctest: +SKIP
>>> res.df[["plant.load.mass", "itae", "status"]]          # doctest: +SKIP

See ``docs/studies.md``.

May import: ``ehalab.paper`` (the report's style), ``ehalab.analysis``, ``ehalab.sim``,
``ehalab.model`` and the package's utilities.
"""

from __future__ import annotations

from ._batch import METRIC_UNITS, METRICS, batch_run, objective_text, prepare
from ._common import StudyResult, TuneResult
from ._exec import (
    EXECUTORS,
    Progress,
    SerialExecutor,
    StudyInterrupted,
    check_stop,
    cpu_count,
    interrupts,
    open_executor,
    quiet_worker,
)
from ._lock import StudyLockedError
from ._spec import (
    MAX_RUNS,
    Axis,
    Dist,
    Spaced,
    TuneParam,
    draw,
    parse_dist,
    parse_param,
    parse_vary,
    run_seed,
)
from ._store import CorruptPartError, StudyExistsError, read_results
from ._sweep import montecarlo, sweep
from ._tune import tune

__all__ = ["sweep", "montecarlo", "tune", "StudyResult", "TuneResult", "read_results",
           "METRICS", "METRIC_UNITS", "Axis", "Dist", "TuneParam", "parse_vary", "parse_dist",
           "parse_param", "run_seed", "draw", "prepare", "batch_run", "open_executor",
           "SerialExecutor", "Progress", "EXECUTORS", "StudyExistsError", "StudyLockedError",
           "CorruptPartError", "StudyInterrupted", "MAX_RUNS", "Spaced", "add_cli", "cpu_count",
           "objective_text", "interrupts", "check_stop", "quiet_worker"]


def add_cli(subparsers) -> None:
    """Register ``sweep``, ``montecarlo`` and ``tune`` on the ``ehalab`` command line.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``ehalab`` command's subparsers.
    """
    from ._cli import add_cli as _add

    _add(subparsers)
