"""Argument checks and motion primitives shared by the simulators."""

from numbers import Integral, Real

import numpy as np


def _check_int(name, value, *, low=None, high=None):
    """Return ``value`` as a Python int, or raise naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise TypeError(f"{name} must be an int; got {type(value).__name__} {value!r}.")
    if (low is not None and value < low) or (high is not None and value > high):
        lo = "-inf" if low is None else low
        hi = "inf" if high is None else high
        raise ValueError(f"{name} must be in [{lo}, {hi}]; got {name}={value!r}.")
    return int(value)


def _check_real(name, value, *, low=None, high=None, low_open=False, high_open=False):
    """Return ``value`` as a finite float in the stated range, or raise."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise TypeError(
            f"{name} must be a real number; got {type(value).__name__} {value!r}."
        )
    value = float(value)
    bad = not np.isfinite(value)
    if low is not None:
        bad |= value <= low if low_open else value < low
    if high is not None:
        bad |= value >= high if high_open else value > high
    if bad:
        left = "(" if low_open or low is None else "["
        right = ")" if high_open or high is None else "]"
        lo = "-inf" if low is None else f"{low:g}"
        hi = "inf" if high is None else f"{high:g}"
        raise ValueError(
            f"{name} must be a finite number in {left}{lo}, {hi}{right}; "
            f"got {name}={value!r}."
        )
    return value


def _min_jerk(tau):
    """Minimum-jerk position profile ``10 tau^3 - 15 tau^4 + 6 tau^5``.

    ``tau`` is clipped to [0, 1], so the profile is 0 before a move and 1 after.
    """
    tau = np.clip(tau, 0.0, 1.0)
    return tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))


def _bend(tau):
    """Path-bending bump ``64 tau^3 (1 - tau)^3``: 1 at mid-move, 0 outside.

    Its velocity and acceleration vanish at both ends of the move, so adding
    this bump times ``via_offset`` to a minimum-jerk reach curves the path through a via
    point without changing where or how the hand starts and stops.
    """
    tau = np.clip(tau, 0.0, 1.0)
    return 64.0 * tau**3 * (1.0 - tau) ** 3


def _keypoint_profile(t, times, levels):
    """Piecewise minimum-jerk interpolation through ``(times[k], levels[k])``.

    The value is ``levels[0]`` before ``times[0]``, ``levels[-1]`` after
    ``times[-1]``, and moves between consecutive keypoints with the
    minimum-jerk profile (zero velocity and acceleration at every keypoint).
    """
    times = np.asarray(times, dtype=np.float64)
    levels = np.asarray(levels, dtype=np.float64)
    out = np.full(t.shape, levels[0])
    for k in range(len(times) - 1):
        span = max(times[k + 1] - times[k], 1e-9)
        out += (levels[k + 1] - levels[k]) * _min_jerk((t - times[k]) / span)
    return out
