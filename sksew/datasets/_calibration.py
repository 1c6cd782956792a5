"""Simulated calibration sweeps of the finger-width force sensor."""

from numbers import Integral, Real

import numpy as np
import pandas as pd
from scipy.signal import lfilter
from sklearn.utils import check_random_state

from sksew.datasets._common import _keypoint_profile
from sksew.utils._sklearn_compat import IntervalNotBool, validate_params

__all__ = ["NOMINAL_GAIN", "calibration_parameters", "make_calibration_sweep"]

#: Force in N per raw unit of the bare ShokacChip z axis pressed flat and rigid,
#: the fixed conversion a sensor without finger-width compensation would use.
NOMINAL_GAIN = 0.08

# operator -> (a in N, b in raw units, tau in s). Operator 0 is chosen so that the
# nominal conversion of its sweep is off by the paper's "before" RMSE (about
# 1.33 N over 0-10 N and 2.70 N over 0-15 N, section VI-A); the others are
# plausible neighbours (wider or narrower fingers, softer or stiffer pads).
_OPERATORS = {
    0: (36.0, 467.0, 0.12),
    1: (32.0, 420.0, 0.09),
    2: (62.0, 900.0, 0.15),
    3: (42.0, 560.0, 0.07),
}

_DESK_NOISE = 0.01  # N, standard deviation of the desk reference sensor


# The constraint of every simulator's `operator` argument.
_OPERATOR = IntervalNotBool(Integral, 0, len(_OPERATORS) - 1, closed="both")


@validate_params({"operator": [_OPERATOR]}, prefer_skip_nested_validation=True)
def calibration_parameters(operator):
    """Return the simulated operator's finger-sensor calibration constants.

    Each simulated operator wears the finger-width sensor with a response
    ``F = a (1 - exp(-x / b))`` between the raw z output ``x`` and the force
    ``F`` at the fingertip in newtons (equation (4) of [1]_), and a first-order
    lag of time constant ``tau`` between force and output.

    Parameters
    ----------
    operator : int
        Operator index, 0 to 3 (the four people of Fig. 6 in [1]_).

    Returns
    -------
    params : dict
        ``{"a": a, "b": b, "tau": tau, "nominal_gain": NOMINAL_GAIN}``: the
        saturation force ``a`` in N, the scale ``b`` in raw units, the lag time
        constant ``tau`` in s, and the fixed uncompensated conversion in N per
        raw unit used to define the error "before calibration".

    Raises
    ------
    ValueError
        If ``operator`` is not one of 0, 1, 2, 3.

    See Also
    --------
    make_calibration_sweep : Simulated calibration recording of one operator.

    References
    ----------
    .. [1] Mo, Nakagawa, Nagahama and Yamazaki, "Motion Measurement and
       Segmentation Toward Automated Sewing Operations", section VI-A.

    Examples
    --------
    >>> from sksew.datasets import calibration_parameters
    >>> calibration_parameters(0)
    {'a': 36.0, 'b': 467.0, 'tau': 0.12, 'nominal_gain': 0.08}
    """
    a, b, tau = _OPERATORS[int(operator)]
    return {"a": a, "b": b, "tau": tau, "nominal_gain": NOMINAL_GAIN}


def _press_cycles(t, duration, max_force, rng):
    """Desk force of a few smooth press-and-release cycles, in N."""
    n_cycles = max(1, int(round(duration / 6.5)))
    length = duration / n_cycles
    times, levels = [0.0], [0.0]
    for c in range(n_cycles):
        start = c * length
        rest = rng.uniform(0.06, 0.12) * length
        rise = rng.uniform(0.45, 0.55) * length
        hold = rng.uniform(0.0, 0.05) * length
        fall = rng.uniform(0.22, 0.28) * length
        t_on = start + rest
        times += [t_on, t_on + rise, t_on + rise + hold, t_on + rise + hold + fall]
        levels += [0.0, max_force, max_force, 0.0]
    return _keypoint_profile(t, times, levels)


@validate_params(
    {
        "operator": [_OPERATOR],
        "fs": [IntervalNotBool(Real, 0, None, closed="neither")],
        "duration": [IntervalNotBool(Real, 1, None, closed="left")],
        "max_force": [IntervalNotBool(Real, 0, None, closed="neither")],
        "noise": [IntervalNotBool(Real, 0, None, closed="left")],
    },
    prefer_skip_nested_validation=True,
)
def make_calibration_sweep(
    operator=0,
    *,
    fs=100.0,
    duration=20.0,
    max_force=15.0,
    noise=1.0,
    random_state=None,
):
    """Simulate the finger-sensor calibration procedure of one operator.

    The operator presses the finger wearing the sensor onto a desk force
    sensor (section IV-B, Fig. 4 of [1]_) in a few smooth press cycles, each
    rising from 0 to `max_force` and back. The finger sensor's raw z output
    follows the inverse of the operator's curve ``F = a (1 - exp(-x / b))``
    (equation (4) of [1]_) through a first-order lag, plus noise.

    Parameters
    ----------
    operator : int, default=0
        Simulated operator, 0 to 3, each with its own ``a``, ``b`` and lag
        (see :func:`calibration_parameters`).
    fs : float, default=100.0
        Sampling rate of both sensors in Hz.
    duration : float, default=20.0
        Length of the recording in s, at least 1 s. One press cycle per
        about 6.5 s (at least one).
    max_force : float, default=15.0
        Peak desk force of every press in N; must be below the operator's
        saturation force ``a``.
    noise : float, default=1.0
        Standard deviation of the white Gaussian noise on the raw output, in
        raw units (1 raw unit is about 0.08 N near zero force for operator 0).
    random_state : int, RandomState instance or None, default=None
        Seed of the press timing and the noise. Pass an int for identical
        sweeps across calls.

    Returns
    -------
    sweep : pandas.DataFrame
        Columns ``time`` (s, ``frame / fs``), ``raw`` (finger sensor z output
        in raw units) and ``force`` (desk sensor in N). ``sweep.attrs`` holds
        ``operator, a, b, tau, fs, noise, max_force, nominal_gain`` and
        ``source``.

    Raises
    ------
    ValueError
        If an argument is out of range, or `max_force` is not below ``a``.
    TypeError
        If an argument has the wrong type.

    See Also
    --------
    calibration_parameters : The constants of each simulated operator.
    make_pickup_trials : Force trials recorded through the same curves.

    Notes
    -----
    Generative model, per sample at time ``t``:

    1. Desk force ``F(t)``: piecewise minimum-jerk moves through the keypoints
       rest (0 N) - rise to `max_force` (about half a cycle) - short hold -
       release (about a quarter cycle) - rest, with cycle timing jittered by
       ``random_state``; plus 0.01 N Gaussian noise of the desk sensor.
    2. Static raw output ``x*(t) = -b ln(1 - F(t) / a)``, the inverse of
       equation (4).
    3. First-order lag ``tau dx/dt = x* - x`` (exact discretisation
       ``x[n] = alpha x[n-1] + (1 - alpha) x*[n]``, ``alpha = exp(-1 / (fs
       tau))``), as the paper describes the sensor's step response.
    4. ``raw = x + N(0, noise^2)``.

    "Before calibration" means reading the raw output with a fixed,
    operator-independent gain, ``raw * nominal_gain`` (``NOMINAL_GAIN`` =
    0.08 N per raw unit), as a bare sensor without finger-width compensation
    would. Over the samples with a desk force in [0, 10] N and [0, 15] N, this
    reads about 1.34 and 2.71 N RMSE for operator 0 with the defaults (mean of
    5 seeds), the paper's 1.33 and 2.70 N. The lag leaves a hysteresis that no
    static curve removes (up to about 1 N at the fastest part of each press),
    so equation (4) fitted by least squares to all samples still leaves about
    0.9 and 0.8 N RMSE (the paper: 0.59 and 1.35 N), and its ``a`` and ``b``
    come out 2-7 % above the true ones.

    Equation (4) makes the raw output grow faster than linearly with force,
    while the paper's text describes the slope of Fig. 6 as decreasing; the
    simulator follows the equation, which is what gets fitted.

    References
    ----------
    .. [1] Mo, Nakagawa, Nagahama and Yamazaki, "Motion Measurement and
       Segmentation Toward Automated Sewing Operations", sections IV-B and
       VI-A.

    Examples
    --------
    >>> from sksew.datasets import make_calibration_sweep
    >>> sweep = make_calibration_sweep(operator=0, random_state=0)
    >>> sweep.shape
    (2000, 3)
    >>> list(sweep.columns)
    ['time', 'raw', 'force']
    >>> bool(sweep["force"].max() > 14.9)
    True
    """
    operator = int(operator)
    fs, duration, noise, max_force = map(float, (fs, duration, noise, max_force))
    a, b, tau = _OPERATORS[operator]
    if max_force >= a:
        raise ValueError(
            f"max_force must be below operator {operator}'s saturation force "
            f"a={a:g} N, where F = a(1 - exp(-x/b)) has no inverse; got "
            f"max_force={max_force!r}."
        )
    n_frames = int(round(duration * fs))
    if n_frames < 10:
        raise ValueError(
            "duration * fs must give at least 10 samples; got "
            f"duration={duration!r} s at fs={fs!r} Hz ({n_frames} samples)."
        )
    rng = check_random_state(random_state)

    t = np.arange(n_frames) / fs
    force = _press_cycles(t, n_frames / fs, max_force, rng)
    x_static = -b * np.log1p(-np.clip(force, 0.0, None) / a)
    alpha = np.exp(-1.0 / (fs * tau))
    x = lfilter([1.0 - alpha], [1.0, -alpha], x_static)
    raw = x + noise * rng.standard_normal(n_frames)
    desk = force + rng.normal(0.0, _DESK_NOISE, n_frames)

    sweep = pd.DataFrame({"time": t, "raw": raw, "force": desk})
    sweep.attrs = {
        "operator": operator,
        "a": a,
        "b": b,
        "tau": tau,
        "fs": fs,
        "noise": noise,
        "max_force": max_force,
        "nominal_gain": NOMINAL_GAIN,
        "source": "sksew.datasets.make_calibration_sweep",
    }
    return sweep
