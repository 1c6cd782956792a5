"""Figures of a segmentation: ribbons, hand paths and motion primitives."""

import numpy as np

from sksew.plotting._common import (
    as_trials,
    axes_grid,
    check_indices,
    check_labels,
    class_colours,
    pyplot,
    rate,
    runs,
    time_axis,
)

__all__ = ["plot_hand_paths", "plot_motion_primitives", "plot_segmentation"]

# Height of a ribbon and the gap above it, as fractions of the data's span.
_RIBBON = 0.14
_GAP = 0.04
# Channels are drawn dark, told apart by the dash, so colour means class only.
_STYLES = ("-", "--", ":", "-.")


def _legend_handles(colours, used_pred, used_true):
    from matplotlib.patches import Patch

    handles = [
        Patch(facecolor=colours.pred[c], label=colours.name(c))
        for c in colours.order(used_pred)
    ]
    matched = set(colours.match.values())
    handles += [
        Patch(facecolor=colours.true[t], label=f"{t} (no class)")
        for t in sorted(used_true, key=str)
        if t not in matched
    ]
    return handles


def _ribbon(ax, t, labels, colour_of, y0, height, fs):
    """One ribbon of coloured bars, a bar per run of equal labels."""
    starts, stops, values = runs(labels)
    step = 1.0 / fs if fs is not None else 1.0
    # Each frame owns [t_i, t_i + step): bars touch and the last frame shows.
    xranges = [(t[a], (b - a) * step) for a, b in zip(starts, stops, strict=True)]
    return ax.broken_barh(
        xranges,
        (y0, height),
        facecolors=[colour_of[v.item()] for v in values],
        edgecolor="none",
    )


def plot_segmentation(
    X,
    labels,
    *,
    labels_true=None,
    trials=None,
    channels=None,
    channel_names=None,
    fs=None,
    ax=None,
):
    """Plot trajectories with the found classes as a ribbon beneath each one.

    One panel per trial, as in the sewing paper's Figs. 12 and 13: the chosen
    channels over time, and under them a ribbon coloured by the class of
    every frame. Given the true labels, a second ribbon shows them, and every
    found class takes the colour of the true class it is matched to, by the
    Hungarian matching of :func:`sksew.metrics.frame_accuracy_score`, so
    that equal colours mean agreement.

    Parameters
    ----------
    X : trial collection
        The trajectories, e.g. the planar hand positions a
        :class:`~sksew.segmentation.GPHSMMSegmenter` was fitted on; NaN
        frames (occlusions) leave gaps in the lines.
    labels : list of ndarray of shape (n_frames_i,) or fitted segmenter
        Class of every frame of every trial, e.g. ``segmenter.labels_`` or
        ``segmenter.predict(X)``; a fitted segmenter gives its `labels_`.
    labels_true : list of array-like of shape (n_frames_i,), default=None
        True class (motion) of every frame, e.g. from a simulator's ground
        truth; drawn as a second ribbon and used to match the colours.
    trials : int or list of int, default=None
        Positions of the trials to draw; ``None`` draws all. The matching
        uses every trial either way.
    channels : int or list of int, default=None
        Channels to draw; ``None`` draws all.
    channel_names : list of str, default=None
        Legend name of each channel of `X`; ``None`` names them by number.
    fs : float, default=None
        Frame rate in Hz, for a time axis in seconds; ``None`` uses the rate
        `X` carries, if any, and otherwise frame numbers.
    ax : matplotlib Axes or sequence of Axes, default=None
        One Axes per drawn trial; ``None`` makes a new figure.

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure drawn on.

    Notes
    -----
    Trials that carry their frame numbers (a :class:`~sksew.io.Trials` from
    :func:`~sksew.io.to_trials`, through the pipeline's transformers) are
    drawn where they lie in their recording: frame number over `fs`, which
    is Motive's time column, each panel over its own trial's span. A take cut
    into stretches (at frame jumps or long occlusions) then shows each at its
    own time, as ``sksew segment``'s ``segments.csv`` gives it. Other trials
    start at 0 on a shared axis.

    See Also
    --------
    plot_hand_paths : The same classes along the 2-D hand paths.
    sksew.metrics.frame_accuracy_score : The score of the matching.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.plotting import plot_segmentation
    >>> X = [np.c_[np.sin(np.linspace(0, 6, 90)), np.cos(np.linspace(0, 6, 90))]]
    >>> found = [np.repeat([2, 0, 1], 30)]
    >>> truth = [np.repeat(["reach", "carry", "feed"], 30)]
    >>> fig = plot_segmentation(X, found, labels_true=truth, fs=30.0)
    >>> len(fig.axes)
    1
    """
    pyplot()  # first, so a missing matplotlib is said at once
    fs = rate(fs, X)
    numbers = getattr(X, "frames", None)
    X = as_trials(X)
    labels = check_labels(labels, X, "labels")
    if labels_true is not None:
        labels_true = check_labels(labels_true, X, "labels_true")
    shown = check_indices(trials, len(X), "trials")
    chosen = check_indices(channels, X[0].shape[1], "channels")
    if channel_names is not None and len(channel_names) != X[0].shape[1]:
        raise ValueError(
            f"channel_names must name all {X[0].shape[1]} channels of X; got "
            f"{len(channel_names)} names."
        )
    colours = class_colours(labels, labels_true)
    fig, axes = axes_grid(
        ax,
        len(shown),
        name="one per drawn trial",
        figsize=(8.0, 0.6 + 1.9 * len(shown)),
        sharex=numbers is None,
    )
    step = 1.0 / fs if fs is not None else 1.0
    used_pred, used_true = set(), set()
    for axis, i in zip(axes, shown, strict=True):
        own = None if numbers is None else numbers[i]
        t, xlabel = time_axis(X[i].shape[0], fs, own)
        if own is not None:
            axis.set_xlim(t[0], t[-1] + step)
            axis.set_xlabel(xlabel)
        lines = []
        for k in chosen:
            name = channel_names[k] if channel_names is not None else f"channel {k}"
            lines += axis.plot(
                t, X[i][:, k], lw=1.0, color="0.15", ls=_STYLES[k % 4], label=name
            )
        values = X[i][:, chosen]
        if np.isfinite(values).any():
            lo, hi = float(np.nanmin(values)), float(np.nanmax(values))
        else:
            lo, hi = 0.0, 1.0
        span = hi - lo if hi > lo else 1.0
        height = _RIBBON * span
        y = lo - _GAP * span - height
        _ribbon(axis, t, labels[i], colours.pred, y, height, fs).set_gid("found")
        ticks, names = [y + height / 2], ["found"]
        used_pred.update(v.item() for v in np.unique(labels[i]))
        if labels_true is not None:
            y_true = y - _GAP * span - height
            bars = _ribbon(axis, t, labels_true[i], colours.true, y_true, height, fs)
            bars.set_gid("true")
            ticks.append(y_true + height / 2)
            names.append("true")
            used_true.update(v.item() for v in np.unique(labels_true[i]))
        axis.set_ylim(ticks[-1] - height, hi + _GAP * span)
        right = axis.secondary_yaxis("right")
        right.set_yticks(ticks, names)
        right.tick_params(length=0)
        axis.set_ylabel(f"trial {i}")
    if numbers is None:
        longest = max(X[i].shape[0] for i in shown)
        axes[-1].set_xlim(0.0, longest * step)
        axes[-1].set_xlabel(xlabel)
    axes[0].legend(
        handles=lines + _legend_handles(colours, used_pred, used_true),
        loc="upper left",
        bbox_to_anchor=(1.08, 1.0),
        fontsize="small",
        frameon=False,
    )
    return fig


def plot_hand_paths(
    X,
    labels,
    *,
    labels_true=None,
    trials=None,
    hand_names=None,
    ax=None,
):
    """Plot the 2-D path of each hand, coloured by the class of every frame.

    Each consecutive pair of channels of `X` is one hand's planar position
    (the output of :class:`~sksew.preprocessing.PlanarProjector`); its path is
    drawn as a line whose colour changes with the class, and a dot marks
    where each trial starts. Given the true labels, classes take the colours
    of the true classes they are matched to, as in :func:`plot_segmentation`.

    Parameters
    ----------
    X : trial collection
        Planar positions, two channels per hand, an even number in all.
    labels : list of ndarray of shape (n_frames_i,) or fitted segmenter
        Class of every frame of every trial; a fitted segmenter gives its
        `labels_`.
    labels_true : list of array-like of shape (n_frames_i,), default=None
        True class of every frame, used only to match the colours.
    trials : int or list of int, default=None
        Positions of the trials to draw; ``None`` draws all.
    hand_names : list of str, default=None
        Name of each hand (pair of channels), written at its first start;
        ``None`` names them "hand 0", "hand 1", ...
    ax : matplotlib Axes, default=None
        Where to draw; ``None`` makes a new figure.

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure drawn on.

    See Also
    --------
    plot_segmentation : The same classes under the trajectories over time.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.plotting import plot_hand_paths
    >>> angle = np.linspace(0, 3, 60)
    >>> X = [np.c_[np.cos(angle), np.sin(angle), 2 + np.cos(angle), np.sin(angle)]]
    >>> fig = plot_hand_paths(X, [np.repeat([0, 1], 30)], hand_names=["L", "R"])
    >>> len(fig.axes[0].collections)
    2
    """
    pyplot()  # first, so a missing matplotlib is said at once
    from matplotlib.collections import LineCollection

    X = as_trials(X)
    labels = check_labels(labels, X, "labels")
    if labels_true is not None:
        labels_true = check_labels(labels_true, X, "labels_true")
    n_channels = X[0].shape[1]
    if n_channels % 2:
        raise ValueError(
            "X must hold two planar coordinates per hand, an even number of "
            f"channels; got {n_channels}. PlanarProjector makes them."
        )
    n_hands = n_channels // 2
    if hand_names is not None and len(hand_names) != n_hands:
        raise ValueError(
            f"hand_names must name all {n_hands} hand(s); got {len(hand_names)} names."
        )
    shown = check_indices(trials, len(X), "trials")
    colours = class_colours(labels, labels_true)
    fig, (axis,) = axes_grid(ax, 1, name="one", figsize=(6.4, 5.2))
    used = set()
    for h in range(n_hands):
        for i in shown:
            xy = X[i][:, 2 * h : 2 * h + 2]
            pieces = np.stack([xy[:-1], xy[1:]], axis=1)
            line = LineCollection(
                pieces,
                colors=[colours.pred[v.item()] for v in labels[i][:-1]],
                linewidths=1.4,
            )
            axis.add_collection(line)
            used.update(v.item() for v in np.unique(labels[i]))
            first = np.flatnonzero(np.isfinite(xy).all(axis=1))
            if first.size:
                axis.plot(*xy[first[0]], "o", color="k", ms=3)
        first_trial = X[shown[0]][:, 2 * h : 2 * h + 2]
        finite = first_trial[np.isfinite(first_trial).all(axis=1)]
        if finite.size:
            name = hand_names[h] if hand_names is not None else f"hand {h}"
            axis.annotate(
                name,
                finite[0],
                xytext=(4, 4),
                textcoords="offset points",
                fontsize="small",
            )
    axis.autoscale_view()
    axis.set_aspect("equal", adjustable="datalim")
    axis.set_xlabel("first planar coordinate")
    axis.set_ylabel("second planar coordinate")
    axis.legend(
        handles=_legend_handles(colours, used, []),
        loc="best",
        fontsize="small",
    )
    return fig


def plot_motion_primitives(
    segmenter,
    *,
    labels_true=None,
    channels=None,
    channel_names=None,
    fs=None,
    ax=None,
):
    """Plot each class's mean trajectory with a band of one standard deviation.

    The learned motion primitives of a fitted
    :class:`~sksew.segmentation.GPHSMMSegmenter`: `class_means_` over the
    within-segment frame index, and ``class_means_ +- class_stds_`` as a
    band, one panel per channel. Each class is drawn up to the longest
    segment it was fitted on; classes that hold no frame are left out.

    Parameters
    ----------
    segmenter : GPHSMMSegmenter
        A fitted segmenter.
    labels_true : list of array-like of shape (n_frames_i,), default=None
        True class of every frame of the training trials; the classes then
        take the colours of the true classes their `labels_` are matched to,
        as in :func:`plot_segmentation`.
    channels : int or list of int, default=None
        Channels to draw; ``None`` draws all.
    channel_names : list of str, default=None
        Name of each channel, used as the panel's label.
    fs : float, default=None
        Frame rate in Hz, for a time axis in seconds; ``None`` uses the
        segmenter's `fs_` if it has one, and otherwise frame indices.
    ax : matplotlib Axes or sequence of Axes, default=None
        One Axes per drawn channel; ``None`` makes a new figure.

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure drawn on.

    See Also
    --------
    plot_segmentation : Where each class occurs in the trials.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.plotting import plot_motion_primitives
    >>> from sksew.segmentation import GPHSMMSegmenter
    >>> t = np.linspace(0, 1, 20)
    >>> X = [np.r_[t, 1 - t, t, 1 - t][:, None]]
    >>> model = GPHSMMSegmenter(2, min_length=10, max_length=30, random_state=0)
    >>> fig = plot_motion_primitives(model.fit(X))
    >>> len(fig.axes)
    1
    """
    pyplot()  # first, so a missing matplotlib is said at once
    from sklearn.utils.validation import check_is_fitted

    check_is_fitted(segmenter, "class_means_")
    means = np.asarray(segmenter.class_means_)
    stds = np.asarray(segmenter.class_stds_)
    counts = np.asarray(segmenter.class_counts_)
    n_channels = means.shape[2]
    chosen = check_indices(channels, n_channels, "channels")
    if channel_names is not None and len(channel_names) != n_channels:
        raise ValueError(
            f"channel_names must name all {n_channels} channels; got "
            f"{len(channel_names)} names."
        )
    if fs is None:
        fs = getattr(segmenter, "fs_", None)
    fs = rate(fs)
    used = [c for c in range(means.shape[0]) if counts[c].any()]
    labels = [np.asarray(lab) for lab in segmenter.labels_]
    if labels_true is not None:
        labels_true = [np.asarray(lab) for lab in labels_true]
    colours = class_colours(labels, labels_true)
    fig, axes = axes_grid(
        ax,
        len(chosen),
        name="one per drawn channel",
        figsize=(6.4, 0.8 + 1.8 * len(chosen)),
        sharex=True,
    )
    for axis, k in zip(axes, chosen, strict=True):
        for c in colours.order(used):
            n = int(np.flatnonzero(counts[c])[-1]) + 1
            t = time_axis(n, fs)[0]
            colour = colours.pred.get(c, "0.5")
            mean, std = means[c, :n, k], stds[c, :n, k]
            axis.fill_between(t, mean - std, mean + std, color=colour, alpha=0.25)
            axis.plot(t, mean, color=colour, lw=1.6, label=colours.name(c))
        name = channel_names[k] if channel_names is not None else f"channel {k}"
        axis.set_ylabel(name)
    axes[-1].set_xlabel(
        "time since segment start (s)" if fs is not None else "frame within segment"
    )
    axes[0].legend(fontsize="small", loc="best", title="mean, +-1 s.d.")
    return fig
