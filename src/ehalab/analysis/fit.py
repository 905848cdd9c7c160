"""Calibrate a circuit to measured data: ``ehalab fit`` and :func:`fit`
(docs/identification.md).

Each data file is an experiment: its recorded command (and force) drives the
plant open loop from the state at its first sample, and the weighted residuals
(simulated - measured) / sigma of the compared signals (x, p1, p2 by default;
sigma the sensor noise, given or estimated from the data) are minimised over
the listed parameters by scipy's ``least_squares`` (trust-region reflective,
bounds). The parameters are searched in coordinates scaled to [0, 1] over their
bounds (log-spaced with ``:log``); the Jacobian is by forward differences of
1e-3 of that range, all runs of one Jacobian in parallel batch calls of the C
core, every simulation at a relative tolerance of 1e-8 (so that the
differences stand far above the solver's error: at the default 1e-6 and
scipy's own 1.5e-8 step the Jacobian is noise and the fit stalls).

The covariance is the Gauss-Newton one, s^2 (J^T J)^-1 with the residual
variance s^2 = 2 cost / (m - n); 95 % intervals are value +- t(0.975, m - n) x
stderr, taken in log space for a ``:log`` parameter.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..datafile import Data, read_data
from ..scenario import Scenario, ScenarioError, load_scenario
from ..units import UnitError, to_si
from ._fitproblem import Problem, nuisance
from ._fitsim import Experiment, workers
from ._fitstats import statistics

__all__ = ["Param", "FitResult", "fit", "parse_param"]

_PARAM = re.compile(r"^(?P<key>[\w.]+)=(?P<lo>[^:]+):(?P<hi>[^:]+)(?P<opts>(:(log|each))*)$")


@dataclass(frozen=True)
class Param:
    """One fitted parameter.

    Attributes
    ----------
    key : str
        Scenario key (``plant.fluid.bulk_modulus``).
    lo, hi : float
        Bounds in the key's SI unit.
    log : bool
        Searched log-spaced (for a parameter spanning decades).
    each : bool
        One value per experiment (a load mass that differs between runs), else shared.
    unit : str
        The key's SI unit.
    """

    key: str
    lo: float
    hi: float
    log: bool = False
    each: bool = False
    unit: str = ""

    def to_z(self, p: float) -> float:
        """Scaled coordinate in [0, 1] of value ``p``."""
        if self.log:
            return math.log(p / self.lo) / math.log(self.hi / self.lo)
        return (p - self.lo) / (self.hi - self.lo)

    def from_z(self, z: float) -> float:
        """Value of the scaled coordinate ``z``."""
        z = min(max(z, 0.0), 1.0)
        if self.log:
            return self.lo * (self.hi / self.lo) ** z
        return self.lo + z * (self.hi - self.lo)


def parse_param(text: str, scenario: Scenario) -> Param:
    """Read ``KEY=LOW:HIGH[:log][:each]`` (units accepted) against the scenario's schema.

    Parameters
    ----------
    text : str
        E.g. ``plant.fluid.bulk_modulus=0.5GPa:3GPa:log``.
    scenario : Scenario
        Whose keys are admissible (plant keys of its circuit).

    Returns
    -------
    Param
        The parameter with SI bounds.

    Raises
    ------
    ScenarioError
        Unknown or non-plant key, unreadable bounds, bounds the wrong way round or
        outside the key's limits, a log range not above zero.
    """
    from ..scenario import _schema, _suggest

    m = _PARAM.match(text.replace(" ", "")) if isinstance(text, str) else None
    if m is None:
        raise ScenarioError(f"--param {text!r}: expected KEY=LOW:HIGH[:log][:each], e.g. "
                            "plant.fluid.bulk_modulus=0.5GPa:3GPa:log")
    key = m["key"]
    sch = _schema(scenario.circuit)
    if key not in sch or not key.startswith("plant.") or sch[key].kind != "float":
        hint = _suggest(key, {k: v for k, v in sch.items() if k.startswith("plant.")})
        raise ScenarioError(f"--param {key}: not a plant parameter of circuit "
                            f"{scenario.circuit.name}{hint} (ehalab keys plant)")
    k = sch[key]
    try:
        lo, hi = (to_si(m[b], k.unit, f"--param {key} {b}") for b in ("lo", "hi"))
    except UnitError as exc:
        raise ScenarioError(str(exc)) from None
    opts = set(filter(None, m["opts"].split(":")))
    if not lo < hi:
        raise ScenarioError(f"--param {key}={m['lo']}:{m['hi']}: the lower bound {lo:g} "
                            f"{k.unit} must be below the upper bound {hi:g} {k.unit}")
    if (k.lo is not None and lo < k.lo) or (k.hi is not None and hi > k.hi):
        raise ScenarioError(f"--param {key}: bounds [{lo:g}, {hi:g}] {k.unit} leave the key's "
                            f"limits [{k.lo:g}, {k.hi:g}] {k.unit}")
    if "log" in opts and lo <= 0:
        raise ScenarioError(f"--param {key}: a :log range needs a lower bound above 0 "
                            f"(got {lo:g} {k.unit})")
    return Param(key, lo, hi, "log" in opts, "each" in opts, k.unit)


@dataclass
class FitResult:
    """What a fit found (every value SI).

    Attributes
    ----------
    names : list of str
        The fitted quantities: the key, or ``KEY@i`` for a per-experiment one (i from 1).
    values, stderr : ndarray
        Estimates and standard errors.
    ci95 : ndarray
        ``[n, 2]`` 95 % intervals.
    units : list of str
        SI unit of each.
    correlation : ndarray
        Correlation matrix of the estimates.
    rank, condition : int, float
        Rank and condition number of the scaled sensitivity matrix.
    unidentifiable : list of str
        Plain messages naming what the data cannot tell apart (empty when all is fine).
    sensitivity : list of tuple
        (name, RMS change of the weighted residual per 1 % change of the value),
        largest first.
    rmse, validation : dict of str to float
        RMSE per signal over the fitted / held-out experiments [SI].
    cost, cost_start : float
        Final and starting cost (half the sum of squared weighted residuals).
    evaluations, seconds : int, float
        Simulations run and wall time.
    interrupted : bool
        Ctrl-C stopped the search: the values are the best point found.
    n_user : int
        The first ``n_user`` names are the listed parameters; the rest are the
        experiments' initial states (``plant.initial.*@i``, nuisance parameters).
    """

    names: list[str]
    values: np.ndarray
    stderr: np.ndarray
    ci95: np.ndarray
    units: list[str]
    correlation: np.ndarray
    rank: int
    condition: float
    unidentifiable: list[str]
    sensitivity: list[tuple[str, float]]
    rmse: dict[str, float]
    validation: dict[str, float]
    cost: float
    cost_start: float
    evaluations: int
    seconds: float
    interrupted: bool = False
    message: str = ""
    n_user: int = 0
    experiments: list[Experiment] = field(default_factory=list, repr=False)
    validations: list[Experiment] = field(default_factory=list, repr=False)
    params: list[Param] = field(default_factory=list, repr=False)
    base: Scenario | None = field(default=None, repr=False)
    series: dict[str, list[np.ndarray]] = field(default_factory=dict, repr=False)

    def value(self, name: str) -> float:
        """Estimate of one fitted quantity (a key or ``KEY@i``)."""
        return float(self.values[self.names.index(name)])

    def to_json(self) -> dict[str, Any]:
        """The ``fit.json`` document (DESIGN.md's identification interface)."""
        from .fit_report import to_json

        return to_json(self)

    def scenario(self, experiment: int | None = None) -> Scenario:
        """The base scenario with the fitted values (per-experiment ones: that
        experiment's, 1-based; default their mean).

        Parameters
        ----------
        experiment : int, optional
            Which experiment's per-experiment values to take.
        """
        from .fit_report import fitted_overrides

        return self.base.with_overrides(fitted_overrides(self, experiment))

    def summary(self) -> str:
        """A table of the estimates, their intervals and the checks, with units."""
        from .fit_report import summary

        return summary(self)


def _experiments(base: Scenario, files, maps, signals, sigma, rtol) -> list[Experiment]:
    out = []
    for f in files:
        data = f if isinstance(f, Data) else read_data(f, maps, base.circuit)
        out.append(Experiment.build(base, data, signals, sigma, rtol))
    return out


def _sigma(weights: dict[str, Any] | None, base: Scenario) -> dict[str, float]:
    """``{signal: noise sd}`` from values with units (``{"x": "5 um"}``)."""
    from ..columns import table

    units = {c: u for c, (u, _) in table(base.circuit).items()}
    out = {}
    for s, v in (weights or {}).items():
        if s not in units:
            raise ScenarioError(f"--weights {s}: not a result column ({', '.join(list(units))})")
        try:
            out[s] = to_si(v, units[s], f"--weights {s}")
        except UnitError as exc:
            raise ScenarioError(str(exc)) from None
        if not out[s] > 0:
            raise ScenarioError(f"--weights {s} = {v!r}: a noise level must be above 0")
    return out


def fit(scenario: str | Path | Scenario, data: list, params: list[str | Param],
        signals: list[str] | None = None, weights: dict[str, Any] | None = None,
        validate: list | None = None, maps: list[str] | None = None,
        overrides: list[str] | dict | None = None, starts: int = 1, rtol: float = 1e-6,
        step: float = 1e-3, max_evaluations: int = 2000, initial: bool = True,
        progress: Callable[[int, float], None] | None = None) -> FitResult:
    """Fit plant parameters of a scenario to measured experiments.

    Parameters
    ----------
    scenario : str, Path or Scenario
        The plant (its values are the start of the search).
    data : list
        Data files (or :class:`~ehalab.datafile.Data`), one experiment each, with the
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
        ``COLUMN=SIGNAL[UNIT]`` for foreign files (:func:`ehalab.datafile.parse_map`).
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
    sigma = _sigma(weights, base)
    exps = _experiments(base, data, maps, signals, sigma, rtol)
    vals = _experiments(base, validate or [], maps, signals, sigma, rtol)
    with ThreadPoolExecutor(workers()) as pool:
        prob = Problem(plist, exps, pool, step, progress, nuisance(exps) if initial else [])
        sol, cost0, interrupted = _search(prob, starts, max_evaluations)
        return statistics(prob, sol, cost0, interrupted, vals, base, t0)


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
        return (z0 if prob.best[1] is None else prob.best[1]), cost0, True
    return best[1], cost0, False
