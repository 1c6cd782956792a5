"""C3D motion-capture files through ezc3d (optional extra ``c3d``)."""

import os
import struct
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from sksew.io._common import LENGTH_UNITS, concat_trials, format_error, length_unit

__all__ = ["read_c3d", "write_c3d"]

_C3D_UNITS = ("mm", "cm", "dm", "m", "in", "ft")  # as POINT:UNITS writes them
_NON_MARKER_GROUPS = ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS")
_BLOCK = 512


def _import_ezc3d():
    try:
        import ezc3d
    except ImportError as exc:
        raise ImportError(
            "Reading and writing C3D files needs ezc3d: pip install sksew[c3d]"
        ) from exc
    return ezc3d


def _check_c3d_bytes(data, name):
    """Check the header and sizes, so that ezc3d never reads past the end.

    (ezc3d 1.7 loops forever on some truncated files.)
    """
    if not data:
        raise format_error(
            name, "byte 0", "expected a C3D header block; got an empty file."
        )
    if len(data) < _BLOCK or data[1] != 0x50:
        got = f"{len(data)} bytes" if len(data) < _BLOCK else f"0x{data[1]:02X}"
        raise format_error(
            name,
            "byte 1",
            "expected a C3D file (512-byte header whose second byte is 0x50); got "
            f"{got}.",
        )
    param_block = data[0]
    start = (param_block - 1) * _BLOCK
    if param_block < 2 or len(data) < start + 4:
        raise format_error(
            name,
            "byte 0",
            f"expected the parameter section at block {param_block} inside the file; "
            f"the file has {len(data)} bytes (truncated?).",
        )
    n_param_blocks, processor = data[start + 2], data[start + 3]
    if processor not in (84, 85, 86):
        raise format_error(
            name,
            f"byte {start + 3}",
            "expected processor type 84 (Intel), 85 (DEC) or 86 (MIPS); got "
            f"{processor}.",
        )
    endian = ">" if processor == 86 else "<"
    n_points, n_analog, first, last = struct.unpack(endian + "4H", data[2:10])
    if processor == 85:  # DEC F-float: the sign is the top bit of the first word
        float_format = bool(data[13] & 0x80)
    else:
        float_format = struct.unpack(endian + "f", data[12:16])[0] < 0
    data_block = struct.unpack(endian + "H", data[16:18])[0]
    param_end = start + n_param_blocks * _BLOCK
    if len(data) < param_end:
        raise format_error(
            name,
            f"byte {len(data)}",
            f"expected {n_param_blocks} parameter blocks ending at byte {param_end}; "
            f"the file ends at byte {len(data)} (truncated?).",
        )
    _check_parameters(data, name, start + 4, param_end, endian)
    n_frames = max(last - first + 1, 0)
    word = 4 if float_format else 2
    data_end = (data_block - 1) * _BLOCK + n_frames * (4 * n_points + n_analog) * word
    if data_block >= 1 and len(data) < data_end:
        raise format_error(
            name,
            f"byte {len(data)}",
            f"expected {n_frames} frames of {n_points} points and {n_analog} analog "
            f"values ending at byte {data_end}; the file ends at byte {len(data)} "
            "(truncated?).",
        )


def _check_parameters(data, name, pos, end, endian):
    """Walk the parameter records; every offset and size must stay in bounds."""
    groups, params = set(), []
    while pos + 2 <= end:
        n_chars = struct.unpack("b", data[pos : pos + 1])[0]
        if n_chars == 0:
            break
        ident = struct.unpack("b", data[pos + 1 : pos + 2])[0]
        off_pos = pos + 2 + abs(n_chars)
        if ident == 0 or off_pos + 2 > end:
            raise format_error(
                name,
                f"byte {pos}",
                "expected a parameter record (name length, group id, name, offset) "
                "inside the parameter section; got a malformed record.",
            )
        offset = struct.unpack(endian + "H", data[off_pos : off_pos + 2])[0]
        if ident > 0:
            params.append((pos, ident))
            if off_pos + 4 > end:
                raise format_error(
                    name, f"byte {pos}", "expected a parameter type and size."
                )
            kind, n_dims = struct.unpack("bB", data[off_pos + 2 : off_pos + 4])
            if kind not in (-1, 1, 2, 4) or n_dims > 7:
                raise format_error(
                    name,
                    f"byte {off_pos + 2}",
                    "expected a parameter type of -1, 1, 2 or 4 and at most 7 "
                    f"dimensions; got type {kind} with {n_dims} dimensions.",
                )
            dims = list(data[off_pos + 4 : off_pos + 4 + n_dims])
            size = abs(kind) * int(np.prod(dims, dtype=np.int64))
            span = abs(kind) * int(np.prod([max(d, 1) for d in dims], dtype=np.int64))
            desc_pos = off_pos + 4 + n_dims + size
            if desc_pos + 1 > end or span > end - pos:
                raise format_error(
                    name,
                    f"byte {pos}",
                    f"expected the parameter's {size} data bytes inside the "
                    "parameter section; they run past its end.",
                )
        else:
            groups.add(-ident)
            desc_pos = off_pos + 2
        record_end = desc_pos + 1 + data[desc_pos] if desc_pos < end else end + 1
        if offset == 0:
            break
        nxt = off_pos + offset
        if record_end > nxt:
            raise format_error(
                name,
                f"byte {pos}",
                f"expected the parameter record to end by byte {nxt}, where the "
                f"next one starts; it runs to byte {record_end}.",
            )
        if nxt <= pos or nxt > end:
            raise format_error(
                name,
                f"byte {off_pos}",
                f"expected an offset to the next parameter record inside the "
                f"parameter section (bytes {pos + 1} to {end}); got {nxt}.",
            )
        pos = nxt
    orphans = [p for p, ident in params if ident not in groups]
    if orphans:
        raise format_error(
            name,
            f"byte {orphans[0]}",
            "expected every parameter to belong to a group of the file; this one's "
            "group id has no group.",
        )


def _labels(point, n_points, name):
    labels = []
    for key in ["LABELS"] + [f"LABELS{i}" for i in range(2, 100)]:
        if key not in point:
            break
        labels += [str(label).strip() for label in point[key]["value"]]
    labels = labels[:n_points]
    if len(labels) < n_points:
        labels += [f"point{i}" for i in range(len(labels), n_points)]
    return labels


def read_c3d(
    path_or_buffer, *, names=None, kind="markers", length_units=None, residuals=False
):
    """Read the 3-D points of C3D files into a tidy marker frame.

    Uses `ezc3d <https://github.com/pyomeca/ezc3d>`_ (``pip install
    sksew[c3d]``). Coordinates are converted to metres from the file's
    ``POINT:UNITS``; points with a negative residual (the C3D mark of an
    invalid point) or NaN coordinates are occlusions: rows of NaN, kept, so
    every marker has a row in every frame.

    Parameters
    ----------
    path_or_buffer : str, os.PathLike, binary file-like or list of these
        C3D file(s). A list reads several files as trials 0, 1, ...
    names : str or list of str, default=None
        Point labels to keep, in that order. ``None`` keeps all of ``kind``.
    kind : {"markers", "all"}, default="markers"
        ``"markers"`` leaves out the model outputs a C3D file may list under
        ``POINT:ANGLES``, ``FORCES``, ``MOMENTS``, ``POWERS``, ``SCALARS`` or
        ``REACTIONS`` (they are not positions); ``"all"`` keeps every point.
    length_units : {"mm", "cm", "dm", "m", "in", "ft"}, default=None
        Units of the stored coordinates. ``None`` uses ``POINT:UNITS``; a file
        without it raises an error asking for this argument.
    residuals : bool, default=False
        Whether to add a ``residual`` column (the file's point residual; NaN
        for occluded points).

    Returns
    -------
    df : pandas.DataFrame
        Columns ``trial, frame, time, marker, x, y, z`` (metres, the file's
        coordinate frame) and ``residual`` if asked, frame by frame, markers
        in label order. ``frame`` counts from the file's first frame (the
        header's first frame minus 1, so a file that starts at its first
        frame has frame 0) and ``time = frame / fs``. ``attrs`` holds ``fs``
        (``POINT:RATE`` in Hz), ``length_units`` (as found), ``first_frame``,
        ``n_frames``, ``path``, ``format_version`` (``"c3d"``) and
        ``metadata`` (``TRIAL``, ``SUBJECTS`` and ``MANUFACTURER`` parameters
        when present).

    Raises
    ------
    FormatError
        If the file is not a C3D file, is truncated, or ezc3d cannot read it.
    ValueError
        If the units are missing or unknown, or a name is not in the file.
    ImportError
        If ezc3d is not installed.

    See Also
    --------
    write_c3d : Write a marker frame as a C3D file.
    sksew.io.read_motive : Read Motive CSV exports into the same schema.
    sksew.io.to_trials : Turn the frame into a trial collection.

    Examples
    --------
    >>> import pandas as pd
    >>> from sksew.io import read_c3d, write_c3d
    >>> df = pd.DataFrame({"trial": 0, "frame": [0, 0, 1, 1],
    ...                    "time": [0, 0, 1 / 120, 1 / 120],
    ...                    "marker": ["tip", "wrist"] * 2,
    ...                    "x": [0.1, 0.2, 0.1, float("nan")], "y": 0.5, "z": 0.0})
    >>> write_c3d(df, "session.c3d", fs=120.0)  # doctest: +SKIP
    >>> read_c3d("session.c3d")[["frame", "marker", "x"]]  # doctest: +SKIP
       frame marker    x
    0      0    tip  0.1
    1      0  wrist  0.2
    2      1    tip  0.1
    3      1  wrist  NaN
    """
    if isinstance(path_or_buffer, list | tuple):
        frames = [
            read_c3d(
                p,
                names=names,
                kind=kind,
                length_units=length_units,
                residuals=residuals,
            ).assign(trial=i)
            for i, p in enumerate(path_or_buffer)
        ]
        if not frames:
            raise ValueError("path_or_buffer must name at least one file; got [].")
        return concat_trials(frames)
    if kind not in ("markers", "all"):
        raise ValueError(f"kind must be one of ['markers', 'all']; got {kind!r}.")
    ezc3d = _import_ezc3d()
    if isinstance(path_or_buffer, str | os.PathLike):
        path = os.fspath(path_or_buffer)
        if not os.path.isfile(path):
            raise FileNotFoundError(f"No such C3D file: {path!r}.")
        data, name = Path(path).read_bytes(), path
    elif hasattr(path_or_buffer, "read"):
        data = path_or_buffer.read()
        if not isinstance(data, bytes):
            raise TypeError("A C3D buffer must be binary (opened with 'rb').")
        path, name = None, getattr(path_or_buffer, "name", None) or "<buffer>"
    else:
        raise TypeError(
            "path_or_buffer must be a path or a binary file-like object; got "
            f"{type(path_or_buffer).__name__}."
        )
    _check_c3d_bytes(data, str(name))
    try:
        if path is not None:
            c3d = ezc3d.c3d(path, extract_forceplat_data=False)
        else:
            with tempfile.TemporaryDirectory() as tmp:
                tmp_path = os.path.join(tmp, "buffer.c3d")
                Path(tmp_path).write_bytes(data)
                c3d = ezc3d.c3d(tmp_path, extract_forceplat_data=False)
    except (OSError, RuntimeError, ValueError) as exc:
        raise format_error(
            str(name), "parameters", f"ezc3d could not read it: {exc}"
        ) from None

    params = c3d["parameters"]
    point = params.get("POINT", {})
    xyz = np.asarray(c3d["data"]["points"], dtype=np.float64)[:3]  # (3, points, frames)
    n_points, n_frames = xyz.shape[1], xyz.shape[2]
    labels = _labels(point, n_points, name)
    if len(set(labels)) != len(labels):
        dup = sorted({label for label in labels if labels.count(label) > 1})
        raise format_error(
            str(name), "POINT:LABELS", f"expected unique point labels; got {dup} twice."
        )
    if kind == "markers":
        other = set()
        for group in _NON_MARKER_GROUPS:
            if group in point:
                other |= {str(v).strip() for v in np.ravel(point[group]["value"])}
        keep = [i for i, label in enumerate(labels) if label not in other]
    else:
        keep = list(range(n_points))
    if names is not None:
        names = [names] if isinstance(names, str) else list(names)
        missing = [n for n in names if n not in labels]
        if missing:
            raise ValueError(
                f"names {missing} are not points of {name!r}; it has {labels}."
            )
        keep = [labels.index(n) for n in names]

    units_found = None
    if "UNITS" in point and len(point["UNITS"]["value"]):
        units_found = str(point["UNITS"]["value"][0]).strip()
    units = length_units if length_units is not None else units_found
    if units is None or units == "":
        raise ValueError(
            f"File {name!r} has no POINT:UNITS parameter; pass length_units= (one "
            f"of {list(_C3D_UNITS)})."
        )
    if length_unit(units) is None:
        source = (
            "length_units" if length_units is not None else f"POINT:UNITS of {name!r}"
        )
        raise ValueError(
            f"length units must be one of {list(_C3D_UNITS)}; got {units!r} ({source})."
        )
    scale = LENGTH_UNITS[length_unit(units)]["metres"]
    fs = float(c3d["header"]["points"]["frame_rate"])
    if "RATE" in point and len(point["RATE"]["value"]):
        fs = float(point["RATE"]["value"][0])
    first_frame = int(c3d["header"]["points"]["first_frame"])

    residual = np.asarray(c3d["data"]["meta_points"]["residuals"], dtype=np.float64)[0]
    xyz = xyz[:, keep, :] * scale
    residual = residual[keep, :]
    occluded = (residual < 0) | np.isnan(xyz).any(axis=0)
    xyz[:, occluded] = np.nan
    m = len(keep)
    frame = np.repeat(first_frame + np.arange(n_frames, dtype=np.int64), m)
    df = pd.DataFrame(
        {
            "trial": np.zeros(n_frames * m, dtype=np.int64),
            "frame": frame,
            "time": frame / fs if fs > 0 else np.full(len(frame), np.nan),
            "marker": pd.Series(
                np.tile(np.asarray([labels[i] for i in keep], dtype=object), n_frames),
                dtype=str,
            ),
            "x": xyz[0].T.ravel(),
            "y": xyz[1].T.ravel(),
            "z": xyz[2].T.ravel(),
        }
    )
    if residuals:
        df["residual"] = np.where(occluded, np.nan, residual).T.ravel()
    metadata = {}
    for group in ("TRIAL", "SUBJECTS", "MANUFACTURER"):
        if group in params:
            metadata[group] = {
                k: (
                    v["value"].tolist() if hasattr(v["value"], "tolist") else v["value"]
                )
                for k, v in params[group].items()
                if k != "__METADATA__"
            }
    df.attrs = {
        "fs": fs,
        "length_units": units_found,
        "first_frame": first_frame,
        "n_frames": n_frames,
        "path": path,
        "format_version": "c3d",
        "metadata": metadata,
    }
    return df


def write_c3d(df, path, *, fs=None, length_units="mm"):
    """Write a tidy marker frame of one trial as a C3D file.

    Uses ezc3d (``pip install sksew[c3d]``). Points are stored as 32-bit
    floats in ``length_units``; NaN (occluded) points get residual -1, the C3D
    mark of an invalid point, and every other point residual 0.

    Parameters
    ----------
    df : pandas.DataFrame
        Marker frame with columns ``frame``, ``marker``, ``x, y, z`` (metres)
        and optionally ``trial`` (one value) and ``time``; exactly one row per
        frame and marker. Frames must be consecutive integers.
    path : str or os.PathLike
        Destination file.
    fs : float, default=None
        Frame rate in Hz. ``None`` uses ``df.attrs["fs"]``.
    length_units : {"mm", "cm", "dm", "m", "in", "ft"}, default="mm"
        Units written to ``POINT:UNITS``.

    Returns
    -------
    None
        The file is written to ``path``.

    Raises
    ------
    ValueError
        If ``df`` holds several trials, lacks ``fs`` or a column, or its
        frames are not one row per frame and marker, consecutive.
    ImportError
        If ezc3d is not installed.

    See Also
    --------
    read_c3d : Read the file back (equal up to float32 rounding).

    Examples
    --------
    >>> import pandas as pd
    >>> from sksew.io import write_c3d
    >>> df = pd.DataFrame({"frame": [0, 1], "marker": "tip", "x": [0.1, 0.2],
    ...                    "y": 0.0, "z": 0.0})
    >>> write_c3d(df, "tip.c3d", fs=120.0)  # doctest: +SKIP
    """
    from sksew.io._tidy import to_trials

    ezc3d = _import_ezc3d()
    if length_units not in _C3D_UNITS:
        raise ValueError(
            f"length_units must be one of {list(_C3D_UNITS)}; got {length_units!r}."
        )
    missing = [c for c in ("frame", "marker", "x", "y", "z") if c not in df.columns]
    if missing:
        raise ValueError(
            f"df must have columns frame, marker, x, y, z; it lacks {missing}."
        )
    fs = df.attrs.get("fs") if fs is None else fs
    if fs is None or not float(fs) > 0:
        raise ValueError(f"fs= (frame rate in Hz, > 0) is required; got {fs!r}.")
    if "trial" in df.columns and df["trial"].nunique(dropna=False) > 1:
        raise ValueError(
            "A C3D file holds one trial; df holds trials "
            f"{list(pd.unique(df['trial']))[:5]}. Write one file per trial."
        )
    one = df.assign(trial=0)
    names = [str(n) for n in pd.unique(one["marker"])]
    (trial,) = to_trials(
        one, names=names, channels=["x", "y", "z"], entity="marker", jumps="join"
    )
    frames = pd.unique(one["frame"])
    frames = np.asarray(frames, dtype=np.int64)
    if len(frames) and (np.diff(frames) != 1).any():
        raise ValueError(
            "C3D stores consecutive frames; df's frames must increase by 1 from "
            f"{frames[0]}; got a step at frame {frames[1:][np.diff(frames) != 1][0]}."
        )
    if len(frames) and frames[0] < 0:
        raise ValueError(f"frames must be non-negative; got {frames[0]}.")
    n, m = trial.shape[0], len(names)
    xyz = (
        trial.reshape(n, m, 3).transpose(2, 1, 0) / LENGTH_UNITS[length_units]["metres"]
    )
    points = np.ones((4, m, n))
    points[:3] = np.nan_to_num(xyz, nan=0.0)
    invalid = np.isnan(xyz).any(axis=0)
    points[:3, invalid] = np.nan
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [float(fs)]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(names)
    c3d["parameters"]["POINT"]["UNITS"]["value"] = [length_units]
    c3d["data"]["points"] = points
    c3d["data"]["meta_points"] = {
        "residuals": np.where(invalid, -1.0, 0.0)[None],
        "camera_masks": np.zeros((7, m, n), dtype=bool),
    }
    if len(frames):
        c3d["header"]["points"]["first_frame"] = int(frames[0])
    c3d.write(os.fspath(path))
