"""Speed-up of a dask.distributed cluster over one process (extra ``dask``).

Everything sksew runs in parallel goes through joblib, so
``joblib.parallel_backend("dask")`` sends it to a cluster. This runs two
workloads in one process, then on a LocalCluster of N single-threaded worker
processes on loopback, and prints the median wall time of each (3 runs):

* GP-HSMM restarts: ``GPHSMMSegmenter(n_init=4)`` on a simulated 10-minute
  sewing session at 120 Hz (107 tasks, about 70,000 frames, the defaults),
  and on the demo's 5-task session at the input rate (``coarse_factor=1``),
  where each restart is seconds of work;
* model selection: ``GridSearchCV`` over a LowPassFilter + DTWNearestTemplate
  pipeline on 120 pick-up force trials (8 candidates x 5 folds).

Small work (a restart or a fit of well under a second) gains nothing from a
cluster: each task pays for shipping the estimator and the data.

    python benchmarks/bench_dask.py --workers 2
"""

import argparse
import time
import warnings

import numpy as np
from sklearn.model_selection import GridSearchCV
from sklearn.pipeline import make_pipeline

from sksew.datasets import make_pickup_trials, make_sewing_session
from sksew.io import to_trials
from sksew.neighbors import DTWNearestTemplate
from sksew.preprocessing import GapFiller, LowPassFilter, PlanarProjector
from sksew.segmentation import GPHSMMSegmenter


def _gphsmm(n_tasks=107, **params):
    markers, _ = make_sewing_session(n_tasks, fs=120.0, random_state=0)
    X = to_trials(markers, names=["left_hand", "right_hand"])
    X = PlanarProjector("y").fit_transform(GapFiller(warn=False).fit_transform(X))
    model = GPHSMMSegmenter(
        3,
        min_length="0.5s",
        max_length="3.5s",
        mean_length="2s",
        n_init=4,
        random_state=0,
        **params,
        n_jobs=-1,
    )
    return lambda: model.fit(X)


def _grid():
    force, labels = make_pickup_trials(n_per_class=40, random_state=0)
    X = to_trials(force, names=["thumb", "index"], channels=["fz"])
    grid = GridSearchCV(
        make_pipeline(LowPassFilter(4.0, fs=force.attrs["fs"]), DTWNearestTemplate()),
        {
            "lowpassfilter__cutoff": [2.0, 3.0, 4.0, 6.0],
            "dtwnearesttemplate__window": [None, 10],
        },
        cv=5,
        n_jobs=-1,
    )
    return lambda: grid.fit(X, labels)


def _median_time(run, repeat=3):
    times = []
    for _ in range(repeat):
        tic = time.perf_counter()
        run()
        times.append(time.perf_counter() - tic)
    return float(np.median(times))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    import distributed
    import joblib

    warnings.simplefilter("ignore")
    workloads = {
        "GP-HSMM n_init=4": _gphsmm(),
        "GP-HSMM full rate": _gphsmm(5, coarse_factor=1),
        "GridSearchCV DTW": _grid(),
    }
    local = {}
    for name, run in workloads.items():
        run()  # compile and warm up
        with joblib.parallel_backend("sequential"):
            local[name] = _median_time(run)
    cluster = distributed.LocalCluster(
        n_workers=args.workers,
        threads_per_worker=1,
        host="127.0.0.1",
        dashboard_address=None,
    )
    with distributed.Client(cluster), joblib.parallel_backend("dask"):
        for name, run in workloads.items():
            run()  # warm the workers
            remote = _median_time(run)
            print(
                f"{name:<20} one process {local[name]:6.2f} s   dask, "
                f"{args.workers} workers {remote:6.2f} s   speed-up "
                f"{local[name] / remote:4.2f}x"
            )
    cluster.close()


if __name__ == "__main__":
    main()
