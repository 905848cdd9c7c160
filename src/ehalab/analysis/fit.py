"""Calibrate a circuit to measured data: ``ehalab fit`` and :func:`fit`
(docs/identification.md).

Each data file is an experiment: its recorded command (and force) drives the
plant open loop, and the weighted residuals (simulated - measured) / sigma of
the compared signals (x, p1, p2 by default; sigma the sensor noise, given or
estimated from the data) are minimised over the listed parameters and each
experiment's initial state by scipy's ``least_squares`` (trust-region
reflective, bounds). The parameters are searched in coordinates scaled to
[0, 1] over their bounds (log-spaced with ``:log``); the Jacobian is by forward
differences of 1e-3 of that range (far above the solver's error at rtol 1e-6;
scipy's own relative step of 1.5e-8 is not), all runs of one Jacobian in
parallel batch calls of the C core; the compared window grows from 0.25 s to
the whole record (:func:`_horizons`).

The covariance is the Gauss-Newton one, s^2 (J^T J)^-1 with the residual
variance s^2 = 2 cost / (m - n); 95 % intervals are value +- t(0.975, m - n) x
stderr, taken in log space for a ``:log`` parameter.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from ..model.datafile import Data, read_data
from ..model.scenario import Scenario, ScenarioError, load_scenario
from ._fitproblem import Problem, nuisance
from ._fitresult import FitResult
from ._fitsim import Experiment, workers
from ._fitstats import statistics
from .fit_params import Param, noise_levels, parse_param

__all__ = ["Param", "FitResult", "fit", "parse_param"]

def _experiments(base: Scenario, files, maps, signals, sigma, rtol) -> list[Experiment]:
    out = []
    for f in files:
        data = f if isinstance(f, Data) else read_data(f, maps, base.circuit)
        out.append(Experiment.build(base, data, signals, sigma, rtol))
    return out


def fit(scenario: str | Path | Scenario, data: list, params: list[str | Param],
        signals: list[str] | None = None, weights: dict[str, Any] | None = None,
        validate: list | None = None, maps: list[str] | None = None,
        overrides: list[str] | dict | None = None, starts: int = 1, rtol: float = 1e-6,
        step: float = 1e-3, max_evaluations: int = 2000, initial: bool = True,
        progress: Callable[[int, float], None] | None = None, profile: bool = False
        ) -> FitResult:
    """Fit plant parameters of a scenario to measured experiments.

    Parameters
    ----------
    scenario : str, Path or Scenario
        The plant (its values are the start of the search).
    data : list
        Data files (or :class:`~ehalab.model.datafile.Data`), one experiment each, with the
        command ``u`` the plant got and the measured signals.
    params : list
        ``KEY=LOW:HIGH[:log][:each]`` strings or :class:`Param`.
    signals : list of str, optional
        Compared signals (default: x, p1, p2, those measured).
    weights : dict, optional
        Noise standard deviation per signal, units accepted (``{"x": "5 um"}``);
        default estimated from each file's second differences.
    validate : list, optional
        Held-out data files: the fitted model's RMSE on them.
    maps : list of str, optional
        ``COLUMN=SIGNAL[UNIT]`` for foreign files (:func:`ehalab.model.datafile.parse_map`).
    overrides : list or dict, optional
        Scenario overrides (``--set``).
    starts : int
        Starting points: 1 = the scenario's values; more adds a scrambled Sobol
        design over the bounds, each polished, the best kept (``--global``).
    rtol : float
        Relative tolerance of every simulation.
    step : float
        Forward-difference step in the scaled coordinates.
    max_evaluations : int
        Most ``least_squares`` iterations (each is 1 + n simulations per experiment).
    initial : bool
        Fit each experiment's initial position (and pressures, where measured) as
        nuisance parameters within 50 noise levels of the first sample (reported as
        ``plant.initial.*@i``); otherwise they are the first sample's values.
    progress : callable, optional
        ``progress(simulations, best_cost)`` after each batch.
    profile : bool
        Profile-likelihood intervals for the listed parameters (each end found by
        re-fitting the others with it held; several fits per parameter) instead of
        the Gauss-Newton (Wald) ones.

    Returns
    -------
    FitResult
        Values, standard errors, intervals, correlation, identifiability,
        sensitivity, RMSE and validation RMSE.
    """
    t0 = time.perf_counter()
    base = load_scenario(scenario, overrides)
    if not data:
        raise ScenarioError("fit: no data (--data FILE, at least one)")
    plist = [p if isinstance(p, Param) else parse_param(p, base) for p in params]
    if not plist:
        raise ScenarioError("fit: no parameters (--param KEY=LOW:HIGH)")
    dup = {p.key for p in plist if sum(q.key == p.key for q in plist) > 1}
    if dup:
        raise ScenarioError(f"--param {sorted(dup)[0]}: given twice")
    sigma = noise_levels(weights, base)
    exps = _experiments(base, data, maps, signals, sigma, rtol)
    vals = _experiments(base, validate or [], maps, signals, sigma, rtol)
    with ThreadPoolExecutor(workers()) as pool:
        prob = Problem(plist, exps, pool, step, progress, nuisance(exps) if initial else [])
        sol, cost0, interrupted = _search(prob, starts, max_evaluations)
        return statistics(prob, sol, cost0, interrupted, vals, base, t0, profile)


#: first window of the growing horizon [s] (doubled up to the whole record)
HORIZON0 = 0.25


def _horizons(prob: Problem, grow: bool) -> list[float | None]:
    """Windows of the growing horizon: HORIZON0, doubled, up to the longest record.
    An open-loop run integrates the flow: far from the truth its error grows with
    time and the cost of a long record is a narrow curved valley (least_squares
    then crawls for hundreds of iterations); over a short window the cost is
    nearly quadratic, and each longer window starts at the last one's solution."""
    longest = max(e.scenario["sim.duration"] for e in prob.exps)
    out: list[float | None] = []
    h = HORIZON0
    while grow and h < 0.75 * longest:
        out.append(h)
        h *= 2.0
    return out + [None]


def _search(prob: Problem, starts: int, max_nfev: int, grow: bool = True):
    """least_squares from the scenario's values (and from ``starts - 1`` Sobol
    points), over a growing horizon (:func:`_horizons`)."""
    from scipy.optimize import least_squares
    from scipy.stats import qmc

    z0 = prob.z0()
    r0 = prob.fun(z0)
    cost0 = 0.5 * float(r0 @ r0)
    cands = [z0]
    if starts > 1:
        sob = qmc.Sobol(z0.size, scramble=True, seed=0).random(starts - 1)
        cands += list(0.05 + 0.9 * sob)
    best = None
    try:
        for z in cands:
            for h in _horizons(prob, grow):
                for e in prob.exps:
                    e.horizon = h
                prob.best = (math.inf, z)  # costs of different windows do not compare
                tol = 1e-7 if h is None else 1e-4
                z = least_squares(prob.fun, z, jac=prob.jac, bounds=(0.0, 1.0), method="trf",
                                  x_scale=1.0, xtol=1e-8, ftol=tol, gtol=1e-8,
                                  max_nfev=max_nfev).x
            cost = 0.5 * float(np.sum(prob.fun(z) ** 2))
            if best is None or cost < best[0]:
                best = (cost, z)
    except KeyboardInterrupt:
        for e in prob.exps:
            e.horizon = None
        prob.progress = None  # the statistics at the kept point run without the callback
        return (z0 if prob.best[1] is None else prob.best[1]), cost0, True
    return best[1], cost0, False
