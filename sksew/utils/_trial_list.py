"""A list of trials that also carries their sampling rate and origin."""

import numpy as np

__all__ = ["Trials"]


class Trials(list):
    """A trial collection that carries its sampling rate and where it came from.

    A :class:`list` of ``(n_frames_i, n_channels)`` arrays, accepted wherever a
    trial collection is, that also carries the rate of the recording and, for
    every trial, its ``trial`` id and frame numbers in the tidy frame it came
    from. :func:`sksew.io.to_trials` returns one; sksew's estimators read the
    rate from it, and transformers hand a ``Trials`` back as a ``Trials`` with
    the same rate, so in a :class:`~sklearn.pipeline.Pipeline` the rate reaches
    every step. :func:`sksew.io.labels_to_frame` uses the ids and frames to put
    results back on the tidy frame.

    Only slicing (``trials[1:3]``) keeps the metadata. Any other list operation,
    and scikit-learn's indexing inside cross-validation, gives a plain list:
    there, give the rate as the estimators' ``fs`` parameter.

    Parameters
    ----------
    trials : iterable of array-like, default=()
        The trials.
    fs : float, default=None
        Sampling rate in Hz; ``None`` when unknown.
    ids : array-like of shape (n_trials,), default=None
        The ``trial`` value each trial came from (repeated when a recording
        was split into several trials).
    frames : list of array-like of shape (n_frames_i,), default=None
        The frame number of every frame of every trial.

    Attributes
    ----------
    fs : float or None
        Sampling rate in Hz.
    ids : ndarray of shape (n_trials,) or None
        Trial id of each trial.
    frames : list of ndarray of shape (n_frames_i,) or None
        Int64 frame numbers of each trial.

    See Also
    --------
    sksew.io.to_trials : Build a ``Trials`` from a tidy frame.
    sksew.io.labels_to_frame : Put per-frame results back on the tidy frame.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.io import Trials
    >>> X = Trials([np.zeros((5, 2)), np.ones((3, 2))], fs=120.0)
    >>> X.fs, len(X), X[:1].fs
    (120.0, 2, 120.0)
    """

    def __init__(self, trials=(), *, fs=None, ids=None, frames=None):
        super().__init__(trials)
        from sksew.utils._time import check_rate

        self.fs = check_rate(fs)
        n = len(self)
        if ids is not None:
            ids = np.asarray(ids)
            if ids.shape != (n,):
                raise ValueError(
                    f"ids must hold one value per trial ({n}); got shape {ids.shape}."
                )
        if frames is not None:
            frames = [np.asarray(f, dtype=np.int64) for f in frames]
            if len(frames) != n:
                raise ValueError(
                    f"frames must hold one array per trial ({n}); got {len(frames)}."
                )
            for i, (trial, f) in enumerate(zip(self, frames)):
                if f.shape != (len(trial),):
                    raise ValueError(
                        f"frames[{i}] has {f.shape[0]} values; trial {i} has "
                        f"{len(trial)} frames."
                    )
        self.ids = ids
        self.frames = frames

    def __getitem__(self, key):
        item = super().__getitem__(key)
        if not isinstance(key, slice):
            return item
        return Trials(
            item,
            fs=self.fs,
            ids=None if self.ids is None else self.ids[key],
            frames=None if self.frames is None else self.frames[key],
        )

    def __repr__(self):
        shapes = [getattr(t, "shape", (len(t),)) for t in self[:3]]
        more = ", ..." if len(self) > 3 else ""
        shown = ", ".join(str(s) for s in shapes)
        return f"Trials(n_trials={len(self)}, fs={self.fs!r}, shapes=[{shown}{more}])"

    def with_trials(self, trials):
        """Return other trials of the same frames with this collection's metadata.

        Parameters
        ----------
        trials : list of ndarray of shape (n_frames_i, n_channels_out)
            Trials with the same number of trials and frames (e.g. a
            transformer's output).

        Returns
        -------
        trials : Trials
            `trials` with this collection's rate, ids and frames.

        Examples
        --------
        >>> import numpy as np
        >>> from sksew.io import Trials
        >>> Trials([np.zeros((4, 3))], fs=100.0).with_trials([np.ones((4, 2))]).fs
        100.0
        """
        same = len(trials) == len(self) and all(
            len(a) == len(b) for a, b in zip(trials, self)
        )
        return Trials(
            trials,
            fs=self.fs,
            ids=self.ids if same else None,
            frames=self.frames if same else None,
        )
