"""Zero-phase low-pass filtering of trials."""

from numbers import Integral, Real

import numpy as np
from scipy.signal import butter, sosfiltfilt
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

from sksew.utils._sklearn_compat import Interval, _fit_context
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


class LowPassFilter(TransformerMixin, BaseEstimator, auto_wrap_output_keys=None):
    """Zero-phase Butterworth low-pass filter applied to every channel of a trial.

    Each trial is filtered forward and backward along its frames (axis 0) with
    a Butterworth filter in second-order sections [1]_, so the output has no
    phase lag and the effective magnitude response is the square of the
    filter's. This is the 4 Hz low-pass filter the paper applies to all
    fingertip force data before DTW classification [2]_. Trials may have
    different lengths; each is filtered on its own. In a NaN-padded 3-D array
    the padding frames are left as NaN.

    The filter has nothing to learn: :term:`fit` only validates the
    parameters and records the number of channels.

    Parameters
    ----------
    cutoff : float, default=4.0
        Cut-off (-3 dB of one pass) frequency in Hz. Must be below the Nyquist
        frequency ``fs / 2``.
    fs : float, default=100.0
        Sampling frequency of the trials in Hz (frames per second). The default
        suits a force sensor logged at 100 Hz; pass ``fs=120.0`` for the V120
        motion capture frames.
    order : int, default=4
        Order of the Butterworth filter (of one pass).
    padlen : int, default=None
        Number of frames of odd extension at each end of a trial, as in
        :func:`scipy.signal.sosfiltfilt`. ``None`` uses scipy's default,
        ``3 * (2 * n_sections + 1 - n_trailing_zero_sections)`` (15 frames for
        ``order=4``). A trial needs more than ``padlen`` frames; ``padlen=0``
        filters trials of any length at the cost of larger edge transients.

    Attributes
    ----------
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
        "fs": [Interval(Real, 0, None, closed="neither")],
        "order": [Interval(Integral, 1, None, closed="left")],
        "padlen": [Interval(Integral, 0, None, closed="left"), None],
    }

    def __init__(self, cutoff=4.0, *, fs=100.0, order=4, padlen=None):
        self.cutoff = cutoff
        self.fs = fs
        self.order = order
        self.padlen = padlen

    def _sos(self):
        """Second-order sections of the filter, after checking ``cutoff < fs/2``."""
        nyquist = self.fs / 2
        if not self.cutoff < nyquist:
            raise ValueError(
                f"cutoff must be below the Nyquist frequency fs/2={nyquist:g} Hz; "
                f"got cutoff={self.cutoff!r}."
            )
        return butter_sos(self.cutoff, self.fs, self.order)

    def _padlen(self, sos):
        return default_padlen(sos) if self.padlen is None else int(self.padlen)

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Check the parameters and record the number of channels.

        Parameters
        ----------
        X : trial collection
            List of ``(n_frames_i, n_channels)`` arrays, NaN-padded
            ``(n_trials, n_frames, n_channels)`` array, or
            ``(n_trials, n_frames)`` array of univariate trials.
        y : None
            Ignored.

        Returns
        -------
        self : object
            Fitted filter.
        """
        check_trials(self, X, reset=True)
        self._sos()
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
            NaN-padded 3-D array for a 3-D array, a 2-D array for 2-D input).
        """
        check_is_fitted(self)
        trials, form = check_trials(self, X, reset=False, return_form=True)
        sos = self._sos()
        padlen = self._padlen(sos)
        for i, trial in enumerate(trials):
            if trial.shape[0] <= padlen:
                raise ValueError(
                    f"Trial {i} has {trial.shape[0]} frame(s); LowPassFilter with "
                    f"order={self.order} and padlen={padlen} needs at least "
                    f"{padlen + 1} frames per trial. Use longer trials or a smaller "
                    "padlen."
                )
        filtered = [filtfilt(trial, sos, padlen) for trial in trials]
        return restore_form(filtered, form)
