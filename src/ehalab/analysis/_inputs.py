"""The input checks every metric shares: one-dimensional finite float arrays, a strictly
increasing time vector, equal lengths, finite scalars, an evaluation window of at least two
samples; each failure one :class:`ValueError` naming the argument, its value and the limit.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence

    import pandas as pd

    ArrayLike = np.ndarray | pd.Series | Sequence[float]

__all__ = ["as_signal", "as_time", "check_length", "as_scalar", "window_mask"]


def as_signal(name: str, value: ArrayLike) -> np.ndarray:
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


def as_time(t: ArrayLike) -> np.ndarray:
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
    arr = as_signal("t", t)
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


def check_length(name: str, arr: np.ndarray, n: int, ref: str = "t") -> None:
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


def as_scalar(name: str, value: float) -> float:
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


def window_mask(t: np.ndarray, t_start: float | None) -> np.ndarray:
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
    t0 = as_scalar("t_start", t_start)
    mask = t >= t0
    count = int(np.count_nonzero(mask))
    if count < 2:
        msg = (
            f"t_start={t0!r} leaves {count} sample(s) with t >= t_start, "
            f"at least 2 are required (t[-1]={float(t[-1])!r})"
        )
        raise ValueError(msg)
    return mask
