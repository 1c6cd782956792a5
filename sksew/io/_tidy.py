"""The bridge between tidy device frames and trial collections."""

import numpy as np
import pandas as pd

__all__ = ["from_trials", "to_trials"]

_DEFAULT_CHANNELS = {"marker": ["x", "y", "z"], "sensor": ["fx", "fy", "fz"]}


def _entity_column(df, entity):
    if entity is not None:
        if entity not in df.columns:
            raise ValueError(
                f"entity={entity!r} is not a column of the frame; columns are "
                f"{list(df.columns)}."
            )
        return entity
    for candidate in ("marker", "sensor"):
        if candidate in df.columns:
            return candidate
    raise ValueError(
        "The frame has neither a 'marker' nor a 'sensor' column; pass entity= to "
        f"name the column that identifies each recorded object. Columns are "
        f"{list(df.columns)}."
    )


def _frame_column(df):
    for candidate in ("frame", "time"):
        if candidate in df.columns:
            return candidate
    raise ValueError(
        "The frame has neither a 'frame' nor a 'time' column to order the rows of "
        f"each trial; columns are {list(df.columns)}."
    )


def _layout(df, names, channels, entity):
    """Resolve entity column, names and channels, as to_trials reads them."""
    for required in ("trial",):
        if required not in df.columns:
            raise ValueError(
                f"The frame has no {required!r} column; columns are {list(df.columns)}."
            )
    entity = _entity_column(df, entity)
    present = list(pd.unique(df[entity]))
    if names is None:
        names = present
    else:
        names = [names] if isinstance(names, str) else list(names)
        missing = [n for n in names if n not in set(present)]
        if missing:
            raise ValueError(
                f"{entity} name(s) {missing} are not in the frame; it holds {present}."
            )
        if len(set(names)) != len(names):
            raise ValueError(f"names must be unique; got {names}.")
    if channels is None:
        channels = _DEFAULT_CHANNELS.get(entity)
        if channels is None or not set(channels) <= set(df.columns):
            raise ValueError(
                f"No default channels for entity column {entity!r}; pass channels=."
            )
    channels = [channels] if isinstance(channels, str) else list(channels)
    missing = [c for c in channels if c not in df.columns]
    if missing:
        raise ValueError(
            f"Channel column(s) {missing} are not in the frame; columns are "
            f"{list(df.columns)}."
        )
    return entity, names, channels


def _row_positions(df, entity, names):
    """Locate each selected row: trial code, frame code within trial, name code."""
    key = _frame_column(df)
    name_code = pd.Index(names).get_indexer(df[entity])
    selected = name_code >= 0
    sub = df.loc[selected]
    trial_code, trial_ids = pd.factorize(sub["trial"], sort=False)
    frame_code = np.empty(len(sub), dtype=np.int64)
    n_frames = np.zeros(len(trial_ids), dtype=np.int64)
    # One factorize per trial (a loop over trials, not frames).
    for t in range(len(trial_ids)):
        rows = np.flatnonzero(trial_code == t)
        codes, uniques = pd.factorize(sub[key].to_numpy()[rows], sort=False)
        frame_code[rows] = codes
        n_frames[t] = len(uniques)
    return (
        selected,
        trial_code,
        trial_ids,
        frame_code,
        n_frames,
        name_code[selected],
        key,
    )


def to_trials(df, *, names=None, channels=None, entity=None, return_ids=False):
    """Turn a tidy marker or force frame into a trial collection.

    Each value of the ``trial`` column becomes one trial, in order of first
    appearance; its frames keep the order in which they appear. The columns of
    a trial are the chosen channels of each chosen marker (or sensor), name
    after name: ``[m0.x, m0.y, m0.z, m1.x, ...]``.

    Parameters
    ----------
    df : pandas.DataFrame
        Tidy frame with a ``trial`` column, a ``frame`` (or ``time``) column, a
        ``marker`` (or ``sensor``) column and the channel columns.
    names : str or list of str, default=None
        Markers or sensors to keep, in the order their columns should appear.
        ``None`` keeps all, in order of first appearance.
    channels : str or list of str, default=None
        Value columns per marker or sensor. ``None`` means ``["x", "y", "z"]``
        for markers and ``["fx", "fy", "fz"]`` for sensors.
    entity : str, default=None
        Column that names the marker or sensor of each row. ``None`` uses
        ``"marker"`` if present, else ``"sensor"``.
    return_ids : bool, default=False
        Whether to also return the trial ids.

    Returns
    -------
    trials : list of ndarray of shape (n_frames_i, len(names) * len(channels))
        Float64 trials; occluded values stay NaN.
    trial_ids : ndarray of shape (n_trials,)
        The ``trial`` value of each trial; only if ``return_ids=True``.

    Raises
    ------
    ValueError
        If a column is missing, or a (trial, frame, name) has no row or more
        than one row.

    See Also
    --------
    from_trials : The inverse conversion.

    Examples
    --------
    >>> import pandas as pd
    >>> from sksew.io import to_trials
    >>> df = pd.DataFrame({"trial": [0, 0, 0, 0], "frame": [0, 0, 1, 1],
    ...                    "marker": ["a", "b", "a", "b"],
    ...                    "x": [1., 2., 3., 4.], "y": 0., "z": 0.})
    >>> to_trials(df, channels=["x"])[0]
    array([[1., 2.],
           [3., 4.]])
    """
    entity, names, channels = _layout(df, names, channels, entity)
    selected, trial_code, trial_ids, frame_code, n_frames, name_code, key = (
        _row_positions(df, entity, names)
    )
    values = df.loc[selected, channels].to_numpy(dtype=np.float64)
    n_names, n_channels = len(names), len(channels)
    trials = []
    for t in range(len(trial_ids)):
        rows = trial_code == t
        cell = frame_code[rows] * n_names + name_code[rows]
        counts = np.bincount(cell, minlength=n_frames[t] * n_names)
        if (counts != 1).any():
            bad = int(np.flatnonzero(counts != 1)[0])
            frame_value = df.loc[selected, key].to_numpy()[rows][
                frame_code[rows] == bad // n_names
            ]
            what = "more than one row" if counts[bad] > 1 else "no row"
            raise ValueError(
                f"Trial {trial_ids[t]!r} has {what} for {entity} "
                f"{names[bad % n_names]!r} "
                f"at {key} {frame_value[0] if len(frame_value) else bad // n_names!r}; "
                "a tidy frame needs exactly one row per trial, frame and "
                f"{entity} (occluded frames are rows of NaN)."
            )
        block = np.empty((n_frames[t] * n_names, n_channels))
        block[cell] = values[rows]
        trials.append(block.reshape(n_frames[t], n_names * n_channels))
    if return_ids:
        return trials, np.asarray(trial_ids)
    return trials


def from_trials(
    trials,
    like=None,
    *,
    names=None,
    channels=None,
    entity=None,
    fs=120.0,
    trial_ids=None,
):
    """Turn a trial collection back into a tidy frame.

    With ``like``, the values are written into a copy of that frame, row for
    row, so ``from_trials(to_trials(df), like=df)`` equals ``df``. Without it, a
    new frame is built with frames numbered from 0 and ``time = frame / fs``.

    Parameters
    ----------
    trials : list of ndarray of shape (n_frames_i, len(names) * len(channels))
        Trials laid out as :func:`to_trials` lays them out.
    like : pandas.DataFrame, default=None
        Tidy frame whose rows, index columns and other columns are kept.
    names : list of str, default=None
        Marker or sensor names; with ``like``, defaults as in :func:`to_trials`.
        Required without ``like``.
    channels : list of str, default=None
        Value column names; defaults as in :func:`to_trials`.
    entity : str, default=None
        Name column; defaults to ``"marker"`` (or as in :func:`to_trials` with
        ``like``).
    fs : float, default=120.0
        Frame rate in Hz, used for ``time`` without ``like``.
    trial_ids : array-like of shape (n_trials,), default=None
        Trial values without ``like``; ``None`` numbers trials from 0.

    Returns
    -------
    df : pandas.DataFrame
        Tidy frame: ``trial, frame, time, <entity>, <channels>`` without
        ``like``; the columns of ``like`` otherwise.

    See Also
    --------
    to_trials : The inverse conversion.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.io import from_trials
    >>> from_trials([np.array([[1., 2.]])], names=["a", "b"], channels=["x"])
       trial  frame  time marker    x
    0      0      0   0.0      a  1.0
    1      0      0   0.0      b  2.0
    """
    trials = [np.asarray(t, dtype=np.float64) for t in trials]
    for i, trial in enumerate(trials):
        if trial.ndim != 2:
            raise ValueError(f"Trial {i} must be 2-D; got {trial.ndim} dimensions.")
    if like is not None:
        entity, names, channels = _layout(like, names, channels, entity)
        selected, trial_code, trial_ids_like, frame_code, n_frames, name_code, _ = (
            _row_positions(like, entity, names)
        )
        width = len(names) * len(channels)
        if len(trials) != len(trial_ids_like):
            raise ValueError(
                f"like holds {len(trial_ids_like)} trials; got {len(trials)} trials."
            )
        for i, trial in enumerate(trials):
            if trial.shape != (n_frames[i], width):
                raise ValueError(
                    f"Trial {i} has shape {trial.shape}; like's trial "
                    f"{trial_ids_like[i]!r} needs ({n_frames[i]}, {width})."
                )
        packed = np.concatenate(trials, axis=0) if trials else np.empty((0, width))
        starts = np.concatenate([[0], np.cumsum(n_frames)[:-1]]).astype(np.int64)
        row = starts[trial_code] + frame_code
        out = like.copy()
        cols = name_code[:, None] * len(channels) + np.arange(len(channels))
        new_values = packed[row[:, None], cols]
        for j, channel in enumerate(channels):
            out.loc[selected, channel] = new_values[:, j]
        return out

    entity = "marker" if entity is None else entity
    if names is None:
        raise ValueError("names= is required without like=.")
    names = [names] if isinstance(names, str) else list(names)
    channels = _DEFAULT_CHANNELS.get(entity) if channels is None else channels
    if channels is None:
        raise ValueError(f"No default channels for entity {entity!r}; pass channels=.")
    channels = [channels] if isinstance(channels, str) else list(channels)
    width = len(names) * len(channels)
    if trial_ids is None:
        trial_ids = np.arange(len(trials))
    trial_ids = np.asarray(trial_ids)
    if len(trial_ids) != len(trials):
        raise ValueError(
            f"trial_ids has {len(trial_ids)} values for {len(trials)} trials."
        )
    frames = []
    for i, trial in enumerate(trials):
        if trial.shape[1] != width:
            raise ValueError(
                f"Trial {i} has {trial.shape[1]} columns; {len(names)} names x "
                f"{len(channels)} channels need {width}."
            )
        n = trial.shape[0]
        frame = np.repeat(np.arange(n), len(names))
        part = {
            "trial": np.repeat(trial_ids[i], n * len(names)),
            "frame": frame,
            "time": frame / fs,
            entity: np.tile(np.asarray(names, dtype=object), n),
        }
        values = trial.reshape(n * len(names), len(channels))
        for j, channel in enumerate(channels):
            part[channel] = values[:, j]
        frames.append(pd.DataFrame(part))
    return pd.concat(frames, ignore_index=True)
