"""Property-based tests of the trial validator: a clear error or nothing lost.

Whatever comes in, check_trials either raises a ValueError/TypeError whose
message says something, or returns C-contiguous float64 2-D trials that hold
exactly the input's values (padding of the 3-D form aside).
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from sksew.io import Trials
from sksew.utils._trials import check_trials

pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")

_VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.integers(-(2**40), 2**40),
)
_SETTINGS = settings(
    max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)


def _outcome(X, **kwargs):
    try:
        return check_trials(None, X, reset=True, **kwargs)
    except (ValueError, TypeError) as exc:
        assert len(str(exc)) > 20, str(exc)
        return None


def _assert_valid(trials):
    assert isinstance(trials, list) and trials
    n_channels = {t.shape[1] for t in trials}
    assert len(n_channels) == 1
    for t in trials:
        assert t.dtype == np.float64 and t.ndim == 2 and t.flags.c_contiguous
        assert t.shape[0] >= 1
        assert not np.isinf(t).any()


@_SETTINGS
@given(
    st.lists(
        hnp.arrays(
            np.float64,
            st.tuples(st.integers(0, 6), st.integers(1, 3)),
            elements=_VALUES.map(float),
        ),
        min_size=0,
        max_size=4,
    ),
    st.booleans(),
)
def test_list_of_arrays(trials, allow_nan):
    out = _outcome(trials, allow_nan=allow_nan)
    if out is None:
        return
    _assert_valid(out)
    assert len(out) == len(trials)
    for got, given_ in zip(out, trials):
        np.testing.assert_array_equal(got, given_)  # nothing lost or changed
        if not allow_nan:
            assert not np.isnan(got).any()


@_SETTINGS
@given(
    hnp.arrays(
        st.sampled_from([np.float64, np.float32, np.int64, np.int8, np.bool_]),
        hnp.array_shapes(min_dims=0, max_dims=4, min_side=0, max_side=5),
    )
)
def test_arrays_of_any_shape_and_dtype(X):
    out = _outcome(X, allow_nan=True)
    if out is None:
        return
    _assert_valid(out)
    assert X.ndim in (2, 3) and len(out) == X.shape[0]
    if X.ndim == 2:
        np.testing.assert_array_equal(np.stack([t[:, 0] for t in out]), X)


@_SETTINGS
@given(
    st.recursive(
        _VALUES | st.text(max_size=3) | st.none(),
        lambda children: st.lists(children, max_size=4),
        max_leaves=20,
    )
)
def test_nested_python_lists(X):
    out = _outcome(X, allow_nan=True)
    if out is not None:
        _assert_valid(out)


@_SETTINGS
@given(
    hnp.arrays(np.float64, st.tuples(st.integers(1, 6), st.integers(1, 3))),
    hnp.arrays(np.bool_, st.tuples(st.integers(1, 6), st.integers(1, 3))),
)
def test_masked_values_become_nan_never_numbers(data, mask):
    if data.shape != mask.shape:
        mask = np.zeros(data.shape, dtype=bool)
    X = [np.ma.masked_array(data, mask=mask)]
    out = _outcome(X, allow_nan=True)
    if out is None:
        return
    assert np.isnan(out[0][mask]).all()
    np.testing.assert_array_equal(out[0][~mask], data[~mask])


@_SETTINGS
@given(st.floats(0.001, 1e6), st.integers(1, 4))
def test_trials_keep_their_rate(fs, n):
    X = Trials([np.zeros((3, 2))] * n, fs=fs)
    _, form = check_trials(None, X, reset=True, return_form=True)
    assert form.fs == fs and form.source is X
