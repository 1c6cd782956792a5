"""Filling the gaps that occlusions leave in marker trajectories."""

from numbers import Integral, Real

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

from sksew.utils._sklearn_compat import Interval, StrOptions, _fit_context
from sksew.utils._time import (
    DURATION_TYPES,
    check_rate,
    duration_frames,
    resolve_rate,
)
from sksew.utils._trial_list import Trials
from sksew.utils._trials import check_trials, find_gaps, interpolate_gaps, restore_form
from sksew.utils._warnings import reset_warned, warn_once

__all__ = ["GapFiller", "gap_table"]


def gap_table(X, *, fs=None):
    """List every gap (run of NaN frames) of every channel of every trial.

    Parameters
    ----------
    X : trial collection
        Trials that may hold NaN (occluded markers).
    fs : float, default=None
        Sampling rate in Hz, for the ``duration`` column, if `X` carries none.

    Returns
    -------
    gaps : pandas.DataFrame
        One row per gap, with columns ``trial, channel, start, stop, length``
        (``stop`` is the frame after the last NaN frame; ``length`` is in
        frames) and ``duration`` (seconds; NaN when the rate is unknown).

    See Also
    --------
    GapFiller : Fill the gaps.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.preprocessing import gap_table
    >>> gap_table([np.array([[0.0], [np.nan], [np.nan], [3.0]])], fs=100.0)
       trial  channel  start  stop  length  duration
    0      0        0      1     3       2      0.02
    """
    trials, form = check_trials(None, X, reset=True, allow_nan=True, return_form=True)
    rate = resolve_rate(check_rate(fs), form.fs, who="gap_table", needed=False)
    rows = []
    for i, trial in enumerate(trials):
        channel, start, stop = find_gaps(trial)
        rows.append((np.full(channel.size, i, dtype=np.int64), channel, start, stop))
    trial, channel, start, stop = (np.concatenate(col) for col in zip(*rows))
    length = stop - start
    return pd.DataFrame(
        {
            "trial": trial,
            "channel": channel,
            "start": start,
            "stop": stop,
            "length": length,
            "duration": length / rate if rate else np.full(length.size, np.nan),
        }
    )


class GapFiller(TransformerMixin, BaseEstimator, auto_wrap_output_keys=None):
    """Fill the gaps that occlusions leave in trials, and say how much was filled.

    A motion capture system loses a marker whenever the cameras cannot see it;
    sksew's readers keep such frames as NaN. Each gap (a run of NaN frames in
    one channel) up to `max_gap` long is filled from the channel's finite
    values: by straight lines, a cubic spline, or a shape-preserving cubic.
    Frames before a channel's first value or after its last take that value.
    Longer gaps are kept as NaN, cut out of the trial, or raise, as
    `long_gaps` says. Filling is a per-trial operation: :term:`fit` learns
    nothing from the data but the number of channels and the rate.

    Parameters
    ----------
    method : {"linear", "cubic", "pchip"}, default="linear"
        How gaps are filled: ``"linear"`` interpolation; ``"cubic"``, a cubic
        spline through all finite values (smooth, may overshoot in long
        gaps); ``"pchip"``, a piecewise cubic that never overshoots the values
        either side of a gap.
    max_gap : int or str, default=None
        Longest gap that is filled: a number of frames (int) or a duration
        (``"0.25s"``, ``"200ms"``; needs the rate). ``None`` fills every gap.
    long_gaps : {"keep", "split", "raise"}, default="keep"
        What becomes of gaps longer than `max_gap` (and of channels with no
        value at all): ``"keep"`` leaves them NaN (:class:`LowPassFilter`
        filters around them); ``"split"`` cuts the trial there, so each
        stretch between long gaps becomes a trial of its own (the output then
        has more trials than the input: use it where no per-trial target
        follows, e.g. before a segmenter); ``"raise"`` raises an error naming
        the trial, channel and frames.
    fs : float, default=None
        Sampling rate in Hz. ``None`` takes the rate the trials carry (a
        :class:`~sksew.io.Trials`); it is needed only when `max_gap` is a
        duration.
    warn : bool, default=True
        Whether :meth:`transform` warns with how much it filled, kept and
        split (once per fitted filler, so that model selection does not repeat
        it for every fit and score).

    Attributes
    ----------
    fs_ : float or None
        Sampling rate used, in Hz.
    max_gap_frames_ : int or None
        `max_gap` in frames.
    n_channels_in_ : int
        Number of channels per frame seen during :term:`fit`.
    n_features_in_ : int
        Number of frames of 2-D ``(n_trials, n_frames)`` input seen during
        :term:`fit`. Only defined for that form.

    See Also
    --------
    gap_table : List the gaps of trials.
    sksew.io.to_trials : Turn a tidy frame into trials (``jumps="pad"`` makes
        absent frames NaN for this filler).

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.preprocessing import GapFiller
    >>> x = np.array([[0.0], [np.nan], [2.0], [np.nan], [np.nan], [np.nan], [6.0]])
    >>> GapFiller(max_gap=2, warn=False).fit_transform([x])[0].ravel()
    array([ 0.,  1.,  2., nan, nan, nan,  6.])
    """

    _parameter_constraints: dict = {
        "method": [StrOptions({"linear", "cubic", "pchip"})],
        "max_gap": [Interval(Integral, 1, None, closed="left"), *DURATION_TYPES, None],
        "long_gaps": [StrOptions({"keep", "split", "raise"})],
        "fs": [Interval(Real, 0, None, closed="neither"), None],
        "warn": ["boolean"],
    }

    def __init__(
        self, method="linear", *, max_gap=None, long_gaps="keep", fs=None, warn=True
    ):
        self.method = method
        self.max_gap = max_gap
        self.long_gaps = long_gaps
        self.fs = fs
        self.warn = warn

    def __sklearn_tags__(self):
        """Estimator tags: NaN is this transformer's input.

        Returns
        -------
        tags : sklearn.utils.Tags
            A transformer's tags, with ``input_tags.allow_nan`` set.
        """
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = True
        return tags

    def _max_gap_frames(self, fs):
        return duration_frames(
            self.max_gap, fs, "max_gap", who="GapFiller", integral=True, low=1
        )

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Check the parameters and record the rate and the number of channels.

        Parameters
        ----------
        X : trial collection
            Trials that may hold NaN.
        y : None
            Ignored.

        Returns
        -------
        self : object
            Fitted filler.
        """
        _, form = check_trials(self, X, reset=True, allow_nan=True, return_form=True)
        self.fs_ = resolve_rate(self.fs, form.fs, who="GapFiller", needed=False)
        self.max_gap_frames_ = self._max_gap_frames(self.fs_)
        reset_warned(self)
        return self

    def transform(self, X):
        """Fill the gaps of every trial.

        Parameters
        ----------
        X : trial collection
            Trials with ``n_channels_in_`` channels.

        Returns
        -------
        X_filled : trial collection
            The trials in the form of `X`, gaps up to `max_gap` filled. With
            ``long_gaps="split"`` and a long gap, a :class:`~sksew.io.Trials`
            of the stretches between long gaps, each with the id and frames
            of the trial it came from.
        """
        check_is_fitted(self)
        trials, form = check_trials(
            self, X, reset=False, allow_nan=True, return_form=True
        )
        fs = resolve_rate(self.fs, form.fs, self.fs_, who="GapFiller", needed=False)
        max_gap = self._max_gap_frames(fs)
        filled, gaps = interpolate_gaps(trials, method=self.method, max_gap=max_gap)
        long = ~gaps["filled"]
        if long.any() and self.long_gaps == "raise":
            k = int(np.flatnonzero(long)[0])
            raise ValueError(
                f"Trial {gaps['trial'][k]} channel {gaps['channel'][k]} has a gap "
                f"of {gaps['stop'][k] - gaps['start'][k]} frames (frames "
                f"{gaps['start'][k]}-{gaps['stop'][k] - 1}), longer than max_gap="
                f"{self.max_gap!r} ({int(long.sum())} such gap(s) in all). Raise "
                "max_gap, or pass long_gaps='keep' or 'split'."
            )
        out = restore_form(filled, form, fs=fs)
        n_split = 0
        if long.any() and self.long_gaps == "split":
            out, n_split = self._split(filled, gaps, form)
        if self.warn and gaps["trial"].size:
            warn_once(self, "gaps", self._report(gaps, fs, len(trials), n_split))
        return out

    def _split(self, filled, gaps, form):
        """Cut every trial at its long gaps; the stretches between become trials."""
        source = form.source
        pieces, ids, frames = [], [], []
        long = ~gaps["filled"]
        for i, trial in enumerate(filled):
            mine = long & (gaps["trial"] == i)
            keep = np.ones(trial.shape[0], dtype=bool)
            for a, b in zip(gaps["start"][mine], gaps["stop"][mine]):
                keep[a:b] = False
            edges = np.diff(np.r_[0, keep.astype(np.int8), 0])
            starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
            trial_frames = (
                source.frames[i]
                if source is not None and source.frames is not None
                else np.arange(trial.shape[0])
            )
            has_ids = source is not None and source.ids is not None
            trial_id = source.ids[i] if has_ids else i
            for a, b in zip(starts, stops):
                pieces.append(np.ascontiguousarray(trial[a:b]))
                ids.append(trial_id)
                frames.append(trial_frames[a:b])
        fs = form.fs if form.fs is not None else self.fs_
        return Trials(pieces, fs=fs, ids=ids, frames=frames), len(pieces) - len(filled)

    def _report(self, gaps, fs, n_trials, n_split):
        length = gaps["stop"] - gaps["start"]
        done = gaps["filled"]

        def seconds(n):
            return f" ({n / fs:.3g} s)" if fs else ""

        parts = []
        if done.any():
            parts.append(
                f"filled {int(length[done].sum())} value(s) in {int(done.sum())} "
                f"gap(s) (longest {int(length[done].max())} frames"
                f"{seconds(int(length[done].max()))}) in "
                f"{np.unique(gaps['trial'][done]).size} of {n_trials} trial(s) by "
                f"{self.method} interpolation (at a trial's start or end, the "
                "nearest value held)"
            )
        if (~done).any():
            k = int(np.flatnonzero(~done)[0])
            what = "kept as NaN" if self.long_gaps == "keep" else "cut out"
            parts.append(
                f"{what} {int((~done).sum())} gap(s) longer than max_gap="
                f"{self.max_gap!r} or in channels without any value "
                f"({int(length[~done].sum())} value(s); first: trial "
                f"{gaps['trial'][k]}, channel {gaps['channel'][k]}, frames "
                f"{gaps['start'][k]}-{gaps['stop'][k] - 1})"
            )
        if n_split:
            parts.append(f"the trials became {n_trials + n_split}")
        return "GapFiller " + "; ".join(parts) + ". Pass warn=False to silence this."
