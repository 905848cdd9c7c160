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

import itertools
import math
import tempfile
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..model import core as _core
from ..model.scenario import Scenario, ScenarioError, load_scenario
from ..model.scenario import circuit_schema as _scenario_schema
from ._batch import METRIC_UNITS, METRICS, Task, batch_run, prepare, run_task
from ._exec import (
    EXECUTORS,
    Progress,
    SerialExecutor,
    StudyInterrupted,
    check_executor,
    check_stop,
    cpu_count,
    interrupts,
    open_executor,
    pump,
    quiet_worker,
)
from ._identity import identity
from ._lock import StudyLockedError
from ._spec import (
    INT_MAX,
    MAX_RUNS,
    Axis,
    Dist,
    Spaced,
    TuneParam,
    check_runs,
    draw,
    key_info,
    parse_dist,
    parse_param,
    parse_vary,
    run_seed,
)
from ._store import CorruptPartError, ResultStore, StudyExistsError, read_results

__all__ = ["sweep", "montecarlo", "tune", "StudyResult", "TuneResult", "read_results",
           "METRICS", "METRIC_UNITS", "Axis", "Dist", "TuneParam", "parse_vary", "parse_dist",
           "parse_param", "run_seed", "draw", "prepare", "batch_run", "open_executor",
           "SerialExecutor", "EXECUTORS", "StudyExistsError", "StudyLockedError",
           "CorruptPartError", "StudyInterrupted", "MAX_RUNS", "Spaced", "add_cli", "cpu_count",
           "interrupts", "check_stop", "quiet_worker"]

#: columns every results row starts with
BASE_COLUMNS = ["run", "seed", "status", "error", "code", "fail_t"]
ExecutorLike = Any  # str | concurrent.futures.Executor | dask Client


@dataclass
class StudyResult:
    """What a study returns.

    Attributes
    ----------
    kind : str
        ``sweep``, ``montecarlo`` or ``tune``.
    path : Path or None
        The results directory (None when no ``output`` was given).
    df : pandas.DataFrame
        One row per run, sorted by ``run``: ``run, seed, status`` (ok | failed
        | invalid), ``error``, ``code`` (core status, -1 for a Python-side
        validation error), ``fail_t``, the study's parameter columns, then
        the metrics (:data:`METRICS`).
    spec : dict
        The study's specification (as stored in ``_study.json``).
    elapsed : float
        Wall time of this call [s].
    new_runs : int
        Runs executed by this call (fewer than ``len(df)`` after a resume).
    report : Path or None
        The HTML report, if one was asked for.
    """

    kind: str
    path: Path | None
    df: Any
    spec: dict
    elapsed: float
    new_runs: int
    report: Path | None = None

    @property
    def n_ok(self) -> int:
        """Number of completed runs."""
        return int((self.df["status"] == "ok").sum()) if len(self.df) else 0

    @property
    def n_failed(self) -> int:
        """Number of runs that failed or were invalid."""
        return len(self.df) - self.n_ok

    def summary(self) -> str:
        """A one-paragraph text summary."""
        rate = self.new_runs / self.elapsed if self.elapsed > 0 else math.nan
        where = f" -> {self.path}" if self.path else ""
        return (f"{self.kind}: {len(self.df)} runs ({self.n_ok} ok, {self.n_failed} failed or "
                f"invalid); {self.new_runs} new runs in {self.elapsed:.2f} s "
                f"({rate:.1f} runs/s){where}")


@dataclass
class TuneResult(StudyResult):
    """A tuning study's result: the :class:`StudyResult` fields plus

    Attributes
    ----------
    best_params : dict
        Best parameter values (SI).
    best_value : float
        Objective at the best parameters.
    study : optuna.Study
        The optuna study (history, importances, ...).
    """

    best_params: dict = field(default_factory=dict)
    best_value: float = math.nan
    study: Any = None

    def best_text(self) -> str:
        """The best parameters in the units their ranges were given in (SI in brackets)."""
        from ._spec import TuneParam, key_info

        ps = {p["key"]: TuneParam(**p) for p in self.spec.get("params", [])}
        out = []
        for k, v in self.best_params.items():
            p = ps.get(k)
            text = p.user_value(v) if p else str(v)
            if p and p.unit and isinstance(v, float):
                text += f" ({v:.6g} {key_info(k).unit})"
            out.append(f"{k} = {text}")
        return ", ".join(out)

    def summary(self) -> str:
        return (super().summary() + f"\nbest {self.spec['objective']} = {self.best_value:.6g}"
                f" at {self.best_text()}")

    def best_scenario(self):
        """The first tuned scenario with the best parameters, in the users' units.

        Returns
        -------
        Scenario
            Validated; its ``to_toml()`` is what ``--write-scenario`` writes.
        """
        from ._spec import TuneParam

        ps = {p["key"]: TuneParam(**p) for p in self.spec.get("params", [])}
        base = load_scenario(self.spec["scenarios"][0], self.spec.get("overrides") or None)
        best = {k: (ps[k].user_value(v) if k in ps else v) for k, v in self.best_params.items()}
        best["default_controller"] = self.spec["controller"]
        best["name"] = f"{base.name}-tuned"
        return base.with_overrides(best)


# ---------------------------------------------------------------------------
# shared machinery
# ---------------------------------------------------------------------------
def _base(scenario: str | Path | Scenario | dict, overrides) -> Scenario:
    return load_scenario(scenario, overrides)


def _controller(base: Scenario, controller: str | None) -> str:
    c = controller or base["default_controller"]
    if c not in _core.CTRL_TYPES:
        raise ScenarioError(f"controller {c!r}: studies run the built-in controllers "
                            f"({', '.join(_core.CTRL_TYPES)})")
    return c


def _overrides_spec(overrides) -> Any:
    if not overrides:
        return {}
    if isinstance(overrides, dict):
        return {k: v if isinstance(v, (str, int, float, list)) else str(v)
                for k, v in overrides.items()}
    return list(overrides)


def _schema(param_cols: dict[str, str], extra: dict[str, str] | None = None) -> dict[str, str]:
    s = {"run": "int64", "seed": "int64", "status": "string", "error": "string",
         "code": "int64", "fail_t": "float64"}
    s.update(extra or {})
    s.update(param_cols)
    s.update({m: "float64" for m in METRICS})
    return s


def _param_type(key: str, sch=None) -> str:
    return {"str": "string", "int": "int64"}.get(key_info(key, sch).kind, "float64")


def _count(value, name: str, low: int = 1, high: int = MAX_RUNS) -> int:
    """An integer option within [low, high], or a clear error naming it."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ScenarioError(f"{name} = {value!r}: must be an integer")
    if value < low:
        raise ScenarioError(f"{name} = {value}: must be at least {low}")
    if value > high:
        check_runs(int(value), f"{name} = {value:,}")
        raise ScenarioError(f"{name} = {value:,}: the limit is {high:,}")
    return int(value)


def _check_t_start(t_start, bases: list[Scenario], varied: Sequence[str]) -> float | None:
    """``--metrics-from``: finite, >= 0, leaving at least two samples of every base run
    (unless the study varies the duration or the sample time: then per run)."""
    if t_start is None:
        return None
    if isinstance(t_start, bool) or not isinstance(t_start, (int, float, np.floating,
                                                             np.integer)):
        raise ScenarioError(f"--metrics-from = {t_start!r}: must be a number of seconds")
    t = float(t_start)
    if not math.isfinite(t) or t < 0:
        raise ScenarioError(f"--metrics-from = {t_start!r}: must be a finite time >= 0 s")
    if not {"sim.duration", "sim.sample_time"} & set(varied):
        for b in bases:
            last = b["sim.duration"] - b["sim.sample_time"]
            if t > last * (1 + 1e-12):
                raise ScenarioError(
                    f"--metrics-from = {t:g} s: the metrics window needs two samples; the "
                    f"latest start of the {b['sim.duration']:g} s run of {b.name} is {last:g} s")
    return t


def _auto_batch(pending: int, workers: int, batch_size: int | None, series_rows: int,
                n_cols: int) -> int:
    if batch_size is not None:
        return _count(batch_size, "batch_size")
    # ~16 tasks per worker: the last tasks' tail costs little parallel efficiency
    b = max(1, min(200, math.ceil(pending / (16 * max(1, workers)))))
    if series_rows:  # keep a batch's series buffer under ~64 MB
        b = max(1, min(b, int(64e6 // (series_rows * n_cols * 8))))
    return b


#: most values a study may store as time series (16 GB of doubles on disk)
MAX_SERIES_VALUES = 2_000_000_000


def _check_series(n_runs: int, n_samples: int, n_cols: int) -> None:
    n = n_runs * n_samples * (n_cols + 1)  # + the run column
    if n > MAX_SERIES_VALUES:
        raise ScenarioError(
            f"--series: {n_runs:,} runs x {n_samples:,} samples x {n_cols + 1} columns is "
            f"{n:,} values ({n * 8 / 1e9:.0f} GB); the limit is {MAX_SERIES_VALUES:,}: store "
            "fewer columns or runs, or a shorter or coarser run")


def _base_seed(sc: Scenario) -> int:
    """The base scenario's sensor seed, for the int64 ``seed`` column."""
    seed = int(sc["sensor.seed"])
    if seed > INT_MAX:
        raise ScenarioError(f"sensor.seed = {seed}: studies store seeds in an int64 column; "
                            f"the limit is {INT_MAX}")
    return seed


def _n_samples(sc: Scenario) -> int:
    return int(round(sc["sim.duration"] / sc["sim.sample_time"])) + 1


def _failed_records(task: Task, exc: BaseException) -> dict[str, list]:
    n = len(task.runs)
    rec: dict[str, list] = {"run": list(task.runs), "status": ["failed"] * n,
                            "error": [f"worker error: {exc!r}"] * n, "code": [-1] * n,
                            "fail_t": [math.nan] * n}
    for m in METRICS:
        rec[m] = [math.nan] * n
    rec.update({k: list(v) for k, v in task.extra.items()})
    return rec


class _Open:
    """The output store and its bookkeeping for one call."""

    def __init__(self, output, spec, schema, resume, overwrite, bases):
        self.tmp = None
        if output is None:
            self.tmp = tempfile.TemporaryDirectory(prefix="ehalab-study-")
            output = Path(self.tmp.name) / "results.parquet"
            resume = False
        try:
            self.store = ResultStore(output, spec, schema, resume=resume, overwrite=overwrite,
                                     identity=identity(spec, bases))
        except BaseException:
            self.close()
            raise
        self.persistent = self.tmp is None

    def close(self):
        store = getattr(self, "store", None)
        if store is not None:
            store.close()
        if self.tmp is not None:
            self.tmp.cleanup()


def _run_study(kind: str, base: Scenario, controller: str, n_runs: int,
               make_changes, param_cols: dict[str, str], spec: dict, *, output, resume,
               overwrite, executor, workers, scheduler, batch_size, t_start, series, progress,
               report, extra_cols=None) -> StudyResult:
    """Run ids 0..n_runs-1; ``make_changes(run) -> (changes | message, seed, extra)``."""
    t_begin = time.perf_counter()
    cols = list(series) if series else None
    if cols:
        names = base.circuit.columns
        bad = [c for c in cols if c not in names]
        if bad:
            raise ValueError(f"series columns {bad}: not output columns "
                             f"({', '.join(names)})")
    schema = _schema(param_cols, extra_cols)
    check_executor(executor, workers)
    if batch_size is not None:
        _count(batch_size, "batch_size")
    spec["series"] = cols or []
    if cols:
        _check_series(n_runs, _n_samples(base), len(cols))
    op = _Open(output, spec, schema, resume, overwrite, [base])
    try:
        store = op.store
        stored = np.zeros(n_runs, dtype=bool)
        ids = store.verify() if resume else np.zeros(0, dtype=np.int64)
        stored[ids[ids < n_runs]] = True
        n_pending = n_runs - int(stored.sum())
        with _noting(store, n_runs), interrupts(), \
                open_executor(executor, workers, scheduler) as (ex, nw):
            bs = _auto_batch(n_pending, nw, batch_size, _n_samples(base) if cols else 0,
                             len(base.circuit.columns))
            bar = Progress(n_runs, n_runs - n_pending, desc=kind, enabled=progress)

            def tasks():
                pending = _pending(stored)
                while runs := list(itertools.islice(pending, bs)):
                    changes, extra = [], {}
                    for r in runs:
                        ch, seed, ex_cols = make_changes(r)
                        changes.append(ch)
                        extra.setdefault("seed", []).append(seed)
                        for k, v in ex_cols.items():
                            extra.setdefault(k, []).append(v)
                    yield Task(base, controller, runs, changes, t_start, cols, extra)

            def on_done(task, res, err):
                if err is not None:
                    store.write(_failed_records(task, err))
                else:
                    store.write(res["records"], res["series"])
                bar.update(len(task.runs))

            try:
                pump(ex, run_task, tasks(), on_done, max_inflight=2 * nw + 1)
            finally:
                bar.close()
        df = store.read()
        res = StudyResult(kind, store.path if op.persistent else None, df, spec,
                          time.perf_counter() - t_begin, n_pending)
        if report:
            from ._report import make_report

            res.report = make_report(res, report)
        return res
    finally:
        op.close()


@contextmanager
def _noting(store: ResultStore, total: int):
    """Give an interruption the numbers its message needs (runs stored, where)."""
    try:
        yield
    except StudyInterrupted as exc:
        exc.path, exc.total = store.path, total
        exc.stored = sum(int(p.name.split("-")[3]) for p in store.parts())
        raise


def _pending(stored: np.ndarray, chunk: int = 1 << 16) -> Iterator[int]:
    """Run ids not yet stored, generated lazily (never a list of the whole design)."""
    for start in range(0, len(stored), chunk):
        yield from (np.flatnonzero(~stored[start:start + chunk]) + start).tolist()


def _common_spec(kind, base, controller, overrides, t_start) -> dict:
    return {"kind": kind, "scenario": base.source, "scenario_name": base.name,
            "controller": controller, "overrides": _overrides_spec(overrides),
            "t_start": t_start}


# ---------------------------------------------------------------------------
# sweep
# ---------------------------------------------------------------------------
def sweep(scenario: str | Path | Scenario | dict, controller: str | None = None,
          vary: Sequence[str | tuple | Axis] = (), *,
          overrides: dict[str, Any] | list[str] | None = None,
          output: str | Path | None = None, workers: int | None = None,
          executor: ExecutorLike = None, scheduler: str | None = None,
          resume: bool = False, overwrite: bool = False, batch_size: int | None = None,
          t_start: float | None = None, series: Sequence[str] | None = None,
          progress: bool = True, report: str | Path | None = None) -> StudyResult:
    """Full-factorial grid over one or more keys.

    Parameters
    ----------
    scenario : str, Path, Scenario or dict
        Base scenario (bundled name, TOML path, ...).
    controller : str, optional
        Built-in controller (default: the scenario's).
    vary : sequence
        Grid axes: ``"KEY=lo:hi:n"`` (``:log`` for geometric spacing),
        ``"KEY=a,b,c"``, ``(key, values)`` pairs or :class:`Axis`; units
        accepted (``"plant.load.mass=80kg:160kg:9"``). ``KEY[i]`` varies entry
        i of a list key (``reference.values[0]``). Run ids follow
        ``itertools.product`` order (last axis fastest).
    overrides : dict or list of str, optional
        Applied to the base scenario first (``{"sim.duration": "1 s"}``).
    output : str or Path, optional
        Results directory (``NAME.parquet``); None keeps results in memory only.
    workers : int, optional
        Number of workers (default: all cores).
    executor : {"processes", "dask", "serial"}, Executor or dask Client, optional
        Where batches run (see :func:`ehalab.studies.open_executor`). Default:
        local processes, or Dask when ``scheduler`` is given.
    scheduler : str, optional
        Dask scheduler address (implies ``executor="dask"`` when executor is None).
    resume : bool
        Continue the study stored at ``output``: only missing runs are run.
    overwrite : bool
        Replace an existing ``output``.
    batch_size : int, optional
        Runs per task (default: about 16 tasks per worker, at most 200).
    t_start : float, optional
        Start of the metrics window [s] (default: whole run).
    series : sequence of str, optional
        Output columns to store as time series (``output/_series``, a dataset apart from the run table), e.g.
        ``["t", "x_ref", "x", "u"]``.
    progress : bool
        Show a progress bar with rate and ETA.
    report : str or Path, optional
        Directory for the PNG plots and ``report.html``.

    Returns
    -------
    StudyResult
        One row per grid point.

    Raises
    ------
    ScenarioError
        Bad base scenario, key or axis; values out of range are recorded per
        run (status ``invalid``), not raised.
    """
    base = _base(scenario, overrides)
    controller = _controller(base, controller)
    sch = _scenario_schema(base.circuit)
    axes = [parse_vary(v, sch) for v in vary]
    if not axes:
        raise ScenarioError("sweep: give at least one --vary KEY=...")
    keys = [a.key for a in axes]  # canonical spellings: KEY[01] and KEY[1] are one key
    if len(set(keys)) != len(keys):
        twice = sorted({k for k in keys if keys.count(k) > 1})
        raise ScenarioError(f"sweep: {', '.join(twice)} varied twice (axes {keys})")
    shape = tuple(len(a.values) for a in axes)
    n = check_runs(math.prod(shape), f"sweep {' x '.join(f'{s:,}' for s in shape)}")
    t_start = _check_t_start(t_start, [base], keys)
    seed = _base_seed(base)
    spec = _common_spec("sweep", base, controller, overrides, t_start)
    spec["axes"] = [a.to_dict() for a in axes]

    def make(r):
        ch, rest = {}, r
        for a, size in zip(reversed(axes), reversed(shape), strict=True):  # last axis fastest
            rest, i = divmod(rest, size)
            ch[a.key] = a.values[i]
        ch = {k: ch[k] for k in keys}
        return ch, seed, dict(ch)

    return _run_study("sweep", base, controller, n, make, {k: _param_type(k, sch) for k in keys},
                      spec, output=output, resume=resume, overwrite=overwrite,
                      executor=executor, workers=workers, scheduler=scheduler,
                      batch_size=batch_size, t_start=t_start, series=series,
                      progress=progress, report=report)


# ---------------------------------------------------------------------------
# Monte Carlo
# ---------------------------------------------------------------------------
def montecarlo(scenario: str | Path | Scenario | dict, controller: str | None = None,
               runs: int = 100, dists: Sequence[str | Dist] = (), *, seed: int = 0,
               overrides: dict[str, Any] | list[str] | None = None,
               output: str | Path | None = None, workers: int | None = None,
               executor: ExecutorLike = None, scheduler: str | None = None,
               resume: bool = False, overwrite: bool = False, batch_size: int | None = None,
               t_start: float | None = None, series: Sequence[str] | None = None,
               progress: bool = True, report: str | Path | None = None) -> StudyResult:
    """Monte Carlo study: ``runs`` runs with keys drawn from distributions.

    Run ``r`` draws its values (in the order of ``dists``) from
    ``numpy.random.default_rng(run_seed(seed, r))``, so each run is
    reproducible on its own, whatever the batching, workers or resumes; its
    ``sensor.seed`` is the same per-run seed (independent noise per run).

    Parameters
    ----------
    scenario, controller
        As :func:`sweep`.
    runs : int
        Number of runs. A resumed study may be extended by giving more runs.
    dists : sequence
        ``"KEY=normal(mean,sd)"``, ``"KEY=uniform(lo,hi)"``,
        ``"KEY=loguniform(lo,hi)"`` or :class:`Dist`; units and percentages
        accepted (``"plant.fluid.bulk_modulus=normal(1.5GPa,10%)"``). A draw
        outside a key's limits is recorded as an ``invalid`` run.
    seed : int
        Study seed.
    overrides, output, workers, executor, scheduler, resume, overwrite, batch_size, \
    t_start, series, progress, report
        As :func:`sweep`.

    Returns
    -------
    StudyResult
        One row per run, with the drawn values and the per-run ``seed``.
    """
    base = _base(scenario, overrides)
    controller = _controller(base, controller)
    sch = _scenario_schema(base.circuit)
    ds = [parse_dist(d, sch) for d in dists]
    runs = _count(runs, "montecarlo: runs")
    keys = [d.key for d in ds]
    if len(set(keys)) != len(keys):
        raise ScenarioError(f"montecarlo: a key has two distributions ({keys})")
    t_start = _check_t_start(t_start, [base], keys)
    spec = _common_spec("montecarlo", base, controller, overrides, t_start)
    spec["dists"] = [d.to_dict() for d in ds]
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ScenarioError(f"seed = {seed!r}: must be a non-negative integer")
    spec["seed"] = int(seed)
    own_seed = "sensor.seed" not in keys

    def make(r):
        rs = run_seed(seed, r)
        ch: dict[str, Any] = draw(ds, rs)
        cols = dict(ch)
        if own_seed:
            ch["sensor.seed"] = rs
        return ch, rs, cols

    return _run_study("montecarlo", base, controller, int(runs), make,
                      {k: "float64" for k in keys}, spec, output=output, resume=resume,
                      overwrite=overwrite, executor=executor, workers=workers,
                      scheduler=scheduler, batch_size=batch_size, t_start=t_start,
                      series=series, progress=progress, report=report)


# ---------------------------------------------------------------------------
# tune
# ---------------------------------------------------------------------------
_AGG = {"mean": np.mean, "max": np.max, "median": np.median}
#: most sampled cases per scenario and trial (each trial runs them all in one task)
MAX_CASES = 100_000


def tune(scenario: str | Path | Scenario | dict | Sequence, controller: str | None = None,
         params: Sequence[str | TuneParam] = (), *, objective: str = "itae",
         trials: int = 50, seed: int = 0, direction: str = "minimize",
         storage: str | None = None, study_name: str | None = None,
         dists: Sequence[str | Dist] = (), samples: int = 0, aggregate: str = "mean",
         overrides: dict[str, Any] | list[str] | None = None,
         output: str | Path | None = None, workers: int | None = None,
         executor: ExecutorLike = None, scheduler: str | None = None,
         resume: bool = False, overwrite: bool = False, t_start: float | None = None,
         progress: bool = True, report: str | Path | None = None) -> TuneResult:
    """Tune controller gains (or any keys) with Optuna.

    Each trial evaluates its parameters on every *case*: every scenario given,
    times ``samples`` Monte Carlo draws of ``dists`` (the same draws for every
    trial), all in one C batch per scenario; the trial's value is the
    ``aggregate`` of ``objective`` over the cases (a robust objective when
    there are several). A trial with a failed case is told to Optuna as FAIL.

    Parameters
    ----------
    scenario : str, Path, Scenario, dict or a sequence of them
        One scenario, or several for an objective robust over scenarios.
    controller : str, optional
        Built-in controller (default: the first scenario's).
    params : sequence
        ``"KEY=lo:hi"``, ``"KEY=lo:hi:log"``, ``"KEY=a,b,c"`` (text keys) or
        :class:`TuneParam`, units accepted
        (``"controller.pid.kp=10rpm/mm:1000rpm/mm:log"``).
    objective : str
        A metric of :data:`METRICS` (default ``itae``).
    trials : int
        Total number of trials (a resumed study runs the missing ones).
    seed : int
        Seed of the TPE sampler and of the case draws.
    direction : {"minimize", "maximize"}
    storage : str, optional
        Optuna storage URL. Default: ``sqlite:///<output>.db`` next to
        ``output`` (in memory without an output).
    study_name : str, optional
        Optuna study name (default ``ehalab-tune``).
    dists : sequence, optional
        Distributions of sampled cases (as :func:`montecarlo`).
    samples : int
        Number of sampled cases per scenario (0: the scenario itself).
    aggregate : {"mean", "max", "median"}
        How case objectives combine.
    overrides, output, workers, executor, scheduler, resume, overwrite, t_start, progress, report
        As :func:`sweep`; ``workers`` trials are evaluated at a time.

    Returns
    -------
    TuneResult
        One row per (trial, case) run, with ``trial``, ``case``, ``scenario``
        and ``objective`` columns; best parameters and the optuna study.
    """
    from .._optional import require

    optuna = require("optuna")
    t_begin = time.perf_counter()
    scen = list(scenario) if isinstance(scenario, (list, tuple)) else [scenario]
    bases = [_base(s, overrides) for s in scen]
    controller = _controller(bases[0], controller)
    sch = _scenario_schema(bases[0].circuit)
    ps = [parse_param(p, sch) for p in params]
    if not ps:
        raise ScenarioError("tune: give at least one --param KEY=lo:hi")
    if objective not in METRICS:
        raise ScenarioError(f"objective {objective!r}: must be one of {', '.join(METRICS)}")
    if aggregate not in _AGG:
        raise ScenarioError(f"aggregate {aggregate!r}: must be one of {', '.join(_AGG)}")
    if direction not in ("minimize", "maximize"):
        raise ScenarioError(f"direction {direction!r}: minimize or maximize")
    keys = [p.key for p in ps]
    if len(set(keys)) != len(keys):
        raise ScenarioError(f"tune: a key is tuned twice ({keys})")
    ds = [parse_dist(d, sch) for d in dists]
    if len({d.key for d in ds}) != len(ds):
        raise ScenarioError(f"tune: a key has two distributions ({[d.key for d in ds]})")
    trials = _count(trials, "tune: trials")
    # one task per trial and scenario carries all its cases: keep it one C call's worth
    samples = _count(samples, "tune: samples", 0, MAX_CASES)
    if samples and not ds:
        raise ScenarioError(f"tune: samples = {samples} needs --dist (the distributions the "
                            "cases are drawn from)")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ScenarioError(f"seed = {seed!r}: must be a non-negative integer")
    nsamp = (samples or 16) if ds else 1
    check_runs(trials * nsamp * len(bases), f"tune: {trials:,} trials x {nsamp:,} cases x "
               f"{len(bases)} scenario(s)")
    t_start = _check_t_start(t_start, bases, keys + [d.key for d in ds])
    cases = []  # (base index, sample index, drawn changes, seed)
    for b in range(len(bases)):
        for j in range(nsamp):
            if ds:
                rs = run_seed(seed, b * nsamp + j)
                cases.append((b, j, draw(ds, rs), rs))
            else:
                cases.append((b, j, {}, _base_seed(bases[b])))
    ncase = len(cases)
    spec = _common_spec("tune", bases[0], controller, overrides, t_start)
    spec.update(scenarios=[b.source for b in bases], params=[p.to_dict() for p in ps],
                objective=objective, direction=direction, dists=[d.to_dict() for d in ds],
                samples=nsamp if ds else 0, aggregate=aggregate, seed=int(seed))
    pcols = {p.key: _param_type(p.key, sch) for p in ps}
    for d in ds:
        pcols.setdefault(d.key, "float64")
    extra = {"trial": "int64", "case": "int64", "scenario": "string", "objective": "float64"}
    schema = _schema(pcols, extra)
    op = _Open(output, spec, schema, resume, overwrite, bases)
    try:
        store = op.store
        if storage is None and op.persistent:
            storage = f"sqlite:///{store.path.with_suffix('.db')}"
        name = study_name or "ehalab-tune"
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        if overwrite and storage:
            try:
                optuna.delete_study(study_name=name, storage=storage)
            except KeyError:
                pass
        sampler = optuna.samplers.TPESampler(seed=seed)
        if not resume and storage:
            try:
                optuna.load_study(study_name=name, storage=storage)
                raise StudyExistsError(f"optuna study {name!r} exists in {storage}: pass "
                                       "--resume or --overwrite")
            except KeyError:
                pass
        study = optuna.create_study(storage=storage, study_name=name, sampler=sampler,
                                    direction=direction, load_if_exists=bool(resume))
        if resume:
            store.verify()
        stored = read_results(store.path) if resume else None
        stored_trials = set(stored["trial"].tolist()) if stored is not None and len(stored) \
            else set()
        # trials left RUNNING by an interrupted session
        for t in study.get_trials(deepcopy=False):
            if t.state != optuna.trial.TrialState.RUNNING:
                continue
            if t.number in stored_trials:  # evaluated and stored, not yet told
                rows = stored[stored["trial"] == t.number]
                _tell(study, t.number, rows, objective, aggregate)
            else:
                study.tell(t.number, state=optuna.trial.TrialState.FAIL)
                study.enqueue_trial(t.params, skip_if_exists=False)
        n_done = len(stored_trials)
        todo = max(0, int(trials) - n_done)
        pending_rows: dict[int, list] = {}
        with _noting(store, trials * ncase), interrupts(), \
                open_executor(executor, workers, scheduler) as (ex, nw):
            bar = Progress(int(trials), n_done, desc="tune", unit="trial", enabled=progress)
            asked = [0]
            inflight_trials: dict[int, Any] = {}

            def tasks():
                while asked[0] < todo:
                    if len(inflight_trials) >= nw:
                        yield None
                        continue
                    trial = study.ask()
                    asked[0] += 1
                    values = {p.key: p.suggest(trial) for p in ps}
                    inflight_trials[trial.number] = trial
                    pending_rows[trial.number] = []
                    for b, base in enumerate(bases):
                        idx = [c for c in range(ncase) if cases[c][0] == b]
                        runs = [trial.number * ncase + c for c in idx]
                        changes = []
                        for c in idx:
                            ch = dict(cases[c][2])
                            if ds and "sensor.seed" not in values:
                                ch["sensor.seed"] = cases[c][3]
                            ch.update(values)
                            changes.append(ch)
                        extra_cols = {"seed": [cases[c][3] for c in idx],
                                      "trial": [trial.number] * len(idx), "case": idx,
                                      "scenario": [base.name] * len(idx)}
                        for k in pcols:
                            extra_cols[k] = [values.get(k, cases[c][2].get(k, math.nan))
                                             for c in idx]
                        yield Task(base, controller, runs, changes, t_start, None, extra_cols)

            def on_done(task, res, err):
                rec = _failed_records(task, err) if err is not None else res["records"]
                tn = rec["trial"][0]
                pending_rows[tn].append(rec)
                if sum(len(r["run"]) for r in pending_rows[tn]) < ncase:
                    return
                merged = _merge(pending_rows.pop(tn))
                value = _objective(merged, objective, aggregate)
                merged["objective"] = [value] * len(merged["run"])
                store.write(merged)       # rows first, then tell: see the resume logic
                trial = inflight_trials.pop(tn)
                if math.isfinite(value):
                    study.tell(trial, value)
                else:
                    study.tell(trial, state=optuna.trial.TrialState.FAIL)
                bar.update(1)

            try:
                pump(ex, run_task, tasks(), on_done, max_inflight=max(2 * nw, len(bases) * nw))
            finally:
                bar.close()
        df = store.read()
        res = TuneResult("tune", store.path if op.persistent else None, df, spec,
                         time.perf_counter() - t_begin, todo * ncase, study=study)
        try:
            res.best_params = dict(study.best_params)
            res.best_value = float(study.best_value)
        except ValueError:  # no completed trial
            pass
        if report:
            from ._report import make_report

            res.report = make_report(res, report)
        return res
    finally:
        op.close()


def _merge(recs: list[dict[str, list]]) -> dict[str, list]:
    keys = list(recs[0])
    out = {k: [] for k in keys}
    for r in recs:
        for k in keys:
            out[k].extend(r[k])
    order = np.argsort(out["run"], kind="stable")
    return {k: [v[i] for i in order] for k, v in out.items()}


def _objective(rec: dict[str, list], objective: str, aggregate: str) -> float:
    if any(s != "ok" for s in rec["status"]):
        return math.nan
    vals = np.asarray(rec[objective], dtype=float)
    if not np.all(np.isfinite(vals)):
        return math.nan
    return float(_AGG[aggregate](vals))


def _tell(study, number: int, rows, objective: str, aggregate: str) -> None:
    import optuna

    rec = {"status": rows["status"].tolist(), objective: rows[objective].tolist()}
    v = _objective(rec, objective, aggregate)
    if math.isfinite(v):
        study.tell(number, v)
    else:
        study.tell(number, state=optuna.trial.TrialState.FAIL)


def add_cli(subparsers) -> None:
    """Register ``sweep``, ``montecarlo`` and ``tune`` on the ``ehalab`` command line.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``ehalab`` command's subparsers.
    """
    from ._cli import add_cli as _add

    _add(subparsers)
