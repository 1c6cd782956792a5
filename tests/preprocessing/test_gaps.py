"""GapFiller and gap_table."""

import pickle

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from sklearn.model_selection import GridSearchCV
from sklearn.pipeline import make_pipeline

from sksew.io import Trials
from sksew.preprocessing import GapFiller, LowPassFilter, gap_table
from sksew.segmentation import GPHSMMSegmenter

pytestmark = pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")


def _gappy(n=200, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 100.0
    x = np.column_stack([np.sin(2 * np.pi * t), np.cos(2 * np.pi * t), t])
    x += 0.001 * rng.normal(size=x.shape)
    out = x.copy()
    out[20:25, 0] = np.nan  # 5 frames
    out[100:160, 1] = np.nan  # 60 frames
    out[:3, 2] = np.nan  # leading
    return x, out


@pytest.mark.parametrize("method", ["linear", "cubic", "pchip"])
def test_fills_every_gap_close_to_the_truth(method):
    truth, x = _gappy()
    filled = GapFiller(method, warn=False).fit_transform([x])[0]
    assert not np.isnan(filled).any()
    ok = ~np.isnan(x)
    assert_array_equal(filled[ok], x[ok])  # recorded values are never changed
    tol = 0.01 if method != "linear" else 0.05
    assert np.abs(filled[20:25, 0] - truth[20:25, 0]).max() < tol
    assert_allclose(filled[:3, 2], x[3, 2])  # edges hold the nearest value


def test_cubic_is_closer_than_linear_inside_a_long_gap():
    truth, x = _gappy()
    errors = {
        m: np.abs(GapFiller(m, warn=False).fit_transform([x])[0] - truth)[
            100:160, 1
        ].max()
        for m in ("linear", "cubic")
    }
    assert errors["cubic"] < 0.5 * errors["linear"]


def test_max_gap_keeps_long_gaps_and_warns_how_much():
    _, x = _gappy()
    filler = GapFiller(max_gap="0.1s", fs=100.0)
    with pytest.warns(UserWarning, match=r"filled 8 value\(s\) in 2 gap\(s\).*kept as"):
        out = filler.fit_transform([x])[0]
    assert np.isnan(out[100:160, 1]).all() and not np.isnan(out[20:25, 0]).any()
    assert filler.max_gap_frames_ == 10


def test_long_gaps_raise_names_trial_channel_frames():
    _, x = _gappy()
    with pytest.raises(ValueError, match=r"Trial 0 channel 1 has a gap of 60 frames"):
        GapFiller(max_gap=10, long_gaps="raise").fit_transform([x])


def test_split_cuts_at_long_gaps_and_keeps_origin():
    _, x = _gappy()
    X = Trials([x], fs=100.0, ids=["take"], frames=[np.arange(500, 700)])
    with pytest.warns(UserWarning, match="the trials became 2"):
        out = GapFiller(max_gap=10, long_gaps="split").fit_transform(X)
    assert isinstance(out, Trials) and out.fs == 100.0
    assert [len(t) for t in out] == [100, 40]
    assert out.ids.tolist() == ["take", "take"]
    assert_array_equal(out.frames[1], np.arange(660, 700))
    assert not np.isnan(np.concatenate(out)).any()


def test_duration_without_rate_is_an_error_that_says_how():
    with pytest.raises(ValueError, match=r"GapFiller needs the sampling rate.*fs="):
        GapFiller(max_gap="0.2s").fit([np.zeros((5, 1))])
    with pytest.raises(ValueError, match=r"'max_gap' parameter of GapFiller must be"):
        GapFiller(max_gap=0.2).fit([np.zeros((5, 1))])


def test_warns_once_per_fitted_filler():
    _, x = _gappy()
    filler = GapFiller().fit([x])
    with pytest.warns(UserWarning, match="GapFiller filled") as record:
        filler.transform([x])
        filler.transform([x])
    assert len(record) == 1
    pickle.loads(pickle.dumps(filler))


def test_gap_table_lists_every_gap_with_durations():
    _, x = _gappy()
    table = gap_table(Trials([x], fs=100.0))
    assert table[["channel", "start", "stop", "length"]].to_numpy().tolist() == [
        [0, 20, 25, 5],
        [1, 100, 160, 60],
        [2, 0, 3, 3],
    ]
    assert_allclose(table["duration"], [0.05, 0.6, 0.03])


def test_in_a_pipeline_the_rate_reaches_every_step():
    _, x = _gappy(n=400)
    X = Trials([x[:200], x[200:]], fs=100.0)
    pipe = make_pipeline(
        GapFiller(max_gap="0.1s", warn=False),
        LowPassFilter(6.0),
        GapFiller(warn=False),
        GPHSMMSegmenter(2, min_length="0.3s", max_length="1s", max_iter=2, n_init=1),
    ).fit(X)
    assert pipe[1].fs_ == 100.0 and pipe[-1].fs_ == 100.0
    assert pipe[-1].min_length_ == 30 and pipe[-1].max_length_ == 100
    # Cross-validation drops the rate of Trials: the first step's fs carries it.
    grid = GridSearchCV(
        make_pipeline(
            GapFiller(fs=100.0, warn=False),
            LowPassFilter(6.0),
            GPHSMMSegmenter(2, min_length="0.3s", max_length="1s", max_iter=2),
        ),
        {"lowpassfilter__cutoff": [4.0, 6.0]},
        cv=2,
    ).fit(X)
    assert grid.best_estimator_[-1].fs_ == 100.0
    with pytest.raises(ValueError, match=r"LowPassFilter needs the sampling rate"):
        GridSearchCV(
            make_pipeline(GapFiller(warn=False), LowPassFilter(6.0)),
            {"lowpassfilter__cutoff": [4.0]},
            cv=2,
            error_score="raise",
            scoring=lambda est, X, y=None: 0.0,
        ).fit(X)
