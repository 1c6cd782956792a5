"""The bridge between tidy device frames and trial collections."""

import numpy as np
import pandas as pd

from sksew.utils._time import check_rate, resolve_rate
from sksew.utils._trial_list import Trials
from sksew.utils._warnings import warn

__all__ = ["from_trials", "labels_to_frame", "to_trials"]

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
    if not isinstance(df, pd.DataFrame):
        raise TypeError(
            f"df must be a pandas DataFrame (a tidy frame from sksew's readers); "
            f"got {type(df).__name__}."
        )
    _check_trial_column(df)
    entity = _entity_column(df, entity)
    present = list(pd.unique(df[entity]))
    if names is None:
        names = present
    else:
        names = [names] if isinstance(names, str) else list(names)
        missing = [n for n in names if n not in set(present)]
        if missing and not len(df):
            raise ValueError(
                f"{entity} name(s) {missing} have no rows: the frame has none at "
                "all (its recording holds no frames or samples, e.g. an export "
                "with a header only)."
            )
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


_JUMPS = (None, "split", "pad", "join", "raise")


def _check_trial_column(df):
    if "trial" not in df.columns:
        raise ValueError(
            "The frame has no 'trial' column; columns are "
            f"{list(df.columns)}. sksew's readers add one; for a frame of one "
            "recording, add it with df.insert(0, 'trial', 0)."
        )
    missing = df["trial"].isna().to_numpy()
    if missing.any():
        rows = df.index[missing]
        raise ValueError(
            f"{int(missing.sum())} row(s) have no trial value (NaN), first at index "
            f"{rows[0]!r}; every row needs one (e.g. after pd.concat of frames with "
            "and without a 'trial' column). Fill the column, or drop those rows "
            "on purpose."
        )


def _plain(value):
    """A numpy scalar as the Python scalar it holds (for messages)."""
    return value.item() if isinstance(value, np.generic) else value


def _nominal_step(values):
    """The most common step between consecutive distinct frame keys."""
    steps = np.diff(values)
    if steps.size == 0:
        return None
    uniq, counts = np.unique(steps, return_counts=True)
    return uniq[np.argmax(counts)]


class _Plan:
    """Where every selected row of a tidy frame goes in the trial collection.

    ``row_trial[r]``, ``row_frame[r]`` and ``row_name[r]`` place selected row
    ``r`` (in the frame's row order) at frame ``row_frame[r]`` of output trial
    ``row_trial[r]``, in the columns of name ``row_name[r]``. ``n_frames``,
    ``ids`` and ``frames`` describe each output trial; ``jumps`` lists every
    jump found as ``(trial id, last key before, first key after)``.
    """

    def __init__(self, df, entity, names, key, jumps, fs):
        name_code = pd.Index(names).get_indexer(df[entity])
        self.selected = name_code >= 0
        sub = df.loc[self.selected]
        keys = sub[key].to_numpy()
        if pd.isna(keys).any():
            bad = sub.index[pd.isna(keys)][0]
            raise ValueError(
                f"Column {key!r} has a missing value at index {bad!r}; to_trials "
                f"orders each trial's rows by {key!r}, so every row needs one."
            )
        keys = keys.astype(np.float64) if key == "time" else keys.astype(np.int64)
        trial_code, trial_ids = pd.factorize(sub["trial"], sort=False)
        n_rows = len(sub)
        self.row_trial = np.empty(n_rows, dtype=np.int64)
        self.row_frame = np.empty(n_rows, dtype=np.int64)
        self.row_name = name_code[self.selected]
        self.n_frames, self.ids, self.frames, self.jumps = [], [], [], []
        self.key = key
        # One factorize per trial (a loop over trials, not frames).
        for t, trial_id in enumerate(trial_ids):
            rows = np.flatnonzero(trial_code == t)
            distinct, code = np.unique(keys[rows], return_inverse=True)
            pieces = self._pieces(distinct, jumps, fs, trial_id)
            for lo, hi, frame_keys in pieces:
                inside = (code >= lo) & (code < hi)
                self.row_trial[rows[inside]] = len(self.n_frames)
                positions = np.searchsorted(frame_keys, distinct[code[inside]])
                self.row_frame[rows[inside]] = positions
                self.n_frames.append(len(frame_keys))
                self.ids.append(trial_id)
                self.frames.append(frame_keys)
        self.ids = np.asarray(self.ids, dtype=np.asarray(trial_ids).dtype)

    def _pieces(self, distinct, jumps, fs, trial_id):
        """Runs of the trial's keys without jumps: (first, stop, frame keys)."""
        if self.key == "time":
            step = 1.0 / fs if fs else _nominal_step(distinct)
            gaps = np.diff(distinct) > 1.5 * step if step else np.zeros(0, bool)
        else:
            step = _nominal_step(distinct)
            gaps = np.diff(distinct) > step if step else np.zeros(0, bool)
        at = np.flatnonzero(gaps)
        self.jumps.extend(
            (_plain(trial_id), _plain(distinct[j]), _plain(distinct[j + 1])) for j in at
        )
        if at.size and jumps == "raise":
            trial_id, before, after = self.jumps[-at.size]
            raise ValueError(
                f"Trial {trial_id!r} jumps from {self.key} {before!r} to "
                f"{after!r} ({at.size} jump(s) in all); frames are "
                "missing from the recording. Pass jumps='split' to make each "
                "continuous stretch a trial, jumps='pad' to fill the absent frames "
                "with NaN, or jumps='join' to ignore the jumps."
            )
        if not at.size or jumps == "join":
            return [(0, len(distinct), distinct)]
        if jumps == "pad":
            if self.key == "time":
                n = int(round((distinct[-1] - distinct[0]) / step)) + 1
                full = distinct[0] + step * np.arange(n)
                # Keep the recorded times; invented frames get the nominal ones.
                pos = np.clip(np.searchsorted(full, distinct - step / 2), 0, n - 1)
                full[pos] = distinct
            else:
                full = np.arange(distinct[0], distinct[-1] + 1, step, dtype=np.int64)
            return [(0, len(distinct), full)]
        cuts = np.r_[0, at + 1, len(distinct)]
        return [
            (int(lo), int(hi), distinct[lo:hi]) for lo, hi in zip(cuts[:-1], cuts[1:])
        ]

    def report(self, jumps, fs):
        """Warn about the jumps found, as the ``jumps`` policy asks."""
        if not self.jumps or jumps in ("split", "pad"):
            return
        widths = [after - before for _, before, after in self.jumps]
        absent = ""
        if self.key == "frame":
            n_absent = int(sum(widths)) - len(widths)
            seconds = f" ({n_absent / fs:.3g} s)" if fs else ""
            absent = f"; {n_absent} frame(s){seconds} are absent"
        trial_id, before, after = self.jumps[0]
        done = (
            "joined across them (jumps='join')"
            if jumps == "join"
            else f"split there into {len(self.n_frames)} trial(s)"
        )
        warn(
            f"The recording's {self.key} numbers jump {len(self.jumps)} time(s) "
            f"(first in trial {trial_id!r}: {before!r} -> {after!r}){absent}; "
            f"to_trials {done}. Pass jumps='split' (split, no warning), 'pad' "
            "(absent frames as NaN, for a gap filler), 'join' or 'raise' to "
            "choose."
        )


def _check_fs(df, fs):
    carried = df.attrs.get("fs")
    fs = check_rate(fs)
    if fs is None and isinstance(carried, list | tuple) and len(set(carried)) > 1:
        # Files read together at different rates (read_motive of a list): the
        # rate was dropped without a word, and the filters then asked for it.
        raise ValueError(
            f"df.attrs['fs'] holds one rate per file, and they differ: {carried} Hz; "
            "a trial collection has one rate. Read and convert the files of each "
            "rate separately, or pass fs= if the selected rows share one."
        )
    try:
        carried = check_rate(carried, "df.attrs['fs']")
    except (TypeError, ValueError):
        carried = None
    return resolve_rate(fs, carried, who="to_trials", needed=False, data="df.attrs")


def to_trials(
    df,
    *,
    names=None,
    channels=None,
    entity=None,
    jumps=None,
    fs=None,
    return_ids=False,
):
    """Turn a tidy marker or force frame into a trial collection.

    Each value of the ``trial`` column becomes one trial (or several, at jumps
    in the frame numbers), in order of first appearance; a trial's rows are
    ordered by ``frame`` (or ``time``). The columns of a trial are the chosen
    channels of each chosen marker (or sensor), name after name:
    ``[m0.x, m0.y, m0.z, m1.x, ...]``. No row of the chosen names is dropped
    and none is invented (except the NaN frames of ``jumps='pad'``).

    Parameters
    ----------
    df : pandas.DataFrame
        Tidy frame with a ``trial`` column, a ``frame`` (or ``time``) column, a
        ``marker`` (or ``sensor``) column and the channel columns; its
        ``attrs["fs"]`` (set by sksew's readers) is the sampling rate.
    names : str or list of str, default=None
        Markers or sensors to keep, in the order their columns should appear.
        ``None`` keeps all, in order of first appearance.
    channels : str or list of str, default=None
        Value columns per marker or sensor. ``None`` means ``["x", "y", "z"]``
        for markers and ``["fx", "fy", "fz"]`` for sensors.
    entity : str, default=None
        Column that names the marker or sensor of each row. ``None`` uses
        ``"marker"`` if present, else ``"sensor"``.
    jumps : {"split", "pad", "join", "raise"}, default=None
        What to do where a trial's frame numbers jump (frames absent from the
        recording: a trimmed export, dropped frames), i.e. where two
        consecutive frames differ by more than the trial's usual step (by
        more than 1.5 frame periods when only ``time`` orders the rows).
        ``"split"`` makes each continuous stretch a trial of its own (same id,
        its own frames); ``"pad"`` inserts the absent frames as NaN, for a gap
        filler to fill; ``"join"`` ignores the jump; ``"raise"`` raises.
        ``None`` splits like ``"split"`` and warns how many jumps there were
        and how many frames are absent.
    fs : float, default=None
        Sampling rate in Hz, if ``df.attrs`` has none; a rate that disagrees
        with ``df.attrs["fs"]`` is an error.
    return_ids : bool, default=False
        Whether to also return the trial ids.

    Returns
    -------
    trials : Trials of ndarray of shape (n_frames_i, len(names) * len(channels))
        Float64 trials (occluded values stay NaN), as a
        :class:`~sksew.io.Trials` carrying the rate, each trial's id and its
        frame numbers (or times, when only ``time`` orders the rows).
    trial_ids : ndarray of shape (n_trials,)
        The ``trial`` value of each trial; only if ``return_ids=True``.

    Raises
    ------
    ValueError
        If a column is missing, a row has no trial value, a (trial, frame,
        name) has no row or more than one row, or ``jumps="raise"`` finds a
        jump.

    See Also
    --------
    from_trials : The inverse conversion.
    labels_to_frame : Put per-frame results back on the tidy frame.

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
    if jumps not in _JUMPS:
        raise ValueError(f"jumps must be one of {list(_JUMPS)}; got {jumps!r}.")
    entity, names, channels = _layout(df, names, channels, entity)
    fs = _check_fs(df, fs)
    plan = _Plan(df, entity, names, _frame_column(df), jumps, fs)
    plan.report(jumps, fs)
    values = df.loc[plan.selected, channels].to_numpy(dtype=np.float64)
    n_names, n_channels = len(names), len(channels)
    trials = []
    for t, n_frames in enumerate(plan.n_frames):
        rows = np.flatnonzero(plan.row_trial == t)
        cell = plan.row_frame[rows] * n_names + plan.row_name[rows]
        counts = np.bincount(cell, minlength=n_frames * n_names)
        if (counts > 1).any() or (jumps != "pad" and (counts == 0).any()):
            bad = int(np.flatnonzero((counts > 1) | (counts == 0))[0])
            if counts[bad] == 0 and jumps == "pad":
                bad = int(np.flatnonzero(counts > 1)[0])
            what = "more than one row" if counts[bad] > 1 else "no row"
            raise ValueError(
                f"Trial {_plain(plan.ids[t])!r} has {what} for {entity} "
                f"{names[bad % n_names]!r} at {plan.key} "
                f"{_plain(plan.frames[t][bad // n_names])!r}; a tidy frame needs "
                f"exactly one row per trial, frame and {entity} (occluded frames are "
                f"rows of NaN).{_ragged_end(counts, bad, n_names, plan, t, entity)}"
            )
        block = np.full((n_frames * n_names, n_channels), np.nan)
        block[cell] = values[rows]
        trials.append(block.reshape(n_frames, n_names * n_channels))
    frames = plan.frames if plan.key == "frame" else None
    out = Trials(trials, fs=fs, ids=plan.ids, frames=frames)
    if return_ids:
        return out, np.asarray(plan.ids)
    return out


def _ragged_end(counts, bad, n_names, plan, t, entity):
    """Say so when a name's rows stop before the trial's last frame, else ''.

    A force log cut short (or one whose device lost samples of one sensor)
    ends one sensor's rows a few frames before the others'.
    """
    if counts[bad] != 0:
        return ""
    name = bad % n_names
    own = np.flatnonzero(counts.reshape(-1, n_names)[:, name])
    if own.size and own[-1] >= bad // n_names:
        return ""  # a hole inside the name's rows, not an early end
    keys = plan.frames[t]
    if not own.size:
        return f" The trial has no row of it at all; select the {entity}s it holds."
    last = f"{plan.key} {_plain(keys[own[-1]])!r}"
    n_absent = len(keys) - (own[-1] + 1)
    return (
        f" Its rows end at {last}, {n_absent} frame(s) before the trial's last "
        f"({_plain(keys[-1])!r}). For a recording cut short, pass jumps='pad' "
        "to take the frames it lacks as NaN; where the device lost samples (the "
        "reader warns), its later frames do not line up with the others', so "
        f"select the {entity}s that go on."
    )


def from_trials(
    trials,
    like=None,
    *,
    names=None,
    channels=None,
    entity=None,
    fs=120.0,
    trial_ids=None,
    jumps=None,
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
    jumps : {"split", "pad", "join", "raise"}, default=None
        With ``like``, how :func:`to_trials` treated the jumps in ``like``'s
        frame numbers (``None`` is ``"split"``, without a warning).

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
        plan = _Plan(
            like,
            entity,
            names,
            _frame_column(like),
            "split" if jumps is None else jumps,
            _check_fs(like, None),
        )
        n_frames = plan.n_frames
        width = len(names) * len(channels)
        if len(trials) != len(n_frames):
            raise ValueError(
                f"like holds {len(n_frames)} trials (with jumps={jumps!r}); got "
                f"{len(trials)} trials."
            )
        for i, trial in enumerate(trials):
            if trial.shape != (n_frames[i], width):
                raise ValueError(
                    f"Trial {i} has shape {trial.shape}; like's trial "
                    f"{plan.ids[i]!r} needs ({n_frames[i]}, {width})."
                )
        packed = np.concatenate(trials, axis=0) if trials else np.empty((0, width))
        starts = np.concatenate([[0], np.cumsum(n_frames)[:-1]]).astype(np.int64)
        row = starts[plan.row_trial] + plan.row_frame
        out = like.copy()
        cols = plan.row_name[:, None] * len(channels) + np.arange(len(channels))
        new_values = packed[row[:, None], cols]
        for j, channel in enumerate(channels):
            out.loc[plan.selected, channel] = new_values[:, j]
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


def labels_to_frame(labels, trials, *, like=None, name="label", fs=None):
    """Put per-frame labels (segment classes, regimes) back on the time axis.

    Parameters
    ----------
    labels : list of array-like of shape (n_frames_i,) or ndarray
        One label per frame of every trial, e.g. ``GPHSMMSegmenter.labels_``
        or the output of ``predict``; a 2-D array is read row by row.
    trials : trial collection
        The trials the labels belong to. A :class:`~sksew.io.Trials` from
        :func:`to_trials` gives each trial's id, frame numbers and rate; for a
        plain list, trials are numbered from 0 and frames from 0.
    like : pandas.DataFrame, default=None
        The tidy frame the trials came from: the labels are added to a copy of
        it as column `name`, matched on ``trial`` and ``frame`` (every marker
        of a frame gets the frame's label; rows of frames without a label get
        ``<NA>``). ``None`` returns a new frame.
    name : str, default="label"
        Name of the label column.
    fs : float, default=None
        Sampling rate in Hz for the ``time`` column of a new frame, if the
        trials carry none.

    Returns
    -------
    frame : pandas.DataFrame
        Without `like`: columns ``trial, frame, time, <name>``, one row per
        frame (``time`` is ``frame / fs``; NaN when the rate is unknown).
        With `like`: a copy of `like` with the column `name` (nullable
        integers for integer labels).

    Raises
    ------
    ValueError
        If the labels and the trials disagree in number or length, or `name`
        is already a column of `like`.

    See Also
    --------
    to_trials : Build the trials (and their ids and frames) from a tidy frame.

    Examples
    --------
    >>> import numpy as np
    >>> import pandas as pd
    >>> from sksew.io import labels_to_frame, to_trials
    >>> df = pd.DataFrame({"trial": 0, "frame": [5, 6, 7], "marker": "hand",
    ...                    "x": [0., 1., 2.], "y": 0., "z": 0.})
    >>> df.attrs["fs"] = 100.0
    >>> X = to_trials(df)
    >>> labels_to_frame([np.array([0, 0, 1])], X)
       trial  frame  time  label
    0      0      5  0.05      0
    1      0      6  0.06      0
    2      0      7  0.07      1
    """
    labels = [np.asarray(lab).reshape(-1) for lab in labels]
    n_trials = len(trials)
    if len(labels) != n_trials:
        raise ValueError(
            f"labels hold {len(labels)} trial(s); trials hold {n_trials}. Give the "
            "trials the labels were computed on (after any step that splits "
            "trials, e.g. pipeline[:-1].transform(X))."
        )
    for i, (lab, trial) in enumerate(zip(labels, trials)):
        if len(lab) != len(trial):
            raise ValueError(
                f"labels of trial {i} hold {len(lab)} value(s); the trial has "
                f"{len(trial)} frames."
            )
    ids = getattr(trials, "ids", None)
    frames = getattr(trials, "frames", None)
    rate = resolve_rate(
        check_rate(fs), getattr(trials, "fs", None), who="labels_to_frame", needed=False
    )
    if ids is None:
        ids = np.arange(n_trials)
    if frames is None:
        frames = [np.arange(len(t), dtype=np.int64) for t in trials]
    lengths = [len(lab) for lab in labels]
    frame_col = np.concatenate(frames) if n_trials else np.zeros(0, np.int64)
    out = pd.DataFrame(
        {
            "trial": np.repeat(ids, lengths),
            "frame": frame_col,
            "time": frame_col / rate if rate else np.full(len(frame_col), np.nan),
            name: np.concatenate(labels) if n_trials else np.zeros(0),
        }
    )
    if like is None:
        return out
    if name in like.columns:
        raise ValueError(f"like already has a column {name!r}; pass another name=.")
    for column in ("trial", "frame"):
        if column not in like.columns:
            raise ValueError(
                f"like needs a {column!r} column to match the labels; columns are "
                f"{list(like.columns)}."
            )
    labelled = out[["trial", "frame", name]]
    if labelled.duplicated(["trial", "frame"]).any():
        raise ValueError(
            "Two trials share a (trial, frame); the labels cannot be placed on "
            "like unambiguously."
        )
    if labelled[name].dtype.kind in "iu":
        labelled = labelled.astype({name: "Int64"})
    merged = like.merge(labelled, on=["trial", "frame"], how="left", sort=False)
    merged.index = like.index
    merged.attrs = dict(like.attrs)
    return merged
