"""Scores of a segmentation against reference labels or change points.

Segmentations come as *label collections*: one 1-D array of per-frame class
labels per trial (a list of arrays, a 2-D array of equal-length trials, or one
1-D array for a single trial), the form of ``GPHSMMSegmenter.labels_``. Every
score pools the frames (or boundaries) of all trials; class labels are global
across trials, so the same predicted class must mean the same motion in every
trial.
"""

from numbers import Integral, Real

import numpy as np
from scipy.optimize import linear_sum_assignment

from sksew.utils._sklearn_compat import (
    IntervalNotBool,
    Options,
    StrOptions,
    validate_params,
)

__all__ = [
    "adjusted_rand_score",
    "boundaries_from_labels",
    "boundary_precision_recall_f1",
    "covering_score",
    "frame_accuracy_score",
    "normalized_hamming_distance",
]


# Constraints of a label collection pair, shared by the frame-wise scores.
_LABEL_PAIR = {"labels_true": ["array-like"], "labels_pred": ["array-like"]}


def _as_label_list(labels, name):
    """Return ``labels`` as a list of 1-D arrays, one per trial."""
    if isinstance(labels, np.ndarray):
        if labels.ndim == 1:
            return [labels]
        if labels.ndim == 2:
            return list(labels)
        raise ValueError(
            f"{name} must be a 1-D array (one trial), a 2-D array (n_trials, "
            f"n_frames) or a list of 1-D arrays; got an array with {labels.ndim} "
            "dimensions."
        )
    if not isinstance(labels, list | tuple):
        raise TypeError(
            f"{name} must be a list of 1-D arrays of per-frame labels or an array; "
            f"got {type(labels).__name__}."
        )
    if len(labels) == 0:
        raise ValueError(f"{name} must hold at least one trial; got an empty list.")
    if all(np.ndim(item) == 0 for item in labels):
        # A flat list of labels is one trial.
        return [np.asarray(labels)]
    trials = []
    for i, item in enumerate(labels):
        arr = np.asarray(item)
        if arr.ndim != 1:
            raise ValueError(
                f"Trial {i} of {name} must be a 1-D array of per-frame labels; got "
                f"shape {arr.shape}."
            )
        trials.append(arr)
    return trials


def _check_label_pair(labels_true, labels_pred):
    """Validate two label collections frame by frame; return them as lists."""
    true = _as_label_list(labels_true, "labels_true")
    pred = _as_label_list(labels_pred, "labels_pred")
    if len(true) != len(pred):
        raise ValueError(
            "labels_true and labels_pred must hold the same number of trials; got "
            f"{len(true)} and {len(pred)}."
        )
    for i, (t, p) in enumerate(zip(true, pred, strict=True)):
        if t.shape[0] != p.shape[0]:
            raise ValueError(
                f"Trial {i} has {t.shape[0]} true labels but {p.shape[0]} predicted "
                "labels; both must have one label per frame."
            )
    if sum(t.shape[0] for t in true) == 0:
        raise ValueError("labels_true and labels_pred hold no frames.")
    return true, pred


def _contingency(true, pred):
    """Counts of frames per (true class, predicted class), pooled over trials."""
    _, t_idx = np.unique(np.concatenate(true), return_inverse=True)
    _, p_idx = np.unique(np.concatenate(pred), return_inverse=True)
    t_idx = t_idx.reshape(-1)
    p_idx = p_idx.reshape(-1)
    table = np.zeros((t_idx.max() + 1, p_idx.max() + 1), dtype=np.int64)
    np.add.at(table, (t_idx, p_idx), 1)
    return table


@validate_params(_LABEL_PAIR, prefer_skip_nested_validation=True)
def normalized_hamming_distance(labels_true, labels_pred):
    """Fraction of frames whose class is wrong after the best class matching.

    A segmenter's class numbers are arbitrary, so each predicted class is first
    matched to at most one true class, one to one, so that as many frames as
    possible agree (the Hungarian algorithm on the contingency table of all
    trials' frames). The distance is the fraction of frames whose matched
    predicted class differs from the true class. Frames of predicted classes
    left unmatched (when there are more predicted than true classes) and of
    true classes left unmatched (fewer predicted classes) count as errors.

    Parameters
    ----------
    labels_true : list of array-like of shape (n_frames_i,) or ndarray
        True class of every frame, one 1-D array per trial (a 2-D array
        ``(n_trials, n_frames)`` or a single 1-D array are accepted too).
    labels_pred : list of array-like of shape (n_frames_i,) or ndarray
        Predicted class of every frame, in the same layout as `labels_true`.

    Returns
    -------
    distance : float
        Normalized Hamming distance in [0, 1]; 0 is a perfect segmentation up
        to the naming of classes. Lower is better.

    See Also
    --------
    frame_accuracy_score : One minus this distance.
    adjusted_rand_score : Chance-corrected agreement, without matching.

    Notes
    -----
    With :math:`n_{tp}` the contingency table of true class :math:`t` against
    predicted class :math:`p` over all :math:`N` frames and :math:`\\sigma` a
    one-to-one partial map from predicted to true classes,

    .. math:: \\mathrm{NHD} = 1 - \\frac{1}{N} \\max_\\sigma \\sum_p
              n_{\\sigma(p)\\,p}.

    This is the score of the GP-HSMM papers [1]_ and of HDP-HSMM work on
    unsupervised motion segmentation.

    References
    ----------
    .. [1] T. Nakamura, T. Nagai, D. Mochihashi, I. Kobayashi, H. Asoh and
       M. Kaneko, "Segmenting continuous motions with hidden semi-Markov
       models and Gaussian processes", Frontiers in Neurorobotics 11:67, 2017.

    Examples
    --------
    >>> from sksew.metrics import normalized_hamming_distance
    >>> normalized_hamming_distance([[0, 0, 1, 1], [1, 1]], [[5, 5, 3, 3], [3, 5]])
    0.16666666666666663
    """
    true, pred = _check_label_pair(labels_true, labels_pred)
    table = _contingency(true, pred)
    rows, cols = linear_sum_assignment(table, maximize=True)
    return float(1.0 - table[rows, cols].sum() / table.sum())


@validate_params(_LABEL_PAIR, prefer_skip_nested_validation=True)
def frame_accuracy_score(labels_true, labels_pred):
    """Fraction of frames whose class is right after the best class matching.

    This is ``1 - normalized_hamming_distance(labels_true, labels_pred)``:
    predicted classes are matched one to one to true classes so that most
    frames agree (Hungarian algorithm over all trials' frames), and the
    fraction of agreeing frames is returned.

    Parameters
    ----------
    labels_true : list of array-like of shape (n_frames_i,) or ndarray
        True class of every frame, one 1-D array per trial (a 2-D array
        ``(n_trials, n_frames)`` or a single 1-D array are accepted too).
    labels_pred : list of array-like of shape (n_frames_i,) or ndarray
        Predicted class of every frame, in the same layout as `labels_true`.

    Returns
    -------
    accuracy : float
        Frame accuracy in [0, 1]. Higher is better.

    See Also
    --------
    normalized_hamming_distance : One minus this score.

    Examples
    --------
    >>> from sksew.metrics import frame_accuracy_score
    >>> frame_accuracy_score([0, 0, 1, 1, 2], [1, 1, 0, 0, 0])
    0.8
    """
    return 1.0 - normalized_hamming_distance(labels_true, labels_pred)


@validate_params(_LABEL_PAIR, prefer_skip_nested_validation=True)
def adjusted_rand_score(labels_true, labels_pred):
    """Adjusted Rand index of two segmentations over all trials' frames.

    The frames of all trials are pooled and scored with
    :func:`sklearn.metrics.adjusted_rand_score`: the chance-corrected fraction
    of frame pairs that both segmentations put in the same class or both in
    different classes. Class names need not match.

    Parameters
    ----------
    labels_true : list of array-like of shape (n_frames_i,) or ndarray
        True class of every frame, one 1-D array per trial (a 2-D array
        ``(n_trials, n_frames)`` or a single 1-D array are accepted too).
    labels_pred : list of array-like of shape (n_frames_i,) or ndarray
        Predicted class of every frame, in the same layout as `labels_true`.

    Returns
    -------
    ari : float
        Adjusted Rand index, 1 for identical partitions, about 0 for random
        ones, negative for worse than chance. Higher is better.

    See Also
    --------
    sklearn.metrics.adjusted_rand_score : The score on one flat array.
    normalized_hamming_distance : Error rate after matching classes.

    Examples
    --------
    >>> from sksew.metrics import adjusted_rand_score
    >>> adjusted_rand_score([[0, 0, 1], [1, 1]], [[2, 2, 0], [0, 0]])
    1.0
    """
    from sklearn.metrics import adjusted_rand_score as _ari

    true, pred = _check_label_pair(labels_true, labels_pred)
    return float(_ari(np.concatenate(true), np.concatenate(pred)))


@validate_params({"labels": ["array-like"]}, prefer_skip_nested_validation=True)
def boundaries_from_labels(labels):
    """Find the frames where a new segment starts, from per-frame labels.

    Parameters
    ----------
    labels : list of array-like of shape (n_frames_i,) or ndarray
        Class of every frame, one 1-D array per trial (a 2-D array
        ``(n_trials, n_frames)`` or a single 1-D array are accepted too).

    Returns
    -------
    boundaries : list of ndarray of shape (n_boundaries_i,)
        For each trial, the sorted int64 frame indices ``t`` (``0 < t <
        n_frames_i``) where ``labels[t] != labels[t - 1]``: the change points
        in the convention of TSSB and TCPDBench. The first frame of a trial is
        not a boundary.

    See Also
    --------
    covering_score : Scores change points such as these.
    boundary_precision_recall_f1 : Boundary detection rates with a tolerance.

    Examples
    --------
    >>> from sksew.metrics import boundaries_from_labels
    >>> boundaries_from_labels([[0, 0, 1, 1, 0], [2, 2]])
    [array([2, 4]), array([], dtype=int64)]
    """
    trials = _as_label_list(labels, "labels")
    return [(np.flatnonzero(t[1:] != t[:-1]) + 1).astype(np.int64) for t in trials]


def _count_matches(true_b, pred_b, tolerance):
    """Size of a maximum one-to-one matching with ``|t - p| <= tolerance``.

    Both inputs are sorted. On a line, matching each true boundary in turn to
    the earliest unmatched prediction within reach is a maximum matching
    (the usual exchange argument for interval bipartite graphs).
    """
    matches = 0
    j = 0
    n_pred = pred_b.shape[0]
    for t in true_b:
        while j < n_pred and pred_b[j] < t - tolerance:
            j += 1
        if j < n_pred and pred_b[j] <= t + tolerance:
            matches += 1
            j += 1
    return matches


def _safe_divide(num, den, zero_division, what):
    if den > 0:
        return num / den
    if zero_division == "warn":
        import warnings

        warnings.warn(
            f"Boundary {what} is ill-defined and set to 0.0: there are no "
            f"{'predicted' if what == 'precision' else 'true'} boundaries in any "
            "trial. Use `zero_division` to choose the value.",
            UserWarning,
            stacklevel=3,
        )
        return 0.0
    return float(zero_division)


@validate_params(
    {
        **_LABEL_PAIR,
        "tolerance": [IntervalNotBool(Integral, 0, None, closed="left")],
        "zero_division": [StrOptions({"warn"}), Options(Real, {0.0, 1.0})],
    },
    prefer_skip_nested_validation=True,
)
def boundary_precision_recall_f1(
    labels_true, labels_pred, *, tolerance=5, zero_division="warn"
):
    """Precision, recall and F1 of segment boundaries within a tolerance.

    Boundaries are the frames where the label changes (see
    :func:`boundaries_from_labels`); class names do not matter. In each trial,
    true and predicted boundaries are paired one to one, a pair being allowed
    when the two are at most `tolerance` frames apart, and the largest possible
    number of pairs is taken as true positives. Counts are pooled over trials
    (boundaries are never paired across trials). Precision is true positives
    over predicted boundaries, recall true positives over true boundaries.

    Parameters
    ----------
    labels_true : list of array-like of shape (n_frames_i,) or ndarray
        True class of every frame, one 1-D array per trial (a 2-D array
        ``(n_trials, n_frames)`` or a single 1-D array are accepted too).
    labels_pred : list of array-like of shape (n_frames_i,) or ndarray
        Predicted class of every frame, in the same layout as `labels_true`.
    tolerance : int, default=5
        Largest distance in frames between a true and a predicted boundary that
        still counts as a hit (TCPDBench's default margin is 5). At 120 Hz,
        0.25 s is 30 frames.
    zero_division : {"warn", 0.0, 1.0}, default="warn"
        Value of precision (recall) when no boundary is predicted (true) in any
        trial; ``"warn"`` gives 0.0 and a warning, as in scikit-learn. F1 is 0
        when precision and recall are both 0.

    Returns
    -------
    precision : float
        Fraction of predicted boundaries matched to a true one.
    recall : float
        Fraction of true boundaries matched to a predicted one.
    f1 : float
        Harmonic mean of `precision` and `recall`.

    See Also
    --------
    boundaries_from_labels : The boundaries scored here.
    covering_score : Segment-overlap score of change points.

    Notes
    -----
    TCPDBench's ``f_measure`` [1]_ also counts the series start as a boundary
    of both segmentations and matches greedily; here only interior boundaries
    count, and the matching is a maximum one.

    References
    ----------
    .. [1] G. J. J. van den Burg and C. K. I. Williams, "An evaluation of
       change point detection algorithms", arXiv:2003.06222, 2020.

    Examples
    --------
    >>> from sksew.metrics import boundary_precision_recall_f1
    >>> true = [0] * 10 + [1] * 10 + [0] * 10      # boundaries at 10 and 20
    >>> pred = [0] * 12 + [1] * 3 + [2] * 15       # boundaries at 12 and 15
    >>> boundary_precision_recall_f1(true, pred, tolerance=2)
    (0.5, 0.5, 0.5)
    """
    true, pred = _check_label_pair(labels_true, labels_pred)
    n_true = n_pred = hits = 0
    for tb, pb in zip(
        boundaries_from_labels(true), boundaries_from_labels(pred), strict=True
    ):
        n_true += tb.shape[0]
        n_pred += pb.shape[0]
        hits += _count_matches(tb, pb, int(tolerance))
    precision = _safe_divide(hits, n_pred, zero_division, "precision")
    recall = _safe_divide(hits, n_true, zero_division, "recall")
    if precision + recall == 0:
        f1 = 0.0
    else:
        f1 = 2 * precision * recall / (precision + recall)
    return float(precision), float(recall), float(f1)


def _segment_edges(boundaries, n_frames, name, trial):
    """Start/stop of each segment from change points, as TCPDBench reads them."""
    b = np.asarray(boundaries)
    if b.ndim != 1:
        raise ValueError(
            f"{name} of trial {trial} must be a 1-D array of frame indices; got "
            f"shape {b.shape}."
        )
    if b.size and not np.issubdtype(b.dtype, np.integer):
        if not np.all(np.equal(np.mod(b, 1), 0)):
            raise ValueError(
                f"{name} of trial {trial} must hold integer frame indices; got "
                f"{float(b[np.mod(b, 1) != 0][0])!r}."
            )
    b = b.astype(np.int64)
    if b.size and (b.min() < 0 or b.max() > n_frames):
        bad = b[(b < 0) | (b > n_frames)][0]
        raise ValueError(
            f"{name} of trial {trial} must lie in [0, n_frames={n_frames}]; got {bad}."
        )
    inner = np.unique(b[(b > 0) & (b < n_frames)])
    return np.concatenate(([0], inner, [n_frames]))


@validate_params(
    {
        "true_boundaries": ["array-like"],
        "pred_boundaries": ["array-like"],
        "n_frames": [IntervalNotBool(Integral, 1, None, closed="left"), "array-like"],
    },
    prefer_skip_nested_validation=True,
)
def covering_score(true_boundaries, pred_boundaries, n_frames):
    """Segmentation Covering of true segments by predicted segments.

    Each true segment is scored by its best Jaccard index (intersection over
    union of frame sets) with any predicted segment; the Covering is the
    average of these, weighted by the true segments' lengths [1]_. This is the
    score of TCPDBench [2]_ and of the Time Series Segmentation Benchmark
    (TSSB), so values sit beside their published figures. Several trials are
    pooled: the sum over all trials' true segments is divided by the total
    number of frames.

    Parameters
    ----------
    true_boundaries : array-like of shape (n_cps,) or list of such
        True change points: frame indices where a new segment starts. A list of
        1-D arrays gives one array per trial. Indices 0 and `n_frames` and
        duplicates are ignored, as in TCPDBench.
    pred_boundaries : array-like of shape (n_cps_pred,) or list of such
        Predicted change points, in the same layout as `true_boundaries`.
    n_frames : int or sequence of int
        Number of frames of the series, or of each trial.

    Returns
    -------
    covering : float
        Covering in [0, 1]; 1 when the two segmentations are identical. Higher
        is better.

    See Also
    --------
    boundaries_from_labels : Change points from per-frame labels.
    boundary_precision_recall_f1 : Boundary hits within a tolerance.

    Notes
    -----
    With true segments :math:`A`, predicted segments :math:`A'` and :math:`T`
    frames,

    .. math:: C(A', A) = \\frac{1}{T} \\sum_{R \\in A} |R| \\max_{R' \\in A'}
              \\frac{|R \\cap R'|}{|R \\cup R'|}.

    The score is not symmetric: predicting no change point at all still
    covers a long true segment well.

    References
    ----------
    .. [1] P. Arbelaez, M. Maire, C. Fowlkes and J. Malik, "Contour detection
       and hierarchical image segmentation", IEEE TPAMI 33(5), 2011, Eq. 8.
    .. [2] G. J. J. van den Burg and C. K. I. Williams, "An evaluation of
       change point detection algorithms", arXiv:2003.06222, 2020.

    Examples
    --------
    >>> from sksew.metrics import covering_score
    >>> round(covering_score([50], [40], 100), 4)  # (50 * 40/50 + 50 * 50/60) / 100
    0.8167
    >>> covering_score([50], [], 100)
    0.5
    """
    if isinstance(n_frames, Integral) and not isinstance(n_frames, bool):
        true_list, pred_list, lengths = [true_boundaries], [pred_boundaries], [n_frames]
    else:
        lengths = list(n_frames)
        true_list, pred_list = list(true_boundaries), list(pred_boundaries)
        if not (len(true_list) == len(pred_list) == len(lengths)):
            raise ValueError(
                "true_boundaries, pred_boundaries and n_frames must have one entry "
                f"per trial; got {len(true_list)}, {len(pred_list)} and "
                f"{len(lengths)}."
            )
    total = 0
    weighted = 0.0
    for i, (tb, pb, n) in enumerate(zip(true_list, pred_list, lengths, strict=True)):
        if not isinstance(n, Integral) or isinstance(n, bool) or n < 1:
            raise ValueError(
                f"n_frames of trial {i} must be a positive int; got {n!r}."
            )
        n = int(n)
        t_edges = _segment_edges(tb, n, "true_boundaries", i)
        p_edges = _segment_edges(pb, n, "pred_boundaries", i)
        t_start, t_stop = t_edges[:-1, None], t_edges[1:, None]
        p_start, p_stop = p_edges[None, :-1], p_edges[None, 1:]
        inter = np.clip(
            np.minimum(t_stop, p_stop) - np.maximum(t_start, p_start), 0, None
        )
        union = (t_stop - t_start) + (p_stop - p_start) - inter
        best = (inter / union).max(axis=1)
        weighted += float(((t_stop - t_start)[:, 0] * best).sum())
        total += n
    return weighted / total
