"""Everything parallel goes through joblib, so a dask.distributed cluster takes it.

A LocalCluster of two worker processes on loopback stands in for a real
cluster: the results must equal the local run's.
"""

import numpy as np
import pytest
from numpy.testing import assert_array_equal
from sklearn.model_selection import GridSearchCV
from sklearn.pipeline import make_pipeline

from sksew.datasets import make_pickup_trials
from sksew.io import to_trials
from sksew.neighbors import DTWNearestTemplate
from sksew.preprocessing import LowPassFilter
from sksew.segmentation import GPHSMMSegmenter

distributed = pytest.importorskip("distributed", reason="needs the dask extra")
joblib = pytest.importorskip("joblib")

pytestmark = pytest.mark.filterwarnings(
    "ignore::sklearn.exceptions.ConvergenceWarning",
    # distributed's own start-up and shut-down chatter
    "ignore::DeprecationWarning",
    "ignore::ResourceWarning",
    "ignore:Port .* is already in use:UserWarning",
)


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    )
    with distributed.Client(cluster) as client:
        yield client
    cluster.close()


def _grid():
    force, labels = make_pickup_trials(n_per_class=6, random_state=0)
    X = to_trials(force, names=["thumb"], channels=["fz"])
    grid = GridSearchCV(
        make_pipeline(LowPassFilter(4.0, fs=100.0), DTWNearestTemplate()),
        {
            "lowpassfilter__cutoff": [2.0, 4.0, 8.0],
            "dtwnearesttemplate__window": [None, 10],
        },
        cv=3,
        n_jobs=-1,
    )
    return grid, X, labels


def test_grid_search_on_the_cluster_equals_the_local_run(client):
    grid, X, y = _grid()
    local = grid.fit(X, y).cv_results_["mean_test_score"]
    with joblib.parallel_backend("dask"):
        remote_grid, _, _ = _grid()
        remote = (
            remote_grid.set_params(n_jobs=-1).fit(X, y).cv_results_["mean_test_score"]
        )
    assert_array_equal(local, remote)


def test_gphsmm_restarts_on_the_cluster_equal_the_local_run(client, units_task):
    X, _ = units_task(0, n_sequences=3)
    params = dict(min_length=4, max_length=10, n_init=4, max_iter=5, random_state=0)
    local = GPHSMMSegmenter(5, n_jobs=1, **params).fit(X)
    with joblib.parallel_backend("dask"):
        remote = GPHSMMSegmenter(5, **params).fit(X)
    assert_array_equal(local.log_likelihood_, remote.log_likelihood_)
    for a, b in zip(local.labels_, remote.labels_):
        assert_array_equal(a, b)
    assert np.isfinite(remote.score(X))
