"""Zero-phase low-pass filtering of trials."""

from numbers import Integral, Real

import numpy as np
from scipy.signal import butter, sosfiltfilt
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

from sksew.utils._sklearn_compat import Interval, _fit_context
from sksew.utils._time import resolve_rate
from sksew.utils._trials import check_trials, restore_form

__all__ = ["LowPassFilter", "butter_sos", "default_padlen", "filtfilt"]


def butter_sos(cutoff, fs, order):
    """Second-order sections of a Butterworth low-pass filter.

    The one filter design of sksew: :class:`LowPassFilter` and the
    GP-HSMM's `smoothing` both use it.

    Parameters
    ----------
    cutoff : float
        Cut-off (-3 dB of one pass) frequency, in the units of `fs`.
    fs : float
        Sampling frequency (``1.0`` gives `cutoff` in cycles per frame).
    order : int
        Order of the filter (of one pass).

    Returns
    -------
    sos : ndarray of shape (n_sections, 6)
        Second-order sections for :func:`scipy.signal.sosfiltfilt`.

    Examples
    --------
    >>> from sksew.preprocessing._filter import butter_sos
    >>> butter_sos(4.0, 100.0, 4).shape
    (2, 6)
    """
    return butter(order, cutoff, btype="low", fs=fs, output="sos")


def default_padlen(sos):
    """scipy.signal.sosfiltfilt's default padding for `sos`, in frames.

    Parameters
    ----------
    sos : ndarray of shape (n_sections, 6)
        Second-order sections.

    Returns
    -------
    padlen : int
        ``3 * (2 * n_sections + 1 - n_trailing_zero_sections)``.

    Examples
    --------
    >>> from sksew.preprocessing._filter import butter_sos, default_padlen
    >>> default_padlen(butter_sos(4.0, 100.0, 4))
    15
    """
    n_zeros = min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    return 3 * (2 * len(sos) + 1 - n_zeros)


def filtfilt(trial, sos, padlen):
    """Filter one trial forward and backward along its frames (axis 0).

    Parameters
    ----------
    trial : ndarray of shape (n_frames, n_channels)
        Float64 trial with more than `padlen` frames.
    sos : ndarray of shape (n_sections, 6)
        Second-order sections.
    padlen : int
        Frames of odd extension at each end.

    Returns
    -------
    filtered : ndarray of shape (n_frames, n_channels)
        C-contiguous filtered trial.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.preprocessing._filter import butter_sos, filtfilt
    >>> filtfilt(np.ones((20, 1)), butter_sos(4.0, 100.0, 4), 15).round(6).max()
    np.float64(1.0)
    """
    return np.ascontiguousarray(sosfiltfilt(sos, trial, axis=0, padlen=padlen))


def _finite_runs(values):
    """``(start, stop)`` of every run of finite values of a 1-D array."""
    edges = np.diff(np.r_[0, np.isfinite(values).astype(np.int8), 0])
    return zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1))


class LowPassFilter(TransformerMixin, BaseEstimator, auto_wrap_output_keys=None):
    """Zero-phase Butterworth low-pass filter applied to every channel of a trial.

    Each trial is filtered forward and backward along its frames (axis 0) with
    a Butterworth filter in second-order sections [1]_, so the output has no
    phase lag and the effective magnitude response is the square of the
    filter's. This is the 4 Hz low-pass filter the paper applies to all
    fingertip force data before DTW classification [2]_. Trials may have
    different lengths; each is filtered on its own.

    Gaps (NaN frames of occluded markers) stay NaN: every run of finite values
    of a channel is filtered on its own, as if it were a trial. Runs of
    `padlen` frames or fewer are padded less (a run of one frame is kept as it
    is). To filter across the gaps instead, fill them first with
    :class:`GapFiller`. In a NaN-padded 3-D array the padding frames are left
    as NaN.

    The filter has nothing to learn: :term:`fit` only validates the
    parameters and records the rate and the number of channels.

    Parameters
    ----------
    cutoff : float, default=4.0
        Cut-off (-3 dB of one pass) frequency in Hz. Must be below the Nyquist
        frequency ``fs / 2``.
    fs : float, default=None
        Sampling frequency of the trials in Hz (frames per second). ``None``
        takes the rate the trials carry (a :class:`~sksew.io.Trials`, e.g.
        from :func:`sksew.io.to_trials`); a rate that is unknown, or given
        here and carried by the trials but different, is an error.
    order : int, default=4
        Order of the Butterworth filter (of one pass).
    padlen : int, default=None
        Number of frames of odd extension at each end of a trial, as in
        :func:`scipy.signal.sosfiltfilt`. ``None`` uses scipy's default,
        ``3 * (2 * n_sections + 1 - n_trailing_zero_sections)`` (15 frames for
        ``order=4``). A trial without gaps needs more than ``padlen`` frames;
        ``padlen=0`` filters trials of any length at the cost of larger edge
        transients.

    Attributes
    ----------
    fs_ : float
        Sampling rate used, in Hz.
    n_channels_in_ : int
        Number of channels per frame seen during :term:`fit`.
    n_features_in_ : int
        Number of frames of 2-D ``(n_trials, n_frames)`` input seen during
        :term:`fit`. Only defined for that form.

    See Also
    --------
    scipy.signal.sosfiltfilt : The forward-backward filter used per trial.
    sksew.preprocessing.FingerWidthCalibrator : Converts raw sensor output to
        newtons before filtering.
    sksew.preprocessing.GapFiller : Fills gaps before filtering.

    Notes
    -----
    The second-order sections are recomputed from the parameters on every
    call to :meth:`transform` (they cost microseconds), so a fitted filter
    holds no arrays and unpickles safely as a read-only memory map. Outputs
    are trial collections, so ``set_output`` is not offered.

    References
    ----------
    .. [1] S. Butterworth, "On the theory of filter amplifiers", Wireless
       Engineer, 7, 536-541, 1930.
    .. [2] Y. Mo, Y. Nakagawa, K. Nagahama and K. Yamazaki, "Motion
       Measurement and Segmentation Toward Automated Sewing Operations",
       section VI-B.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.preprocessing import LowPassFilter
    >>> t = np.arange(200) / 100.0
    >>> slow, fast = np.sin(2 * np.pi * 1 * t), np.sin(2 * np.pi * 10 * t)
    >>> trial = np.column_stack([slow, fast])  # 1 Hz and 10 Hz channels
    >>> out = LowPassFilter(cutoff=4.0, fs=100.0).fit_transform([trial])
    >>> np.abs(out[0][50:150]).max(axis=0).round(3)  # amplitudes away from the ends
    array([1.   , 0.002])
    """

    _parameter_constraints: dict = {
        "cutoff": [Interval(Real, 0, None, closed="neither")],
        "fs": [Interval(Real, 0, None, closed="neither"), None],
        "order": [Interval(Integral, 1, None, closed="left")],
        "padlen": [Interval(Integral, 0, None, closed="left"), None],
    }

    def __init__(self, cutoff=4.0, *, fs=None, order=4, padlen=None):
        self.cutoff = cutoff
        self.fs = fs
        self.order = order
        self.padlen = padlen

    def __sklearn_tags__(self):
        """Estimator tags: gaps (NaN) are filtered around.

        Returns
        -------
        tags : sklearn.utils.Tags
            A transformer's tags, with ``input_tags.allow_nan`` set.
        """
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = True
        return tags

    def _sos(self, fs):
        """Second-order sections of the filter, after checking ``cutoff < fs/2``."""
        nyquist = fs / 2
        if not self.cutoff < nyquist:
            raise ValueError(
                f"cutoff must be below the Nyquist frequency fs/2={nyquist:g} Hz; "
                f"got cutoff={self.cutoff!r}."
            )
        return butter_sos(self.cutoff, fs, self.order)

    def _padlen(self, sos):
        return default_padlen(sos) if self.padlen is None else int(self.padlen)

    def _frames_needed(self, fs):
        """Fewest frames of a trial without gaps that the filter takes at `fs`."""
        return self._padlen(self._sos(fs)) + 1

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Check the parameters and record the rate and the number of channels.

        Parameters
        ----------
        X : trial collection
            List of ``(n_frames_i, n_channels)`` arrays (or a
            :class:`~sksew.io.Trials`), NaN-padded
            ``(n_trials, n_frames, n_channels)`` array, or
            ``(n_trials, n_frames)`` array of univariate trials.
        y : None
            Ignored.

        Returns
        -------
        self : object
            Fitted filter.
        """
        _, form = check_trials(self, X, reset=True, allow_nan=True, return_form=True)
        self.fs_ = resolve_rate(
            self.fs, form.fs, who="LowPassFilter", needed="its cut-off is in Hz"
        )
        self._sos(self.fs_)
        return self

    def transform(self, X):
        """Filter every channel of every trial, forward and backward.

        Parameters
        ----------
        X : trial collection
            Trials with ``n_channels_in_`` channels, each with more than
            ``padlen`` frames.

        Returns
        -------
        X_filtered : trial collection
            Filtered trials in the form of `X` (a list for a list, a
            :class:`~sksew.io.Trials` for a ``Trials``, a NaN-padded 3-D array
            for a 3-D array, a 2-D array for 2-D input); gaps stay NaN.
        """
        check_is_fitted(self)
        sos = self._sos(self.fs_)
        padlen = self._padlen(sos)
        trials, form = check_trials(
            self,
            X,
            reset=False,
            allow_nan=True,
            usable_frames=padlen + 1,
            return_form=True,
        )
        resolve_rate(self.fs, form.fs, self.fs_, who="LowPassFilter", needed=True)
        filtered = []
        for i, trial in enumerate(trials):
            gappy = np.isnan(trial).any()
            if trial.shape[0] <= padlen and not gappy:
                raise ValueError(
                    f"Trial {i} has {trial.shape[0]} frame(s); LowPassFilter with "
                    f"order={self.order} and padlen={padlen} needs at least "
                    f"{padlen + 1} frames per trial. Use longer trials or a smaller "
                    "padlen."
                )
            filtered.append(
                self._filter_gappy(trial, sos, padlen)
                if gappy
                else filtfilt(trial, sos, padlen)
            )
        return restore_form(filtered, form, fs=self.fs_)

    @staticmethod
    def _filter_gappy(trial, sos, padlen):
        """Filter each run of finite values of each channel on its own."""
        out = np.full_like(trial, np.nan)
        for ch in range(trial.shape[1]):
            for a, b in _finite_runs(trial[:, ch]):
                run = trial[a:b, ch : ch + 1]
                out[a:b, ch : ch + 1] = (
                    run if b - a < 2 else filtfilt(run, sos, min(padlen, b - a - 1))
                )
        return out
