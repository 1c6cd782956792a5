"""Nearest-template classification of trials under dynamic time warping."""

from numbers import Integral, Real

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted

from sksew.metrics._dtw import (
    _cdist_distances,
    _nearest_template,
    _packs,
    _search_templates,
    _window_args,
)
from sksew.neighbors._templates import class_templates
from sksew.utils._sklearn_compat import (
    Interval,
    IntervalNotBool,
    RealNotInt,
    StrOptions,
    _fit_context,
)
from sksew.utils._trials import check_class_targets, check_trials

__all__ = ["DTWNearestTemplate"]


class DTWNearestTemplate(ClassifierMixin, BaseEstimator):
    """Classify trials by their nearest class templates under DTW.

    The templates are every training trial (default), or a few per class: the
    class's DTW medoid(s), or its DTW barycentre(s) by DBA [3]_. A query gets
    the label of the template at the smallest dynamic time warping (DTW)
    distance [1]_, or the (weighted) majority label of the `n_neighbors`
    nearest ones. Trials may differ in length and have any number of
    channels; distances are those of :func:`sksew.metrics.cdist_dtw` (square
    root of the accumulated squared Euclidean cost, as tslearn). See
    :ref:`dtw-templates`.

    Parameters
    ----------
    n_neighbors : int, default=1
        Number of nearest templates that vote.
    weights : {"uniform", "distance"}, default="uniform"
        ``"uniform"``: every neighbour votes with weight 1. ``"distance"``:
        weight ``1 / distance``; when some neighbours are at distance 0, they
        alone vote, with equal weights (as scikit-learn's
        :class:`~sklearn.neighbors.KNeighborsClassifier`).
    window : int, float or None, default=None
        Sakoe-Chiba band: an int is the radius in frames, a float in (0, 1]
        the radius as a fraction of the longer trial of each pair, ``None``
        no band (see :func:`sksew.metrics.dtw`). An int larger than the
        longest trial is an error.
    multivariate : {"dependent", "independent"}, default="dependent"
        One warping path for all channels, or one per channel with the
        accumulated costs summed.
    templates : {"all", "medoid", "dba"}, default="all"
        ``"all"``: every training trial is a template. ``"medoid"``: the
        training trial(s) of each class with the least summed DTW distance to
        the class's trials (k-medoids, PAM, for ``n_templates > 1``).
        ``"dba"``: the DTW barycentre(s) of each class, by tslearn's
        :func:`~tslearn.barycenters.dtw_barycenter_averaging` (k-means under
        DTW with DBA updates for ``n_templates > 1``).
    n_templates : int, default=1
        Templates per class for ``"medoid"`` and ``"dba"``, at most the
        class's number of trials; ignored with ``"all"``.
    dba_max_iter : int, default=30
        Largest number of DBA iterations per barycentre (tslearn's
        ``max_iter``), and of k-means iterations.
    dba_tol : float, default=1e-5
        DBA stops when its mean squared DTW cost changes by less (tslearn's
        ``tol``, in squared units of the trials).
    n_init : int, default=1
        Starts of DBA (``n_templates=1``) or of k-means (``n_templates > 1``);
        the one of least summed squared DTW wins. The first starts from the
        class medoid(s), the others from trials drawn with `random_state`
        (k-means++ for k-means). Not used by ``"all"`` and ``"medoid"``.
    random_state : int, RandomState instance or None, default=None
        Draws the starts after the first; pass an int for identical templates
        across calls. With ``n_init=1`` the templates do not depend on it.
    n_jobs : int, default=None
        Number of threads sharing the queries and the DTW distance matrices
        of template construction (the DTW kernels release the GIL). ``None``
        means 1 unless in a :obj:`joblib.parallel_backend` context; ``-1``
        means all processors. The threads are always local: under another
        backend's context (e.g. dask's, where the cross-validation folds are
        the tasks), ``None`` means 1. Results do not depend on it. A small
        search (queries times templates of at most about 5e5 frame pairs, a
        millisecond's work) runs in the calling thread.

    Attributes
    ----------
    classes_ : ndarray of shape (n_classes,)
        Class labels seen during :term:`fit`.
    templates_ : list of ndarray of shape (n_frames_i, n_channels)
        Templates as float64 arrays: the training trials in training order
        (``"all"``), or the class templates grouped by class in the order of
        `classes_` (a barycentre has the length of the trial it started
        from).
    template_labels_ : ndarray of shape (n_templates_total,)
        Index into `classes_` of each template.
    template_indices_ : ndarray of shape (n_templates_total,)
        Index of each template among the training trials; only with
        ``"all"`` and ``"medoid"`` (a barycentre is no training trial).
    n_channels_in_ : int
        Number of channels per frame seen during :term:`fit`.
    n_features_in_ : int
        Number of frames of the training trials; only defined when `X` was a
        2-D array ``(n_trials, n_frames)`` of univariate trials.

    See Also
    --------
    sksew.metrics.cdist_dtw : Pairwise DTW distances between trials.
    sksew.metrics.lb_keogh : The lower bound used for pruning.
    tslearn.neighbors.KNeighborsTimeSeriesClassifier : The same 1-NN answer,
        from the full distance matrix.

    Notes
    -----
    **Exact pruning for one neighbour.** With ``n_neighbors=1``, `predict`,
    `predict_proba` and `kneighbors` do not compute the full distance matrix.
    For each query, templates are visited in increasing order of LB_Kim (the
    cost of the first and last frame pairs, which every warping path
    contains), stopping once it exceeds the best cost so far; a template
    whose LB_Keogh [2]_ exceeds the best is skipped; otherwise its DTW
    recursion drops the cells whose cost plus the LB_Keogh of the rows still
    to come exceeds the best, and is abandoned when none is left. Kept cells
    hold exactly the values of the full recursion, so the neighbour and its
    distance are those of the full matrix.

    **Templates.** Medoids and barycentres use this estimator's `window`
    and `multivariate`. tslearn's DBA aligns each trial on its own frames
    (it pads the collection with NaN and drops the padding per trial), so
    trials of any lengths average into a barycentre of the length of its
    start. With ``"independent"`` each channel is averaged on its own (the
    cost is a sum over channels, so this is the barycentre under that
    distance). tslearn takes one Sakoe-Chiba radius for all pairs, so a
    fractional `window` with ``"dba"`` needs trials of one length within
    each class. A barycentre scoring worse than its start under sksew's DTW
    is replaced by the start. tslearn is imported at the first fit with
    ``"dba"``; its numba functions compile then (seconds, once per process).

    **Ties.** Among templates at equal distance, the one fitted first (lowest
    index in `templates_`) is nearer, for any `n_neighbors`. Among classes
    with equal votes, the first in `classes_` wins.

    A query in the 2-D form ``(n_trials, n_frames)`` must have the training
    number of frames when the training trials were also 2-D (scikit-learn's
    feature check); give trials of other lengths as a list.

    References
    ----------
    .. [1] H. Sakoe and S. Chiba, "Dynamic programming algorithm optimization
       for spoken word recognition", IEEE Trans. ASSP, 26(1), 43-49, 1978.
    .. [2] T. Rakthanmanon et al., "Searching and mining trillions of time
       series subsequences under dynamic time warping", KDD 2012.
    .. [3] F. Petitjean, A. Ketterlin and P. Gancarski, "A global averaging
       method for dynamic time warping, with applications to clustering",
       Pattern Recognition, 44(3), 678-693, 2011.

    Examples
    --------
    >>> from sksew.neighbors import DTWNearestTemplate
    >>> X = [[0, 1, 2, 3], [3, 2, 1, 0], [0, 0, 1, 3]]
    >>> clf = DTWNearestTemplate(window=1).fit(X, ["up", "down", "up"])
    >>> clf.predict([[0, 1, 1, 3]])
    array(['up'], dtype='<U4')
    >>> dist, idx = clf.kneighbors([[0, 1, 1, 3]], n_neighbors=2)
    >>> dist, idx
    (array([[0., 1.]]), array([[2, 0]]))

    One template per class: the medoid is a training trial, the barycentre
    an average of the class's trials along their warping paths.

    >>> X = [[0, 1, 2, 3], [3, 2, 1, 0], [0, 0, 1, 3], [0, 1, 3, 3]]
    >>> y = ["up", "down", "up", "up"]
    >>> medoid = DTWNearestTemplate(templates="medoid").fit(X, y)
    >>> medoid.template_indices_, medoid.template_labels_
    (array([1, 2]), array([0, 1]))
    >>> dba = DTWNearestTemplate(templates="dba").fit(X, y)
    >>> len(dba.templates_), dba.predict([[0, 1, 1, 3], [3, 3, 1, 0]])
    (2, array(['up', 'down'], dtype='<U4'))
    """

    _parameter_constraints: dict = {
        "n_neighbors": [Interval(Integral, 1, None, closed="left")],
        "weights": [StrOptions({"uniform", "distance"})],
        "window": [
            Interval(Integral, 0, None, closed="left"),
            Interval(RealNotInt, 0, 1, closed="right"),
            None,
        ],
        "multivariate": [StrOptions({"dependent", "independent"})],
        "templates": [StrOptions({"all", "medoid", "dba"})],
        "n_templates": [IntervalNotBool(Integral, 1, None, closed="left")],
        "dba_max_iter": [IntervalNotBool(Integral, 1, None, closed="left")],
        "dba_tol": [Interval(Real, 0, None, closed="left")],
        "n_init": [IntervalNotBool(Integral, 1, None, closed="left")],
        "random_state": ["random_state"],
        "n_jobs": [Integral, None],
    }

    def __init__(
        self,
        n_neighbors=1,
        *,
        weights="uniform",
        window=None,
        multivariate="dependent",
        templates="all",
        n_templates=1,
        dba_max_iter=30,
        dba_tol=1e-5,
        n_init=1,
        random_state=None,
        n_jobs=None,
    ):
        self.n_neighbors = n_neighbors
        self.weights = weights
        self.window = window
        self.multivariate = multivariate
        self.templates = templates
        self.n_templates = n_templates
        self.dba_max_iter = dba_max_iter
        self.dba_tol = dba_tol
        self.n_init = n_init
        self.random_state = random_state
        self.n_jobs = n_jobs

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y):
        """Store the training trials as templates.

        Parameters
        ----------
        X : trial collection
            List of ``(n_frames_i, n_channels)`` arrays (lengths may differ),
            NaN-padded ``(n_trials, n_frames, n_channels)`` array, or
            ``(n_trials, n_frames)`` array of univariate trials.
        y : array-like of shape (n_trials,)
            Class label of each trial.

        Returns
        -------
        self : object
            Fitted estimator.
        """
        if y is None:
            raise ValueError(
                f"{type(self).__name__} requires y to be passed, but the target y "
                "is None."
            )
        trials, y, *trials_packed = check_trials(
            self, X, y, reset=True, return_packed=True
        )
        check_class_targets(y)
        _window_args(self.window, int(np.diff(trials_packed[1]).max()))
        self.classes_, labels = np.unique(y, return_inverse=True)
        if self.templates == "all":
            self.templates_ = trials
            self.template_labels_ = labels
            self.template_indices_ = np.arange(len(trials), dtype=np.int64)
            self._search_cache = _search_templates(trials, trials_packed)
            return self
        templates, template_labels, indices = class_templates(
            trials,
            labels,
            len(self.classes_),
            kind=self.templates,
            n_templates=self.n_templates,
            window=self.window,
            multivariate=self.multivariate,
            dba_max_iter=self.dba_max_iter,
            dba_tol=self.dba_tol,
            n_init=self.n_init,
            rng=check_random_state(self.random_state),
            n_jobs=self.n_jobs,
        )
        self.templates_ = templates
        self.template_labels_ = template_labels
        if indices is not None:
            self.template_indices_ = indices
        elif hasattr(self, "template_indices_"):
            del self.template_indices_  # from an earlier fit with other templates
        self._search_cache = _search_templates(templates)
        return self

    def _check_fitted(self):
        """:func:`~sklearn.utils.validation.check_is_fitted`, when not fitted.

        A fitted estimator has `templates_`; scikit-learn's check reads the
        estimator's tags first, which took 60 us of a call's serial time.
        """
        if not hasattr(self, "templates_"):
            check_is_fitted(self)

    def _packed_templates(self):
        """The templates packed at fit (:func:`_search_templates`).

        Packed again when `templates_` is no longer the list fit packed (an
        estimator fitted before this cache existed, or templates set by
        hand).
        """
        cache = getattr(self, "_search_cache", None)
        if not _packs(cache, self.templates_):
            cache = _search_templates(self.templates_)
        return cache

    def _check_queries(self, X):
        """Validated queries, the band, the packed templates, packed queries."""
        queries, *qpacked = check_trials(self, X, reset=False, return_packed=True)
        packed = self._packed_templates()
        max_len = max(int(np.diff(qpacked[1]).max()), packed[4])
        return queries, _window_args(self.window, max_len), packed, qpacked

    def _search(self, queries, window_args, n_neighbors, exclude_self, packed, qpacked):
        """Distances and indices of the nearest templates of each query."""
        radius, frac = window_args
        independent = self.multivariate == "independent"
        n_templates = len(self.templates_)
        limit = n_templates - 1 if exclude_self else n_templates
        if n_neighbors > limit:
            raise ValueError(
                f"Expected n_neighbors <= n_templates{' - 1' if exclude_self else ''}"
                f" = {limit}, but n_neighbors = {n_neighbors} (the estimator was "
                f"fitted with {n_templates} templates)."
            )
        n_queries = len(queries)
        exclude = (
            np.arange(n_queries, dtype=np.int64)
            if exclude_self
            else np.full(n_queries, -1, dtype=np.int64)
        )
        if n_neighbors == 1:
            dist, idx = _nearest_template(
                queries,
                self.templates_,
                radius,
                frac,
                independent,
                exclude,
                self.n_jobs,
                packed,
                qpacked,
            )
            return dist[:, np.newaxis], idx[:, np.newaxis]

        dist = _cdist_distances(
            queries,
            self.templates_,
            radius,
            frac,
            independent,
            self.n_jobs,
            packed=(qpacked, packed[1:3]),
        )
        if exclude_self:
            dist[np.arange(n_queries), np.arange(n_queries)] = np.inf
        # Stable sort of the distances: ties go to the lower template index,
        # as in the pruned search.
        idx = np.argsort(dist, axis=1, kind="stable")[:, :n_neighbors]
        return np.take_along_axis(dist, idx, axis=1), idx

    def kneighbors(self, X=None, n_neighbors=None, return_distance=True):
        """Find the nearest templates of each trial.

        Parameters
        ----------
        X : trial collection, default=None
            Query trials, in any form accepted by :meth:`fit`. ``None`` takes
            the templates themselves as queries, each excluding itself.
        n_neighbors : int, default=None
            Number of neighbours; ``None`` uses the `n_neighbors` parameter.
        return_distance : bool, default=True
            Whether to return the distances too.

        Returns
        -------
        neigh_dist : ndarray of shape (n_queries, n_neighbors)
            DTW distances to the neighbours, nearest first; only when
            `return_distance` is true.
        neigh_ind : ndarray of shape (n_queries, n_neighbors)
            Indices of the neighbours in `templates_`; ties go to the lower
            index.
        """
        self._check_fitted()
        if n_neighbors is None:
            n_neighbors = self.n_neighbors
        if (
            isinstance(n_neighbors, bool | np.bool_)
            or not isinstance(n_neighbors, Integral)
            or n_neighbors < 1
        ):
            raise ValueError(
                f"n_neighbors must be a positive int; got {n_neighbors!r}."
            )
        if X is None:
            queries = self.templates_
            packed = self._packed_templates()
            qpacked = packed[1:3]
            window_args = _window_args(self.window, packed[4])
        else:
            queries, window_args, packed, qpacked = self._check_queries(X)
        dist, idx = self._search(
            queries, window_args, int(n_neighbors), X is None, packed, qpacked
        )
        return (dist, idx) if return_distance else idx

    def predict_proba(self, X):
        """Class probabilities from the votes of the nearest templates.

        Parameters
        ----------
        X : trial collection
            Query trials, in any form accepted by :meth:`fit`.

        Returns
        -------
        proba : ndarray of shape (n_queries, n_classes)
            Weighted share of the neighbours' votes of each class, columns in
            the order of `classes_`; one-hot when ``n_neighbors=1``.
        """
        self._check_fitted()
        queries, window_args, packed, qpacked = self._check_queries(X)
        dist, idx = self._search(
            queries, window_args, self.n_neighbors, False, packed, qpacked
        )
        return self._proba(dist, idx)

    def _proba(self, dist, idx):
        labels = self.template_labels_[idx]
        if self.weights == "uniform" or self.n_neighbors == 1:
            w = np.ones_like(dist)
        else:
            zero = dist == 0
            with np.errstate(divide="ignore"):
                w = 1.0 / dist
            has_zero = zero.any(axis=1)
            w[has_zero] = zero[has_zero].astype(float)
        proba = np.zeros((len(idx), len(self.classes_)))
        rows = np.repeat(np.arange(len(idx)), idx.shape[1])
        np.add.at(proba, (rows, labels.ravel()), w.ravel())
        proba /= proba.sum(axis=1, keepdims=True)
        return proba

    def predict(self, X):
        """Predict the class of each trial.

        Parameters
        ----------
        X : trial collection
            Query trials, in any form accepted by :meth:`fit`, with
            `n_channels_in_` channels; lengths may differ from the templates'.

        Returns
        -------
        y_pred : ndarray of shape (n_queries,)
            Label of the nearest template (``n_neighbors=1``), or the class
            with the largest weighted vote among the nearest templates.
        """
        self._check_fitted()
        queries, window_args, packed, qpacked = self._check_queries(X)
        dist, idx = self._search(
            queries, window_args, self.n_neighbors, False, packed, qpacked
        )
        if self.n_neighbors == 1:
            return self.classes_[self.template_labels_[idx[:, 0]]]
        return self.classes_[self._proba(dist, idx).argmax(axis=1)]
