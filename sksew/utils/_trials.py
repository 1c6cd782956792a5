"""Validation and conversion of trial collections.

This is the one module that decides what a trial collection is. Estimators call
:func:`check_trials` on every input, :func:`restore_form` to hand transformed
trials back in the form they came in, and :func:`pack_trials` to give ragged
trials to numba kernels as one contiguous block.

It also holds what several estimators do to trials on their way in and out:
:func:`interpolate_gaps` fills occluded frames, :func:`restore_labels` gives
per-frame labels back in the input's form.

The accepted forms (see ``docs/development.rst``):

* a list (or tuple) of 2-D arrays ``(n_frames_i, n_channels)``: variable-length
  trials, the natural form;
* a list of 1-D sequences ``(n_frames_i,)``: univariate trials; when they all
  have the same length the list is read as the 2-D form below;
* a 3-D array ``(n_trials, n_frames, n_channels)``: tslearn's convention, the
  shorter trials padded with NaN at the end;
* a 2-D array ``(n_trials, n_frames)``: equal-length univariate trials (what
  scikit-learn's ``check_estimator`` sends).
"""

from dataclasses import dataclass
from numbers import Number

import numpy as np

from sksew.utils._sklearn_compat import validate_data
from sksew.utils._trial_list import Trials

__all__ = [
    "TrialForm",
    "carried_rate",
    "check_class_targets",
    "check_frame_targets",
    "check_trials",
    "pack_trials",
    "interpolate_gaps",
    "restore_form",
    "restore_labels",
    "trial_offsets",
]

_FORMS = ("list", "list1d", "padded", "univariate")


@dataclass(frozen=True)
class TrialForm:
    """How a trial collection was given, so outputs can be given back alike.

    Attributes
    ----------
    kind : {"list", "list1d", "padded", "univariate"}
        ``"list"``: list of 2-D arrays; ``"list1d"``: list of 1-D arrays of
        different lengths; ``"padded"``: 3-D NaN-padded array;
        ``"univariate"``: 2-D array of equal-length univariate trials.
    n_frames : int or None
        Padded length of the 3-D form (``None`` for the other forms).
    fs : float or None
        Sampling rate carried by the input (a :class:`~sksew.io.Trials`).
    source : Trials or None
        The input itself when it was a :class:`~sksew.io.Trials`, so that
        :func:`restore_form` can hand its rate and origin on.
    """

    kind: str
    n_frames: int | None = None
    fs: float | None = None
    source: Trials | None = None


def _name(estimator):
    return "input" if estimator is None else type(estimator).__name__


def _is_scalar(value):
    return isinstance(value, Number | np.generic | str | bytes)


def _check_not_a_frame(X, name):
    """Point a tidy or wide DataFrame at sksew.io.to_trials."""
    columns = getattr(X, "columns", None)
    if columns is None or not hasattr(X, "dtypes"):
        return
    cols = [str(c) for c in columns]
    tidy = {"trial", "frame", "marker", "sensor"} & set(cols)
    numeric = all(getattr(dt, "kind", "O") in "biuf" for dt in X.dtypes)
    if tidy or not numeric:
        kind = "a tidy DataFrame" if tidy else "a DataFrame with non-numeric columns"
        raise TypeError(
            f"{name} got {kind} (columns {cols[:8]}{'...' if len(cols) > 8 else ''}), "
            "but it takes a trial collection: a list of (n_frames, n_channels) "
            "arrays. Build one with sksew.io.to_trials(df, names=[...]) (one trial "
            "per value of the 'trial' column, the chosen markers' or sensors' "
            "channels side by side), or pass [df.to_numpy()] for a wide frame "
            "that is one trial."
        )


def _unmask(X):
    """A masked array (or list of them) with its masked values as NaN."""
    if isinstance(X, np.ma.MaskedArray):
        return np.ma.filled(X.astype(np.float64), np.nan)
    if isinstance(X, list | tuple) and any(isinstance(t, np.ma.MaskedArray) for t in X):
        out = [_unmask(t) for t in X]
        return X.with_trials(out) if isinstance(X, Trials) else out
    return X


def carried_rate(X):
    """The sampling rate a trial collection carries, or None.

    Parameters
    ----------
    X : trial collection
        Any accepted form.

    Returns
    -------
    fs : float or None
        ``X.fs`` for a :class:`~sksew.io.Trials`, else ``None``.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.io import Trials
    >>> from sksew.utils._trials import carried_rate
    >>> carried_rate(Trials([np.zeros((3, 1))], fs=50.0)), carried_rate([[0, 1]])
    (50.0, None)
    """
    return X.fs if isinstance(X, Trials) else None


def _detect(X):
    """Return the form of ``X`` without converting it."""
    if isinstance(X, list | tuple):
        if len(X) == 0:
            raise ValueError(
                "A trial collection needs at least one trial; got an empty "
                f"{type(X).__name__}."
            )
        first = X[0]
        if _is_scalar(first):
            # A flat list of numbers is one 1-D array, not a collection.
            return "array"
        ndims = set()
        try:
            for trial in X:
                # An ndarray first: the isinstance checks of _is_scalar (an
                # abstract class among them) cost more than the rest of the
                # validation of a thousand short trials.
                if type(trial) is np.ndarray:
                    ndims.add(trial.ndim)
                else:
                    ndims.add(0 if _is_scalar(trial) else np.ndim(trial))
        except ValueError:  # a ragged nested list: each trial is checked later
            return "list"
        if ndims == {1}:
            lengths = {len(trial) for trial in X}
            return "univariate-list" if len(lengths) == 1 else "list1d"
        return "list"
    return "array"


def _as_float_trial(trial, index, estimator):
    try:
        arr = np.asarray(trial, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"Trial {index} is not numeric: {exc}. Every trial must hold numbers "
            f"(int or float) for {_name(estimator)}."
        ) from None
    return arr


def _check_finite(trial, index, estimator, allow_nan):
    """Raise for inf (always) and NaN (unless allowed), naming trial and frame."""
    if np.isfinite(trial).all():
        return
    bad_inf = np.isinf(trial).any(axis=1)
    if bad_inf.any():
        frame = int(np.flatnonzero(bad_inf)[0])
        raise ValueError(
            f"Trial {index} contains inf at frame {frame} "
            f"({int(bad_inf.sum())} frame(s) in all). {_name(estimator)} needs "
            "finite values; replace or drop the bad frames."
        )
    if not allow_nan:
        bad_nan = np.isnan(trial).any(axis=1)
        frame = int(np.flatnonzero(bad_nan)[0])
        raise ValueError(
            f"Trial {index} contains NaN at frame {frame} "
            f"({int(bad_nan.sum())} frame(s) in all). {_name(estimator)} does not "
            "accept missing values inside a trial (NaN is allowed only as end "
            "padding of a 3-D array); interpolate the gaps or cut the trial."
        )


def _writeable(trial):
    """``trial`` as a writeable C-contiguous float64 array (a copy if need be).

    The kernels compile once per array type, and a read-only array
    (memory-mapped, a pandas view, ``setflags(write=False)``) is a type of its
    own: it would compile them again (2 s for ``dtw`` on first use).
    """
    trial = np.ascontiguousarray(trial, dtype=np.float64)
    return trial if trial.flags.writeable else trial.copy()


def _array_trials(X, padded):
    """Trials, packed values and lengths of a 3-D float64 array, at once.

    ``padded``: each trial ends at its last frame with a non-NaN value
    (trailing frames NaN in every channel are padding); otherwise every trial
    has every frame. The trials are views of ``X`` made C-contiguous once,
    and the packed values a view of it when no trial is padded. A loop over
    the trials took 4 us a trial (2000 trials of 24 frames: 7.9 ms). A
    read-only array is copied (:func:`_writeable`).
    """
    X = _writeable(X)
    n, n_frames, d = X.shape
    # Padding ends a trial, so none is padded when no last frame is all NaN.
    if not padded or n_frames == 0 or not np.isnan(X[:, -1]).all(axis=1).any():
        lengths = np.full(n, n_frames, dtype=np.int64)
        return list(X), X.reshape(n * n_frames, d), lengths
    has_value = ~np.isnan(X).all(axis=2)
    lengths = n_frames - np.argmax(has_value[:, ::-1], axis=1)
    lengths[~has_value.any(axis=1)] = 0
    lengths = lengths.astype(np.int64)
    # Some trial is padded here (its last frame is all NaN).
    stacked = X[np.arange(n_frames) < lengths[:, np.newaxis]]
    trials = [trial[:length] for trial, length in zip(X, lengths.tolist())]
    return trials, stacked, lengths


def _to_trial_list(X, kind, estimator):
    """Convert ``X`` of a detected kind into a list of float64 2-D arrays."""
    if kind == "list":
        trials = []
        for i, trial in enumerate(X):
            arr = _as_float_trial(trial, i, estimator)
            if arr.ndim == 1:
                arr = arr[:, np.newaxis]
            if arr.ndim != 2:
                raise ValueError(
                    f"Trial {i} has {arr.ndim} dimensions; each trial must be a "
                    "2-D array (n_frames, n_channels) or a 1-D array (n_frames,)."
                )
            trials.append(arr)
        return trials
    if kind == "list1d":
        return [
            _as_float_trial(t, i, estimator)[:, np.newaxis] for i, t in enumerate(X)
        ]
    raise AssertionError(f"unknown kind {kind!r}")  # pragma: no cover


def check_trials(
    estimator,
    X,
    y=None,
    *,
    reset,
    allow_nan=False,
    min_frames=1,
    usable_frames=None,
    return_form=False,
    return_packed=False,
):
    """Validate a trial collection and return it as a list of 2-D arrays.

    Parameters
    ----------
    estimator : estimator instance or None
        The estimator validating the input; it receives ``n_channels_in_``
        (and ``n_features_in_`` for 2-D input) when ``reset=True``. ``None``
        validates without touching any estimator (for functions).
    X : trial collection
        List of ``(n_frames_i, n_channels)`` arrays (or a
        :class:`~sksew.io.Trials`), list of 1-D arrays, NaN-padded
        ``(n_trials, n_frames, n_channels)`` array, or ``(n_trials, n_frames)``
        array of univariate trials. Masked values of numpy masked arrays are
        read as NaN.
    y : array-like of shape (n_trials,), default=None
        One target per trial, validated and returned beside the trials.
    reset : bool
        Whether this call learns the input's shape (``fit``) or checks it
        against what was learnt (every other method).
    allow_nan : bool, default=False
        Whether NaN may appear inside a trial (occlusion). Trailing frames that
        are NaN in every channel of a 3-D array are padding either way.
    min_frames : int, default=1
        Fewest frames a trial may have.
    usable_frames : int, default=None
        Fewest frames the estimator can make use of in a trial. A 2-D array
        that, read as ``(n_trials, n_frames)``, has fewer frames per trial is
        an error that names the other reading (one multichannel trial passed
        bare). ``None`` means `min_frames`.
    return_form : bool, default=False
        Whether to also return the :class:`TrialForm` of ``X``.
    return_packed : bool, default=False
        Whether to also return the trials packed as :func:`pack_trials` packs
        them: the validation stacks them anyway, so a caller that needs them
        packed saves a second copy.

    Returns
    -------
    trials : list of ndarray of shape (n_frames_i, n_channels)
        Writeable C-contiguous float64 arrays, one per trial, in input order
        (a read-only one is copied).
    y : ndarray of shape (n_trials,)
        Only when ``y`` is given.
    form : TrialForm
        Only when ``return_form=True``.
    values, offsets : ndarray
        Only when ``return_packed=True``: the output of
        :func:`pack_trials` for ``trials``.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.utils._trials import check_trials
    >>> trials = check_trials(None, [np.zeros((3, 2)), np.ones((5, 2))], reset=True)
    >>> [t.shape for t in trials]
    [(3, 2), (5, 2)]
    """
    try:
        return _check_trials(
            estimator, X, y, reset, allow_nan, min_frames, usable_frames, return_form,
            return_packed,
        )  # fmt: skip
    except OverflowError:
        raise ValueError(
            f"X holds a number too large for a float64 (beyond about 1.8e308) for "
            f"{_name(estimator)}; every value must be a finite float."
        ) from None


_FLOAT64 = np.dtype(np.float64)


def _plain_trials(X):
    """Whether ``X`` is a list (a tuple, a :class:`~sksew.io.Trials`) of
    writeable C-contiguous float64 2-D arrays.

    Such a collection is already what :func:`check_trials` returns (its
    conversions would hand back the same arrays), so only the checks of the
    channels, lengths and values remain (1000 trials of 24 frames and 3
    channels: 1.5-1.9 ms for all of :func:`check_trials`, 4.3 ms the general
    way).
    Exact ``np.ndarray`` only (a masked array or another subclass takes the
    general path, and so does a read-only array: see :func:`_writeable`).
    The dtype is compared by identity first (NumPy's own float64), then by
    value: an array unpickled (``pickle``, ``joblib.load``) has a float64
    dtype of its own, and took the general path (1029 trials of 24 frames:
    4.4 ms, against 1.0-1.6 ms).
    """
    if type(X) not in (list, tuple, Trials) or not X:
        return False
    ndarray, f8 = np.ndarray, _FLOAT64
    for t in X:
        if (
            type(t) is not ndarray
            or (t.dtype is not f8 and t.dtype != f8)
            or t.ndim != 2
            or not (flags := t.flags).c_contiguous
            or not flags.writeable
        ):
            return False
    return True


def _check_trials(
    estimator, X, y, reset, allow_nan, min_frames, usable_frames, return_form,
    return_packed,
):  # fmt: skip
    name = _name(estimator)
    if _plain_trials(X):
        # Kind "list", every conversion the identity (see _plain_trials); a
        # Trials (what sksew.io.to_trials returns) keeps its rate and origin.
        _forget_features(estimator, reset)
        source = X if type(X) is Trials else None
        form = TrialForm("list", fs=carried_rate(source), source=source)
        return _checked_trials(
            estimator,
            list(X),
            y,
            form,
            reset,
            allow_nan,
            min_frames,
            return_form,
            return_packed,
            plain=True,
        )
    _check_not_a_frame(X, name)
    source = X if isinstance(X, Trials) else None
    X = _unmask(X)
    kind = _detect(X)
    if kind == "univariate-list":
        X, kind = np.asarray(X, dtype=object), "array"
        try:
            X = X.astype(np.float64)
        except (TypeError, ValueError):
            pass  # validate_data below gives the standard message
    if kind == "array":
        ndim = getattr(X, "ndim", None)
        if ndim is None:
            X = np.asarray(X)
            ndim = X.ndim
        if ndim == 3:
            kind = "padded"
            try:
                X = np.asarray(X, dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise ValueError(
                    f"The 3-D trial array is not numeric: {exc}."
                ) from None
            if X.shape[0] == 0:
                raise ValueError("A trial collection needs at least one trial; got 0.")
        elif ndim == 2:
            # Tabular path: scikit-learn's own validation, so the common checks'
            # messages (sparse input, feature counts) are the usual ones.
            kwargs = dict(
                reset=reset,
                dtype=np.float64,
                ensure_all_finite=False,
                ensure_min_features=1,
            )
            if estimator is None:
                from sklearn.utils import check_array

                X = check_array(X, dtype=np.float64, ensure_all_finite=False)
            elif y is None:
                X = validate_data(estimator, X, **kwargs)
            else:
                X, y = validate_data(estimator, X, y, **kwargs)
            kind = "univariate"
            _check_univariate_reading(X, name, max(min_frames, usable_frames or 1))
        elif ndim < 2:
            shape = np.shape(X)
            raise ValueError(
                f"{name} got a {ndim}-D array of shape {shape}, but a trial "
                "collection holds trials. Reshape your data: for one univariate "
                f"trial of {shape[0] if shape else 1} frames pass [x] (or "
                "x.reshape(1, -1)); for several trials pass a list of arrays, or a "
                "2-D array of shape (n_trials, n_frames)."
            )
        else:
            raise ValueError(
                f"A trial array must be 2-D (n_trials, n_frames) or 3-D "
                f"(n_trials, n_frames, n_channels); got {ndim} dimensions."
            )
    form = TrialForm(
        kind,
        X.shape[1] if kind == "padded" else None,
        fs=carried_rate(source),
        source=source if kind in ("list", "list1d") else None,
    )

    if kind in ("univariate", "padded"):
        # Every trial at once (a view each), not trial by trial.
        trials, stacked, lengths = _array_trials(
            X[:, :, np.newaxis] if kind == "univariate" else X, kind == "padded"
        )
        if kind == "padded":
            _forget_features(estimator, reset)
        return _checked_trials(
            estimator, trials, y, form, reset, allow_nan, min_frames, return_form,
            return_packed, plain=True, stacked=stacked, lengths=lengths,
        )  # fmt: skip
    trials = _to_trial_list(X, kind, estimator)
    _forget_features(estimator, reset)
    return _checked_trials(
        estimator, trials, y, form, reset, allow_nan, min_frames, return_form,
        return_packed,
    )  # fmt: skip


def _forget_features(estimator, reset):
    """A list or a 3-D array has no fixed number of columns: forget those of
    a previous 2-D fit."""
    if estimator is not None and reset and hasattr(estimator, "n_features_in_"):
        del estimator.n_features_in_


def _checked_trials(
    estimator, trials, y, form, reset, allow_nan, min_frames, return_form,
    return_packed, plain=False, stacked=None, lengths=None,
):  # fmt: skip
    """The checks of :func:`check_trials` on a list of 2-D float arrays.

    ``plain``: the trials are C-contiguous float64 arrays already
    (:func:`_plain_trials`). ``stacked``, ``lengths``: their values packed
    and their lengths, when the caller has them (:func:`_array_trials`).
    """
    name = _name(estimator)
    kind = form.kind
    # One check of every value and every length at once; the per-trial checks
    # below, which name the trial and frame, run only when something is
    # wrong. Trials of other channel counts do not stack (counting them first
    # took 0.2 us a trial).
    try:
        if stacked is None:
            stacked = np.concatenate(trials, axis=0)
    except ValueError:
        channel_counts = [t.shape[1] for t in trials]
        if len(set(channel_counts)) == 1:
            raise
        shown = channel_counts if len(channel_counts) <= 10 else "..."
        first_odd = next(
            i for i, c in enumerate(channel_counts) if c != channel_counts[0]
        )
        raise ValueError(
            "All trials must have the same number of channels; got "
            f"{shown} (trial {first_odd} has {channel_counts[first_odd]}, trial 0 "
            f"has {channel_counts[0]}). Select the same markers and channels for "
            "every trial (sksew.io.to_trials does)."
        ) from None
    finite = bool(np.isfinite(stacked).all())
    if lengths is None:
        lengths = np.fromiter(map(len, trials), np.int64, len(trials))
    short = lengths.min() < max(min_frames, 1)
    for i, trial in enumerate(trials if short or not finite else ()):
        if trial.shape[0] == 0:
            raise ValueError(
                f"Trial {i} has no frames. Remove empty trials before calling {name}."
            )
        if trial.shape[0] < min_frames:
            raise ValueError(
                f"Trial {i} has {trial.shape[0]} frame(s); {name} needs at least "
                f"{min_frames} per trial."
            )
        if not finite:
            _check_finite(trial, i, estimator, allow_nan)
    if not plain:
        trials = [_writeable(t) for t in trials]

    n_channels = trials[0].shape[1]
    if estimator is not None:
        if reset:
            estimator.n_channels_in_ = n_channels
        elif (
            hasattr(estimator, "n_channels_in_")
            and n_channels != estimator.n_channels_in_
        ):
            raise ValueError(
                f"X has {n_channels} channel(s), but {name} was fitted with "
                f"{estimator.n_channels_in_} channel(s)."
            )

    out = [trials]
    if y is not None:
        if kind != "univariate":
            y = _check_trial_targets(y, len(trials))
        out.append(y)
    if return_form:
        out.append(form)
    if return_packed:
        out += [np.ascontiguousarray(stacked, dtype=np.float64), trial_offsets(lengths)]
    return out[0] if len(out) == 1 else tuple(out)


def _check_univariate_reading(X, name, usable):
    """A 2-D array too short as (n_trials, n_frames) is likely one bare trial."""
    n_trials, n_frames = X.shape
    if n_frames >= usable:
        return
    raise ValueError(
        f"{name} read X of shape {X.shape} as {n_trials} univariate trials of "
        f"{n_frames} frame(s) each ({n_frames} feature(s) per row, scikit-learn's "
        f"(n_trials, n_frames) form), but it needs at least {usable} frames per "
        f"trial. If X is one trial of {n_trials} frames and {n_frames} channels, "
        "pass it in a list: [X]."
    )


def _check_trial_targets(y, n_trials):
    from sklearn.utils.validation import column_or_1d

    # A 1-D array of numbers, booleans or strings is what column_or_1d would
    # return (it costs more than the validation of a few trials).
    if type(y) is not np.ndarray or y.ndim != 1 or y.dtype.kind not in "biufU":
        y = column_or_1d(y, warn=True)
    if len(y) != n_trials:
        raise ValueError(
            f"y must have one value per trial; got {len(y)} values for "
            f"{n_trials} trials."
        )
    return y


def check_class_targets(y):
    """Check that targets from :func:`check_trials` are class labels.

    scikit-learn's ``check_classification_targets``, which a 1-D array of
    integers, booleans or strings always passes (it costs more than the
    validation of a few trials), so such an array skips it. Float and object
    labels go through it, with its messages.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.utils._trials import check_class_targets
    >>> check_class_targets(np.array(["one", "several"]))
    """
    if y.ndim == 1 and y.dtype.kind in "biuU":
        return
    from sklearn.utils.multiclass import check_classification_targets

    check_classification_targets(y)


def check_frame_targets(y, trials):
    """Validate per-frame targets against validated trials.

    Parameters
    ----------
    y : array-like
        Either one value per trial (broadcast over the trial's frames), or one
        value per frame: a list of 1-D arrays of the trials' lengths, or an
        array ``(n_trials, n_frames)`` when all trials have ``n_frames``.
    trials : list of ndarray of shape (n_frames_i, n_channels)
        Output of :func:`check_trials`.

    Returns
    -------
    targets : list of ndarray of shape (n_frames_i,)
        Float64 targets, one array per trial.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.utils._trials import check_frame_targets
    >>> [t.tolist() for t in check_frame_targets([1.0, 2.0], [np.zeros((2, 1))] * 2)]
    [[1.0, 1.0], [2.0, 2.0]]
    """
    if y is None:
        raise ValueError(
            "This estimator requires y to be passed, but the target y is None."
        )
    n_trials = len(trials)
    lengths = [t.shape[0] for t in trials]
    if isinstance(y, list | tuple) and len(y) and not _is_scalar(y[0]):
        if len(y) != n_trials:
            raise ValueError(
                f"y must have one entry per trial; got {len(y)} for {n_trials} trials."
            )
        targets = []
        for i, (target, n) in enumerate(zip(y, lengths, strict=True)):
            target = np.asarray(target, dtype=np.float64).reshape(-1)
            if target.shape[0] != n:
                raise ValueError(
                    f"y for trial {i} has {target.shape[0]} values; the trial has "
                    f"{n} frames."
                )
            targets.append(target)
    else:
        arr = np.asarray(y, dtype=np.float64)
        if arr.ndim == 1 or (arr.ndim == 2 and arr.shape[1] == 1 and n_trials > 1):
            arr = arr.reshape(-1)
            if arr.shape[0] != n_trials:
                raise ValueError(
                    f"y must have one value per trial or one per frame; got "
                    f"{arr.shape[0]} values for {n_trials} trials."
                )
            targets = [np.full(n, value) for n, value in zip(lengths, arr, strict=True)]
        elif arr.ndim == 2:
            if (
                arr.shape[0] != n_trials
                or len(set(lengths)) != 1
                or arr.shape[1] != lengths[0]
            ):
                raise ValueError(
                    f"y of shape {arr.shape} matches neither one value per trial "
                    f"({n_trials},) nor one per frame ({n_trials}, {lengths[0]})."
                )
            targets = list(arr)
        else:
            raise ValueError(f"y must be 1-D or 2-D; got {arr.ndim} dimensions.")
    for i, target in enumerate(targets):
        if not np.isfinite(target).all():
            frame = int(np.flatnonzero(~np.isfinite(target))[0])
            raise ValueError(
                f"y for trial {i} is not finite (NaN or inf) at frame {frame}."
            )
    return [np.ascontiguousarray(t) for t in targets]


def restore_form(trials, form, fs=None):
    """Give transformed trials back in the form the input came in.

    Parameters
    ----------
    trials : list of ndarray of shape (n_frames_i, n_channels_out)
        Transformed trials.
    form : TrialForm
        The form returned by :func:`check_trials` for the input.
    fs : float, default=None
        The rate the transformer used: a list comes back as a
        :class:`~sksew.io.Trials` carrying it, so the next step of a pipeline
        receives it.

    Returns
    -------
    X_out : list of ndarray or ndarray
        A list for list input (1-D arrays for ``"list1d"`` when one channel
        comes out; a :class:`~sksew.io.Trials` with the input's rate for a
        ``Trials``), a NaN-padded 3-D array for 3-D input, and a 2-D array for
        2-D input when one channel comes out (a 3-D array otherwise).

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.utils._trials import TrialForm, restore_form
    >>> restore_form([np.ones((2, 1)), np.ones((3, 1))], TrialForm("padded", 4)).shape
    (2, 4, 1)
    """
    if form.kind not in _FORMS:
        raise ValueError(f"form.kind must be one of {_FORMS}; got {form.kind!r}.")
    n_out = trials[0].shape[1] if trials else 0
    if form.kind in ("list", "list1d"):
        if form.kind == "list1d" and n_out == 1:
            trials = [t[:, 0] for t in trials]
        if form.source is not None:
            return form.source.with_trials(trials)
        return list(trials) if fs is None else Trials(trials, fs=fs)
    lengths = {t.shape[0] for t in trials}
    if form.kind == "univariate" and n_out == 1 and len(lengths) == 1:
        return np.stack([t[:, 0] for t in trials])
    n_frames = max(max(lengths), form.n_frames or 0)
    out = np.full((len(trials), n_frames, n_out), np.nan)
    for i, trial in enumerate(trials):
        out[i, : trial.shape[0]] = trial
    return out


def pack_trials(trials, lengths=None):
    """Stack ragged trials into one block for numba kernels.

    Parameters
    ----------
    trials : list of ndarray of shape (n_frames_i, n_channels)
        Validated trials (output of :func:`check_trials`).
    lengths : ndarray of shape (n_trials,), default=None
        Their numbers of frames, when the caller has them.

    Returns
    -------
    values : ndarray of shape (sum(n_frames_i), n_channels)
        All frames, trial after trial, float64 and C-contiguous.
    offsets : ndarray of shape (n_trials + 1,)
        Int64 start of each trial in ``values``; trial ``i`` is
        ``values[offsets[i]:offsets[i + 1]]``.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.utils._trials import pack_trials
    >>> values, offsets = pack_trials([np.zeros((2, 1)), np.ones((3, 1))])
    >>> values.shape, offsets.tolist()
    ((5, 1), [0, 2, 5])
    """
    if lengths is None:
        lengths = [t.shape[0] for t in trials]
    values = np.ascontiguousarray(np.concatenate(trials, axis=0), dtype=np.float64)
    return values, trial_offsets(lengths)


def trial_offsets(lengths):
    """Int64 start of each of trials of these lengths when packed, and the end.

    The ``offsets`` of :func:`pack_trials`: ``offsets[i]`` is the sum of the
    first ``i`` lengths.

    Examples
    --------
    >>> from sksew.utils._trials import trial_offsets
    >>> trial_offsets([2, 3]).tolist()
    [0, 2, 5]
    """
    offsets = np.zeros(len(lengths) + 1, dtype=np.int64)
    np.cumsum(lengths, out=offsets[1:])
    return offsets


def restore_labels(labels, form):
    """Give per-frame labels back in the form the input came in.

    Parameters
    ----------
    labels : list of ndarray of shape (n_frames_i,)
        Integer labels of every frame of every trial.
    form : TrialForm
        The form returned by :func:`check_trials` for the input.

    Returns
    -------
    labels : list of ndarray or ndarray
        An array of shape ``(n_trials, n_frames)`` for 2-D input of equal-length
        trials; the list otherwise.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.utils._trials import TrialForm, restore_labels
    >>> restore_labels([np.zeros(3, int), np.ones(3, int)], TrialForm("univariate"))
    array([[0, 0, 0],
           [1, 1, 1]])
    """
    if form.kind == "univariate" and len({len(lab) for lab in labels}) == 1:
        return np.stack(labels)
    return labels


_GAP_METHODS = ("linear", "cubic", "pchip")


def find_gaps(trial):
    """Every run of NaN frames in every channel of one trial.

    Parameters
    ----------
    trial : ndarray of shape (n_frames, n_channels)
        One trial.

    Returns
    -------
    channel, start, stop : ndarray of shape (n_gaps,)
        Int64 channel, first NaN frame and the frame after the last of each
        gap, ordered by channel, then start.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.utils._trials import find_gaps
    >>> [a.tolist() for a in find_gaps(np.array([[0.0], [np.nan], [np.nan], [3.0]]))]
    [[0], [1], [3]]
    """
    missing = np.isnan(trial).T
    padded = np.zeros((missing.shape[0], missing.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = missing
    edges = np.diff(padded, axis=1)
    channel, start = np.nonzero(edges == 1)
    _, stop = np.nonzero(edges == -1)
    return channel.astype(np.int64), start.astype(np.int64), stop.astype(np.int64)


def _fill_channel(values, frames, gaps, method):
    """Fill the given gaps ``[(start, stop), ...]`` of one channel in place."""
    ok = ~np.isnan(values)
    x, y = frames[ok], values[ok]
    targets = np.concatenate([frames[a:b] for a, b in gaps])
    inside = (targets > x[0]) & (targets < x[-1])
    # Before the first and after the last value: the nearest value (no
    # extrapolation); between values, the chosen interpolant.
    out = np.where(targets < x[0], y[0], y[-1])
    if inside.any():
        if method == "linear" or len(x) < 3:
            out[inside] = np.interp(targets[inside], x, y)
        else:
            from scipy.interpolate import CubicSpline, PchipInterpolator

            curve = CubicSpline(x, y) if method == "cubic" else PchipInterpolator(x, y)
            out[inside] = curve(targets[inside])
    values[targets] = out


def interpolate_gaps(trials, *, method="linear", max_gap=None):
    """Fill runs of NaN frames in every channel by interpolation.

    Each channel of each trial is interpolated on its own, over the frame
    index, from all its finite values. NaN frames before the first or after
    the last finite value take that value (no extrapolation).

    Parameters
    ----------
    trials : list of ndarray of shape (n_frames_i, n_channels)
        Validated trials (output of :func:`check_trials` with
        ``allow_nan=True``); they are not modified.
    method : {"linear", "cubic", "pchip"}, default="linear"
        Straight lines, a cubic spline (:class:`scipy.interpolate.CubicSpline`)
        or a shape-preserving cubic (:class:`scipy.interpolate.PchipInterpolator`,
        no overshoot) through the channel's finite values. Channels with fewer
        than 3 values are filled linearly.
    max_gap : int, default=None
        Longest gap filled, in frames; longer gaps stay NaN. ``None`` fills
        every gap of a channel that has at least one value.

    Returns
    -------
    filled : list of ndarray of shape (n_frames_i, n_channels)
        The trials with their gaps filled (the input arrays where nothing was
        missing).
    gaps : dict of ndarray
        Every gap: ``trial, channel, start, stop`` (Int64, ``stop`` is the
        frame after the last) and ``filled`` (bool; false for gaps longer than
        `max_gap` and channels with no value at all).

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.utils._trials import interpolate_gaps
    >>> filled, gaps = interpolate_gaps([np.array([[0.0], [np.nan], [2.0]])])
    >>> filled[0].ravel().tolist(), gaps["filled"].tolist()
    ([0.0, 1.0, 2.0], [True])
    """
    if method not in _GAP_METHODS:
        raise ValueError(f"method must be one of {list(_GAP_METHODS)}; got {method!r}.")
    filled, parts = [], []
    for i, trial in enumerate(trials):
        channel, start, stop = find_gaps(trial)
        if channel.size == 0:
            filled.append(trial)
            continue
        n_frames = trial.shape[0]
        empty = np.isnan(trial).all(axis=0)
        ok = ~empty[channel]
        if max_gap is not None:
            ok &= stop - start <= max_gap
        parts.append((np.full(channel.size, i), channel, start, stop, ok))
        if not ok.any():
            filled.append(trial)
            continue
        trial = trial.copy()
        frames = np.arange(n_frames)
        for ch in np.unique(channel[ok]):
            mine = ok & (channel == ch)
            _fill_channel(
                trial[:, ch], frames, list(zip(start[mine], stop[mine])), method
            )
        filled.append(np.ascontiguousarray(trial))
    names = ("trial", "channel", "start", "stop", "filled")
    gaps = {
        name: np.concatenate([p[k] for p in parts]).astype(
            bool if name == "filled" else np.int64
        )
        if parts
        else np.zeros(0, dtype=bool if name == "filled" else np.int64)
        for k, name in enumerate(names)
    }
    return filled, gaps
