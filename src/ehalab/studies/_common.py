"""The machinery every study shares: results (:class:`StudyResult`, :class:`TuneResult`),
argument checks, the store opened or resumed, one study's tasks run and written; the
studies themselves are in :mod:`._sweep` and :mod:`._tune`."""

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
from ._batch import METRICS, Task, objective_text, run_task
from ._exec import (
    Progress,
    StudyInterrupted,
    check_executor,
    interrupts,
    open_executor,
    pump,
)
from ._identity import identity
from ._spec import (
    INT_MAX,
    MAX_RUNS,
    TuneParam,
    check_runs,
    key_info,
)
from ._store import ResultStore

__all__ = ["StudyResult", "TuneResult", "BASE_COLUMNS"]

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
        from ._spec import key_info

        ps = {p["key"]: TuneParam(**p) for p in self.spec.get("params", [])}
        out = []
        for k, v in self.best_params.items():
            p = ps.get(k)
            text = p.user_value(v) if p else str(v)
            if p and p.unit and isinstance(v, float):
                text += f" ({v:.6g} {key_info(k).unit})"
            out.append(f"{k} = {text}")
        return ", ".join(out)

    def objective_text(self) -> str:
        """The best objective with its unit (``itae = 0.00123 m*s**2``)."""
        return objective_text(self.spec["objective"], self.best_value)

    def summary(self) -> str:
        return super().summary() + f"\nbest {self.objective_text()} at {self.best_text()}"

    def best_scenario(self):
        """The first tuned scenario with the best parameters, in the users' units.

        Returns
        -------
        Scenario
            Validated; its ``to_toml()`` is what ``--write-scenario`` writes.
        """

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
