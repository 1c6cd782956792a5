"""Class templates under DTW: medoids (k-medoids) and DBA barycentres.

The distances are sksew's (:func:`sksew.metrics.cdist_dtw`: square root of
the accumulated squared Euclidean cost). Barycentres come from tslearn's DTW
Barycenter Averaging, :func:`tslearn.barycenters.dtw_barycenter_averaging`,
whose DTW has the same convention; tslearn is imported only when a barycentre
is asked for, so that importing sksew stays fast.
"""

import warnings
from numbers import Integral

import numpy as np

from sksew.metrics import _dtw_kernels as _k
from sksew.metrics import cdist_dtw
from sksew.metrics._dtw import _window_args

__all__ = ["class_templates", "dba_barycentre", "dba_objective", "k_medoids"]


def k_medoids(D, k):
    """Indices of `k` medoids of a distance matrix (PAM: BUILD then SWAP).

    Parameters
    ----------
    D : ndarray of shape (n, n)
        Symmetric distances.
    k : int
        Number of medoids, ``1 <= k <= n``.

    Returns
    -------
    medoids : ndarray of shape (k,)
        Increasing indices into ``D``. For ``k=1`` this is the exact
        ``argmin`` of the summed distances (ties to the lowest index); for
        ``k > 1`` a local minimum of ``sum_i min_m D[i, m]`` that no single
        swap of a medoid for another point improves. Deterministic.
    """
    n = D.shape[0]
    medoids = [int(np.argmin(D.sum(axis=0)))]
    nearest = D[:, medoids[0]].copy()
    while len(medoids) < k:
        gain = np.maximum(nearest[:, np.newaxis] - D, 0.0).sum(axis=0)
        gain[medoids] = -1.0
        j = int(np.argmax(gain))
        medoids.append(j)
        nearest = np.minimum(nearest, D[:, j])
    if k == 1 or k == n:
        return np.sort(np.asarray(medoids, dtype=np.int64))
    cost = D[:, medoids].min(axis=1).sum()
    for _ in range(100 * k):
        best = (cost, None, None)
        for slot in range(k):
            others = medoids[:slot] + medoids[slot + 1 :]
            base = D[:, others].min(axis=1)
            costs = np.minimum(base[:, np.newaxis], D).sum(axis=0)
            costs[medoids] = np.inf
            h = int(np.argmin(costs))
            # A strict gain beyond rounding, so that swaps cannot cycle.
            if costs[h] < best[0] - 1e-12 * max(abs(best[0]), 1.0):
                best = (costs[h], slot, h)
        if best[1] is None:
            break
        cost = best[0]
        medoids[best[1]] = best[2]
    return np.sort(np.asarray(medoids, dtype=np.int64))


def _cdist(X, Y=None, *, window=None, multivariate="dependent", n_jobs=None):
    """``cdist_dtw`` on subsets of the training trials.

    An int radius at least as long as every trial involved is no band;
    ``cdist_dtw`` refuses it (as a likely unit error), so it becomes ``None``.
    """
    trials = list(X) + ([] if Y is None else list(Y))
    if isinstance(window, Integral) and window >= max(t.shape[0] for t in trials):
        window = None
    return cdist_dtw(X, Y, window=window, multivariate=multivariate, n_jobs=n_jobs)


def _tslearn_metric_params(window, lengths):
    """tslearn's DTW constraint for sksew's `window`, or a ValueError.

    tslearn's DBA takes one Sakoe-Chiba radius for every pair; sksew's float
    window is a fraction of each pair's longer length, the same radius for
    all pairs only when all lengths are equal.
    """
    if window is None:
        return None
    if isinstance(window, Integral):
        return {"global_constraint": "sakoe_chiba", "sakoe_chiba_radius": int(window)}
    distinct = sorted(set(int(n) for n in lengths))
    if len(distinct) > 1:
        raise ValueError(
            f"templates='dba' with a fractional window={window!r} needs trials of "
            "one length within each class: tslearn's DBA takes one Sakoe-Chiba "
            "radius for all pairs, while a fraction gives each pair of lengths its "
            f"own radius; got lengths {distinct[0]} to {distinct[-1]} frames. Give "
            "the window as an int radius in frames, or window=None."
        )
    n = distinct[0]
    radius, frac = _window_args(window, n)
    return {
        "global_constraint": "sakoe_chiba",
        "sakoe_chiba_radius": int(_k.pair_radius(n, n, radius, frac)),
    }


def dba_objective(barycentre, trials, *, window=None, multivariate="dependent"):
    """Sum of squared sksew DTW distances from `barycentre` to `trials`.

    This is the quantity DBA decreases (tslearn reports it divided by the
    number of trials).
    """
    d = _cdist([barycentre], trials, window=window, multivariate=multivariate)
    return float(np.sum(d**2))


def _tslearn_dba(trials, init, metric_params, max_iter, tol):
    from sklearn.exceptions import ConvergenceWarning

    with warnings.catch_warnings():
        # tslearn warns at import that h5py (its model files) is missing,
        # which sksew never uses.
        warnings.filterwarnings("ignore", "h5py not installed", category=UserWarning)
        from tslearn.barycenters import dtw_barycenter_averaging

    with warnings.catch_warnings():
        # tslearn stops, and warns, when a step raises its cost by rounding;
        # the caller keeps the start instead when the result is worse.
        warnings.filterwarnings(
            "ignore", "DBA loss is increasing", category=ConvergenceWarning
        )
        bary = dtw_barycenter_averaging(
            list(trials),
            init_barycenter=init,
            max_iter=max_iter,
            tol=tol,
            metric_params=metric_params,
        )
    return np.ascontiguousarray(bary, dtype=np.float64)


def dba_barycentre(
    trials,
    init,
    *,
    window=None,
    multivariate="dependent",
    max_iter=30,
    tol=1e-5,
):
    """DBA barycentre of `trials` started from `init`, through tslearn.

    Parameters
    ----------
    trials : list of ndarray of shape (n_frames_i, n_channels)
        Trials to average; lengths may differ (tslearn pads them with NaN and
        aligns each one on its own frames).
    init : ndarray of shape (n_frames, n_channels)
        Starting barycentre; the result has its length.
    window, multivariate
        As in :func:`sksew.metrics.dtw`. ``"independent"`` averages each
        channel on its own: the independent DTW cost is a sum over channels,
        so the barycentre under it is the per-channel barycentres side by
        side.
    max_iter, tol
        tslearn's ``max_iter`` and ``tol`` (absolute change of its mean cost).

    Returns
    -------
    barycentre : ndarray of shape (n_frames, n_channels)
        tslearn's barycentre, or `init` itself when that scores lower under
        sksew's DTW (DBA never raises its objective except by rounding).
    """
    lengths = [t.shape[0] for t in trials] + [init.shape[0]]
    params = _tslearn_metric_params(window, lengths)
    if multivariate == "independent" and init.shape[1] > 1:
        bary = np.hstack(
            [
                _tslearn_dba(
                    [t[:, [c]] for t in trials], init[:, [c]], params, max_iter, tol
                )
                for c in range(init.shape[1])
            ]
        )
    else:
        bary = _tslearn_dba(trials, init, params, max_iter, tol)
    kw = dict(window=window, multivariate=multivariate)
    if dba_objective(bary, trials, **kw) > dba_objective(init, trials, **kw):
        return np.array(init, dtype=np.float64)
    return bary


def _kmeans_pp(D, k, rng):
    """k-means++ seeding on a distance matrix (distinct indices)."""
    n = D.shape[0]
    centres = [int(rng.randint(n))]
    for _ in range(1, k):
        p = D[:, centres].min(axis=1) ** 2
        if p.sum() <= 0:
            rest = np.setdiff1d(np.arange(n), centres)
            centres.append(int(rng.choice(rest)))
            continue
        centres.append(int(rng.choice(n, p=p / p.sum())))
    return centres


def _dba_kmeans(
    trials, D, k, rng, *, window, multivariate, max_iter, tol, n_init, n_jobs
):
    """k-means under sksew's DTW with DBA updates; `k` barycentres."""
    n = len(trials)
    kw = dict(window=window, multivariate=multivariate)
    best_inertia, best = np.inf, None
    for run in range(n_init):
        idx = list(k_medoids(D, k)) if run == 0 else _kmeans_pp(D, k, rng)
        centres = [trials[i] for i in idx]
        assign = None
        for _ in range(max_iter):
            C = _cdist(trials, centres, n_jobs=n_jobs, **kw)
            new = C.argmin(axis=1)
            for c in range(k):
                if not np.any(new == c):
                    # Empty cluster: it takes the trial farthest from its
                    # centre among clusters of two or more.
                    sizes = np.bincount(new, minlength=k)
                    far = C[np.arange(n), new].copy()
                    far[sizes[new] < 2] = -np.inf
                    new[int(np.argmax(far))] = c
            if assign is not None and np.array_equal(new, assign):
                break
            assign = new
            centres = [
                dba_barycentre(
                    [trials[i] for i in np.flatnonzero(assign == c)],
                    centres[c],
                    max_iter=max_iter,
                    tol=tol,
                    **kw,
                )
                for c in range(k)
            ]
        C = _cdist(trials, centres, n_jobs=n_jobs, **kw)
        inertia = float(np.sum(C.min(axis=1) ** 2))
        if inertia < best_inertia:
            best_inertia, best = inertia, centres
    return best


def class_templates(
    trials,
    labels,
    n_classes,
    *,
    kind,
    n_templates=1,
    window=None,
    multivariate="dependent",
    dba_max_iter=30,
    dba_tol=1e-5,
    n_init=1,
    rng=None,
    n_jobs=None,
):
    """Templates of each class, grouped by class in label order.

    Parameters
    ----------
    trials : list of ndarray of shape (n_frames_i, n_channels)
        Training trials (validated, float64).
    labels : ndarray of shape (n_trials,)
        Class index of each trial, ``0 <= labels < n_classes``.
    n_classes : int
        Number of classes.
    kind : {"medoid", "dba"}
        Template construction.
    n_templates : int
        Templates per class, at most the class's number of trials.
    window, multivariate, n_jobs
        As in :func:`sksew.metrics.cdist_dtw`.
    dba_max_iter, dba_tol, n_init, rng
        DBA iterations and tolerance (also the cap of k-means iterations),
        number of starts, and the ``RandomState`` drawing starts after the
        first.

    Returns
    -------
    templates : list of ndarray
        The templates, class 0's first.
    template_labels : ndarray of shape (n_templates_total,)
        Class index of each template.
    template_indices : ndarray of shape (n_templates_total,) or None
        For medoids, the index of each template among `trials`; ``None``
        for barycentres.
    """
    templates, template_labels, template_indices = [], [], []
    for c in range(n_classes):
        members = np.flatnonzero(labels == c)
        cls = [trials[i] for i in members]
        k = min(n_templates, len(cls))
        kw = dict(window=window, multivariate=multivariate)
        D = _cdist(cls, n_jobs=n_jobs, **kw)
        if kind == "medoid":
            chosen = members[k_medoids(D, k)]
            template_indices.extend(int(i) for i in chosen)
            templates.extend(trials[i] for i in chosen)
        elif k == 1:
            medoid = int(k_medoids(D, 1)[0])
            starts = [medoid]
            if n_init > 1:
                rest = np.setdiff1d(np.arange(len(cls)), starts)
                extra = rng.permutation(rest)[: n_init - 1]
                starts.extend(int(i) for i in extra)
            best_obj, best = np.inf, None
            for s in starts:
                bary = dba_barycentre(
                    cls, cls[s], max_iter=dba_max_iter, tol=dba_tol, **kw
                )
                obj = dba_objective(bary, cls, **kw)
                if obj < best_obj:
                    best_obj, best = obj, bary
            templates.append(best)
        else:
            templates.extend(
                _dba_kmeans(
                    cls,
                    D,
                    k,
                    rng,
                    max_iter=dba_max_iter,
                    tol=dba_tol,
                    n_init=n_init,
                    n_jobs=n_jobs,
                    **kw,
                )
            )
        template_labels.extend([c] * k)
    labels_out = np.asarray(template_labels, dtype=np.int64)
    indices = np.asarray(template_indices, dtype=np.int64) if kind == "medoid" else None
    return templates, labels_out, indices
