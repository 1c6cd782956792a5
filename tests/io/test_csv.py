"""The pandas options shared by the CSV readers."""

import io

import numpy as np
import pandas as pd
from numpy.testing import assert_array_equal

from sksew.io._csv import EXACT_FLOATS, _exact_float_options


def test_exact_float_options_follow_pandas_version():
    assert _exact_float_options("3.1.2") == {}
    assert _exact_float_options("4.0.0rc1") == {}
    assert _exact_float_options("3.0.6") == {"float_precision": "round_trip"}
    assert _exact_float_options("2.2.3") == {"float_precision": "round_trip"}


def test_exact_floats_read_back_every_written_double():
    values = np.random.default_rng(0).normal(size=20_000) * 100
    text = "\n".join(repr(float(v)) for v in values)
    parsed = pd.read_csv(io.StringIO(text), header=None, **EXACT_FLOATS)
    assert_array_equal(parsed[0].to_numpy(), values)
