"""Simulated fingertip-force trials of picking up pieces of cloth."""

from numbers import Integral, Real

import numpy as np
from sklearn.utils import check_random_state

from sksew.datasets._calibration import _OPERATOR, _OPERATORS
from sksew.datasets._common import _keypoint_profile
from sksew.io import from_trials
from sksew.utils._sklearn_compat import IntervalNotBool, validate_params

__all__ = ["PICKUP_FINGERS", "make_pickup_trials"]

#: Fingers that :func:`make_pickup_trials` can put a sensor on.
PICKUP_FINGERS = ("thumb", "index", "middle")

# operator -> (force scale, tempo scale): how hard and how fast each person
# pinches, relative to operator 0.
_STYLE = {0: (1.0, 1.0), 1: (0.85, 1.15), 2: (1.2, 0.9), 3: (0.95, 1.05)}

# finger -> (normal-force share of the pinch, raw noise sd in raw units)
_FINGER = {"thumb": (1.0, 0.6), "index": (0.95, 0.9), "middle": (0.3, 0.6)}

# finger -> amplitude of the rubbing oscillation of fx, as a share of its peak
_RUB = {"thumb": -0.3, "index": 0.5, "middle": 0.1}


def _check_fingers(fingers):
    if isinstance(fingers, str):
        fingers = (fingers,)
    try:
        fingers = tuple(fingers)
    except TypeError:
        raise TypeError(
            "fingers must be a sequence of finger names; got "
            f"{type(fingers).__name__} {fingers!r}."
        ) from None
    if not fingers:
        raise ValueError("fingers must name at least one finger; got none.")
    bad = [f for f in fingers if f not in PICKUP_FINGERS]
    if bad:
        raise ValueError(
            f"fingers must be among {list(PICKUP_FINGERS)}; got {bad!r} in "
            f"fingers={list(fingers)!r}."
        )
    if len(set(fingers)) != len(fingers):
        raise ValueError(f"fingers must be unique; got {list(fingers)!r}.")
    return fingers


def _pinch(t, several, amp, tempo, rng):
    """Normal pinch force (N) and rubbing envelope of one trial.

    Returns ``fz`` (n,), the rub envelope in [0, 1] (n,), the rub frequency
    in Hz, and the lift-phase envelope (n,).
    """
    duration = t[-1] + (t[1] - t[0])
    contact = rng.uniform(0.10, 0.25) * duration
    release_end = duration - rng.uniform(0.06, 0.15) * duration
    window = release_end - contact
    rise = rng.uniform(0.18, 0.30) * window
    fall = rng.uniform(0.15, 0.25) * window
    peak = amp * rng.uniform(2.0, 3.0)
    t_rise = contact + rise
    t_fall = release_end - fall
    if several:
        # Rubbing the stack: the grip eases while the index slides over the
        # thumb to separate the layers, then tightens on the pieces it kept.
        dip_at = t_rise + rng.uniform(0.25, 0.45) * (t_fall - t_rise)
        regrip = dip_at + rng.uniform(0.25, 0.40) * (t_fall - t_rise)
        depth = rng.uniform(0.4, 0.7)
        second = peak * rng.uniform(1.0, 1.3)
        times = [contact, t_rise, dip_at, regrip, t_fall, release_end]
        levels = [0.0, peak, peak * (1 - depth), second, second * 0.9, 0.0]
        rub = np.clip((t - t_rise) / max(regrip - t_rise, 1e-9), 0.0, 1.0)
        rub = np.sin(np.pi * rub) ** 2
        rub_freq = rng.uniform(1.5, 3.0) / tempo
    else:
        # One piece: pinch, lift with a slowly easing grip, release; in about
        # one trial in four the operator re-adjusts the grip once.
        hold = peak * rng.uniform(0.8, 1.0)
        if rng.random_sample() < 0.25:
            dip_at = t_rise + rng.uniform(0.3, 0.6) * (t_fall - t_rise)
            times = [contact, t_rise, dip_at, t_fall, release_end]
            levels = [0.0, peak, peak * rng.uniform(0.8, 0.95), hold, 0.0]
        else:
            times = [contact, t_rise, t_fall, release_end]
            levels = [0.0, peak, hold, 0.0]
        rub = np.zeros_like(t)
        rub_freq = 0.0
    fz = _keypoint_profile(t, times, levels)
    lift = _keypoint_profile(
        t, [t_rise, t_rise + 0.3 * window, t_fall, release_end], [0.0, 1.0, 1.0, 0.0]
    )
    return fz, rub, rub_freq, lift


def _to_raw(force, a, b):
    """Newtons to raw units: inverse of F = a(1 - exp(-x/b)) on fz, slope b/a on
    fx, fy. ``force`` is (n, 3) with columns fx, fy, fz."""
    raw = force * (b / a)
    fz = np.clip(force[:, 2], 0.0, 0.999 * a)
    raw[:, 2] = -b * np.log1p(-fz / a)
    return raw


@validate_params(
    {
        "n_per_class": [IntervalNotBool(Integral, 1, None, closed="left")],
        "fs": [IntervalNotBool(Real, 10, None, closed="left")],
        "operator": [_OPERATOR],
    },
    prefer_skip_nested_validation=True,
)
def make_pickup_trials(
    n_per_class=6,
    *,
    fingers=("thumb", "index"),
    fs=100.0,
    operator=0,
    random_state=None,
):
    """Simulate fingertip-force trials of picking up one or several cloth pieces.

    The operator pinches cotton cloth between thumb and index finger, wearing
    the finger-width force sensor of section IV-B of [1]_ on each, and either
    picks up one piece or several pieces at once (the task of Table I,
    section VI-B). Each trial records the 3-axis output of every sensor in raw
    units, through the operator's calibration curve.

    Parameters
    ----------
    n_per_class : int, default=6
        Trials per class; the paper records 6 of each (1 template, 5 tests).
    fingers : sequence of str, default=("thumb", "index")
        Fingers wearing a sensor, among "thumb", "index", "middle"; each
        becomes a ``sensor`` of the frame, in this order.
    fs : float, default=100.0
        Sampling rate in Hz; at least 10 Hz.
    operator : int, default=0
        Simulated operator, 0 to 3: sets the calibration curve (see
        :func:`calibration_parameters`) and how hard and fast they pinch.
    random_state : int, RandomState instance or None, default=None
        Seed of every random draw. Pass an int for identical trials across
        calls.

    Returns
    -------
    force : pandas.DataFrame
        Tidy force frame with columns ``trial, frame, time, sensor, fx, fy,
        fz``: one row per trial, frame and sensor, ``time = frame / fs`` in s,
        ``sensor`` the finger name, forces in raw sensor units (``fz`` normal
        to the finger pad, ``fx`` along the rubbing direction, ``fy`` along the
        finger). ``force.attrs`` holds ``fs``, ``units`` ("raw"),
        ``operator``, ``force_curves`` (``{finger: (a, b)}`` of the curve
        ``F = a(1 - exp(-x / b))``), ``fingers`` and ``source``.
    labels : ndarray of shape (2 * n_per_class,)
        Class of each trial in trial order, "one" or "several"; the classes
        are balanced and shuffled.

    Raises
    ------
    ValueError
        If an argument is out of range or names an unknown finger.
    TypeError
        If an argument has the wrong type.

    See Also
    --------
    make_calibration_sweep : Calibration recording through the same curve.
    calibration_parameters : The curve of each simulated operator.
    sksew.io.to_trials : Turn `force` into a trial collection.

    Notes
    -----
    Generative model of one trial (every quantity drawn anew per trial):

    * Length 1.5-3 s for both classes alike, divided by the operator's tempo.
      The finger approaches (no contact, 10-25 % of the trial), pinches,
      holds, releases, and rests until the end (6-15 %).
    * Normal force ``fz`` of the pinch, in N, by piecewise minimum-jerk moves
      between force keypoints. One piece: rise to a peak of 2-3 N (times the
      operator's force scale) over 18-30 % of the contact, a hold easing to
      80-100 % of it while lifting, and release; a quarter of the trials
      re-adjust the grip once (a shallow dip to 80-95 %). Several pieces: the
      same rise, then the operator rubs the stack to separate the layers, so
      the grip eases to 30-60 % of the peak and tightens again to 100-130 % of
      it (a second peak) before the hold and release.
    * Tangential force: ``fx`` = friction share (about 0.1) of ``fz``, plus,
      for several pieces, a rubbing oscillation of 1.5-3 Hz and 20-50 % of the
      peak, strongest on the index finger (thumb opposite and weaker); ``fy``
      rises by 5-15 % of ``fz`` while the cloth is lifted.
    * Each finger carries a share of the pinch (thumb 1.0, index 0.95, middle
      0.3), scaled by 0.9-1.1 and shifted by up to 30 ms per trial.
    * Newtons to raw units through the operator's curve: ``fz_raw = -b ln(1 -
      fz / a)`` (the inverse of ``F = a(1 - exp(-x/b))``, equation (4) of
      [1]_, with ``fz`` clipped to [0, 0.999 a]); ``fx`` and ``fy`` with the
      curve's small-force slope, ``b / a`` raw units per N, because the curve
      is calibrated on the normal axis only. Then a zero offset of sd 0.3 raw
      units per trial and Gaussian noise of 0.6-0.9 raw units per sample.

    The classes differ in shape (a dip and a second peak, rubbing), not in
    length; their peak and mean forces overlap. With one template per class
    and a 4 Hz low-pass, 1-NN DTW on the thumb's ``fz`` classifies roughly
    80-90 % of the remaining trials correctly, as in Table I of [1]_.

    References
    ----------
    .. [1] Mo, Nakagawa, Nagahama and Yamazaki, "Motion Measurement and
       Segmentation Toward Automated Sewing Operations", sections IV-B, VI-A
       and VI-B.

    Examples
    --------
    >>> from sksew.datasets import make_pickup_trials
    >>> force, labels = make_pickup_trials(n_per_class=2, random_state=0)
    >>> list(force.columns)
    ['trial', 'frame', 'time', 'sensor', 'fx', 'fy', 'fz']
    >>> sorted(labels.tolist())
    ['one', 'one', 'several', 'several']
    >>> force.attrs["units"]
    'raw'
    """
    n_per_class, fs, operator = int(n_per_class), float(fs), int(operator)
    fingers = _check_fingers(fingers)
    rng = check_random_state(random_state)
    a, b, _ = _OPERATORS[operator]
    amp, tempo = _STYLE[operator]

    several = rng.permutation(np.repeat([False, True], n_per_class))
    trials = []
    for is_several in several:
        duration = rng.uniform(1.5, 3.0) / tempo
        n_frames = int(round(duration * fs))
        t = np.arange(n_frames) / fs
        mu_x = rng.normal(0.10, 0.04)
        mu_y = rng.uniform(0.05, 0.15)
        phase = rng.uniform(0.0, 2.0 * np.pi)
        # One pinch per trial, felt by every finger with its own share and a
        # small time shift: the same keypoints are drawn from the same state.
        state = rng.randint(np.iinfo(np.int32).max)
        block = []
        for finger in fingers:
            share, sd = _FINGER[finger]
            gain = share * rng.uniform(0.9, 1.1)
            shift = rng.uniform(-0.03, 0.03)
            fz, rub, rub_freq, lift = _pinch(
                t - shift, is_several, amp, tempo, np.random.RandomState(state)
            )
            fz = gain * fz
            wobble = _RUB[finger] * rng.uniform(0.4, 1.0) * fz.max() * rub
            fx = mu_x * fz + wobble * np.sin(2.0 * np.pi * rub_freq * t + phase)
            fy = mu_y * fz * lift
            raw = _to_raw(np.column_stack([fx, fy, fz]), a, b)
            raw += rng.normal(0.0, 0.3, 3) + sd * rng.standard_normal(raw.shape)
            block.append(raw)
        trials.append(np.concatenate(block, axis=1))

    force = from_trials(
        trials, names=list(fingers), entity="sensor", channels=["fx", "fy", "fz"], fs=fs
    )
    force.attrs = {
        "fs": fs,
        "units": "raw",
        "operator": operator,
        # Not "calibration": write_shokac reads that key as the log's
        # per-axis polynomials, and these are the operator's force curves.
        "force_curves": {finger: (a, b) for finger in fingers},
        "fingers": list(fingers),
        "source": "sksew.datasets.make_pickup_trials",
    }
    labels = np.where(several, "several", "one")
    return force, labels
