"""Sampling rates and durations: the one place that turns seconds into frames.

Conventions (see ``docs/development.rst``):

* A *duration* parameter takes an int, a number of frames, or a duration with
  its unit: a string such as ``"0.5s"`` or ``"250ms"``, a
  :class:`datetime.timedelta`, :class:`pandas.Timedelta` or
  :class:`numpy.timedelta64`. A duration with a unit needs the sampling rate.
* The *rate* an estimator uses is its ``fs`` parameter, or the rate the trial
  collection carries (:class:`sksew.io.Trials`), or the rate it was fitted
  with; two that disagree are an error, and so is a rate that is needed but
  unknown.
"""

import datetime
import math
import re
from numbers import Integral, Real

import numpy as np

__all__ = [
    "DURATION_TYPES",
    "check_rate",
    "duration_frames",
    "is_duration",
    "parse_seconds",
    "resolve_rate",
]

# The types a duration parameter takes besides an int of frames (for
# scikit-learn's parameter constraints; strings are parsed in fit).
DURATION_TYPES = [str, datetime.timedelta, np.timedelta64]

_UNITS = {"s": 1.0, "sec": 1.0, "ms": 1e-3, "min": 60.0}
_DURATION = re.compile(
    r"^\s*(?P<value>[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?)\s*(?P<unit>[a-z]+)\s*$"
)

# Relative tolerance when two rates are compared (a rate read from a file as
# 120.000000 and one typed as 120 agree; 119.88 and 120 do not).
_RATE_RTOL = 1e-6

_HOW_TO_GIVE = (
    "Pass fs= (in Hz) to {name}, or give X as a sksew.io.Trials that carries "
    "its rate (sksew.io.to_trials keeps the recording's attrs['fs']). Inside "
    "cross-validation X is a plain list, so set fs= on the estimator (in a "
    "Pipeline, on its first time-dependent step: later steps receive the rate "
    "with the data)."
)


def is_duration(value):
    """Whether `value` is a duration with a unit (not a number of frames).

    Parameters
    ----------
    value : object
        A parameter value.

    Returns
    -------
    is_duration : bool
        True for strings, timedeltas and numpy timedelta64 values.

    Examples
    --------
    >>> from sksew.utils._time import is_duration
    >>> is_duration("0.5s"), is_duration(60)
    (True, False)
    """
    return isinstance(value, str | datetime.timedelta | np.timedelta64)


def parse_seconds(value, name):
    """Return a duration with a unit in seconds.

    Parameters
    ----------
    value : str, datetime.timedelta, pandas.Timedelta or numpy.timedelta64
        E.g. ``"0.5s"``, ``"250ms"``, ``"2min"``.
    name : str
        The parameter's name, for the error message.

    Returns
    -------
    seconds : float
        The duration in seconds.

    Raises
    ------
    ValueError
        If the string has no known unit or the duration is not finite.

    Examples
    --------
    >>> from sksew.utils._time import parse_seconds
    >>> parse_seconds("250ms", "max_gap")
    0.25
    """
    if isinstance(value, np.timedelta64):
        if np.isnat(value):
            raise ValueError(f"{name} must be a duration; got NaT.")
        seconds = float(value / np.timedelta64(1, "ns")) * 1e-9
    elif isinstance(value, datetime.timedelta):  # pandas.Timedelta is one too
        seconds = value.total_seconds()
    else:
        match = _DURATION.match(value)
        unit = match.group("unit") if match else None
        if unit not in _UNITS:
            raise ValueError(
                f"{name}={value!r} is not a duration: write a number and a unit "
                f"({', '.join(repr('0.5' + u) for u in _UNITS)}), or an int for "
                "a number of frames."
            )
        seconds = float(match.group("value")) * _UNITS[unit]
    if not math.isfinite(seconds):
        raise ValueError(f"{name} must be a finite duration; got {value!r}.")
    return seconds


def duration_frames(value, fs, name, *, who, integral=True, low=0):
    """Turn a duration parameter into frames.

    Parameters
    ----------
    value : int, float, str, timedelta or None
        The parameter: an int (or a float where `integral` is false) counts
        frames; a duration with a unit is converted with `fs`. ``None`` is
        returned unchanged.
    fs : float or None
        The sampling rate in Hz; needed only for a duration with a unit.
    name : str
        The parameter's name, for messages.
    who : str
        The estimator's (or function's) name, for messages.
    integral : bool, default=True
        Whether the result is a whole number of frames (rounded to the
        nearest); otherwise a float.
    low : int, default=0
        Smallest number of frames allowed.

    Returns
    -------
    frames : int, float or None
        The duration in frames.

    Raises
    ------
    ValueError
        If a duration with a unit is given and the rate is unknown, or the
        result is below `low`.
    TypeError
        If a float is given where whole frames are needed (ambiguous between
        frames and seconds).

    Examples
    --------
    >>> from sksew.utils._time import duration_frames
    >>> duration_frames("0.5s", 120.0, "min_length", who="GPHSMMSegmenter")
    60
    >>> duration_frames(60, None, "min_length", who="GPHSMMSegmenter")
    60
    """
    if value is None:
        return None
    if is_duration(value):
        seconds = parse_seconds(value, name)
        if fs is None:
            raise ValueError(
                f"{who} needs the sampling rate to turn {name}={value!r} into "
                "frames, and no rate is known. " + _HOW_TO_GIVE.format(name=who)
            )
        frames = seconds * fs
        if integral:
            frames = int(round(frames))
        shown = f"{name}={value!r} ({frames:g} frame(s) at {fs:g} Hz)"
    elif isinstance(value, Integral) and not isinstance(value, bool):
        frames = int(value)
        shown = f"{name}={value!r}"
    elif isinstance(value, Real) and not isinstance(value, bool):
        if integral:
            raise TypeError(
                f"{name}={value!r} is ambiguous: give a number of frames as an int "
                f"({name}={int(round(value))}) or a duration as a string "
                f"({name}='{value:g}s')."
            )
        frames = float(value)
        shown = f"{name}={value!r}"
    else:
        raise TypeError(
            f"{name} must be an int (frames) or a duration such as '0.5s'; got "
            f"{type(value).__name__} {value!r}."
        )
    if not frames >= low:
        raise ValueError(f"{name} must be at least {low} frame(s); got {shown}.")
    return frames


def check_rate(fs, name="fs"):
    """Validate a sampling rate.

    Parameters
    ----------
    fs : float or None
        Rate in Hz.
    name : str, default="fs"
        Where it came from, for messages.

    Returns
    -------
    fs : float or None
        The rate as a float.

    Examples
    --------
    >>> from sksew.utils._time import check_rate
    >>> check_rate(120)
    120.0
    """
    if fs is None:
        return None
    if isinstance(fs, bool) or not isinstance(fs, Real):
        raise TypeError(f"{name} must be a number of Hz; got {fs!r}.")
    fs = float(fs)
    if not (math.isfinite(fs) and fs > 0):
        raise ValueError(f"{name} must be a positive, finite rate in Hz; got {fs!r}.")
    return fs


def resolve_rate(given, carried, fitted=None, *, who, needed, data="X"):
    """The sampling rate an estimator uses for one call.

    Parameters
    ----------
    given : float or None
        The estimator's ``fs`` parameter.
    carried : float or None
        The rate X carries (:class:`sksew.io.Trials`).
    fitted : float or None, default=None
        The rate the estimator was fitted with (``fs_``), for calls after fit.
    who : str
        The estimator's name, for messages.
    needed : bool or str
        Whether the call needs a rate; a string says why (it is put in the
        error message).
    data : str, default="X"
        What carries the rate, for messages (e.g. ``"df.attrs"``).

    Returns
    -------
    fs : float or None
        The rate, or ``None`` when none is known and none is needed.

    Raises
    ------
    ValueError
        If two known rates disagree, or a needed rate is unknown.

    Examples
    --------
    >>> from sksew.utils._time import resolve_rate
    >>> resolve_rate(None, 120.0, who="LowPassFilter", needed=True)
    120.0
    """
    known = [
        (label, rate)
        for label, rate in (
            (f"fs={given!r} was given to {who}", given),
            (f"{data} carries fs={carried!r}", carried),
            (f"{who} was fitted with fs_={fitted!r}", fitted),
        )
        if rate is not None
    ]
    for label, rate in known[1:]:
        if not math.isclose(rate, known[0][1], rel_tol=_RATE_RTOL):
            raise ValueError(
                f"Two sampling rates disagree: {known[0][0]}, but {label}. Give "
                "one rate, or resample the trials."
            )
    if known:
        return float(known[0][1])
    if needed:
        why = f" ({needed})" if isinstance(needed, str) else ""
        raise ValueError(
            f"{who} needs the sampling rate of X{why}, and none is known. "
            + _HOW_TO_GIVE.format(name=who)
        )
    return None
