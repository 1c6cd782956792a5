"""Fixtures shared by several test folders.

Task generators as factory fixtures: each returns a function, so a test
draws the data it needs with its own seed and size: ``X, y =
units_task(0, n_sequences=3)``. And ``search_way``, the ways of a DTW search
that the metrics and neighbors tests run each public call through.
"""

import numpy as np
import pytest

# The three 7-frame unit shapes of the original GP-HSMM work: flat, pulse, triangle.
UNIT_SHAPES = np.array(
    [
        [0, 0, 0, 0, 0, 0, 0],
        [0, 1, 1, 1, 1, 1, 0],
        [0, 0.33, 0.66, 1, 0.66, 0.33, 0],
    ]
)


def _units_task(seed, n_sequences=5, n_units=20, noise=0.05):
    rng = np.random.default_rng(seed)
    X, y = [], []
    for _ in range(n_sequences):
        lab = rng.integers(0, 3, n_units)
        X.append(UNIT_SHAPES[lab].ravel() + noise * rng.normal(size=7 * n_units))
        y.append(np.repeat(lab, 7))
    return X, y


def _random_trials(lengths, n_channels=2, *, seed=0, walk=False):
    rng = np.random.default_rng(seed)
    trials = [rng.standard_normal((n, n_channels)) for n in lengths]
    if walk:
        return [np.cumsum(trial, axis=0) for trial in trials]
    return trials


@pytest.fixture(scope="session")
def units_task():
    """The GP-HSMM units task, as a function of the seed.

    ``units_task(seed, n_sequences=5, n_units=20, noise=0.05)`` gives
    `n_sequences` 1-D trials, each `n_units` units drawn uniformly from the
    three shapes of `UNIT_SHAPES` (7 frames each) plus Gaussian noise of sd
    `noise`, and returns ``(X, y)``: the trials and, per trial, the unit class
    of every frame.
    """
    return _units_task


@pytest.fixture(scope="session")
def random_trials():
    """Small random trials, as a function of their lengths.

    ``random_trials(lengths, n_channels=2, *, seed=0, walk=False)`` gives one
    trial of standard normal frames, of shape ``(n, n_channels)``, per entry
    ``n`` of `lengths`, drawn in order from ``default_rng(seed)``;
    ``walk=True`` gives their cumulative sums (random walks) instead.
    """
    return _random_trials


@pytest.fixture(params=["small", "blocks", "matrix"])
def search_way(request, monkeypatch):
    """The ways of a DTW search or matrix, whatever the test's size.

    ``"small"``: every size takes the small inputs' path (the full matrix
    pair by pair, :func:`sksew.metrics._dtw._small_search`); ``"blocks"``:
    none does (the pruned 1-NN kernels, the lane kernel, in row blocks and
    threads), nor a univariate 1-NN from every cost; ``"matrix"``: not the
    small path, and every univariate 1-NN from every cost
    (:func:`sksew.metrics._dtw._nearest_by_matrix`). None of them times both
    ways on a sample (:func:`sksew.metrics._dtw._nearest_probed`).
    """
    from sksew.metrics import _dtw

    way = request.param
    monkeypatch.setattr(_dtw, "_SMALL_CELLS", float("inf") if way == "small" else -1)
    matrix = float("inf") if way == "matrix" else -1
    monkeypatch.setattr(_dtw, "_MATRIX_SEARCH_MAX_FRAMES", matrix)
    monkeypatch.setattr(_dtw, "_PROBE_MAX_FRAMES", -1)
    return way
