"""Every real Motive export through the paper's pipeline, as a user writes it.

read_motive -> to_trials -> GapFiller -> LowPassFilter -> PlanarProjector ->
GPHSMMSegmenter, in one Pipeline, with no glue: inside GridSearchCV(cv=2), after
a pickle round trip, with the labels put back on the tidy frame. The files are
the third-party exports of ../shared/data/motive (see its README).
"""

import pickle
import warnings
from pathlib import Path

import numpy as np
import pytest
from sklearn.exceptions import ConvergenceWarning
from sklearn.model_selection import GridSearchCV
from sklearn.pipeline import make_pipeline

from sksew.io import labels_to_frame, read_motive, split_trials, to_trials
from sksew.preprocessing import GapFiller, LowPassFilter, PlanarProjector
from sksew.segmentation import GPHSMMSegmenter

SHARED = Path(__file__).parents[1].parent / "shared" / "data" / "motive"
FILES = {
    "ha5dzs_v1.23_motive3_unlabeled_360hz_mm.csv": {},
    "pathviewr_v1.23_25rigidbodies_resaved_trunc.csv": {},
    "pathviewr_v1.23_labeled_markers_30hz_mm.csv": {},
    "pathviewr_v1.23_rigidbodies_100hz_m_from_frame72210.csv": {},
    "pathviewr_v1.23_unlabeled_eulerXYZ_100hz_m.csv": {},
    # Its metadata has no Length Units; the owners' loader assumes cm.
    "rbm_v1.22_euler_240to60hz_resaved.csv": {"length_units": "cm"},
}

pytestmark = [
    pytest.mark.skipif(not SHARED.exists(), reason="../shared/data is not beside"),
    pytest.mark.filterwarnings("ignore::UserWarning"),
    pytest.mark.filterwarnings("ignore", category=ConvergenceWarning),
]


def _take(name):
    df = read_motive(SHARED / name, **FILES[name])
    # The asset seen in the most frames, and the take cut in two at the middle
    # of its visible frames, so that cross-validation has two trials.
    seen = df.dropna(subset=["x"])
    asset = seen["marker"].value_counts().index[0]
    if df["frame"].diff().max() <= 1:  # a take without jumps is one trial
        middle = seen.loc[seen["marker"] == asset, "time"].median()
        df = split_trials(df, at_times=[middle])
    return df, asset


def _pipeline(fs, shortest):
    # Lengths from the shortest trial, so that every file can be segmented.
    return make_pipeline(
        GapFiller(fs=fs),  # under cross-validation X is a plain list: give the rate
        LowPassFilter(min(6.0, fs / 4)),
        PlanarProjector(vertical_axis="y"),
        GPHSMMSegmenter(
            2,
            min_length=f"{shortest / 12:.4f}s",
            max_length=f"{shortest / 4:.4f}s",
            n_init=1,
            max_iter=4,
            random_state=0,
        ),
    )


@pytest.mark.parametrize("name", list(FILES))
def test_real_export_through_the_pipeline(name):
    df, asset = _take(name)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        X = to_trials(df, names=[asset])
    jumps = df.groupby("trial")["frame"].diff().max() > 1
    # Frame jumps are split, and said so.
    assert jumps == any("jump" in str(w.message) for w in caught)
    assert X.fs == df.attrs["fs"] and len(X) >= 2
    shortest = min(len(t) for t in X) / X.fs
    model = _pipeline(X.fs, shortest)
    labels = model.fit_predict(X)
    assert [len(lab) for lab in labels] == [len(t) for t in X]
    loaded = pickle.loads(pickle.dumps(model))
    for a, b in zip(loaded.predict(X), labels):
        np.testing.assert_array_equal(a, b)
    grid = GridSearchCV(model, {"gphsmmsegmenter__n_classes": [2, 3]}, cv=2)
    grid.fit(X)
    assert np.isfinite(grid.cv_results_["mean_test_score"]).all()
    # Labels back on the recording's own frames and times.
    on = labels_to_frame(labels, X, like=df)
    mine = on[on["marker"] == asset]
    assert mine["label"].notna().all() and len(on) == len(df)
