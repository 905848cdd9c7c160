"""Controller auto-tuning with Optuna over one or more scenarios (:func:`tune`)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..model.scenario import Scenario, ScenarioError
from ..model.scenario import circuit_schema as _scenario_schema
from ._batch import METRICS, Task, run_task
from ._common import (
    ExecutorLike,
    TuneResult,
    _base,
    _base_seed,
    _check_t_start,
    _common_spec,
    _controller,
    _count,
    _failed_records,
    _noting,
    _Open,
    _param_type,
    _schema,
)
from ._exec import (
    Progress,
    interrupts,
    open_executor,
    pump,
)
from ._spec import (
    Dist,
    TuneParam,
    check_runs,
    draw,
    parse_dist,
    parse_param,
    run_seed,
)
from ._store import StudyExistsError, read_results

__all__ = ["tune"]

#: an objective over a trial's runs: one dict per run (in run order) with the
#: :data:`METRICS` of that run and ``"scenario"`` (the index of its scenario), or None
#: for a failed run; returns the trial's value
ObjectiveFn = Callable[[list], float]


# ---------------------------------------------------------------------------
# tune
# ---------------------------------------------------------------------------
_AGG = {"mean": np.mean, "max": np.max, "median": np.median}
#: most sampled cases per scenario and trial (each trial runs them all in one task)
MAX_CASES = 100_000
#: the samplers :func:`tune` offers: Optuna's TPESampler options of each
SAMPLERS: dict[str, dict] = {"tpe": {}, "tpe-explore": {"n_startup_trials": 50}}


def tune(scenario: str | Path | Scenario | dict | Sequence, controller: str | None = None,
         params: Sequence[str | TuneParam] = (), *, objective: str | ObjectiveFn = "itae",
         trials: int = 50, seed: int = 0, direction: str = "minimize",
         storage: str | None = None, study_name: str | None = None,
         dists: Sequence[str | Dist] = (), samples: int = 0, aggregate: str = "mean",
         overrides: dict[str, Any] | list[str] | None = None,
         output: str | Path | None = None, workers: int | None = None,
         executor: ExecutorLike = None, scheduler: str | None = None,
         resume: bool = False, overwrite: bool = False,
         t_start: float | Sequence[float | None] | None = None,
         applies: Mapping[str, Sequence[int]] | None = None,
         sampler: str = "tpe", start: Sequence[Mapping[str, Any]] = (),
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
    objective : str or callable
        A metric of :data:`METRICS` (default ``itae``), combined over the cases by
        ``aggregate``; or a function of the trial's runs, ``f(runs) -> float``,
        called with one dict per run in run order (the run's :data:`METRICS` and
        ``"scenario"``, the index of its scenario; None for a failed run), whose
        value is the trial's (``aggregate`` is then not used; a non-finite value
        fails the trial). The stored ``objective`` column holds it, the spec its
        ``__qualname__`` as ``objective_function``.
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
    t_start : float or sequence, optional
        Start of the metrics window [s] (as :func:`sweep`), or one per scenario
        (None: the whole run) for scenarios with different windows.
    applies : mapping, optional
        Tuned key -> indices of the scenarios it is applied to (default: all);
        on the others the scenario's own value stands (a step prefilter tuned on
        the step scenarios of a mixed set).
    sampler : {"tpe", "tpe-explore"}
        Optuna's TPE sampler with its defaults (``"tpe"``; Optuna 5: multivariate,
        10 random start-up trials), or with 50 random start-up trials
        (``"tpe-explore"``) before it models the objective: a wider look before TPE
        settles in one basin (docs/controllers.md, section 18).
    start : sequence of mapping, optional
        Points evaluated first, before the sampler's own (``{key: value}``, every
        tuned key, each value inside its range): Optuna's ``enqueue_trial``. A
        resumed study does not enqueue them again.
    overrides, output, workers, executor, scheduler, resume, overwrite, progress, report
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
    ps, ds, trials, samples = _tune_args(sch, params, dists, objective, aggregate, direction,
                                         trials, samples, seed)
    keys = [p.key for p in ps]
    starts = _starts(start, ps, sampler)
    nsamp = (samples or 16) if ds else 1
    check_runs(trials * nsamp * len(bases), f"tune: {trials:,} trials x {nsamp:,} cases x "
               f"{len(bases)} scenario(s)")
    t_starts = _t_starts(t_start, bases, keys + [d.key for d in ds])
    masks = _applies(applies, keys, len(bases))
    cases = _tune_cases(bases, ds, nsamp, seed)
    ncase = len(cases)
    spec = _common_spec("tune", bases[0], controller, overrides,
                        t_starts[0] if not isinstance(t_start, (list, tuple)) else t_starts)
    spec.update(scenarios=[b.source for b in bases], params=[p.to_dict() for p in ps],
                direction=direction, dists=[d.to_dict() for d in ds],
                samples=nsamp if ds else 0, aggregate=aggregate, seed=int(seed),
                sampler=sampler, start=[dict(p) for p in starts],
                **_objective_spec(objective, masks if applies else None))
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
        study = _optuna_study(optuna, study_name or "ehalab-tune", storage, seed, direction,
                              resume, overwrite, (sampler, starts))
        if resume:
            store.verify()
        stored = read_results(store.path) if resume else None
        n_done = _recover(optuna, study, stored, objective, aggregate, cases)
        todo = max(0, int(trials) - n_done)
        with _noting(store, trials * ncase), interrupts(), \
                open_executor(executor, workers, scheduler) as (ex, nw):
            bar = Progress(int(trials), n_done, desc="tune", unit="trial", enabled=progress)
            try:
                _run_trials(optuna, study, ex, nw, store, bar, todo, bases, controller, ps, ds,
                            pcols, cases, (t_starts, masks), objective, aggregate)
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


def _tune_args(sch, params, dists, objective: str, aggregate: str, direction: str, trials,
               samples, seed) -> tuple[list, list, int, int]:
    """The checked parameters, distributions, trial and sample counts of :func:`tune`."""
    ps = [parse_param(p, sch) for p in params]
    if not ps:
        raise ScenarioError("tune: give at least one --param KEY=lo:hi")
    if isinstance(objective, str):
        if objective not in METRICS:
            raise ScenarioError(f"objective {objective!r}: must be one of {', '.join(METRICS)}")
    elif not callable(objective):
        raise ScenarioError(f"objective {objective!r}: must be a metric name or a function "
                            "of the trial's runs")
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
    return ps, ds, trials, samples


def _objective_spec(objective, masks: dict | None) -> dict:
    """The spec's ``objective`` (a metric name, or ``"objective"`` with the function's
    ``objective_function`` name) and ``applies``."""
    out: dict = {"objective": objective} if isinstance(objective, str) else {
        "objective": "objective",
        "objective_function": getattr(objective, "__qualname__", type(objective).__name__)}
    if masks is not None:
        out["applies"] = {k: sorted(v) for k, v in masks.items()}
    return out


def _t_starts(t_start, bases: list[Scenario], varied: list[str]) -> list[float | None]:
    """One checked metrics-window start per scenario (one value given: the same for all)."""
    if isinstance(t_start, (list, tuple)):
        if len(t_start) != len(bases):
            raise ScenarioError(f"tune: t_start has {len(t_start)} values for "
                                f"{len(bases)} scenarios: give one per scenario")
        return [_check_t_start(t, [b], varied) for t, b in zip(t_start, bases)]
    t = _check_t_start(t_start, bases, varied)
    return [t] * len(bases)


def _applies(applies, keys: list[str], nbase: int) -> dict[str, set[int]]:
    """Tuned key -> the set of scenario indices it is applied to (checked)."""
    masks = {k: set(range(nbase)) for k in keys}
    for k, idx in (applies or {}).items():
        if k not in masks:
            raise ScenarioError(f"tune: applies names {k!r}, which is not a tuned key "
                                f"({', '.join(keys)})")
        bad = [i for i in idx if isinstance(i, bool) or not isinstance(i, (int, np.integer))
               or not 0 <= i < nbase]
        if bad:
            raise ScenarioError(f"tune: applies[{k!r}] = {list(idx)!r}: scenario indices "
                                f"must be integers in 0..{nbase - 1}")
        masks[k] = {int(i) for i in idx}
    return masks


def _tune_cases(bases: list[Scenario], ds: list, nsamp: int, seed: int) -> list[tuple]:
    """(base index, sample index, drawn changes, seed) of every case of a trial."""
    cases = []
    for b in range(len(bases)):
        for j in range(nsamp):
            if ds:
                rs = run_seed(seed, b * nsamp + j)
                cases.append((b, j, draw(ds, rs), rs))
            else:
                cases.append((b, j, {}, _base_seed(bases[b])))
    return cases


def _starts(start, ps: list, sampler: str) -> list[dict]:
    """The checked start points (every tuned key given, each value inside its range); the
    sampler checked."""
    if sampler not in SAMPLERS:
        raise ScenarioError(f"tune: sampler {sampler!r}: must be one of {', '.join(SAMPLERS)}")
    out = []
    keys = [p.key for p in ps]
    for i, p0 in enumerate(start or ()):
        if not isinstance(p0, Mapping) or set(p0) != set(keys):
            raise ScenarioError(f"tune: start point {i} {p0!r}: give a value for every tuned "
                                f"key ({', '.join(keys)}) and no other")
        pt = {}
        for p in ps:
            v = p0[p.key]
            if p.choices:
                if v not in p.choices:
                    raise ScenarioError(f"tune: start point {i}: {p.key} = {v!r} is not one "
                                        f"of {list(p.choices)}")
            elif not (isinstance(v, (int, float, np.number)) and math.isfinite(v)
                      and p.lo <= v <= p.hi):
                raise ScenarioError(f"tune: start point {i}: {p.key} = {v!r} is outside its "
                                    f"range {p.lo:g}..{p.hi:g}")
            pt[p.key] = v
        out.append(pt)
    return out


def _optuna_study(optuna, name: str, storage: str | None, seed: int, direction: str,
                  resume: bool, overwrite: bool, how: tuple = ("tpe", ())):
    """The Optuna study: new, resumed or overwritten (an existing one without --resume or
    --overwrite is a :class:`StudyExistsError`); ``how`` = (sampler, start points), the
    points enqueued in a study that has no trial yet."""
    sampler, starts = how
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    if overwrite and storage:
        try:
            optuna.delete_study(study_name=name, storage=storage)
        except KeyError:
            pass
    smp = optuna.samplers.TPESampler(seed=seed, **SAMPLERS[sampler])
    if not resume and storage:
        try:
            optuna.load_study(study_name=name, storage=storage)
            raise StudyExistsError(f"optuna study {name!r} exists in {storage}: pass "
                                   "--resume or --overwrite")
        except KeyError:
            pass
    study = optuna.create_study(storage=storage, study_name=name,
                                direction=direction, load_if_exists=bool(resume), sampler=smp)
    if not study.get_trials(deepcopy=False):
        for p0 in starts:
            study.enqueue_trial(p0, skip_if_exists=True)
    return study


def _recover(optuna, study, stored, objective, aggregate: str, cases: list) -> int:
    """Settle the trials an interrupted session left RUNNING (told from the stored rows,
    or failed and queued again); the number of trials already stored."""
    stored_trials = set(stored["trial"].tolist()) if stored is not None and len(stored) \
        else set()
    for t in study.get_trials(deepcopy=False):
        if t.state != optuna.trial.TrialState.RUNNING:
            continue
        if t.number in stored_trials:  # evaluated and stored, not yet told
            rows = stored[stored["trial"] == t.number]
            _tell(study, t.number, rows, objective, aggregate, cases)
        else:
            study.tell(t.number, state=optuna.trial.TrialState.FAIL)
            study.enqueue_trial(t.params, skip_if_exists=False)
    return len(stored_trials)


def _run_trials(optuna, study, ex, nw: int, store, bar, todo: int, bases: list[Scenario],
                controller: str, ps: list, ds: list, pcols: dict, cases: list, window: tuple,
                objective, aggregate: str) -> None:
    """Ask ``todo`` trials, run each trial's cases (one task per scenario) on the executor,
    store every finished trial's rows, then tell Optuna its objective."""
    ncase = len(cases)
    t_starts, masks = window
    pending_rows: dict[int, list] = {}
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
                here = {k: v for k, v in values.items() if b in masks[k]}
                changes = []
                for c in idx:
                    ch = dict(cases[c][2])
                    if ds and "sensor.seed" not in values:
                        ch["sensor.seed"] = cases[c][3]
                    ch.update(here)
                    changes.append(ch)
                extra_cols = {"seed": [cases[c][3] for c in idx],
                              "trial": [trial.number] * len(idx), "case": idx,
                              "scenario": [base.name] * len(idx)}
                for k in pcols:  # what the run had: the trial's value where applied
                    extra_cols[k] = [here.get(k, cases[c][2].get(k, _own(base, k)))
                                     for c in idx]
                yield Task(base, controller, runs, changes, t_starts[b], None, extra_cols)

    def on_done(task, res, err):
        rec = _failed_records(task, err) if err is not None else res["records"]
        tn = rec["trial"][0]
        pending_rows[tn].append(rec)
        if sum(len(r["run"]) for r in pending_rows[tn]) < ncase:
            return
        merged = _merge(pending_rows.pop(tn))
        value = _objective({**merged, "_scenario_index": [cases[c][0] for c in merged["case"]]},
                           objective, aggregate)
        merged["objective"] = [value] * len(merged["run"])
        store.write(merged)       # rows first, then tell: see the resume logic
        trial = inflight_trials.pop(tn)
        if math.isfinite(value):
            study.tell(trial, value)
        else:
            study.tell(trial, state=optuna.trial.TrialState.FAIL)
        bar.update(1)

    pump(ex, run_task, tasks(), on_done, max_inflight=max(2 * nw, len(bases) * nw))


def _own(base: Scenario, key: str):
    """The scenario's own value of a key (a tuned key it is not given), NaN if it has none."""
    try:
        return base[key]
    except KeyError:
        return math.nan


def _merge(recs: list[dict[str, list]]) -> dict[str, list]:
    keys = list(recs[0])
    out = {k: [] for k in keys}
    for r in recs:
        for k in keys:
            out[k].extend(r[k])
    order = np.argsort(out["run"], kind="stable")
    return {k: [v[i] for i in order] for k, v in out.items()}


def _objective(rec: dict[str, list], objective, aggregate: str) -> float:
    if not isinstance(objective, str):
        return _call_objective(rec, objective)
    if any(s != "ok" for s in rec["status"]):
        return math.nan
    vals = np.asarray(rec[objective], dtype=float)
    if not np.all(np.isfinite(vals)):
        return math.nan
    return float(_AGG[aggregate](vals))


def _call_objective(rec: dict[str, list], fn) -> float:
    """A function objective over a trial's merged records: one metrics dict per run
    (None when failed)."""
    runs = []
    for i, st in enumerate(rec["status"]):
        if st != "ok":
            runs.append(None)
            continue
        m = {k: float(rec[k][i]) for k in METRICS if k in rec}
        m["scenario"] = int(rec["_scenario_index"][i])
        runs.append(m)
    v = float(fn(runs))
    return v if math.isfinite(v) else math.nan


def _tell(study, number: int, rows, objective, aggregate: str, cases: list) -> None:
    import optuna

    if not isinstance(objective, str):
        rec = {k: rows[k].tolist() for k in ["status", *METRICS] if k in rows}
        rec["_scenario_index"] = [cases[int(c)][0] for c in rows["case"].tolist()]
        v = _objective(rec, objective, aggregate)
        if math.isfinite(v):
            study.tell(number, v)
        else:
            study.tell(number, state=optuna.trial.TrialState.FAIL)
        return
    rec = {"status": rows["status"].tolist(), objective: rows[objective].tolist()}
    v = _objective(rec, objective, aggregate)
    if math.isfinite(v):
        study.tell(number, v)
    else:
        study.tell(number, state=optuna.trial.TrialState.FAIL)
