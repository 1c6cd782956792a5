"""Calibration of the finger-width force sensor against a desk force sensor."""

import numpy as np
from scipy.optimize import brentq, least_squares
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

from sksew.utils._sklearn_compat import StrOptions, _fit_context
from sksew.utils._trials import check_frame_targets, check_trials, restore_form
from sksew.utils._warnings import warn

__all__ = ["FingerWidthCalibrator", "calibration_rmse", "combine_calibrators"]

# Bounds of the scaled parameters (a / force scale, b / raw scale). A fit that
# ends on one of them has no optimum inside: the data do not saturate (b and a
# run off to infinity, the curve degenerates to a line) or are a step.
_SCALED_BOUNDS = (1e-4, 1e4)
_DEFAULT_POINT_FRACTIONS = (0.3, 0.9)
# Half-width of the force window around each point of "two_point", as a
# fraction of the span of the forces used.
_POINT_WINDOW = 0.025


def _local_point(x, force, target, half_width):
    """Median (raw, force) of the samples within ``half_width`` N of ``target``.

    Falls back to the single sample nearest in force when none is that close.
    """
    near = np.abs(force - target) <= half_width
    if not near.any():
        near = np.abs(force - target) == np.abs(force - target).min()
    return float(np.median(x[near])), float(np.median(force[near]))


def _model(x, a, b):
    """``a * (1 - exp(-x / b))`` computed without cancellation near 0."""
    return -a * np.expm1(-x / b)


def _initial_guess(u, g):
    """Starting (A, B) for scaled data from a quadratic Taylor fit through 0."""
    design = np.column_stack([u, u * u])
    (c1, c2), *_ = np.linalg.lstsq(design, g, rcond=None)
    if c1 <= 0:
        c1 = max(float(np.dot(u, g) / np.dot(u, u)), 1e-3)
    if c2 < 0:
        B = -c1 / (2 * c2)
    else:
        B = 10.0  # nearly linear: start far from saturation
    B = float(np.clip(B, 1e-2, 1e2))
    A = float(np.clip(c1 * B, 1e-2, 1e3))
    return A, B


def _fit_least_squares(x, f, channel):
    """Least-squares ``(a, b)`` over all points, on scaled data."""
    sx = float(np.max(np.abs(x)))
    sf = float(np.max(np.abs(f)))
    u, g = x / sx, f / sf
    A0, B0 = _initial_guess(u, g)

    def residuals(theta):
        A, B = np.exp(theta)
        return -A * np.expm1(-u / B) - g

    def jacobian(theta):
        A, B = np.exp(theta)
        e = np.exp(-u / B)
        return np.column_stack([A * (1 - e), -A * e * u / B])

    low, high = np.log(_SCALED_BOUNDS[0]), np.log(_SCALED_BOUNDS[1])
    with np.errstate(over="ignore", invalid="ignore"):
        result = least_squares(
            residuals,
            np.log([A0, B0]),
            jac=jacobian,
            bounds=([low, low], [high, high]),
            method="trf",
            x_scale="jac",
            max_nfev=2000,
        )
    if not result.success or not np.all(np.isfinite(result.x)):
        raise ValueError(
            f"The least-squares fit of F = a(1 - exp(-x/b)) did not converge for "
            f"channel {channel}: {result.message} Check that the raw output and "
            "the force come from the same sweep, or try method='two_point'."
        )
    at_bound = np.isclose(result.x, low, atol=1e-6) | np.isclose(
        result.x, high, atol=1e-6
    )
    if at_bound.any():
        raise ValueError(
            "The data of channel "
            f"{channel} cannot follow F = a(1 - exp(-x/b)): the best fit runs to "
            "the edge of the parameter space (a and b growing without bound), "
            "which happens when the force does not grow ever more slowly with the "
            "raw output (no saturation). Widen fit_range towards higher forces or "
            "check the sweep."
        )
    A, B = np.exp(result.x)
    return A * sf, B * sx


def _solve_two_point(x1, f1, x2, f2, channel):
    """Exact ``(a, b)`` of the curve through (x1, f1) and (x2, f2)."""
    if not (0 < x1 < x2 and 0 < f1 < f2):
        raise ValueError(
            "method='two_point' needs two points with positive, increasing raw "
            f"output and force; channel {channel} got (raw, force) = "
            f"({x1:g}, {f1:g} N) and ({x2:g}, {f2:g} N)."
        )
    r, q = x1 / x2, f1 / f2
    # With t = x2 / b, the force ratio (1 - exp(-r t)) / (1 - exp(-t)) grows
    # from r (t -> 0, a straight line) to 1 (t -> inf, a step).
    if not r < q < 1:
        raise ValueError(
            "method='two_point' has no solution: through two points the curve "
            "F = a(1 - exp(-x/b)) exists only if the force grows more slowly than "
            "the raw output, f1 / f2 > x1 / x2; channel "
            f"{channel} got f1 / f2 = {q:.4g} and x1 / x2 = {r:.4g}."
        )

    def gap(log_t):
        t = np.exp(log_t)
        return np.expm1(-r * t) / np.expm1(-t) - q

    lo, hi = np.log(1e-9), np.log(1e4)
    if gap(lo) >= 0 or gap(hi) <= 0:
        raise ValueError(
            "method='two_point' has no numerically stable solution for channel "
            f"{channel}: f1 / f2 = {q:.6g} is too close to x1 / x2 = {r:.6g} or to "
            "1. Choose points further apart."
        )
    t = np.exp(brentq(gap, lo, hi, xtol=1e-14, rtol=1e-14))
    b = x2 / t
    a = f2 / -np.expm1(-t)
    return float(a), float(b)


class FingerWidthCalibrator(
    TransformerMixin, BaseEstimator, auto_wrap_output_keys=None
):
    """Convert the finger-width sensor's raw output to fingertip force in newtons.

    The sensor measures the widening of the finger pressed against an object.
    The force it corresponds to saturates as the finger flattens, which the
    paper [1]_ models per operator as (its Eq. 4)

    .. math:: F = a \\left(1 - e^{-x / b}\\right),

    with :math:`x` the raw sensor output (zeroed when the sensor is put on),
    :math:`F` the force in newtons, :math:`a` the saturation force in newtons
    and :math:`b` a raw-output scale. :term:`fit` estimates :math:`a` and
    :math:`b` for each channel from a calibration sweep, in which a desk
    force sensor measures the force pressed on the finger; :meth:`transform`
    turns raw output into newtons and :meth:`inverse_transform` goes back.

    Every calibrated channel is fitted on its own against the same desk
    force, so a multi-channel calibrator suits sensors swept together. With
    `channels`, only the chosen channels of a trial are calibrated (e.g. the
    ``fz`` of each sensor) and the others pass through unchanged. Sensors
    swept separately get one calibrator each; :func:`combine_calibrators`
    assembles them into one, for the trials of several fingers.

    Parameters
    ----------
    method : {"least_squares", "two_point"}, default="least_squares"
        ``"least_squares"`` minimises the squared force error over all samples
        in `fit_range` (:func:`scipy.optimize.least_squares`, with ``a`` and
        ``b`` kept positive, started from a quadratic fit through the origin).
        ``"two_point"`` is the paper's procedure: the curve is solved exactly
        through two points of the sweep, one per force of `points`, each the
        median (raw, force) of the samples whose desk force lies within 2.5 %
        of the force span of that force (the nearest sample if none does).
        It raises when no such curve exists (the force must grow more slowly
        than the raw output between the points).
    fit_range : tuple of (float, float), default=None
        ``(low, high)`` desk forces in newtons; only samples whose force lies
        in ``[low, high]`` are used for the fit and for `rmse_`. ``None`` uses
        all samples.
    points : tuple of (float, float), default=None
        The two desk forces in newtons that select the samples of
        ``method="two_point"``. ``None`` means the forces at 30 % and 90 % of
        the span of the forces used (``low + 0.3 * (high - low)`` and
        ``low + 0.9 * (high - low)``). Only for ``method="two_point"``.
    channels : array-like of int, default=None
        Indices of the channels of a trial that are calibrated, one curve
        each; the other channels are passed through unchanged. ``None``
        calibrates every channel.

    Attributes
    ----------
    a_ : ndarray of shape (n_curves,)
        Saturation force of each calibrated channel in newtons.
    b_ : ndarray of shape (n_curves,)
        Raw-output scale of each calibrated channel, in raw sensor units.
    channels_ : ndarray of shape (n_curves,)
        Index of the channel each curve calibrates.
    rmse_ : ndarray of shape (n_curves,)
        Root-mean-square error in newtons of the calibrated force against the
        desk force over the samples used for the fit.
    raw_max_ : ndarray of shape (n_curves,)
        Largest raw output of each channel among the samples used for the
        fit. Above it the curve is extrapolated, and :meth:`transform` warns.
    n_channels_in_ : int
        Number of channels per frame seen during :term:`fit`.
    n_features_in_ : int
        Number of frames of 2-D ``(n_trials, n_frames)`` input seen during
        :term:`fit`. Only defined for that form.

    See Also
    --------
    calibration_rmse : RMSE before and after calibration over force ranges.
    combine_calibrators : One calibrator from the calibrators of several sweeps.
    sksew.preprocessing.LowPassFilter : Smooths the calibrated force.

    Notes
    -----
    ``y`` holds the desk force, not a class label. To use a calibrator inside
    a classification pipeline, fit it on its sweep first and wrap it in
    :class:`sklearn.frozen.FrozenEstimator`, which keeps it fitted when the
    pipeline is fitted on labels.

    Through a first-order sensor lag the sweep traces a hysteresis loop; the
    static curve fits its middle, and ``"least_squares"`` is much less biased
    by it than ``"two_point"`` (see the documentation's calibration table).

    :meth:`inverse_transform` raises for forces at or above `a_`, which no
    raw output can produce. Raw output above `raw_max_` is converted, with a
    :class:`UserWarning` counting the samples: the model saturates towards
    ``a`` there, so such forces are extrapolations and likely too low.

    Outputs are trial collections, so ``set_output`` is not offered.

    References
    ----------
    .. [1] Y. Mo, Y. Nakagawa, K. Nagahama and K. Yamazaki, "Motion
       Measurement and Segmentation Toward Automated Sewing Operations",
       sections IV-B and VI-A.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.preprocessing import FingerWidthCalibrator
    >>> force = np.linspace(0.0, 15.0, 301)
    >>> raw = -8.0 * np.log1p(-force / 20.0)  # inverse of a=20 N, b=8
    >>> cal = FingerWidthCalibrator().fit([raw[:, None]], [force])
    >>> cal.a_.round(3), cal.b_.round(3)
    (array([20.]), array([8.]))
    >>> cal.transform([np.array([[8.0]])])[0].round(3)
    array([[12.642]])

    A calibrator fitted on its sweep enters a classification pipeline frozen:

    >>> from sklearn.frozen import FrozenEstimator
    >>> from sklearn.pipeline import make_pipeline
    >>> from sksew.preprocessing import LowPassFilter
    >>> pipe = make_pipeline(FrozenEstimator(cal), LowPassFilter(fs=100.0))
    >>> trials = [np.full((50, 1), 8.0), np.full((60, 1), 4.0)]
    >>> out = pipe.fit(trials, ["one", "several"]).transform(trials)
    >>> float(out[0][0, 0].round(3))
    12.642
    """

    _parameter_constraints: dict = {
        "method": [StrOptions({"least_squares", "two_point"})],
        "fit_range": ["array-like", None],
        "points": ["array-like", None],
        "channels": ["array-like", None],
    }

    def __init__(
        self, method="least_squares", *, fit_range=None, points=None, channels=None
    ):
        self.method = method
        self.fit_range = fit_range
        self.points = points
        self.channels = channels

    def _chosen_channels(self, n_channels):
        """The channel indices the curves calibrate, checked against the trials."""
        if self.channels is None:
            return np.arange(n_channels)
        chosen = np.asarray(self.channels).reshape(-1)
        if chosen.dtype.kind not in "iu" or chosen.size == 0:
            raise ValueError(
                f"channels must list channel indices (ints); got {self.channels!r}."
            )
        if chosen.min() < 0 or chosen.max() >= n_channels:
            raise ValueError(
                f"channels must be indices below the trials' {n_channels} channel(s); "
                f"got {self.channels!r}."
            )
        if np.unique(chosen).size != chosen.size:
            raise ValueError(f"channels must not repeat; got {self.channels!r}.")
        return chosen.astype(np.int64)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.required = True
        return tags

    def _select(self, force):
        """Boolean mask of the samples whose force lies in `fit_range`."""
        if self.fit_range is None:
            return np.ones(force.shape, dtype=bool)
        fit_range = np.asarray(self.fit_range, dtype=np.float64).reshape(-1)
        if fit_range.shape != (2,) or not fit_range[0] < fit_range[1]:
            raise ValueError(
                "fit_range must be (low, high) in newtons with low < high; got "
                f"fit_range={self.fit_range!r}."
            )
        return (force >= fit_range[0]) & (force <= fit_range[1])

    def _point_forces(self, force):
        """The two desk forces that select the samples of ``two_point``."""
        if self.points is None:
            low, high = float(force.min()), float(force.max())
            return [low + frac * (high - low) for frac in _DEFAULT_POINT_FRACTIONS]
        points = np.asarray(self.points, dtype=np.float64).reshape(-1)
        if points.shape != (2,) or not points[0] < points[1]:
            raise ValueError(
                "points must be two increasing desk forces in newtons; got "
                f"points={self.points!r}."
            )
        if points[0] < force.min() or points[1] > force.max():
            raise ValueError(
                "points must lie within the forces used for the fit, "
                f"[{force.min():g}, {force.max():g}] N; got points={self.points!r}."
            )
        return list(points)

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y):
        """Fit the force curve of each channel to a calibration sweep.

        Parameters
        ----------
        X : trial collection
            Raw sensor output: list of ``(n_frames_i, n_channels)`` arrays,
            NaN-padded ``(n_trials, n_frames, n_channels)`` array, or
            ``(n_trials, n_frames)`` array of univariate trials.
        y : array-like
            Desk-sensor force in newtons, one value per frame (a list of 1-D
            arrays of the trials' lengths, or ``(n_trials, n_frames)``), or
            one value per trial for static holds, broadcast over its frames.

        Returns
        -------
        self : object
            Fitted calibrator.
        """
        trials = check_trials(self, X, reset=True)
        targets = check_frame_targets(y, trials)
        if self.points is not None and self.method != "two_point":
            raise ValueError(
                "points is used only by method='two_point'; got points="
                f"{self.points!r} with method={self.method!r}."
            )
        chosen = self._chosen_channels(trials[0].shape[1])
        raw = np.concatenate(trials, axis=0)[:, chosen]
        force = np.concatenate(targets)
        mask = self._select(force)
        n_used = int(mask.sum())
        if n_used < 3:
            raise ValueError(
                "Fitting a and b needs at least 3 samples with the force in "
                f"fit_range={self.fit_range!r}; got {n_used} of {force.size}."
            )
        raw, force = raw[mask], force[mask]
        if np.ptp(force) == 0:
            raise ValueError(
                "The desk force y must vary over the samples used for the fit; got "
                f"a constant {force[0]:g} N over {n_used} samples."
            )
        n_channels = raw.shape[1]
        a = np.empty(n_channels)
        b = np.empty(n_channels)
        for c in range(n_channels):
            x = raw[:, c]
            if np.ptp(x) == 0:
                raise ValueError(
                    f"Channel {chosen[c]} must vary over the samples used for the "
                    "fit; got a "
                    f"constant raw output {x[0]:g} over {n_used} samples."
                )
            if np.corrcoef(x, force)[0, 1] <= 0:
                raise ValueError(
                    "The force must increase with the raw output of channel "
                    f"{chosen[c]} "
                    "(positive correlation) for F = a(1 - exp(-x/b)) with a, b > 0; "
                    f"got a correlation of {np.corrcoef(x, force)[0, 1]:.3g}. Flip "
                    "the sign of the channel if the sensor counts downwards."
                )
            if self.method == "least_squares":
                a[c], b[c] = _fit_least_squares(x, force, c)
            else:
                (x1, f1), (x2, f2) = (
                    _local_point(x, force, target, _POINT_WINDOW * np.ptp(force))
                    for target in self._point_forces(force)
                )
                a[c], b[c] = _solve_two_point(x1, f1, x2, f2, c)
        self.a_ = a
        self.b_ = b
        self.channels_ = chosen
        self.rmse_ = np.sqrt(np.mean((_model(raw, a, b) - force[:, None]) ** 2, axis=0))
        self.raw_max_ = raw.max(axis=0)
        return self

    def transform(self, X):
        """Convert raw sensor output to force in newtons.

        Parameters
        ----------
        X : trial collection
            Raw output with ``n_channels_in_`` channels.

        Returns
        -------
        X_force : trial collection
            Force in newtons, ``a_ * (1 - exp(-X / b_))`` per channel, in the
            form of `X`.

        Warns
        -----
        UserWarning
            When samples exceed `raw_max_`, giving how many.
        """
        check_is_fitted(self)
        trials, form = check_trials(self, X, reset=False, return_form=True)
        chosen = self.channels_
        beyond = np.zeros(chosen.size, dtype=np.int64)
        out = []
        for trial in trials:
            part = trial[:, chosen]
            beyond += (part > self.raw_max_).sum(axis=0)
            trial = trial.copy()
            trial[:, chosen] = _model(part, self.a_, self.b_)
            out.append(trial)
        if beyond.any():
            total = sum(t.shape[0] for t in trials)
            which = "" if self.channels is None else f" {chosen.tolist()}"
            warn(
                f"{int(beyond.sum())} sample(s) (per channel{which} "
                f"{beyond.tolist()} of {total} frames) exceed the largest raw output "
                f"used in fit (raw_max_={self.raw_max_.tolist()}); the model "
                "saturates towards a_ there, so their forces are extrapolated and "
                "likely too low."
            )
        return restore_form(out, form)

    def inverse_transform(self, X):
        """Convert force in newtons back to raw sensor output.

        Parameters
        ----------
        X : trial collection
            Force in newtons with ``n_channels_in_`` channels, every value
            below the channel's saturation force `a_`.

        Returns
        -------
        X_raw : trial collection
            Raw output, ``-b_ * log(1 - X / a_)`` per channel, in the form of
            `X`.
        """
        check_is_fitted(self)
        trials, form = check_trials(self, X, reset=False, return_form=True)
        chosen = self.channels_
        out = []
        for i, trial in enumerate(trials):
            part = trial[:, chosen]
            saturated = part >= self.a_
            if saturated.any():
                frame, k = (int(v) for v in np.argwhere(saturated)[0])
                raise ValueError(
                    "inverse_transform needs forces below the saturation force a_ "
                    f"of their channel; trial {i} frame {frame} channel {chosen[k]} "
                    f"has {part[frame, k]:g} N >= a_={self.a_[k]:g} N "
                    f"({int(saturated.sum())} value(s) in this trial)."
                )
            trial = trial.copy()
            trial[:, chosen] = -self.b_ * np.log1p(-part / self.a_)
            out.append(trial)
        return restore_form(out, form)


def calibration_rmse(
    calibrator, X, y, *, ranges=((0.0, 10.0), (0.0, 15.0)), nominal_gain=1.0
):
    """Root-mean-square force error before and after calibration, per range.

    "Before" compares the raw output read with a fixed gain,
    ``nominal_gain * raw`` in newtons (what a sensor without finger-width
    compensation would report), with the desk force; "after" compares the
    calibrated force, as the paper does in section VI-A. Each range keeps the
    samples whose desk force lies in ``[low, high]``.

    Parameters
    ----------
    calibrator : FingerWidthCalibrator
        A fitted calibrator.
    X : trial collection
        Raw sensor output of a calibration sweep.
    y : array-like
        Desk force in newtons, one value per frame or per trial (as in
        :meth:`FingerWidthCalibrator.fit`).
    ranges : sequence of (float, float), default=((0.0, 10.0), (0.0, 15.0))
        Desk-force ranges in newtons; the paper reports 0-10 N and 0-15 N.
    nominal_gain : float, default=1.0
        Newtons per raw unit of the uncalibrated reading. ``1.0`` reads the raw
        output as newtons; the simulated sweeps of
        :func:`sksew.datasets.make_calibration_sweep` give theirs in
        ``sweep.attrs["nominal_gain"]``.

    Returns
    -------
    table : pandas.DataFrame
        One row per range and channel with columns ``low``, ``high`` (N),
        ``channel``, ``n_samples``, ``rmse_before`` and ``rmse_after`` (N).

    See Also
    --------
    FingerWidthCalibrator : The calibrator evaluated.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.preprocessing import FingerWidthCalibrator, calibration_rmse
    >>> force = np.linspace(0.0, 15.0, 301)
    >>> raw = -8.0 * np.log1p(-force / 20.0)
    >>> cal = FingerWidthCalibrator().fit([raw[:, None]], [force])
    >>> table = calibration_rmse(cal, [raw[:, None]], [force])
    >>> table[["low", "high", "n_samples"]].to_numpy().tolist()
    [[0.0, 10.0, 201.0], [0.0, 15.0, 301.0]]
    >>> bool((table["rmse_after"] < 1e-6).all())
    True
    """
    import pandas as pd

    check_is_fitted(calibrator)
    trials = check_trials(None, X, reset=False)
    targets = check_frame_targets(y, trials)
    raw = np.concatenate(trials, axis=0)
    force = np.concatenate(targets)
    if raw.shape[1] != calibrator.n_channels_in_:
        raise ValueError(
            f"X has {raw.shape[1]} channel(s), but the calibrator was fitted with "
            f"{calibrator.n_channels_in_} channel(s)."
        )
    chosen = calibrator.channels_
    raw = raw[:, chosen]
    calibrated = _model(raw, calibrator.a_, calibrator.b_)
    rows = []
    for low, high in ranges:
        if not low < high:
            raise ValueError(
                f"Each range must be (low, high) with low < high; got ({low}, {high})."
            )
        mask = (force >= low) & (force <= high)
        n = int(mask.sum())
        if n == 0:
            raise ValueError(
                f"No sample has a desk force in [{low:g}, {high:g}] N; the sweep "
                f"spans [{force.min():g}, {force.max():g}] N."
            )
        before = np.sqrt(
            np.mean((nominal_gain * raw[mask] - force[mask, None]) ** 2, axis=0)
        )
        after = np.sqrt(np.mean((calibrated[mask] - force[mask, None]) ** 2, axis=0))
        for k, c in enumerate(chosen.tolist()):
            rows.append(
                {
                    "low": float(low),
                    "high": float(high),
                    "channel": c,
                    "n_samples": n,
                    "rmse_before": float(before[k]),
                    "rmse_after": float(after[k]),
                }
            )
    return pd.DataFrame(rows)


def combine_calibrators(calibrators, *, channels=None, n_channels=None):
    """Assemble one calibrator from the calibrators of several sweeps.

    Each finger's sensor is swept on its own, so each gets its own
    calibrator; the trials of a task hold the channels of several fingers
    side by side. The combined calibrator applies the curves of the given
    calibrators, in order, to consecutive channels (or to `channels`), and
    passes the other channels through. The same calibrator may be given
    several times, to apply one calibration to several sensors.

    Parameters
    ----------
    calibrators : list of FingerWidthCalibrator
        Fitted calibrators; their curves (`a_`, `b_`) are taken in order.
    channels : array-like of int, default=None
        Channel of the trials each curve calibrates. ``None`` means the first
        channels, one per curve.
    n_channels : int, default=None
        Number of channels of the trials; ``None`` means one more than the
        largest of `channels`.

    Returns
    -------
    calibrator : FingerWidthCalibrator
        A fitted calibrator. Its parameters say which channels it calibrates;
        fitting it again would fit every chosen channel to one sweep, so keep
        it fitted (e.g. in :class:`sklearn.frozen.FrozenEstimator`).

    See Also
    --------
    FingerWidthCalibrator : The calibrator of one sweep.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.preprocessing import FingerWidthCalibrator, combine_calibrators
    >>> force = np.linspace(0.0, 15.0, 301)
    >>> thumb = FingerWidthCalibrator().fit([-8 * np.log1p(-force / 20)[:, None]],
    ...                                     [force])
    >>> index = FingerWidthCalibrator().fit([-5 * np.log1p(-force / 18)[:, None]],
    ...                                     [force])
    >>> both = combine_calibrators([thumb, index])
    >>> both.a_.round(1), both.b_.round(1)
    (array([20., 18.]), array([8., 5.]))
    >>> both.transform([np.array([[8.0, 5.0]])])[0].round(2)
    array([[12.64, 11.38]])
    """
    calibrators = list(calibrators)
    if not calibrators:
        raise ValueError("combine_calibrators needs at least one calibrator.")
    for i, cal in enumerate(calibrators):
        if not isinstance(cal, FingerWidthCalibrator):
            raise TypeError(
                f"calibrators[{i}] must be a FingerWidthCalibrator; got "
                f"{type(cal).__name__}."
            )
        check_is_fitted(cal)
    n_curves = sum(cal.a_.size for cal in calibrators)
    chosen = (
        np.arange(n_curves) if channels is None else np.asarray(channels).reshape(-1)
    )
    if chosen.size != n_curves:
        raise ValueError(
            f"channels must name one channel per curve ({n_curves}); got {channels!r}."
        )
    if n_channels is None:
        n_channels = int(chosen.max()) + 1
    first = calibrators[0]
    combined = FingerWidthCalibrator(
        first.method,
        fit_range=first.fit_range,
        points=first.points,
        channels=None if channels is None else chosen.tolist(),
    )
    combined.channels_ = combined._chosen_channels(n_channels)
    for name in ("a_", "b_", "rmse_", "raw_max_"):
        setattr(combined, name, np.concatenate([getattr(c, name) for c in calibrators]))
    combined.n_channels_in_ = int(n_channels)
    return combined
