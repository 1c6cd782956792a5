"""What every figure function shares: matplotlib on demand, axes, class colours.

matplotlib is an optional extra (``pip install "sksew[plot]"``), imported only
when a figure is drawn, so ``import sksew.plotting`` works without it.
"""

from dataclasses import dataclass

import numpy as np


def pyplot():
    """Return ``matplotlib.pyplot``, or raise an error naming the extra."""
    try:
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise ImportError(
            "sksew.plotting needs matplotlib, which is the optional extra 'plot': "
            'pip install "sksew[plot]".'
        ) from exc
    return plt


def axes_grid(ax, n, *, name, figsize, across=False, **subplot_kw):
    """The ``n`` Axes to draw on and their Figure.

    ``ax=None`` makes a new figure of ``n`` panels, stacked or side by side
    (``across=True``); otherwise ``ax`` must be one Axes (``n == 1``) or a
    sequence of ``n`` Axes of one figure.
    """
    plt = pyplot()
    if ax is None:
        shape = (1, n) if across else (n, 1)
        fig, axes = plt.subplots(
            *shape, figsize=figsize, squeeze=False, layout="constrained", **subplot_kw
        )
        return fig, list(axes.ravel())
    from matplotlib.axes import Axes

    axes = [ax] if isinstance(ax, Axes) else list(np.ravel(np.asarray(ax, object)))
    if len(axes) != n or not all(isinstance(a, Axes) for a in axes):
        kinds = sorted({type(a).__name__ for a in axes})
        raise ValueError(
            f"ax must be None or {n} matplotlib Axes ({name}); got {len(axes)} "
            f"object(s) of type {', '.join(kinds) or 'none'}."
        )
    figures = {id(a.figure) for a in axes}
    if len(figures) != 1:
        raise ValueError("ax must hold Axes of one Figure; got Axes of several.")
    return axes[0].figure, axes


def as_trials(X, name="X"):
    """Trials as a list of 2-D float arrays (NaN allowed), through check_trials."""
    from sksew.utils._trials import check_trials

    return check_trials(None, X, reset=False, allow_nan=True)


def rate(fs, X=None):
    """The frame rate in Hz: ``fs`` if given, else the one ``X`` carries."""
    carried = getattr(X, "fs", None)
    if fs is not None and carried is not None and float(fs) != float(carried):
        raise ValueError(
            f"fs={fs!r} Hz disagrees with the rate the trials carry, {carried!r} "
            "Hz; give one of them."
        )
    chosen = fs if fs is not None else carried
    if chosen is None:
        return None
    chosen = float(chosen)
    if not chosen > 0:
        raise ValueError(f"fs must be a positive frame rate in Hz; got {fs!r}.")
    return chosen


def time_axis(n_frames, fs, frames=None):
    """Frame times (s) when the rate is known, else frame indices, and a label.

    ``frames``: the frames' numbers in their recording (a ``Trials``' own),
    to place them in it; by default they count from 0.
    """
    if frames is None:
        frames = np.arange(n_frames, dtype=float)
    else:
        frames = np.asarray(frames, dtype=float)
    if fs is None:
        return frames, "frame"
    return frames / fs, "time (s)"


def check_indices(indices, n, what):
    """Validated positions into ``n`` items (all of them for ``None``)."""
    if indices is None:
        return list(range(n))
    indices = [int(i) for i in np.atleast_1d(indices)]
    bad = [i for i in indices if not -n <= i < n]
    if bad or not indices:
        raise ValueError(
            f"{what} must be positions in [0, {n}) (at least one); got {indices}."
        )
    return [i % n for i in indices]


def runs(labels):
    """Start, stop (exclusive) and value of each run of equal labels."""
    labels = np.asarray(labels)
    if labels.size == 0:
        return np.zeros(0, int), np.zeros(0, int), labels
    change = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    starts = np.concatenate([[0], change])
    stops = np.concatenate([change, [labels.size]])
    return starts, stops, labels[starts]


@dataclass(frozen=True)
class ClassColours:
    """Colour of each predicted (and true) class, and a legend name for each.

    ``pred[c]`` is the RGBA colour of predicted class ``c``; ``true[t]`` that
    of true class ``t``; ``match[c]`` is the true class predicted class ``c``
    was matched to, when true labels were given.
    """

    pred: dict
    true: dict
    match: dict

    def order(self, classes):
        """``classes`` sorted as their colours are: matched ones by true class."""
        rank = {t: k for k, t in enumerate(self.true)}
        seen = {c: k for k, c in enumerate(self.pred)}
        return sorted(
            classes,
            key=lambda c: (rank.get(self.match.get(c), len(rank)), seen.get(c, 0)),
        )

    def name(self, c):
        """Legend text of predicted class ``c``."""
        if c in self.match:
            return f"class {c} (true {self.match[c]})"
        return f"class {c}"


def palette(k):
    """The ``k``-th colour of the class palette (tab10, then tab20's light ones)."""
    from matplotlib import colormaps

    if k < 10:
        return colormaps["tab10"](k)
    return colormaps["tab20"](2 * ((k - 10) % 10) + 1)


def _in_order_of_appearance(labels):
    """The distinct values of a label collection, as they first appear."""
    values = np.concatenate([np.ravel(lab) for lab in labels])
    distinct, first = np.unique(values, return_index=True)
    return distinct, distinct[np.argsort(first, kind="stable")]


def class_colours(labels_pred, labels_true=None):
    """Colours of the predicted classes, matched to the true ones when given.

    Classes take the palette's colours in the order they first appear. Given
    true labels, each true class gets a colour of its own; predicted classes
    are matched one to one to true classes by the Hungarian matching of
    :func:`sksew.metrics.frame_accuracy_score` (the same contingency table of
    all trials' frames), a matched class takes its true class's colour, and
    the others take the next unused colours.
    """
    sorted_pred, pred_classes = _in_order_of_appearance(labels_pred)
    if labels_true is None:
        pred = {c.item(): palette(k) for k, c in enumerate(pred_classes)}
        return ClassColours(pred=pred, true={}, match={})

    from scipy.optimize import linear_sum_assignment

    from sksew.metrics._segmentation import _check_label_pair, _contingency

    true, found = _check_label_pair(list(labels_true), list(labels_pred))
    # _contingency numbers the classes in sorted order.
    sorted_true, true_classes = _in_order_of_appearance(true)
    table = _contingency(true, found)
    rows, cols = linear_sum_assignment(table, maximize=True)
    match = {
        sorted_pred[c].item(): sorted_true[r].item()
        for r, c in zip(rows, cols, strict=True)
    }
    true_colour = {t.item(): palette(k) for k, t in enumerate(true_classes)}
    pred = {}
    spare = len(true_classes)
    for c in pred_classes.tolist():
        if c in match:
            pred[c] = true_colour[match[c]]
        else:
            pred[c] = palette(spare)
            spare += 1
    return ClassColours(pred=pred, true=true_colour, match=match)


def check_labels(labels, trials, name):
    """Per-frame labels, one 1-D array per trial, each as long as its trial."""
    if hasattr(labels, "labels_"):
        labels = labels.labels_
    if isinstance(labels, np.ndarray) and labels.ndim == 1:
        labels = [labels]
    labels = [np.asarray(lab) for lab in labels]
    if len(labels) != len(trials):
        raise ValueError(
            f"{name} must hold one array per trial; got {len(labels)} for "
            f"{len(trials)} trials."
        )
    for i, (lab, trial) in enumerate(zip(labels, trials, strict=True)):
        if lab.ndim != 1 or lab.shape[0] != trial.shape[0]:
            raise ValueError(
                f"Trial {i} of {name} must hold one label per frame, shape "
                f"({trial.shape[0]},); got shape {lab.shape}."
            )
    return labels
