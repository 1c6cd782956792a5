"""DTWNearestTemplate's class templates: medoids, DBA barycentres, k-means."""

import itertools
import pickle
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from sklearn.utils.estimator_checks import parametrize_with_checks

from sksew.metrics import cdist_dtw, dtw
from sksew.neighbors import DTWNearestTemplate
from sksew.neighbors._templates import dba_barycentre, dba_objective, k_medoids

pytestmark = pytest.mark.filterwarnings("ignore:h5py not installed")


def walks(rng, n, channels=2, lengths=(6, 14)):
    return [
        rng.normal(size=(int(rng.integers(*lengths)), channels)).cumsum(axis=0)
        for _ in range(n)
    ]


def two_classes(seed=0, n=8, channels=2, lengths=(6, 14)):
    """Rising and falling walks, variable lengths."""
    rng = np.random.default_rng(seed)
    X, y = [], []
    for i in range(n):
        sign = 1.0 if i % 2 == 0 else -1.0
        m = int(rng.integers(*lengths))
        ramp = sign * np.linspace(0, 3, m)[:, np.newaxis]
        X.append(ramp + 0.3 * rng.normal(size=(m, channels)))
        y.append("up" if sign > 0 else "down")
    return X, np.array(y)


@pytest.mark.parametrize("window", [None, 0, 2, 5])
def test_tslearn_dtw_equals_sksew_dtw(window):
    from tslearn.metrics import dtw as ts_dtw

    X, _ = two_classes(1)
    params = (
        {}
        if window is None
        else dict(global_constraint="sakoe_chiba", sakoe_chiba_radius=window)
    )
    for a, b in itertools.combinations(X, 2):
        assert_allclose(ts_dtw(a, b, **params), dtw(a, b, window=window), rtol=1e-12)


@pytest.mark.parametrize("window", [None, 3])
def test_dba_objective_is_tslearns_cost_and_decreases(window):
    from tslearn.barycenters.dba import dtw_barycenter_averaging_one_init

    X, y = two_classes(2)
    members = [x for x, label in zip(X, y) if label == "up"]
    init = members[0]
    params = (
        None
        if window is None
        else {"global_constraint": "sakoe_chiba", "sakoe_chiba_radius": window}
    )
    # tslearn's cost at its first iteration is the mean squared DTW of the
    # start: the same number as sksew's objective divided by the count.
    _, ts_cost = dtw_barycenter_averaging_one_init(
        members, init_barycenter=init, max_iter=1, metric_params=params
    )
    start = dba_objective(init, members, window=window)
    assert_allclose(ts_cost, start / len(members), rtol=1e-12)
    bary = dba_barycentre(members, init, window=window)
    assert bary.shape == init.shape
    assert dba_objective(bary, members, window=window) < start


def test_dba_independent_is_per_channel_barycentres():
    X, y = two_classes(3, channels=2)
    members = [x for x, label in zip(X, y) if label == "down"]
    bary = dba_barycentre(members, members[1], multivariate="independent")
    for c in range(2):
        one = dba_barycentre([m[:, [c]] for m in members], members[1][:, [c]])
        assert_array_equal(bary[:, [c]], one)
    # The independent objective separates over the channels.
    total = dba_objective(bary, members, multivariate="independent")
    per_channel = sum(
        dba_objective(bary[:, [c]], [m[:, [c]] for m in members]) for c in range(2)
    )
    assert_allclose(total, per_channel, rtol=1e-12)


@pytest.mark.parametrize("multivariate", ["dependent", "independent"])
@pytest.mark.parametrize("window", [None, 3, 0.5])
def test_medoid_is_the_training_trial_of_least_summed_dtw(multivariate, window):
    X, y = two_classes(4)
    clf = DTWNearestTemplate(
        templates="medoid", window=window, multivariate=multivariate
    ).fit(X, y)
    assert_array_equal(clf.template_labels_, [0, 1])
    for idx, template, label in zip(
        clf.template_indices_, clf.templates_, clf.template_labels_
    ):
        assert_array_equal(template, X[idx])
        members = np.flatnonzero(y == clf.classes_[label])
        sums = [
            sum(
                dtw(X[i], X[j], window=window, multivariate=multivariate)
                for j in members
            )
            for i in members
        ]
        assert idx == members[int(np.argmin(sums))]


def test_k_medoids_reaches_brute_force_optimum():
    rng = np.random.default_rng(5)
    X = walks(rng, 9, channels=1)
    D = cdist_dtw(X)
    for k in (1, 2, 3):
        best = min(
            itertools.combinations(range(9), k),
            key=lambda m: D[:, list(m)].min(axis=1).sum(),
        )
        found = k_medoids(D, k)
        assert_allclose(
            D[:, found].min(axis=1).sum(), D[:, list(best)].min(axis=1).sum()
        )


def test_n_templates_per_class_capped_at_class_size():
    X, y = two_classes(6, n=6)
    clf = DTWNearestTemplate(templates="medoid", n_templates=5).fit(X, y)
    assert len(clf.templates_) == 6
    assert_array_equal(np.sort(clf.template_indices_), np.arange(6))


@pytest.mark.parametrize("multivariate", ["dependent", "independent"])
def test_dba_and_kmeans_run_multichannel_variable_length(multivariate):
    X, y = two_classes(7, n=12, channels=3)
    for k in (1, 2):
        clf = DTWNearestTemplate(
            templates="dba", n_templates=k, window=4, multivariate=multivariate
        ).fit(X, y)
        assert len(clf.templates_) == 2 * k
        assert_array_equal(clf.template_labels_, np.repeat([0, 1], k))
        assert all(t.shape[1] == 3 for t in clf.templates_)
        assert not hasattr(clf, "template_indices_")
        assert clf.score(X, y) == 1.0


def test_templates_deterministic_given_random_state():
    X, y = two_classes(8, n=12)

    def fit(seed):
        return DTWNearestTemplate(
            templates="dba", n_templates=2, n_init=3, random_state=seed
        ).fit(X, y)

    a, b = fit(0), fit(0)
    for ta, tb in zip(a.templates_, b.templates_, strict=True):
        assert_array_equal(ta, tb)
    one_a = DTWNearestTemplate(templates="dba", n_init=3, random_state=1).fit(X, y)
    one_b = DTWNearestTemplate(templates="dba", n_init=3, random_state=1).fit(X, y)
    for ta, tb in zip(one_a.templates_, one_b.templates_, strict=True):
        assert_array_equal(ta, tb)


def test_more_dba_starts_never_score_worse():
    X, y = two_classes(9, n=10)
    members = [x for x, label in zip(X, y) if label == "up"]
    objective = {}
    for n_init in (1, 4):
        clf = DTWNearestTemplate(templates="dba", n_init=n_init, random_state=0)
        (template,) = clf.fit(members, ["up"] * len(members)).templates_
        objective[n_init] = dba_objective(template, members)
    assert objective[4] <= objective[1]


@pytest.mark.parametrize(
    "params",
    [dict(templates="medoid", n_templates=2), dict(templates="dba", n_templates=2)],
    ids=["medoid", "dba"],
)
def test_templates_equal_across_n_jobs(params):
    X, y = two_classes(10, n=12)
    one = DTWNearestTemplate(n_jobs=1, random_state=0, **params).fit(X, y)
    two = DTWNearestTemplate(n_jobs=2, random_state=0, **params).fit(X, y)
    for ta, tb in zip(one.templates_, two.templates_, strict=True):
        assert_array_equal(ta, tb)
    assert_array_equal(one.predict(X), two.predict(X))


@pytest.mark.parametrize("kind", ["medoid", "dba"])
def test_fitted_templates_pickle(kind):
    X, y = two_classes(11)
    clf = DTWNearestTemplate(templates=kind).fit(X, y)
    loaded = pickle.loads(pickle.dumps(clf))
    assert_array_equal(loaded.predict(X), clf.predict(X))
    for ta, tb in zip(loaded.templates_, clf.templates_, strict=True):
        assert_array_equal(ta, tb)


def test_dba_fractional_window_needs_equal_lengths():
    X, y = two_classes(12, lengths=(6, 14))
    with pytest.raises(ValueError, match="one length within each class"):
        DTWNearestTemplate(templates="dba", window=0.3).fit(X, y)
    X_eq, y_eq = two_classes(12, lengths=(9, 10))
    clf = DTWNearestTemplate(templates="dba", window=0.3).fit(X_eq, y_eq)
    # floor(0.3 * 9) = 2 frames: the same barycentres as the int radius.
    ref = DTWNearestTemplate(templates="dba", window=2).fit(X_eq, y_eq)
    for ta, tb in zip(clf.templates_, ref.templates_, strict=True):
        assert_array_equal(ta, tb)


def test_refit_with_barycentres_drops_template_indices():
    X, y = two_classes(13)
    clf = DTWNearestTemplate(templates="medoid").fit(X, y)
    assert hasattr(clf, "template_indices_")
    clf.set_params(templates="dba").fit(X, y)
    assert not hasattr(clf, "template_indices_")
    clf.set_params(templates="all").fit(X, y)
    assert_array_equal(clf.template_indices_, np.arange(len(X)))


@pytest.mark.parametrize(
    "bad",
    [
        dict(templates="mean"),
        dict(n_templates=0),
        dict(n_init=True),
        dict(dba_tol=-1.0),
    ],
)
def test_bad_template_params_raise(bad):
    X, y = two_classes(14)
    with pytest.raises(ValueError, match="parameter of DTWNearestTemplate"):
        DTWNearestTemplate(**bad).fit(X, y)


def test_import_does_not_load_tslearn():
    code = "import sys, sksew.neighbors, sksew.metrics; print('tslearn' in sys.modules)"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "False"


@parametrize_with_checks(
    [
        DTWNearestTemplate(templates="medoid", n_templates=2),
        DTWNearestTemplate(templates="dba", random_state=0),
    ]
)
def test_sklearn_checks_with_templates(estimator, check):
    check(estimator)


@pytest.mark.parametrize("kind", ["medoid", "dba"])
def test_int_window_beyond_a_class_is_no_band_for_it(kind):
    # Class "down" has trials of 5-7 frames, class "up" of 10-14; a radius of 9
    # frames is a band for "up" and no band for "down" (and for any k-means
    # cluster of short trials).
    X_up, _ = two_classes(15, n=12, lengths=(10, 15))
    X_down, _ = two_classes(16, n=12, lengths=(5, 8))
    X = X_up[::2] + X_down[1::2]
    y = np.array(["up"] * 6 + ["down"] * 6)
    banded = DTWNearestTemplate(templates=kind, n_templates=2, window=9).fit(X, y)
    free = DTWNearestTemplate(templates=kind, n_templates=2).fit(X, y)
    down = list(banded.classes_).index("down")
    for ta, tb, label in zip(
        banded.templates_, free.templates_, banded.template_labels_, strict=True
    ):
        if label == down:
            assert_array_equal(ta, tb)
    assert banded.score(X, y) == 1.0
