"""Writer of Motive 1.23-style CSV exports from tidy marker frames."""

import csv
import io
import os

import numpy as np
import pandas as pd

from sksew.io._common import LENGTH_UNITS, length_unit
from sksew.io._motive_header import LENGTH_COLUMNS

__all__ = ["write_motive"]

_WRITTEN_UNITS = ("m", "cm", "mm")  # units write_motive offers
_QUAT = ["qx", "qy", "qz", "qw"]
_EULER = ["rx", "ry", "rz"]
_SCALARS = {
    "mean_marker_error": "Mean Marker Error",
    "error_per_marker": "Error Per Marker",
    "marker_quality": "Marker Quality",
}
# Columns Motive writes for an asset type even when every value is empty.
_TYPE_COLUMNS = {
    "rigid body": {"rotation", "mean_marker_error"},
    "rigid body marker": {"marker_quality"},
}


def _format_start_time(value):
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return ""
    if isinstance(value, str):
        return value
    ts = pd.Timestamp(value)
    hour = ts.hour % 12 or 12
    suffix = "AM" if ts.hour < 12 else "PM"
    return f"{ts:%Y-%m-%d} {hour:02d}.{ts:%M.%S}.{ts.microsecond // 1000:03d} {suffix}"


def _rotation_type(rotation, attrs):
    if rotation != _EULER:
        return "Quaternion"
    found = str(attrs.get("rotation_type") or "")
    return found if sorted(found) == ["X", "Y", "Z"] else "XYZ"


def _display_name(key, type_, id_):
    for suffix in (f" [{type_} {id_}]", f" [{type_}]"):
        if key.endswith(suffix):
            return key[: -len(suffix)]
    return key


def _trial_layout(sub, source):
    """Frames, times and assets of one trial, checked one row per frame and asset."""
    markers = list(pd.unique(sub["marker"].astype(object)))
    frame_codes, frames = pd.factorize(sub["frame"].to_numpy(), sort=False)
    marker_codes = pd.Index(markers, dtype=object).get_indexer(
        sub["marker"].astype(object)
    )
    n_frames, n_assets = len(frames), len(markers)
    cell = frame_codes * n_assets + marker_codes
    counts = np.bincount(cell, minlength=n_frames * n_assets)
    if (counts != 1).any():
        bad = int(np.flatnonzero(counts != 1)[0])
        what = "more than one row" if counts[bad] > 1 else "no row"
        raise ValueError(
            f"{source}: a Motive export needs exactly one row per frame and marker "
            f"(occluded frames are rows of NaN); marker {markers[bad % n_assets]!r} "
            f"has {what} at frame {frames[bad // n_assets]}."
        )
    frames = np.asarray(frames)
    if frames.dtype.kind not in "iu":
        if frames.dtype.kind != "f" or not np.all(frames == np.round(frames)):
            raise ValueError(
                f"{source}: the frame column must hold whole numbers; got dtype "
                f"{frames.dtype}."
            )
        frames = frames.astype(np.int64)
    if np.any(np.diff(frames) <= 0):
        raise ValueError(
            f"{source}: frame numbers must increase within a trial, as Motive "
            "writes them; sort the frame by frame first."
        )
    order = np.empty(n_frames * n_assets, dtype=np.int64)
    order[cell] = np.arange(len(sub))
    return frames, markers, order


def write_motive(
    df,
    path,
    *,
    trial=None,
    fs=None,
    length_units="m",
    take_name=None,
    capture_start_time=None,
    decimals=None,
):
    """Write a tidy marker frame as an OptiTrack Motive CSV export (1.23).

    The file has the layout Motive 2.x writes for format version 1.23: the
    metadata row, a blank row, the ``Type``, ``Name`` and ``ID`` rows, the
    Rotation/Position row, the ``Frame,Time (Seconds)`` row and one data row
    per frame, occlusions as empty cells, CRLF line ends. :func:`read_motive`
    reads it back to the same values.

    Parameters
    ----------
    df : pandas.DataFrame
        Tidy frame with columns ``frame, time, marker, x, y, z`` (metres), and
        optionally ``trial``, ``type``, ``id``, ``timecode``, rotation columns
        (``qx, qy, qz, qw`` or ``rx, ry, rz`` in degrees) and
        ``mean_marker_error``, ``error_per_marker`` (metres),
        ``marker_quality``. Exactly one row per frame and marker. Other
        columns are not written.
    path : str, path-like, or file object
        Where to write. With several trials in `df` and ``trial=None``, a
        path containing ``{trial}`` writes one file per trial, the trial value
        filled in (also for a single trial: 0 without a ``trial`` column).
    trial : object, default=None
        Value of the ``trial`` column to write, if `df` holds several trials.
    fs : float, default=None
        Frame rate in Hz for the ``Capture/Export Frame Rate`` keys. ``None``
        takes ``df.attrs["fs"]`` (and, for a frame read by
        :func:`read_motive`, its capture rate and take length), else the
        median time step.
    length_units : {"m", "cm", "mm"}, default="m"
        Unit of the file's lengths. Metres give a file that reads back
        exactly; other units multiply by 100 or 1000, which rounds in the last
        bit.
    take_name : str, default=None
        ``Take Name`` key; ``None`` takes ``df.attrs["take_name"]``, else the
        file name without extension, else ``"sksew"``.
    capture_start_time : str or Timestamp, default=None
        ``Capture Start Time`` key, written ``2020-06-16 07.51.41.245 PM``;
        ``None`` takes ``df.attrs["capture_start_time"]``, else leaves it empty.
    decimals : int, default=None
        Digits after the decimal point, as Motive writes 6. ``None`` writes the
        shortest text that reads back to the same float64.

    Returns
    -------
    paths : list
        The paths (or the file object) written, one per trial.

    Raises
    ------
    ValueError
        If a column is missing, a frame and marker have no row or several
        rows, several trials are present without `trial` or ``{trial}``, or a
        marker name, type, ID, take name or start time would not read back as
        written (empty, several lines, or leading or trailing blanks).

    See Also
    --------
    read_motive : Read the export back.

    Examples
    --------
    >>> import io
    >>> import numpy as np
    >>> import pandas as pd
    >>> from sksew.io import read_motive, write_motive
    >>> df = pd.DataFrame({"frame": [0, 0, 1, 1], "time": [0, 0, 1 / 120, 1 / 120],
    ...                    "marker": ["a", "b", "a", "b"],
    ...                    "x": [0.1, 0.2, np.nan, 0.4], "y": 0.5, "z": 0.0})
    >>> buf = io.StringIO()
    >>> _ = write_motive(df, buf, fs=120)
    >>> print(buf.getvalue().splitlines()[6])
    Frame,Time (Seconds),X,Y,Z,X,Y,Z
    >>> back = read_motive(io.StringIO(buf.getvalue()))
    >>> back[["frame", "marker", "x"]]
       frame marker    x
    0      0      a  0.1
    1      0      b  0.2
    2      1      a  NaN
    3      1      b  0.4
    """
    if not isinstance(df, pd.DataFrame):
        raise TypeError(f"df must be a pandas DataFrame; got {type(df).__name__}.")
    missing = [c for c in ("frame", "time", "marker", "x", "y", "z") if c not in df]
    if missing:
        raise ValueError(
            f"df must have columns frame, time, marker, x, y, z; {missing} are "
            f"missing from {list(df.columns)}."
        )
    if length_unit(length_units) not in _WRITTEN_UNITS:
        raise ValueError(
            f"length_units must be one of 'm', 'cm', 'mm'; got {length_units!r}."
        )
    if decimals is not None and (not isinstance(decimals, int) or decimals < 0):
        raise ValueError(
            f"decimals must be a non-negative int or None; got {decimals!r}."
        )
    unit = length_unit(length_units)
    has_quat = [c for c in _QUAT if c in df]
    has_euler = [c for c in _EULER if c in df]
    if has_quat and has_euler:
        raise ValueError(
            "df holds both quaternion (qx, qy, qz, qw) and Euler (rx, ry, rz) "
            "columns; a Motive export has one Rotation Type. Drop one set."
        )
    rotation = _QUAT if has_quat else _EULER if has_euler else []
    if rotation and len(has_quat or has_euler) != len(rotation):
        raise ValueError(
            f"df must hold all of {rotation} or none; got only {has_quat or has_euler}."
        )
    if "trial" in df and df["trial"].nunique(dropna=False) > 1:
        values = list(pd.unique(df["trial"]))
        if trial is not None:
            if trial not in set(values):
                raise ValueError(f"trial={trial!r} is not in df; it holds {values}.")
            jobs = [(trial, path)]
        elif isinstance(path, str | os.PathLike) and "{trial}" in os.fspath(path):
            jobs = [(t, os.fspath(path).replace("{trial}", str(t))) for t in values]
        else:
            raise ValueError(
                f"df holds {len(values)} trials {values[:5]}...; pass trial= to "
                "write one, or a path containing '{trial}' to write one file "
                "per trial."
            )
    elif isinstance(path, str | os.PathLike) and "{trial}" in os.fspath(path):
        # One trial: its value fills the pattern too, as for several trials.
        value = df["trial"].iloc[0] if "trial" in df and len(df) else 0
        jobs = [(None, os.fspath(path).replace("{trial}", str(value)))]
    else:
        jobs = [(None, path)]
    written = []
    for value, target in jobs:
        sub = df if value is None else df[df["trial"] == value]
        _write_one(
            sub, target, fs, unit, take_name, capture_start_time, decimals, rotation
        )
        written.append(target)
    return written


def _check_cell(what, text, *, empty_ok=False):
    """A header cell must read back as written: one line, no outer blanks."""
    text = str(text)
    if not text.strip() and not empty_ok:
        raise ValueError(
            f"{what} must be a non-empty text, as read_motive needs one for every "
            f"column; got {text!r}."
        )
    if "\n" in text or "\r" in text or text != text.strip():
        raise ValueError(
            f"{what} must be one line without leading or trailing blanks, so that "
            f"read_motive reads it back the same; got {text!r}."
        )
    return text


def _write_one(sub, target, fs, unit, take_name, start_time, decimals, rotation):
    source = os.fspath(target) if isinstance(target, str | os.PathLike) else "df"
    frames, markers, order = _trial_layout(sub, source)
    n_frames, n_assets = len(frames), len(markers)
    rows = sub.iloc[order]  # frame-major, markers in order of first appearance
    time = rows["time"].to_numpy(dtype=np.float64)[::n_assets] if n_assets else []
    capture_rate, total_frames = None, n_frames
    if fs is None:
        fs = sub.attrs.get("fs")
        # A frame read by read_motive keeps its capture rate and take length.
        if fs is not None and isinstance(sub.attrs.get("capture_frame_rate"), float):
            capture_rate = sub.attrs["capture_frame_rate"]
            if isinstance(sub.attrs.get("total_frames_in_take"), int):
                total_frames = sub.attrs["total_frames_in_take"]
        if fs is None and n_frames > 1:
            fs = float(1.0 / np.median(np.diff(time)))
        if fs is None:
            raise ValueError(
                "fs is needed: df.attrs has no 'fs' and df has < 2 frames."
            )
    if take_name is None:
        take_name = sub.attrs.get("take_name")
        if take_name is None and isinstance(target, str | os.PathLike):
            take_name = os.path.splitext(os.path.basename(os.fspath(target)))[0]
        take_name = take_name or "sksew"
    _check_cell("take_name", take_name)
    if isinstance(start_time, str):
        _check_cell("capture_start_time", start_time, empty_ok=True)
    if start_time is None:
        start_time = sub.attrs.get("capture_start_time")
    per_asset = rows.iloc[:n_assets] if n_assets else rows
    types = (
        [str(t) for t in per_asset["type"].astype(object)]
        if "type" in sub
        else ["Marker"] * n_assets
    )
    ids = (
        [str(i) for i in per_asset["id"].astype(object)]
        if "id" in sub
        else [str(i + 1) for i in range(n_assets)]
    )
    block_cols, header = [], {"type": [], "name": [], "id": [], "cat": [], "axis": []}
    values = {}
    for c in ["x", "y", "z", *rotation, *_SCALARS]:
        if c in sub:
            v = rows[c].to_numpy(dtype=np.float64).reshape(n_frames, n_assets)
            if c in LENGTH_COLUMNS:
                v = v * (1 / LENGTH_UNITS[unit]["metres"])
            values[c] = v
    for a in range(n_assets):
        kind = types[a].lower()
        wanted = []
        usual = _TYPE_COLUMNS.get(kind, set())
        if rotation and (
            "rotation" in usual
            or any(not np.isnan(values[c][:, a]).all() for c in rotation)
        ):
            wanted += [(c, "Rotation", c[1].upper()) for c in rotation]
        wanted += [(c, "Position", c.upper()) for c in ("x", "y", "z")]
        for c, label in _SCALARS.items():
            if c in values and (c in usual or not np.isnan(values[c][:, a]).all()):
                wanted.append((c, label, ""))
        name = _check_cell(
            "Each marker name", _display_name(str(markers[a]), types[a], ids[a])
        )
        _check_cell("Each asset type", types[a])
        _check_cell("Each asset ID", ids[a], empty_ok=True)
        for c, cat, axis in wanted:
            block_cols.append(values[c][:, a])
            header["type"].append(types[a])
            header["name"].append(name)
            header["id"].append(ids[a])
            header["cat"].append(cat)
            header["axis"].append(axis)
    timecode = "timecode" in sub
    lead = ["Frame", "Time (Seconds)"] + (["TimeCode"] if timecode else [])
    pad = [""] * (len(lead) - 2)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\r\n")
    rate = f"{float(fs):.6f}"
    capture = rate if capture_rate is None else f"{float(capture_rate):.6f}"
    writer.writerow(
        [
            "Format Version", "1.23", "Take Name", take_name, "Take Notes", "",
            "Capture Frame Rate", capture, "Export Frame Rate", rate,
            "Capture Start Time", _format_start_time(start_time),
            "Total Frames in Take", total_frames, "Total Exported Frames", n_frames,
            "Rotation Type", _rotation_type(rotation, sub.attrs),
            "Length Units", LENGTH_UNITS[unit]["name"], "Coordinate Space", "Global",
        ]
    )  # fmt: skip
    out.write("\r\n")
    writer.writerow(["", "Type", *pad, *header["type"]])
    writer.writerow(["", "Name", *pad, *header["name"]])
    writer.writerow(["", "ID", *pad, *header["id"]])
    writer.writerow(["", "", *pad, *header["cat"]])
    writer.writerow([*lead, *header["axis"]])
    values = np.column_stack([time, *block_cols]) if n_frames else np.empty((0, 1))
    codes = rows["timecode"].astype(object).to_numpy()[::n_assets] if timecode else None
    number = "%r" if decimals is None else f"%.{decimals}f"
    row_format = ",".join(
        ["%d", number] + (["%s"] if timecode else []) + [number] * len(block_cols)
    )
    if isinstance(target, str | os.PathLike):
        with open(target, "w", encoding="utf-8", newline="") as f:
            f.write(out.getvalue())
            _write_rows(f, frames, values, codes, row_format)
    else:
        target.write(out.getvalue())
        _write_rows(target, frames, values, codes, row_format)


def _write_rows(f, frames, values, codes, row_format, chunk=4096):
    """Write the data rows, `chunk` frames at a time; NaN becomes an empty cell.

    ``%`` formatting of whole rows is about three times faster than
    ``DataFrame.to_csv``; ``%r`` gives the shortest text that reads back to the
    same float64. Only NaN formats as ``nan``, so removing that text empties
    exactly the NaN cells.
    """
    for lo in range(0, len(frames), chunk):
        part = values[lo : lo + chunk].tolist()
        frame = frames[lo : lo + chunk].tolist()
        if codes is None:
            lines = [row_format % (f_, *r) for f_, r in zip(frame, part, strict=True)]
        else:
            lines = [
                row_format % (f_, r[0], c, *r[1:])
                for f_, r, c in zip(frame, part, codes[lo : lo + chunk], strict=True)
            ]
        f.write(("\r\n".join(lines) + "\r\n").replace("nan", ""))
