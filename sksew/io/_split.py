"""Cut one long tidy recording into trials."""

from numbers import Real

import numpy as np
import pandas as pd

from sksew.utils._time import duration_frames, is_duration, parse_seconds

__all__ = ["split_trials"]


def _cuts(values, name):
    cuts = np.asarray(values, dtype=np.float64)
    if cuts.ndim == 0:
        cuts = cuts.reshape(1)
    if cuts.ndim != 1:
        raise ValueError(
            f"{name} must be a 1-D list of cut points; got shape {cuts.shape}."
        )
    if not np.isfinite(cuts).all():
        raise ValueError(f"{name} must hold finite values; got {cuts.tolist()}.")
    if (np.diff(cuts) <= 0).any():
        raise ValueError(f"{name} must be strictly increasing; got {cuts.tolist()}.")
    return cuts


def _gap_trials(df, at_gaps):
    """Trial numbers that start anew after every gap longer than `at_gaps`."""
    if is_duration(at_gaps):
        column, limit = "time", parse_seconds(at_gaps, "at_gaps")
    else:
        column = "frame"
        limit = duration_frames(at_gaps, None, "at_gaps", who="split_trials", low=1)
    if column not in df.columns:
        raise ValueError(
            f"at_gaps={at_gaps!r} needs a {column!r} column; columns are "
            f"{list(df.columns)}."
        )
    values = df[column].to_numpy(dtype=np.float64)
    if np.isnan(values).any():
        row = int(np.flatnonzero(np.isnan(values))[0])
        raise ValueError(
            f"Column {column!r} must be free of NaN to split at gaps; row {row} is NaN."
        )
    distinct, code = np.unique(values, return_inverse=True)
    new_trial = np.r_[0, np.diff(distinct) > limit].astype(np.int64)
    return np.cumsum(new_trial)[code]


def split_trials(df, *, at_times=None, at_frames=None, by=None, at_gaps=None):
    """Cut one long recording into trials.

    Assigns a new ``trial`` number to every row of a tidy marker or force
    frame; no row is dropped, reordered or otherwise changed. Give exactly one
    of ``at_times``, ``at_frames``, ``by`` or ``at_gaps``.

    Parameters
    ----------
    df : pandas.DataFrame
        Tidy frame of one recording (a ``trial`` column, if present, must hold
        a single value), e.g. from :func:`read_motive` or :func:`read_shokac`.
    at_times : float or array-like of float, default=None
        Cut points in seconds, strictly increasing, compared with the ``time``
        column. Trial ``k`` holds the rows with
        ``at_times[k - 1] <= time < at_times[k]``: ``n`` cuts give ``n + 1``
        trials, numbered 0 to ``n``.
    at_frames : int or array-like of int, default=None
        Cut points compared with the ``frame`` column, as ``at_times``.
    by : str, default=None
        Column whose value changes start a new trial: trials are the runs of
        equal values along the recording's frames in order of appearance (so a
        label that comes back later starts a new trial), numbered 0, 1, ...
        NaN values form runs like any other value. The column must have one
        value per frame (the same for all markers or sensors of a frame).
    at_gaps : int or str, default=None
        Cut wherever the recording has a gap: a new trial starts wherever two
        consecutive frames lie further apart than this, as a duration
        (``"0.5s"``, compared with the ``time`` column) or a number of frames
        (an int, compared with the ``frame`` column). Trials are numbered 0,
        1, ... in the order of their times (or frames).

    Returns
    -------
    trials : pandas.DataFrame
        Copy of ``df`` (same rows, order, index and ``attrs``) whose ``trial``
        column (inserted first if absent) holds int64 trial numbers. ``frame``
        and ``time`` keep their recorded values; subtract each trial's first
        value if they must start at zero.

    Raises
    ------
    ValueError
        If not exactly one of ``at_times``, ``at_frames``, ``by`` is given, a
        needed column is missing, ``df`` holds several trials, the cut points
        are not strictly increasing or leave a trial empty, or ``by`` varies
        within a frame.

    See Also
    --------
    sksew.io.to_trials : Turn the split frame into a trial collection.

    Examples
    --------
    >>> import pandas as pd
    >>> from sksew.io import split_trials
    >>> df = pd.DataFrame({"frame": [0, 1, 2, 3, 4], "time": [0, .1, .2, .3, .4],
    ...                    "marker": "tip", "x": 0., "y": 0., "z": 0.,
    ...                    "task": ["a", "a", "b", "b", "a"]})
    >>> split_trials(df, at_times=[0.15])["trial"].tolist()
    [0, 0, 1, 1, 1]
    >>> split_trials(df, by="task")["trial"].tolist()
    [0, 0, 1, 1, 2]
    >>> jumpy = df.assign(time=[0, .1, .2, 1.3, 1.4])  # 1.1 s without frames
    >>> split_trials(jumpy, at_gaps="0.5s")["trial"].tolist()
    [0, 0, 0, 1, 1]
    """
    if not isinstance(df, pd.DataFrame):
        raise TypeError(f"df must be a pandas DataFrame; got {type(df).__name__}.")
    given = [
        name
        for name, value in (
            ("at_times", at_times),
            ("at_frames", at_frames),
            ("by", by),
            ("at_gaps", at_gaps),
        )
        if value is not None
    ]
    if len(given) != 1:
        raise ValueError(
            "Give exactly one of at_times, at_frames, by or at_gaps; got "
            f"{given if given else 'none'}."
        )
    if "trial" in df.columns and df["trial"].nunique(dropna=False) > 1:
        raise ValueError(
            "split_trials cuts one recording; df holds trials "
            f"{list(pd.unique(df['trial']))[:5]}. Split each recording on its own "
            "(e.g. per groupby('trial') group) and renumber."
        )
    if at_gaps is not None:
        trial = _gap_trials(df, at_gaps)
    elif at_times is not None or at_frames is not None:
        column, name = (
            ("time", "at_times") if at_times is not None else ("frame", "at_frames")
        )
        cuts = _cuts(at_times if at_times is not None else at_frames, name)
        if column not in df.columns:
            raise ValueError(
                f"{name} needs a {column!r} column; columns are {list(df.columns)}."
            )
        values = df[column].to_numpy(dtype=np.float64)
        if np.isnan(values).any():
            row = int(np.flatnonzero(np.isnan(values))[0])
            raise ValueError(
                f"Column {column!r} must be free of NaN to split at {name}; row "
                f"{row} is NaN."
            )
        trial = np.searchsorted(cuts, values, side="right").astype(np.int64)
        counts = np.bincount(trial, minlength=len(cuts) + 1)
        if (counts == 0).any():
            k = int(np.flatnonzero(counts == 0)[0])
            lo = "-inf" if k == 0 else f"{cuts[k - 1]:g}"
            hi = "inf" if k == len(cuts) else f"{cuts[k]:g}"
            raise ValueError(
                f"{name} must leave every trial non-empty; trial {k} "
                f"({column} in [{lo}, {hi})) has no row. The recording's {column} "
                f"runs from {values.min():g} to {values.max():g}."
            )
    else:
        if not isinstance(by, str) or isinstance(by, Real):
            raise TypeError(f"by must be a column name (str); got {by!r}.")
        if by not in df.columns:
            raise ValueError(
                f"by={by!r} is not a column; columns are {list(df.columns)}."
            )
        key = "frame" if "frame" in df.columns else "time"
        if key not in df.columns:
            raise ValueError(
                f"by= needs a 'frame' or 'time' column to order the frames; columns "
                f"are {list(df.columns)}."
            )
        frame_code, _ = pd.factorize(df[key], sort=False)
        value_code, _ = pd.factorize(df[by], sort=False, use_na_sentinel=False)
        n_frames = frame_code.max() + 1 if len(frame_code) else 0
        first_row = np.full(n_frames, len(df), dtype=np.int64)
        np.minimum.at(first_row, frame_code, np.arange(len(df)))
        per_frame = value_code[first_row]
        differs = value_code != per_frame[frame_code]
        if differs.any():
            row = int(np.flatnonzero(differs)[0])
            at = df[key].iloc[row]
            at = at.item() if isinstance(at, np.generic) else at
            raise ValueError(
                f"Column {by!r} must have one value per frame to split by it; "
                f"{key} {at!r} holds "
                f"{df[by].iloc[first_row[frame_code[row]]]!r} and "
                f"{df[by].iloc[row]!r} (row {row})."
            )
        starts = np.ones(n_frames, dtype=np.int64)
        starts[:1] = 0
        starts[1:] = per_frame[1:] != per_frame[:-1]
        trial = np.cumsum(starts)[frame_code] if n_frames else np.zeros(0, np.int64)
    out = df.copy()
    if "trial" in out.columns:
        out["trial"] = trial
    else:
        out.insert(0, "trial", trial)
    return out
