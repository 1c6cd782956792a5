"""Figures of fingertip force: the calibration curve and pick-up traces."""

import numpy as np

from sksew.plotting._common import (
    as_trials,
    axes_grid,
    check_indices,
    palette,
    pyplot,
    rate,
    time_axis,
)

__all__ = ["plot_calibration", "plot_force_traces"]


def plot_calibration(
    calibrator,
    X,
    y,
    *,
    nominal_gain=1.0,
    ranges=((0.0, 10.0), (0.0, 15.0)),
    channel=0,
    ax=None,
):
    """Plot a calibration sweep before and after the fitted curve (Fig. 7).

    The left panel shows the raw sensor output against the desk force, with
    the fitted curve ``F = a (1 - exp(-x / b))`` and the nominal gain; the
    right one the force read with the nominal gain (before) and through the
    curve (after) against the desk force, with the root-mean-square errors
    of :func:`~sksew.preprocessing.calibration_rmse` over each range.

    Parameters
    ----------
    calibrator : FingerWidthCalibrator
        A fitted calibrator.
    X : trial collection
        Raw sensor output of the sweep, as given to the calibrator's ``fit``.
    y : array-like
        Desk force in newtons, one value per frame or per trial.
    nominal_gain : float, default=1.0
        Newtons per raw unit of the uncalibrated reading ("before").
    ranges : sequence of (float, float), default=((0.0, 10.0), (0.0, 15.0))
        Desk-force ranges in newtons over which the errors are given.
    channel : int, default=0
        Channel of a multi-channel calibrator to draw.
    ax : sequence of 2 matplotlib Axes, default=None
        The two panels; ``None`` makes a new figure.

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure drawn on.

    See Also
    --------
    sksew.preprocessing.calibration_rmse : The errors shown.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.plotting import plot_calibration
    >>> from sksew.preprocessing import FingerWidthCalibrator
    >>> force = np.linspace(0.0, 15.0, 301)
    >>> raw = -8.0 * np.log1p(-force / 20.0)
    >>> cal = FingerWidthCalibrator().fit([raw[:, None]], [force])
    >>> fig = plot_calibration(cal, [raw[:, None]], [force], nominal_gain=0.6)
    >>> len(fig.axes)
    2
    """
    pyplot()  # first, so a missing matplotlib is said at once
    from sklearn.utils.validation import check_is_fitted

    from sksew.preprocessing import calibration_rmse
    from sksew.utils._trials import check_frame_targets

    check_is_fitted(calibrator)
    table = calibration_rmse(calibrator, X, y, ranges=ranges, nominal_gain=nominal_gain)
    (k,) = check_indices(channel, calibrator.n_channels_in_, "channel")
    trials = as_trials(X)
    raw = np.concatenate(trials, axis=0)
    force = np.concatenate(check_frame_targets(y, trials))
    calibrated = np.concatenate(calibrator.transform(trials), axis=0)[:, k]
    raw = raw[:, k]
    fig, (ax_raw, ax_force) = axes_grid(
        ax, 2, name="the two panels", figsize=(9.0, 4.0), across=True
    )

    grid = np.linspace(0.0, float(np.nanmax(raw)), 200)
    curve = calibrator.a_[k] * (1.0 - np.exp(-grid / calibrator.b_[k]))
    ax_raw.plot(force, raw, ".", ms=2, alpha=0.4, color="0.4", label="sweep")
    ax_raw.plot(curve, grid, "-", color="C3", lw=1.8, label="fitted curve")
    ax_raw.plot(
        nominal_gain * grid, grid, "--", color="C0", lw=1.2, label="nominal gain"
    )
    ax_raw.set(xlabel="desk force (N)", ylabel="raw sensor output", title="(A) sweep")
    ax_raw.legend(fontsize="small", markerscale=4)

    rows = table[table["channel"] == k]
    top = float(np.nanmax(force))
    ax_force.plot(
        force, nominal_gain * raw, ".", ms=2, alpha=0.4, color="C0", label="before"
    )
    ax_force.plot(force, calibrated, ".", ms=2, alpha=0.4, color="C3", label="after")
    ax_force.plot([0.0, top], [0.0, top], ":", color="k", lw=1.0, label="ideal")
    ax_force.set(
        xlabel="desk force (N)",
        ylabel="fingertip force estimate (N)",
        title="(B) before and after calibration",
    )
    ax_force.legend(fontsize="small", markerscale=4, loc="upper left")
    text = "\n".join(
        f"RMSE {r.low:g}-{r.high:g} N: {r.rmse_before:.2f} -> {r.rmse_after:.2f} N"
        for r in rows.itertuples()
    )
    ax_force.text(
        0.98,
        0.03,
        text,
        transform=ax_force.transAxes,
        ha="right",
        va="bottom",
        fontsize="small",
        bbox={"facecolor": "white", "edgecolor": "0.8"},
    )
    return fig


def _classifier_parts(classifier, X):
    """The final template classifier and `X` through the steps before it."""
    from sklearn.pipeline import Pipeline
    from sklearn.utils.validation import check_is_fitted

    if isinstance(classifier, Pipeline):
        final = classifier[-1]
        check_is_fitted(final)
        if len(classifier) > 1:
            X = classifier[:-1].transform(X)
    else:
        final = classifier
        check_is_fitted(final)
    if not hasattr(final, "templates_"):
        raise TypeError(
            "classifier must be a fitted DTWNearestTemplate, or a Pipeline ending "
            f"in one; got {type(final).__name__}, which has no templates_."
        )
    return final, X


def plot_force_traces(
    X,
    y,
    *,
    classifier=None,
    channels=None,
    channel_names=None,
    fs=None,
    ax=None,
):
    """Plot force trials, one panel per class, with the templates (Fig. 9).

    Every trial of a class is drawn thin in its panel; given a fitted
    :class:`~sksew.neighbors.DTWNearestTemplate`, its templates are drawn
    thick in the panel of their class. For a Pipeline ending in the
    classifier (calibrator, filter, classifier), `X` is first sent through
    the steps before it, so trials and templates are drawn in the same
    units.

    Parameters
    ----------
    X : trial collection
        Force trials, e.g. ``to_trials(force, names=["thumb"],
        channels=["fz"])``.
    y : array-like of shape (n_trials,)
        Class of every trial (e.g. "one" or "several" pieces picked up).
    classifier : DTWNearestTemplate or Pipeline, default=None
        Fitted classifier whose templates to draw; ``None`` draws none.
    channels : int or list of int, default=None
        Channels to draw; ``None`` draws all. Each channel has its colour.
    channel_names : list of str, default=None
        Legend name of each channel of `X`; ``None`` names them by number.
    fs : float, default=None
        Frame rate in Hz, for a time axis in seconds; ``None`` uses the rate
        `X` carries, if any, and otherwise frame numbers.
    ax : matplotlib Axes or sequence of Axes, default=None
        One Axes per class; ``None`` makes a new figure.

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure drawn on.

    See Also
    --------
    sksew.neighbors.DTWNearestTemplate : The classifier of the templates.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.neighbors import DTWNearestTemplate
    >>> from sksew.plotting import plot_force_traces
    >>> t = np.linspace(0, 1, 50)
    >>> X = [np.sin(np.pi * t)[:, None], np.sin(2 * np.pi * t)[:, None] ** 2] * 2
    >>> y = np.array(["one", "several", "one", "several"])
    >>> clf = DTWNearestTemplate().fit(X[:2], y[:2])
    >>> fig = plot_force_traces(X, y, classifier=clf, fs=50.0)
    >>> [a.get_title() for a in fig.axes]
    ['one', 'several']
    """
    pyplot()  # first, so a missing matplotlib is said at once
    fs = rate(fs, X)
    templates, template_labels = [], np.zeros(0)
    if classifier is not None:
        final, X = _classifier_parts(classifier, X)
        templates = as_trials(final.templates_)
        template_labels = np.asarray(final.classes_)[final.template_labels_]
    trials = as_trials(X)
    y = np.asarray(y)
    if y.ndim != 1 or y.shape[0] != len(trials):
        raise ValueError(
            f"y must hold one class per trial, shape ({len(trials)},); got shape "
            f"{y.shape}."
        )
    n_channels = trials[0].shape[1]
    chosen = check_indices(channels, n_channels, "channels")
    if channel_names is not None and len(channel_names) != n_channels:
        raise ValueError(
            f"channel_names must name all {n_channels} channels of X; got "
            f"{len(channel_names)} names."
        )
    if templates and templates[0].shape[1] != n_channels:
        raise ValueError(
            f"The classifier's templates have {templates[0].shape[1]} channel(s) "
            f"but X has {n_channels} (after the pipeline's steps)."
        )
    classes = np.unique(np.concatenate([y, template_labels]))
    fig, axes = axes_grid(
        ax,
        len(classes),
        name="one per class",
        figsize=(4.5 * len(classes), 3.4),
        across=True,
        sharey=True,
    )
    xlabel = time_axis(0, fs)[1]
    for axis, cls in zip(axes, classes, strict=True):
        for k in chosen:
            colour = palette(k)
            for i in np.flatnonzero(y == cls):
                t = time_axis(trials[i].shape[0], fs)[0]
                axis.plot(t, trials[i][:, k], color=colour, lw=0.8, alpha=0.6)
            for j in np.flatnonzero(template_labels == cls):
                t = time_axis(templates[j].shape[0], fs)[0]
                axis.plot(t, templates[j][:, k], color=colour, lw=2.6, gid="template")
        axis.set_title(str(cls))
        axis.set_xlabel(xlabel)
    axes[0].set_ylabel("force")
    _force_legend(axes[-1], chosen, channel_names, bool(templates))
    return fig


def _force_legend(axis, chosen, channel_names, with_templates):
    from matplotlib.lines import Line2D

    handles = [
        Line2D(
            [],
            [],
            color=palette(k),
            lw=0.8,
            label=channel_names[k] if channel_names is not None else f"channel {k}",
        )
        for k in chosen
    ]
    if with_templates:
        handles.append(Line2D([], [], color="0.2", lw=2.6, label="template"))
    axis.legend(handles=handles, fontsize="small", loc="upper right")
