"""What :func:`ehalab.analysis.fit.fit` returns."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..model.scenario import Scenario
from ._fitsim import Experiment
from .fit_params import Param

__all__ = ["FitResult"]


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
    message : str
        The residual standard deviation in noise units (1 = the noise level).
    interval : str
        How the listed parameters' ``ci95`` were found: ``wald`` (value +- t stderr)
        or ``profile`` (profile likelihood, ``fit(profile=True)``).
    experiments, validations : list of Experiment
        The fitted and the held-out experiments (data, replay scenario, weights).
    params : list of Param
        The listed parameters.
    base : Scenario
        The scenario fitted (:meth:`scenario` puts the values in).
    series : dict
        ``fit`` and ``validation``: the simulated rows of each experiment at the values.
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
    interval: str = "wald"
    experiments: list[Experiment] = field(default_factory=list, repr=False)
    validations: list[Experiment] = field(default_factory=list, repr=False)
    params: list[Param] = field(default_factory=list, repr=False)
    base: Scenario | None = field(default=None, repr=False)
    series: dict[str, list[np.ndarray]] = field(default_factory=dict, repr=False)

    def value(self, name: str) -> float:
        """Estimate of one fitted quantity.

        Parameters
        ----------
        name : str
            A key or ``KEY@i``.
        """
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
