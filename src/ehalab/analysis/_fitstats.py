"""What a fit's solution says: the Gauss-Newton covariance, 95 % intervals,
correlations, identifiability (rank and condition of the scaled sensitivity
matrix, the pairs and directions the data cannot tell apart), the sensitivity
ranking and the RMSE on fitted and held-out data."""

from __future__ import annotations

import math
import time

import numpy as np

__all__ = ["statistics", "identifiability", "CORRELATED", "RANK_TOL"]

#: absolute correlation above which two estimates are reported as not told apart
CORRELATED = 0.99
#: singular values below this fraction of the largest count as rank lost
RANK_TOL = 1e-4


def identifiability(js: np.ndarray, names: list[str], corr: np.ndarray
                    ) -> tuple[int, float, list[str]]:
    """Rank, condition and plain messages from the sensitivity matrix.

    Parameters
    ----------
    js : ndarray
        ``[m, n]`` weighted-residual sensitivities to relative changes of each value
        (columns J_p p).
    names : list of str
        The quantities.
    corr : ndarray
        Their correlation matrix.

    Returns
    -------
    tuple
        (rank, condition number, messages).
    """
    sv, vt = np.linalg.svd(js, full_matrices=False)[1:]
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    rank = int(np.count_nonzero(sv > RANK_TOL * sv[0])) if sv[0] > 0 else 0
    msgs = []
    for i in range(len(names)):
        if not np.any(js[:, i]):
            msgs.append(f"{names[i]} has no effect on the compared signals")
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            if np.isfinite(corr[i, j]) and abs(corr[i, j]) > CORRELATED:
                msgs.append(f"the data cannot tell {names[i]} and {names[j]} apart (correlation "
                            f"{corr[i, j]:+.4f}): fix one, or add an experiment that moves them "
                            "differently (ehalab excite)")
    if rank < len(names) and not msgs:
        v = vt[-1]
        big = [names[k] for k in np.argsort(-np.abs(v))[:3] if abs(v[k]) > 0.2]
        msgs.append(f"the sensitivity matrix has rank {rank} of {len(names)}: a combination "
                    f"of {', '.join(big)} leaves the residuals unchanged")
    return rank, cond, msgs


def _rmse(exps, rows) -> dict[str, float]:
    acc: dict[str, list[float]] = {}
    for exp, r in zip(exps, rows):
        res = exp.residuals(r)
        k = 0
        tmax = exp.t_end + 1e-9
        for s in exp.signals:
            n = int(np.count_nonzero(exp._masks[s] & (exp.data.t <= tmax)))
            acc.setdefault(s, []).extend((res[k:k + n] * exp.sigma[s]).tolist())
            k += n
    return {s: float(np.sqrt(np.mean(np.square(v)))) for s, v in acc.items()}


def _validation(prob, z, vals) -> tuple[dict[str, float], list[np.ndarray]]:
    """RMSE of held-out experiments at the fitted values (per-experiment ones: their mean)."""
    from ._fitsim import evaluate

    if not vals:
        return {}, []
    shared = {}
    for p in prob.params:
        shared[p.key] = float(np.mean([q.from_z(z[j]) for j, q in
                                       enumerate(prob.quantities[:prob.n_user]) if q is p]))
    keys = [k[0] for k in vals[0].scenario.circuit.params]
    rows = []
    for exp in vals:
        pv = np.array(exp.scenario.plant_vector())
        for k, v in shared.items():
            pv[keys.index(k[len("plant."):])] = v
        r = evaluate(exp, pv[None, :], prob.pool)[0]
        if r is None:
            from ..model.scenario import ScenarioError

            raise ScenarioError(f"fit --validate {exp.data.source}: {exp.last_failure}")
        rows.append(r)
    return _rmse(vals, rows), rows


def statistics(prob, z: np.ndarray, cost0: float, interrupted: bool, vals, base, t0: float,
               profile: bool = False):
    """The :class:`~ehalab.analysis.fit.FitResult` at the solution ``z``.

    Parameters
    ----------
    prob : _Problem
        The fit problem.
    z : ndarray
        Solution in scaled coordinates.
    cost0 : float
        Cost at the start.
    interrupted : bool
        Stopped by Ctrl-C.
    vals : list of Experiment
        Held-out experiments.
    base : Scenario
        The scenario fitted.
    t0 : float
        ``perf_counter`` at the start.
    profile : bool
        Profile-likelihood intervals for the listed parameters (else Wald).
    """
    from scipy import stats

    from ._fitresult import FitResult

    n = z.size
    r0, jz = prob.jacobian(z)
    values = prob.values(z)
    dpdz = np.array([(p.from_z(min(zi + 1e-7, 1)) - p.from_z(max(zi - 1e-7, 0)))
                     / (min(zi + 1e-7, 1) - max(zi - 1e-7, 0))
                     for p, zi in zip(prob.quantities, z)])
    jp = jz / dpdz
    m = r0.size
    dof = max(m - n, 1)
    cost = 0.5 * float(r0 @ r0)
    s2 = 2.0 * cost / dof
    # in the scaled coordinates (columns of like size), then to SI: cov_p = D cov_z D
    cov = s2 * np.linalg.pinv(jz.T @ jz) * np.outer(dpdz, dpdz)
    se = np.sqrt(np.clip(np.diag(cov), 0, None))
    d = np.where(se > 0, se, np.nan)
    corr = cov / np.outer(d, d)
    tq = float(stats.t.ppf(0.975, dof))
    ci = np.empty((n, 2))
    for i, p in enumerate(prob.quantities):
        if p.log and values[i] > 0:
            sl = se[i] / values[i]
            ci[i] = values[i] * math.exp(-tq * sl), values[i] * math.exp(tq * sl)
        else:
            ci[i] = values[i] - tq * se[i], values[i] + tq * se[i]
    if profile and not interrupted:
        from ._fitprofile import profile_intervals

        ci[:prob.n_user] = profile_intervals(prob, z, cost, s2, tq, ci[:prob.n_user])
    js = jp * values
    nu = prob.n_user  # the checks concern the user's parameters, not the initial states
    rank, cond, msgs = identifiability(js[:, :nu], prob.names[:nu], corr[:nu, :nu])
    sens = sorted(((nm, float(np.sqrt(np.mean(np.square(js[:, i] * 0.01)))))
                   for i, nm in enumerate(prob.names[:nu])), key=lambda x: -x[1])
    fitted = [rows[0] for rows in prob.last_rows]
    vrmse, vrows = _validation(prob, z, vals)
    return FitResult(
        names=prob.names, values=values, stderr=se, ci95=ci,
        units=[p.unit for p in prob.quantities], correlation=corr, rank=rank, condition=cond,
        unidentifiable=msgs, sensitivity=sens, rmse=_rmse(prob.exps, fitted),
        validation=vrmse, cost=cost, cost_start=cost0, evaluations=prob.evals,
        seconds=time.perf_counter() - t0, interrupted=interrupted,
        interval="profile" if profile and not interrupted else "wald",
        message=f"residual sd {math.sqrt(s2):.3g} (1 = the noise level given or estimated)",
        experiments=prob.exps, validations=vals, params=prob.params, base=base,
        series={"fit": fitted, "validation": vrows}, n_user=nu)

