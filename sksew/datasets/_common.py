"""Motion primitives shared by the simulators."""

import numpy as np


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
