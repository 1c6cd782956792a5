"""Durations and sampling rates (sksew.utils._time)."""

import datetime

import numpy as np
import pandas as pd
import pytest

from sksew.utils._time import (
    check_rate,
    duration_frames,
    is_duration,
    parse_seconds,
    resolve_rate,
)


@pytest.mark.parametrize(
    "value, seconds",
    [
        ("0.5s", 0.5),
        ("250ms", 0.25),
        (" 2 s ", 2.0),
        ("1.5e-1s", 0.15),
        ("2min", 120.0),
        (datetime.timedelta(milliseconds=40), 0.04),
        (pd.Timedelta("1.25s"), 1.25),
        (np.timedelta64(300, "ms"), 0.3),
    ],
)
def test_parse_seconds_units(value, seconds):
    assert is_duration(value)
    assert parse_seconds(value, "x") == pytest.approx(seconds)


@pytest.mark.parametrize("value", ["0.5", "half a second", "3 frames", "1h"])
def test_parse_seconds_rejects_unitless_and_unknown(value):
    with pytest.raises(ValueError, match=r"is not a duration: write a number and"):
        parse_seconds(value, "max_gap")


def test_duration_frames_rounds_seconds_and_keeps_ints():
    assert duration_frames("0.5s", 120.0, "min_length", who="E") == 60
    assert duration_frames("0.504s", 100.0, "min_length", who="E") == 50
    assert duration_frames(7, None, "min_length", who="E") == 7
    assert duration_frames(None, None, "min_length", who="E") is None
    assert duration_frames("2s", 120.0, "mean", who="E", integral=False) == 240.0
    assert duration_frames(2.5, None, "mean", who="E", integral=False) == 2.5


def test_duration_frames_needs_the_rate_for_a_duration():
    with pytest.raises(ValueError, match=r"E needs the sampling rate to turn "):
        duration_frames("0.5s", None, "min_length", who="E")


def test_duration_frames_float_is_ambiguous():
    with pytest.raises(TypeError, match=r"min_length=0.5 is ambiguous.*'0.5s'"):
        duration_frames(0.5, 120.0, "min_length", who="E")


def test_duration_frames_below_low_names_both_units():
    with pytest.raises(ValueError, match=r"at least 1 frame\(s\); got.*'1ms'.*0 fr"):
        duration_frames("1ms", 100.0, "min_length", who="E", low=1)


def test_resolve_rate_one_source_each():
    assert resolve_rate(120, None, who="E", needed=True) == 120.0
    assert resolve_rate(None, 100.0, who="E", needed=True) == 100.0
    assert resolve_rate(None, None, 30.0, who="E", needed=True) == 30.0
    assert resolve_rate(None, None, who="E", needed=False) is None
    # 120.000000 read from a file and 120 typed agree.
    assert resolve_rate(120.0, 120.0000000001, who="E", needed=True) == 120.0


def test_resolve_rate_disagreement_is_an_error():
    with pytest.raises(ValueError, match=r"fs=100 was given to E, but X carries fs"):
        resolve_rate(100, 120.0, who="E", needed=False)
    with pytest.raises(ValueError, match=r"X carries fs=100.0, but E was fitted"):
        resolve_rate(None, 100.0, 120.0, who="E", needed=False)


def test_resolve_rate_needed_unknown_says_how_to_give_it():
    with pytest.raises(ValueError, match=r"E needs the sampling rate of X \(why\)"):
        resolve_rate(None, None, who="E", needed="why")


@pytest.mark.parametrize("bad", [0, -1.0, np.inf, np.nan])
def test_check_rate_rejects_non_positive(bad):
    with pytest.raises(ValueError, match="positive, finite rate"):
        check_rate(bad)
