"""Input checks shared by the estimators: what counts as malformed and how it is reported.

Sensor data reaches self-localization from hardware (or a simulator standing in for it), and
hardware lies: a serial glitch can deliver NaN or a wrapped counter, a clock can stamp a frame
in the future. Every estimator checks its input with these functions *before* touching its
state; a bad input raises :class:`LocalizationInputError` (a ``ValueError``) that says what was
wrong and where, and the estimator is left exactly as it was.

Each compiled kernel has a plain NumPy twin that states its maths, tested to agree with
it, in ``omnisoccer.localization.validation_reference``.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray


class LocalizationInputError(ValueError):
    """Sensor or vision input that must not be fused; the message says what and where."""


@numba.njit(cache=True)
def all_finite(a):  # pragma: no cover - compiled
    """Whether every entry of the float array ``a`` (any shape) is finite.

    Compiled: it guards every sensor frame and fix, where ``np.all(np.isfinite(a))`` on a
    3-vector costs more than the arithmetic it protects.
    """
    for v in a.flat:  # noqa: SIM110 - numba compiles the loop, not a generator
        if not np.isfinite(v):
            return False
    return True


def check_time(
    t: float,
    where: str,
    *,
    after: float | None = None,
    now: float | None = None,
    future_tolerance_s: float = 0.0,
) -> float:
    """A finite time stamp (s), optionally strictly after ``after`` and not beyond ``now``.

    Args:
        t: the stamp to check (s).
        where: what carries it, for the message (e.g. ``"sensor frame of robot 2"``).
        after: the stamp must be strictly later than this (s), if given.
        now: the stamp must not exceed ``now + future_tolerance_s`` (s), if given.
        future_tolerance_s: slack for clock jitter when checking against ``now`` (s).

    Returns:
        ``t`` as a float.

    Raises:
        LocalizationInputError: a non-finite, non-increasing or future stamp.
    """
    try:
        t = float(t)
    except (TypeError, ValueError):
        raise LocalizationInputError(f"{where}: time stamp {t!r} is not a number") from None
    if not math.isfinite(t):
        raise LocalizationInputError(f"{where}: time stamp {t} is not finite")
    if after is not None and t <= after:
        raise LocalizationInputError(
            f"{where}: time stamp {t:.6f} s is not after the previous one ({after:.6f} s)"
        )
    if now is not None and t > now + future_tolerance_s:
        raise LocalizationInputError(
            f"{where}: time stamp {t:.6f} s lies in the future (now {now:.6f} s)"
        )
    return t


def check_vector(values: ArrayLike, n: int, where: str, what: str) -> NDArray[np.float64]:
    """A finite (n,) float vector.

    Args:
        values: the numbers to check.
        n: the required length.
        where: what carries them, for the message.
        what: their name, for the message (e.g. ``"free_ticks"``).

    Returns:
        The values as a float64 array of shape (n,).

    Raises:
        LocalizationInputError: wrong shape, not numeric, or NaN/inf entries.
    """
    try:
        a = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise LocalizationInputError(f"{where}: {what} is not numeric: {values!r}") from None
    if a.shape != (n,):
        raise LocalizationInputError(f"{where}: {what} must have shape ({n},), got {a.shape}")
    if not all_finite(a):
        bad = ~np.isfinite(a)
        raise LocalizationInputError(
            f"{where}: {what} has non-finite entries at {np.flatnonzero(bad).tolist()}: "
            f"{a.tolist()}"
        )
    return a


def check_points(points: ArrayLike, where: str, what: str = "points") -> NDArray[np.float64]:
    """A (k, 2) array of finite points (m); rows with NaN/inf are an error, not dropped.

    Raises:
        LocalizationInputError: wrong shape or non-finite entries.
    """
    try:
        a = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError):
        raise LocalizationInputError(f"{where}: {what} are not numeric") from None
    if a.ndim != 2 or a.shape[1] != 2:
        raise LocalizationInputError(f"{where}: {what} must have shape (k, 2), got {a.shape}")
    if not all_finite(a):
        raise LocalizationInputError(f"{where}: {what} contain NaN or inf")
    return a
