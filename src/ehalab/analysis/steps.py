"""Step response characteristics (overshoot, peak, rise and settling time, steady-state
error) of a position response, as MATLAB's ``stepinfo``; re-exported by
:mod:`ehalab.analysis.metrics`."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence

    import pandas as pd

    ArrayLike = np.ndarray | pd.Series | Sequence[float]

from ._inputs import as_scalar as _as_scalar
from ._inputs import as_signal as _as_signal
from ._inputs import as_time as _as_time
from ._inputs import check_length as _check_length

__all__ = ["StepInfo", "step_info", "STEADY_STATE_FRACTION"]

#: Fraction of the evaluation window (at its end) averaged for the
#: steady-state error in :func:`step_info`.
STEADY_STATE_FRACTION = 0.05


@dataclass(frozen=True)
class StepInfo:
    """Step response characteristics (see :func:`step_info`).

    Parameters
    ----------
    overshoot : float
        Overshoot beyond the final value in the step's direction, in % of the
        step size ``|x_final - x_initial|``; 0 if the response never passes
        the final value.
    peak : float
        Position at the extreme of the response in the step's direction [m].
    peak_time : float
        Time of (the first sample of) the peak, measured from the step
        instant [s].
    rise_time : float
        Time between the lower and upper rise-limit crossings [s]; NaN if the
        upper limit is never reached.
    settling_time : float
        Time from the step instant after which ``|x - x_final|`` stays within
        ``settling_band * |x_final - x_initial|`` [s]; NaN if never.
    steady_state_error : float
        ``x_final`` minus the mean position over the last 5 % of the window
        (or the last sample if that span holds only one) [m].
    """

    overshoot: float
    peak: float
    peak_time: float
    rise_time: float
    settling_time: float
    steady_state_error: float


def _first_crossing(t: np.ndarray, y: np.ndarray, level: float) -> float:
    """Time at which ``y`` first reaches ``level`` from below.

    Parameters
    ----------
    t : numpy.ndarray
        Time stamps [s].
    y : numpy.ndarray
        Normalised response (0 at the initial, 1 at the final value).
    level : float
        Normalised crossing level.

    Returns
    -------
    float
        Crossing time, linearly interpolated between samples [s]; NaN if the
        level is never reached.
    """
    idx = np.flatnonzero(y >= level)
    if idx.size == 0:
        return math.nan
    k = int(idx[0])
    if k == 0:
        return float(t[0])
    y0, y1 = float(y[k - 1]), float(y[k])
    frac = (level - y0) / (y1 - y0)
    return float(t[k - 1] + frac * (t[k] - t[k - 1]))


def _settling_time(t: np.ndarray, err: np.ndarray, limit: float) -> float:
    """Last exit of ``err`` from the band ``|err| <= limit``, interpolated linearly to the
    boundary between the last sample outside and the next [s, absolute]; ``t[0]`` when
    every sample is inside, NaN when the last one is outside."""
    outside = np.flatnonzero(np.abs(err) > limit)
    if outside.size == 0:
        return float(t[0])
    if outside[-1] == err.size - 1:
        return math.nan
    k = int(outside[-1])
    e0, e1 = float(err[k]), float(err[k + 1])
    boundary = math.copysign(limit, e0)
    frac = (e0 - boundary) / (e0 - e1)
    return float(t[k] + frac * (t[k + 1] - t[k]))


def step_info(
    t: ArrayLike,
    x: ArrayLike,
    t_step: float,
    x_initial: float,
    x_final: float,
    settling_band: float = 0.02,
    rise_limits: tuple[float, float] = (0.1, 0.9),
    t_end: float | None = None,
) -> StepInfo:
    """Step response characteristics of a position response.

    As in MATLAB's ``stepinfo``, everything is measured relative to the step
    size ``d = x_final - x_initial`` and from the step instant ``t_step``, so
    steps between non-zero positions and negative steps are handled alike:
    the response is normalised to ``y = (x - x_initial) / d`` (0 before, 1
    after the step) and overshoot is taken in the step's direction. Only
    samples with ``t >= t_step`` and ``t < t_end`` are used, so a multi-step
    run can be cut into one segment per step.

    Parameters
    ----------
    t : array_like
        Time stamps [s], strictly increasing.
    x : array_like
        Position [m], same length as `t`.
    t_step : float
        Step instant [s]; times are reported relative to it.
    x_initial : float
        Position before the step [m].
    x_final : float
        Commanded position after the step [m]; must differ from `x_initial`.
    settling_band : float, optional
        Settling band as a fraction of ``|d|``, ``0 < settling_band < 1``.
        Default 0.02.
    rise_limits : tuple of float, optional
        Lower and upper fractions of the step for the rise time,
        ``0 <= low < high <= 1``. Crossings are interpolated linearly between
        samples. Default ``(0.1, 0.9)``.
    t_end : float, optional
        End of the segment (exclusive) [s]. Default: end of the data.

    Returns
    -------
    StepInfo
        Overshoot [%], peak [m], peak time [s], rise time [s], settling time
        [s] and steady-state error [m].

    Raises
    ------
    ValueError
        On invalid inputs, ``x_final == x_initial``, parameters out of range
        or a segment with fewer than 2 samples.

    Notes
    -----
    The settling time is interpolated linearly between the last sample
    outside the band and the following one. It is 0 when every sample of the
    segment is inside the band, and NaN when the last sample is outside.
    """
    tt = _as_time(t)
    xx = _as_signal("x", x)
    _check_length("x", xx, tt.size)
    ts = _as_scalar("t_step", t_step)
    x0 = _as_scalar("x_initial", x_initial)
    xf = _as_scalar("x_final", x_final)
    band = _as_scalar("settling_band", settling_band)
    if not 0.0 < band < 1.0:
        msg = f"settling_band must satisfy 0 < settling_band < 1, got {band!r}"
        raise ValueError(msg)
    try:
        lo, hi = (float(v) for v in rise_limits)
    except (TypeError, ValueError) as exc:
        msg = f"rise_limits must be a pair of floats, got {rise_limits!r}"
        raise ValueError(msg) from exc
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo < hi <= 1.0):
        msg = f"rise_limits must satisfy 0 <= low < high <= 1, got {rise_limits!r}"
        raise ValueError(msg)
    d = xf - x0
    if d == 0.0:
        msg = f"x_final={xf!r} must differ from x_initial={x0!r} (step size 0)"
        raise ValueError(msg)

    mask = tt >= ts
    if t_end is not None:
        te = _as_scalar("t_end", t_end)
        if te <= ts:
            msg = f"t_end={te!r} must be greater than t_step={ts!r}"
            raise ValueError(msg)
        mask &= tt < te
    count = int(np.count_nonzero(mask))
    if count < 2:
        end = "end of data" if t_end is None else repr(float(t_end))
        msg = (
            f"t_step={ts!r} (t_end={end}) leaves {count} sample(s) in the "
            f"segment, at least 2 are required "
            f"(t[0]={float(tt[0])!r}, t[-1]={float(tt[-1])!r})"
        )
        raise ValueError(msg)
    tw = tt[mask]
    xw = xx[mask]
    y = (xw - x0) / d

    # Overshoot and peak in the step's direction.
    k_peak = int(np.argmax(y))
    overshoot = max(0.0, float(y[k_peak]) - 1.0) * 100.0
    peak = float(xw[k_peak])
    peak_time = float(tw[k_peak]) - ts

    # Rise time from interpolated first crossings.
    rise_time = _first_crossing(tw, y, hi) - _first_crossing(tw, y, lo)

    settling_time = _settling_time(tw, xw - xf, band * abs(d)) - ts

    # Steady-state error over the tail of the segment.
    tail = tw >= tw[-1] - STEADY_STATE_FRACTION * (tw[-1] - tw[0])
    steady_state_error = xf - float(np.mean(xw[tail]))

    return StepInfo(
        overshoot=overshoot,
        peak=peak,
        peak_time=peak_time,
        rise_time=float(rise_time),
        settling_time=float(settling_time),
        steady_state_error=steady_state_error,
    )
