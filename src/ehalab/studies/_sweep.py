"""Grid sweeps and Monte Carlo robustness studies (:func:`sweep`, :func:`montecarlo`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..model.scenario import Scenario, ScenarioError
from ..model.scenario import circuit_schema as _scenario_schema
from ._common import (
    ExecutorLike,
    StudyResult,
    _base,
    _base_seed,
    _check_t_start,
    _common_spec,
    _controller,
    _count,
    _param_type,
    _run_study,
)
from ._spec import (
    Axis,
    Dist,
    check_runs,
    draw,
    parse_dist,
    parse_vary,
    run_seed,
)

__all__ = ["sweep", "montecarlo"]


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
