"""The least-squares problem of a fit: scaled coordinates z in [0, 1] of every
fitted quantity (shared, per experiment, or an experiment's initial state) ->
the weighted residuals of all experiments, and its forward-difference
Jacobian with each column simulated only for the experiments it changes."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..model.scenario import ScenarioError
from ._fitsim import Experiment, evaluate

__all__ = ["Problem", "nuisance"]

#: half-width of an initial-state nuisance parameter's bounds, in noise levels
NUISANCE_WIDTH = 50.0


def nuisance(exps: list[Experiment]) -> list[tuple[object, int]]:
    """Initial-state parameters of each experiment: the position (if x is compared)
    and both chamber pressures (if p1 and p2 are), bounded to the first sample +-
    :data:`NUISANCE_WIDTH` noise levels. An open-loop run integrates the flow, so
    the first sample's noise would shift every later position (and, in a closed
    circuit, the pressure level) and bias the parameters."""
    from .fit_params import Param

    out = []
    for e, exp in enumerate(exps):
        v = exp.scenario.values
        pairs = [("x", "plant.initial.position")]
        if {"p1", "p2"} <= set(exp.signals) and "plant.initial.p1" in v:
            pairs += [("p1", "plant.initial.p1"), ("p2", "plant.initial.p2")]
        for sig, key in pairs:
            if sig not in exp.signals or key not in v:
                continue
            c, w = v[key], max(NUISANCE_WIDTH * exp.sigma[sig], 1e-9)
            lo, hi = c - w, c + w
            if key == "plant.initial.position":
                lo, hi = max(lo, 0.0), min(hi, v["plant.cylinder.stroke"])
            elif "plant.fluid.vapour_pressure" in v:  # a chamber can start only above it
                p_vap = v["plant.fluid.vapour_pressure"] - v["plant.fluid.atmospheric_pressure"]
                lo = max(lo, p_vap + v.get("plant.fluid.cavitation_transition", 0.0))
                hi = max(hi, lo + w)
            unit = "m" if sig == "x" else "Pa"
            out.append((Param(key, lo, hi, unit=unit), e))
    return out


class Problem:
    """The map z -> residuals, with the count of simulations and the best point so
    far (kept on Ctrl-C).

    Parameters
    ----------
    params : list of Param
        The user's parameters (shared, or ``each`` = one per experiment).
    exps : list of Experiment
        The experiments.
    pool : ThreadPoolExecutor
        Threads for the batch runs.
    step : float
        Forward-difference step in z.
    progress : callable or None
        ``progress(simulations, best_cost)``.
    extra : list of (Param, int)
        Parameters of one experiment only (initial states, :func:`nuisance`).
    """

    def __init__(self, params, exps: list[Experiment], pool, step: float,
                 progress: Callable[[int, float], None] | None, extra=()):
        self.params, self.exps, self.pool, self.step = params, exps, pool, step
        self.progress = progress
        keys = [k[0] for k in exps[0].scenario.circuit.params]
        self.names: list[str] = []
        self.quantities: list = []
        self.slots: list[list[tuple[int, int]]] = [[] for _ in exps]  # (model index, z index)

        def add(p, name: str, members) -> None:
            for e in members:
                self.slots[e].append((keys.index(p.key[len("plant."):]), len(self.names)))
            self.names.append(name)
            self.quantities.append(p)

        for p in params:
            if p.each:
                for e in range(len(exps)):
                    add(p, f"{p.key}@{e + 1}", [e])
            else:
                add(p, p.key, range(len(exps)))
        self.n_user = len(self.names)
        for p, e in extra:
            add(p, f"{p.key}@{e + 1}", [e])
        self.evals, self.best = 0, (math.inf, None)
        self.last_rows: list[list] = []

    def z0(self) -> np.ndarray:
        """Start: the scenario's values (the first samples' for initial states), in the bounds."""
        out = []
        for j, p in enumerate(self.quantities):
            e = next(e for e, sl in enumerate(self.slots) if any(q == j for _, q in sl))
            v = self.exps[e].scenario[p.key]
            out.append(min(max(p.to_z(min(max(v, p.lo), p.hi)), 0.0), 1.0))
        return np.array(out)

    def values(self, z: np.ndarray) -> np.ndarray:
        """Physical values of the scaled coordinates."""
        return np.array([p.from_z(zi) for p, zi in zip(self.quantities, z)])

    def plant(self, e: int, zs: np.ndarray) -> np.ndarray:
        """Plant vectors of experiment ``e`` at each row of ``zs``."""
        out = np.tile(np.array(self.exps[e].scenario.plant_vector()), (zs.shape[0], 1))
        for r, z in enumerate(zs):
            for idx, j in self.slots[e]:
                out[r, idx] = self.quantities[j].from_z(z[j])
        return out

    def _simulate(self, e: int, zs: np.ndarray) -> list[np.ndarray]:
        exp = self.exps[e]
        rows = evaluate(exp, self.plant(e, zs), self.pool)
        self.evals += len(rows)
        for i, r in enumerate(rows):
            if r is None:
                vals = ", ".join(f"{n} = {v:.6g}" for n, v in zip(self.names,
                                                                  self.values(zs[i])))
                raise ScenarioError(f"fit: {exp.data.source}: {exp.last_failure} (at {vals})")
        return rows

    def _track(self, zs, res) -> None:
        for z, r in zip(zs, res):
            c = 0.5 * float(r @ r)
            if c < self.best[0]:
                self.best = (c, z.copy())
        if self.progress:
            self.progress(self.evals, self.best[0])

    def fun(self, z: np.ndarray) -> np.ndarray:
        """Residuals at ``z``."""
        rows = [self._simulate(e, z[None, :]) for e in range(len(self.exps))]
        self.last_rows = rows
        r = np.concatenate([exp.residuals(rw[0]) for exp, rw in zip(self.exps, rows)])
        self._track([z], [r])
        return r

    def jacobian(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Residuals at ``z`` and their forward differences of ``step`` in z (backward at
        the upper bound); each experiment simulates z and only the columns it depends
        on, all in one parallel batch."""
        n = z.size
        hs = np.where(z + self.step <= 1.0, self.step, -self.step)
        r0, cols, self.last_rows = [], [], []
        for e, exp in enumerate(self.exps):
            used = sorted({j for _, j in self.slots[e]})
            zs = np.vstack([z] + [z + np.eye(n)[j] * hs[j] for j in used])
            rows = self._simulate(e, zs)
            self.last_rows.append(rows)
            res = [exp.residuals(r) for r in rows]
            je = np.zeros((res[0].size, n))
            for k, j in enumerate(used):
                je[:, j] = (res[k + 1] - res[0]) / hs[j]
            r0.append(res[0])
            cols.append(je)
        r = np.concatenate(r0)
        self._track([z], [r])
        return r, np.vstack(cols)

    def jac(self, z: np.ndarray) -> np.ndarray:
        """The Jacobian at ``z`` (for ``least_squares``)."""
        return self.jacobian(z)[1]
