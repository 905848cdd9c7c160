"""Profile-likelihood intervals of a fit (``fit(profile=True)``, ``--profile``).

For each listed parameter the others (initial states included) are fitted again
with it held at trial values on both sides of the estimate; the interval's ends
are where the re-fitted cost has risen by ``t(0.975, m - n)^2 s^2 / 2`` (the
likelihood-ratio form of the Wald interval, exact for a quadratic cost). The
trial values follow the cost's own curvature: the first at the Wald end, the next
where a parabola through the estimate and the last trial meets the target, the
end interpolated between the two trials that bracket it (or the bound).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["profile_intervals"]

#: trial values per side (each one re-fit of the other quantities)
TRIALS = 3


def _refit(prob, z: np.ndarray, j: int) -> float:
    """Cost with z[j] held and the rest re-fitted from ``z``."""
    from scipy.optimize import least_squares

    free = [i for i in range(z.size) if i != j]
    if not free:
        r = prob.fun(z)
        return 0.5 * float(r @ r)

    def full(w):
        x = z.copy()
        x[free] = w
        return x

    sol = least_squares(lambda w: prob.fun(full(w)), z[free],
                        jac=lambda w: prob.jac(full(w))[:, free], bounds=(0.0, 1.0),
                        method="trf", xtol=1e-8, ftol=1e-6, gtol=1e-8, max_nfev=50)
    return float(sol.cost)


def _side(prob, z: np.ndarray, j: int, cost: float, target: float, first: float,
          sign: float) -> float:
    """z_j of the interval's end on one side (the bound if the cost never reaches it)."""
    bound = 1.0 if sign > 0 else 0.0
    lo_z, lo_c = z[j], cost
    trial = min(max(first, 0.0), 1.0)
    for _ in range(TRIALS):
        if trial == lo_z:
            return bound
        zt = z.copy()
        zt[j] = trial
        c = _refit(prob, zt, j)
        if c >= target:  # bracketed: interpolate on the parabola's square root
            a, b = math.sqrt(max(lo_c - cost, 0.0)), math.sqrt(c - cost)
            w = (math.sqrt(target - cost) - a) / max(b - a, 1e-300)
            return lo_z + w * (trial - lo_z)
        lo_z, lo_c = trial, c
        if trial == bound:
            return bound
        curv = (c - cost) / (trial - z[j]) ** 2 if c > cost else 0.0
        step = math.sqrt((target - cost) / curv) if curv > 0 else 2 * abs(trial - z[j])
        trial = min(max(z[j] + sign * 1.2 * step, 0.0), 1.0)
    return bound


def profile_intervals(prob, z: np.ndarray, cost: float, s2: float, tq: float,
                      wald: np.ndarray) -> np.ndarray:
    """``[n_user, 2]`` profile-likelihood 95 % intervals of the listed parameters (SI).

    Parameters
    ----------
    prob : Problem
        The fit problem (full horizon).
    z : ndarray
        The solution in scaled coordinates.
    cost : float
        Its cost.
    s2 : float
        Residual variance.
    tq : float
        t(0.975, m - n).
    wald : ndarray
        The Wald intervals (SI), the first trials.
    """
    target = cost + 0.5 * tq * tq * s2
    out = np.empty((prob.n_user, 2))
    progress, prob.progress = prob.progress, None
    try:
        for j in range(prob.n_user):
            q = prob.quantities[j]
            ends = []
            for k, sign in ((0, -1.0), (1, 1.0)):
                w = wald[j, k]
                first = q.to_z(min(max(w, q.lo), q.hi)) if math.isfinite(w) else z[j] + sign * 0.1
                ends.append(q.from_z(_side(prob, z, j, cost, target, first, sign)))
            out[j] = sorted(ends)
    finally:
        prob.progress = progress
    return out
