"""Performance metrics for closed-loop position-control runs of the EHA.

All functions take one-dimensional sequences (numpy arrays, pandas Series or
lists) sampled at the control instants. Sampling is not assumed to be uniform:
integrals use the trapezoidal rule over the actual time stamps.

Every function validates its inputs and raises :class:`ValueError` with a
message naming the offending argument, its value and the violated limit when
lengths differ, fewer than two samples are given, the time vector is not
strictly increasing or a value is NaN or infinite.

Units follow the project convention: time in s, positions in m, pump speed
(control input) in rad/s, flows in m^3/s and pressures in Pa.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

# numpy's own trapezoidal rule (``trapz`` before numpy 2.0): importing
# scipy.integrate for it would cost the command line about 0.4 s
trapezoid = getattr(np, "trapezoid", None) or np.trapz

if TYPE_CHECKING:
    from collections.abc import Sequence

    import pandas as pd

    ArrayLike = np.ndarray | pd.Series | Sequence[float]

__all__ = [
    "StepInfo",
    "error",
    "hydraulic_energy",
    "iae",
    "integral_u2",
    "ise",
    "itae",
    "max_abs_error",
    "rmse",
    "step_info",
    "summary",
    "total_variation",
]

#: Fraction of the evaluation window (at its end) averaged for the
#: steady-state error in :func:`step_info`.
STEADY_STATE_FRACTION = 0.05


# ---------------------------------------------------------------------------
# Input validation helpers
# ---------------------------------------------------------------------------
def _as_signal(name: str, value: ArrayLike) -> np.ndarray:
    """Convert ``value`` to a finite one-dimensional float array.

    Parameters
    ----------
    name : str
        Argument name used in error messages.
    value : array_like
        Sequence to convert.

    Returns
    -------
    numpy.ndarray
        One-dimensional float copy of ``value``.

    Raises
    ------
    ValueError
        If ``value`` is not one-dimensional, has fewer than 2 samples or
        contains NaN/inf.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        msg = f"{name} must be a numeric 1-D sequence, got {value!r}"
        raise ValueError(msg) from exc
    if arr.ndim != 1:
        msg = f"{name} must be 1-D, got shape {arr.shape} (ndim={arr.ndim}, limit: 1)"
        raise ValueError(msg)
    if arr.size < 2:
        msg = f"{name} must contain at least 2 samples, got {arr.size}"
        raise ValueError(msg)
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        k = int(bad[0])
        msg = (
            f"{name} must be finite (no NaN/inf), got {name}[{k}]={float(arr[k])!r} "
            f"({bad.size} non-finite sample(s))"
        )
        raise ValueError(msg)
    return arr


def _as_time(t: ArrayLike) -> np.ndarray:
    """Validate a time vector: finite, at least 2 samples, strictly increasing.

    Parameters
    ----------
    t : array_like
        Time stamps [s].

    Returns
    -------
    numpy.ndarray
        Validated float copy of ``t``.

    Raises
    ------
    ValueError
        If ``t`` is invalid (see :func:`_as_signal`) or not strictly
        increasing.
    """
    arr = _as_signal("t", t)
    steps = np.diff(arr)
    bad = np.flatnonzero(steps <= 0.0)
    if bad.size:
        k = int(bad[0])
        msg = (
            f"t must be strictly increasing, got t[{k + 1}]={float(arr[k + 1])!r} "
            f"<= t[{k}]={float(arr[k])!r}"
        )
        raise ValueError(msg)
    return arr


def _check_length(name: str, arr: np.ndarray, n: int, ref: str = "t") -> None:
    """Raise if ``arr`` does not have ``n`` samples.

    Parameters
    ----------
    name : str
        Argument name used in error messages.
    arr : numpy.ndarray
        Array to check.
    n : int
        Required length.
    ref : str, optional
        Name of the argument that defines the required length.

    Raises
    ------
    ValueError
        If ``len(arr) != n``.
    """
    if arr.size != n:
        msg = f"{name} has length {arr.size}, expected {n} (length of {ref})"
        raise ValueError(msg)


def _as_scalar(name: str, value: float) -> float:
    """Validate a finite real scalar.

    Parameters
    ----------
    name : str
        Argument name used in error messages.
    value : float
        Value to check.

    Returns
    -------
    float
        ``value`` as a Python float.

    Raises
    ------
    ValueError
        If ``value`` is not a finite real number.
    """
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        msg = f"{name} must be a real number, got {value!r}"
        raise ValueError(msg) from exc
    if not math.isfinite(out):
        msg = f"{name} must be finite, got {name}={out!r}"
        raise ValueError(msg)
    return out


def _window_mask(t: np.ndarray, t_start: float | None) -> np.ndarray:
    """Boolean mask of the samples with ``t >= t_start``.

    Parameters
    ----------
    t : numpy.ndarray
        Validated time vector [s].
    t_start : float or None
        Start of the evaluation window [s]; ``None`` selects all samples.

    Returns
    -------
    numpy.ndarray
        Boolean mask with at least 2 true entries.

    Raises
    ------
    ValueError
        If fewer than 2 samples lie in the window.
    """
    if t_start is None:
        return np.ones(t.size, dtype=bool)
    t0 = _as_scalar("t_start", t_start)
    mask = t >= t0
    count = int(np.count_nonzero(mask))
    if count < 2:
        msg = (
            f"t_start={t0!r} leaves {count} sample(s) with t >= t_start, "
            f"at least 2 are required (t[-1]={float(t[-1])!r})"
        )
        raise ValueError(msg)
    return mask


def _tracking(
    t: ArrayLike,
    x_ref: ArrayLike,
    x: ArrayLike,
    t_start: float | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Validate tracking data and return the windowed time and error.

    Parameters
    ----------
    t : array_like
        Time stamps [s].
    x_ref : array_like
        Reference position [m].
    x : array_like
        Measured/simulated position [m].
    t_start : float or None
        Start of the evaluation window [s]; ``None`` uses all samples.

    Returns
    -------
    tuple of numpy.ndarray
        ``(t_w, e_w)``: time [s] and error ``x_ref - x`` [m] in the window.
    """
    e = error(t, x_ref, x)
    tt = np.asarray(t, dtype=float)
    mask = _window_mask(tt, t_start)
    return tt[mask], e[mask]


# ---------------------------------------------------------------------------
# Tracking-error metrics
# ---------------------------------------------------------------------------
def error(t: ArrayLike, x_ref: ArrayLike, x: ArrayLike) -> np.ndarray:
    """Tracking error ``e = x_ref - x``.

    Parameters
    ----------
    t : array_like
        Time stamps [s], strictly increasing (validated only).
    x_ref : array_like
        Reference position [m], same length as `t`.
    x : array_like
        Actual position [m], same length as `t`.

    Returns
    -------
    numpy.ndarray
        Tracking error [m].

    Raises
    ------
    ValueError
        On mismatched lengths, fewer than 2 samples, non-increasing `t` or
        non-finite values.
    """
    tt = _as_time(t)
    r = _as_signal("x_ref", x_ref)
    y = _as_signal("x", x)
    _check_length("x_ref", r, tt.size)
    _check_length("x", y, tt.size)
    return r - y


def iae(
    t: ArrayLike, x_ref: ArrayLike, x: ArrayLike, t_start: float | None = None
) -> float:
    """Integral of the absolute error, ``∫ |e| dt``.

    Parameters
    ----------
    t : array_like
        Time stamps [s], strictly increasing.
    x_ref : array_like
        Reference position [m].
    x : array_like
        Actual position [m].
    t_start : float, optional
        Only samples with ``t >= t_start`` are used [s]. Default: all.

    Returns
    -------
    float
        IAE [m·s].

    Raises
    ------
    ValueError
        On invalid inputs or a window with fewer than 2 samples.
    """
    tw, ew = _tracking(t, x_ref, x, t_start)
    return float(trapezoid(np.abs(ew), tw))


def ise(
    t: ArrayLike, x_ref: ArrayLike, x: ArrayLike, t_start: float | None = None
) -> float:
    """Integral of the squared error, ``∫ e² dt``.

    Parameters
    ----------
    t : array_like
        Time stamps [s], strictly increasing.
    x_ref : array_like
        Reference position [m].
    x : array_like
        Actual position [m].
    t_start : float, optional
        Only samples with ``t >= t_start`` are used [s]. Default: all.

    Returns
    -------
    float
        ISE [m²·s].

    Raises
    ------
    ValueError
        On invalid inputs or a window with fewer than 2 samples.
    """
    tw, ew = _tracking(t, x_ref, x, t_start)
    return float(trapezoid(ew * ew, tw))


def itae(
    t: ArrayLike, x_ref: ArrayLike, x: ArrayLike, t_start: float | None = None
) -> float:
    """Integral of time-weighted absolute error, ``∫ (t - t0) |e| dt``.

    Parameters
    ----------
    t : array_like
        Time stamps [s], strictly increasing.
    x_ref : array_like
        Reference position [m].
    x : array_like
        Actual position [m].
    t_start : float, optional
        Only samples with ``t >= t_start`` are used and the weighting time is
        measured from ``t0 = t_start`` [s]. Default: all samples, ``t0 = t[0]``.

    Returns
    -------
    float
        ITAE [m·s²].

    Raises
    ------
    ValueError
        On invalid inputs or a window with fewer than 2 samples.
    """
    tw, ew = _tracking(t, x_ref, x, t_start)
    t0 = float(np.asarray(t, dtype=float)[0]) if t_start is None else float(t_start)
    return float(trapezoid((tw - t0) * np.abs(ew), tw))


def rmse(
    t: ArrayLike, x_ref: ArrayLike, x: ArrayLike, t_start: float | None = None
) -> float:
    """Time-weighted root-mean-square error, ``sqrt(∫ e² dt / T)``.

    ``T`` is the duration of the evaluation window (first to last sample in
    it), so non-uniform sampling does not bias the result.

    Parameters
    ----------
    t : array_like
        Time stamps [s], strictly increasing.
    x_ref : array_like
        Reference position [m].
    x : array_like
        Actual position [m].
    t_start : float, optional
        Only samples with ``t >= t_start`` are used [s]. Default: all.

    Returns
    -------
    float
        RMSE [m].

    Raises
    ------
    ValueError
        On invalid inputs or a window with fewer than 2 samples.
    """
    tw, ew = _tracking(t, x_ref, x, t_start)
    duration = float(tw[-1] - tw[0])
    return math.sqrt(float(trapezoid(ew * ew, tw)) / duration)


def max_abs_error(
    t: ArrayLike, x_ref: ArrayLike, x: ArrayLike, t_start: float | None = None
) -> float:
    """Maximum absolute tracking error over the window, ``max |e|``.

    Parameters
    ----------
    t : array_like
        Time stamps [s], strictly increasing.
    x_ref : array_like
        Reference position [m].
    x : array_like
        Actual position [m].
    t_start : float, optional
        Only samples with ``t >= t_start`` are used [s]. Default: all.

    Returns
    -------
    float
        Maximum absolute error [m].

    Raises
    ------
    ValueError
        On invalid inputs or a window with fewer than 2 samples.
    """
    _, ew = _tracking(t, x_ref, x, t_start)
    return float(np.max(np.abs(ew)))


# ---------------------------------------------------------------------------
# Step response characteristics
# ---------------------------------------------------------------------------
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

    # Settling time: last exit from the band, interpolated to the boundary.
    limit = band * abs(d)
    err = xw - xf
    outside = np.flatnonzero(np.abs(err) > limit)
    if outside.size == 0:
        settling_time = float(tw[0]) - ts
    elif outside[-1] == err.size - 1:
        settling_time = math.nan
    else:
        k = int(outside[-1])
        e0, e1 = float(err[k]), float(err[k + 1])
        boundary = math.copysign(limit, e0)
        frac = (e0 - boundary) / (e0 - e1)
        settling_time = float(tw[k] + frac * (tw[k + 1] - tw[k])) - ts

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


# ---------------------------------------------------------------------------
# Control effort and energy
# ---------------------------------------------------------------------------
def total_variation(u: ArrayLike) -> float:
    """Total variation of the control input, ``Σ |u[k+1] - u[k]|``.

    Parameters
    ----------
    u : array_like
        Control input, e.g. pump speed command [rad/s].

    Returns
    -------
    float
        Total variation, in the unit of `u` (rad/s for pump speed).

    Raises
    ------
    ValueError
        If `u` has fewer than 2 samples or non-finite values.
    """
    uu = _as_signal("u", u)
    return float(np.sum(np.abs(np.diff(uu))))


def integral_u2(t: ArrayLike, u: ArrayLike) -> float:
    """Control-effort integral ``∫ u² dt``.

    Parameters
    ----------
    t : array_like
        Time stamps [s], strictly increasing.
    u : array_like
        Control input [rad/s], same length as `t`.

    Returns
    -------
    float
        Integral of the squared input [rad²/s].

    Raises
    ------
    ValueError
        On mismatched lengths, fewer than 2 samples, non-increasing `t` or
        non-finite values.
    """
    tt = _as_time(t)
    uu = _as_signal("u", u)
    _check_length("u", uu, tt.size)
    return float(trapezoid(uu * uu, tt))


def hydraulic_energy(
    t: ArrayLike, q_pump: ArrayLike, p1: ArrayLike, p2: ArrayLike
) -> float:
    """Hydraulic energy delivered by the pump, ``∫ q_pump (p1 - p2) dt``.

    Positive values mean the pump delivered energy to the fluid; regenerative
    phases (pump driven by the load) contribute negatively.

    Parameters
    ----------
    t : array_like
        Time stamps [s], strictly increasing.
    q_pump : array_like
        Pump flow from line 2 into line 1 [m^3/s], same length as `t`.
    p1 : array_like
        Pressure in line 1 [Pa], same length as `t`.
    p2 : array_like
        Pressure in line 2 [Pa], same length as `t`.

    Returns
    -------
    float
        Hydraulic energy [J].

    Raises
    ------
    ValueError
        On mismatched lengths, fewer than 2 samples, non-increasing `t` or
        non-finite values.
    """
    tt = _as_time(t)
    q = _as_signal("q_pump", q_pump)
    pa = _as_signal("p1", p1)
    pb = _as_signal("p2", p2)
    _check_length("q_pump", q, tt.size)
    _check_length("p1", pa, tt.size)
    _check_length("p2", pb, tt.size)
    return float(trapezoid(q * (pa - pb), tt))


def summary(
    t: ArrayLike,
    x_ref: ArrayLike,
    x: ArrayLike,
    u: ArrayLike,
    t_start: float | None = None,
    p1: ArrayLike | None = None,
    p2: ArrayLike | None = None,
    q_pump: ArrayLike | None = None,
) -> dict[str, float]:
    """All scalar metrics of a run in one dictionary.

    The window ``t >= t_start`` (if given) applies to every metric, including
    the control-effort and energy terms.

    Parameters
    ----------
    t : array_like
        Time stamps [s], strictly increasing.
    x_ref : array_like
        Reference position [m].
    x : array_like
        Actual position [m].
    u : array_like
        Control input (pump speed command) [rad/s].
    t_start : float, optional
        Start of the evaluation window [s]. Default: all samples.
    p1 : array_like, optional
        Pressure in line 1 [Pa].
    p2 : array_like, optional
        Pressure in line 2 [Pa].
    q_pump : array_like, optional
        Pump flow from line 2 into line 1 [m^3/s].

    Returns
    -------
    dict of str to float
        Keys and units:

        - ``iae`` : integral of absolute error [m·s]
        - ``ise`` : integral of squared error [m²·s]
        - ``itae`` : integral of time-weighted absolute error, time from
          `t_start` or ``t[0]`` [m·s²]
        - ``rmse`` : time-weighted RMS error [m]
        - ``max_abs_error`` : maximum absolute error [m]
        - ``total_variation_u`` : total variation of `u` [rad/s]
        - ``integral_u2`` : ``∫ u² dt`` [rad²/s]
        - ``hydraulic_energy`` : ``∫ q_pump (p1 - p2) dt`` [J]; only present
          when `q_pump`, `p1` and `p2` are all given.

    Raises
    ------
    ValueError
        On invalid inputs, a window with fewer than 2 samples, or when only
        some of `q_pump`, `p1` and `p2` are given.
    """
    tt = _as_time(t)
    uu = _as_signal("u", u)
    _check_length("u", uu, tt.size)
    mask = _window_mask(tt, t_start)
    out = {
        "iae": iae(tt, x_ref, x, t_start),
        "ise": ise(tt, x_ref, x, t_start),
        "itae": itae(tt, x_ref, x, t_start),
        "rmse": rmse(tt, x_ref, x, t_start),
        "max_abs_error": max_abs_error(tt, x_ref, x, t_start),
        "total_variation_u": total_variation(uu[mask]),
        "integral_u2": integral_u2(tt[mask], uu[mask]),
    }
    hydraulic = {"q_pump": q_pump, "p1": p1, "p2": p2}
    given = [name for name, value in hydraulic.items() if value is not None]
    if given and len(given) < len(hydraulic):
        missing = [name for name in hydraulic if name not in given]
        msg = (
            f"hydraulic_energy needs q_pump, p1 and p2; got {given}, missing {missing}"
        )
        raise ValueError(msg)
    if given:
        q = _as_signal("q_pump", q_pump)
        pa = _as_signal("p1", p1)
        pb = _as_signal("p2", p2)
        _check_length("q_pump", q, tt.size)
        _check_length("p1", pa, tt.size)
        _check_length("p2", pb, tt.size)
        out["hydraulic_energy"] = hydraulic_energy(
            tt[mask], q[mask], pa[mask], pb[mask]
        )
    return out
