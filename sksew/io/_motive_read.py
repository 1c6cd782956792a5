"""Reader of OptiTrack Motive CSV exports (format versions 1.21 to 1.24).

The header is parsed by :mod:`sksew.io._motive_header`; this module checks
and parses the data rows with one vectorised ``pandas.read_csv`` call and
assembles the tidy frame.
"""

import io
import math
import mmap
import os
import warnings

import numpy as np
import pandas as pd

from sksew.io._common import (
    check_text,
    concat_trials,
    excerpt,
    find_lone_cr,
    format_error,
    lone_cr_error,
    read_bytes,
    scan_floats,
)
from sksew.io._motive_header import (
    LENGTH_COLUMNS,
    parse_header,
    parse_number,
    parse_start_time,
)

__all__ = ["read_motive"]

_COLUMN_ORDER = [
    "x",
    "y",
    "z",
    "qx",
    "qy",
    "qz",
    "qw",
    "rx",
    "ry",
    "rz",
    "mean_marker_error",
    "error_per_marker",
    "marker_quality",
]
_BLOCK = 4096  # frames per block when interleaving asset columns
_NA_VALUES = ["", "NA", "NaN", "nan"]
_MAX_FRAME = 2**53  # frame numbers beyond it are not exact as float64
_ON_TRUNCATED = ("warn", "raise")
_TIME_ROUNDING = 0.001  # s: Motive 3 writes times rounded to 1 ms


def _data_extent(raw, start):
    """End offset of the data rows, without trailing blank or empty-cell lines."""
    end = len(raw)
    while end > start:
        while end > start and raw[end - 1] in b"\r\n \t":
            end -= 1
        line_start = max(raw.rfind(b"\n", start, end) + 1, start)
        if end > start and not raw[line_start:end].strip(b", \t\r"):
            end = line_start
            continue
        break
    return end


def _cut_row(raw, start, end):
    """Start of the last data row if the file ends inside it, else None.

    A row Motive writes ends with CRLF; a last row without a line end is where
    the writer stopped (a crash, a full disk, a copy cut short), even when it
    has all its cells: its last cell may be a shorter number than written.
    """
    if end < len(raw) and raw[end] in b"\r\n":
        return None
    return max(raw.rfind(b"\n", start, end) + 1, start)


def _data_block(raw, header, source, path, on_truncated):
    """Parse the data rows with one vectorised call and check every row.

    Returns the parsed frame (columns 0 .. n_fields - 1) and the row count.
    A last row the file ends inside is left out with a note
    (``on_truncated="warn"``) or read, and so judged, as it is ("raise").
    """
    start, n_fields = header.data_start, header.n_fields
    end = _data_extent(raw, start)
    if end <= start:
        return None, 0
    cut = _cut_row(raw, start, end)
    if cut is not None:
        n_before = raw[start:cut].count(b"\n")
    if cut is not None and on_truncated == "warn":
        line = header.frame_line + 1 + n_before
        header.notes.append(
            f"{source}, line {line}: the file ends inside this data row (cut "
            f"short?); it is left out and the {n_before} complete rows before it "
            "are read."
        )
        end = _data_extent(raw[:cut], start) if cut > start else start
        header.n_cut, cut = 1, None
        if end <= start:
            return None, 0
    (newlines, n_commas, n_cr), exact = scan_floats(raw, start, end)
    n_rows = newlines + 1
    if n_cr not in (0, newlines):  # pandas would split rows at a lone CR
        lone = find_lone_cr(raw, start, end)
        if lone >= 0:
            line = header.frame_line + 1 + raw[start:lone].count(b"\n")
            raise lone_cr_error(source, line, lone)
    if cut is not None and n_commas == n_rows * (n_fields - 1):
        # on_truncated="raise" and the cut row has all its cells: its last
        # cell may be cut short, so it cannot be read as it is.
        raise format_error(
            source,
            header.frame_line + n_rows,
            "expected the data row to end with a line end; the file ends inside "
            "it, so its last cell may be cut short. Pass on_truncated='warn' to "
            f"read the {n_rows - 1} complete rows before it.",
        )
    # pandas < 3.1 ends a cell at a NUL byte and drops the rest ("1\x005" reads
    # as 1), so a NUL in the data block is located before parsing.
    nul = raw.find(b"\x00", start, end)
    if nul >= 0:
        _locate_bad_cell(raw, start, end, header, source)
    failure = None
    parsed = None
    timecode = 2 if header.n_lead == 3 else -1
    # One dtype for all columns where possible: a dict is 50 % slower on pandas 2.
    dtypes = (
        np.float64
        if timecode < 0
        else {j: str if j == timecode else np.float64 for j in range(n_fields)}
    )
    try:
        with np.errstate(invalid="ignore", over="ignore"):  # pandas' casts
            parsed = pd.read_csv(
                io.BytesIO(raw[:end]) if path is None else path,
                skiprows=header.frame_line,
                nrows=n_rows,
                header=None,
                dtype=dtypes,
                na_values=_NA_VALUES,
                keep_default_na=False,
                engine="c",
                **exact,
            )
    except (ValueError, OverflowError, pd.errors.ParserError) as exc:
        failure = exc
    if (
        failure is not None
        or n_commas != n_rows * (n_fields - 1)
        or parsed.shape != (n_rows, n_fields)
    ):
        arr = np.frombuffer(bytes(raw[start:end]), dtype=np.uint8)
        _check_row_lengths(arr, header, source)
        _locate_bad_cell(raw, start, end, header, source)
        raise format_error(
            source,
            header.frame_line + 1,
            f"expected {n_rows} rows of {n_fields} cells; the parser failed: "
            f"{failure or 'row count differs'}.",
        )
    for j in range(header.n_used, n_fields):
        filled = np.flatnonzero(parsed[j].notna().to_numpy())
        if len(filled):
            raise format_error(
                source,
                header.frame_line + 1 + int(filled[0]),
                f"expected an empty cell in column {j + 1}, which no header row "
                f"names; got {parsed[j].iloc[filled[0]]!r}.",
            )
    _check_finite(parsed, raw, start, end, header, source, timecode)
    return parsed, n_rows


def _check_finite(parsed, raw, start, end, header, source, timecode):
    """Reject inf, -Infinity, 1e400 and the like (NaN is an empty cell)."""
    first = None
    for j in range(header.n_lead, header.n_used):
        if j == timecode:
            continue
        values = parsed[j].to_numpy()
        bad = np.flatnonzero(np.isinf(values))
        if len(bad) and (first is None or bad[0] < first):
            first = int(bad[0])
    if first is not None:
        _locate_bad_cell(raw, start, end, header, source, row=first)


def _check_row_lengths(arr, header, source):
    """Error path: name the first row whose cell count is wrong."""
    n_fields = header.n_fields
    first_line = header.frame_line + 1
    newlines = np.flatnonzero(arr == 10)
    starts = np.concatenate([[0], newlines + 1])
    ends = np.concatenate([newlines, [len(arr)]])
    commas = np.flatnonzero(arr == 44)
    counts = np.searchsorted(commas, ends) - np.searchsorted(commas, starts) + 1
    bad = np.flatnonzero(counts != n_fields)
    if not len(bad):
        return
    i = int(bad[0])
    text = arr[starts[i] : ends[i]].tobytes().decode("utf-8", "replace").rstrip("\r")
    line = first_line + i
    if not text.strip():
        raise format_error(
            source, line, "expected a data row (frame, time, values); got a blank line."
        )
    hint = ""
    if counts[i] > n_fields:
        hint = " A decimal comma ('1,5') or a stray comma would do this."
    elif i == len(counts) - 1:
        hint = " The file looks cut short."
    if counts[i] == 1 and (";" in text or "\t" in text):
        hint = " The cells seem separated by ';' or tabs, not commas."
    if text.startswith("Format Version,"):
        hint = (
            " It is the first line of another export: were files joined end to "
            "end? Read them as a list, read_motive([first, second])."
        )
    raise format_error(
        source,
        line,
        f"expected {n_fields} comma-separated cells, as in the Frame row on "
        f"line {header.frame_line}; got {int(counts[i])}.{hint}",
    )


def _cell_problem(cell, column, header):
    """What is wrong with the text of one data cell, or None."""
    if column == 2 and header.n_lead == 3:
        return None  # TimeCode: text
    if column >= header.n_used:
        if cell.strip():
            return (
                f"expected an empty cell in column {column + 1}, which no header "
                "row names"
            )
        return None
    what = "frame number" if column == 0 else "time" if column == 1 else "number"
    if cell in _NA_VALUES:
        return None
    try:
        value = float(cell)
    except ValueError:
        return f"expected a {what} or an empty cell in column {column + 1}"
    if not math.isfinite(value):
        return f"expected a finite {what} or an empty cell in column {column + 1}"
    return None


def _locate_bad_cell(raw, start, end, header, source, row=0):
    """Error path: name the first cell from data row `row` that is not a number."""
    text = bytes(raw[start:end]).decode("utf-8", "replace").split("\n")
    for i in range(row, len(text)):
        for j, cell in enumerate(text[i].rstrip("\r").split(",")):
            problem = _cell_problem(cell, j, header)
            if problem is not None:
                raise format_error(
                    source,
                    header.frame_line + 1 + i,
                    f"{problem}; got {excerpt(cell)}.",
                )
    raise format_error(
        source,
        header.frame_line + 1,
        "expected a number or an empty cell in every data cell; the parser "
        "disagrees but no cell could be named.",
    )


def _frames_and_time(parsed, header, source, notes):
    first_line = header.frame_line + 1
    if parsed is None:
        return np.empty(0, dtype=np.int64), np.empty(0)
    frame = parsed[0].to_numpy(dtype=np.float64)
    time = parsed[1].to_numpy(dtype=np.float64)
    for column, (values, what) in enumerate(
        ((frame, "a frame number"), (time, "a time in seconds"))
    ):
        bad = np.flatnonzero(~np.isfinite(values))
        if len(bad):
            raise format_error(
                source,
                first_line + int(bad[0]),
                f"expected {what} in column {column + 1}; got "
                f"{'an empty cell' if np.isnan(values[bad[0]]) else values[bad[0]]}.",
            )
    bad = np.flatnonzero((frame != np.round(frame)) | (np.abs(frame) > _MAX_FRAME))
    if len(bad):
        raise format_error(
            source,
            first_line + int(bad[0]),
            "expected a whole frame number (at most 2**53 in size) in column 1; "
            f"got {float(frame[bad[0]])!r}.",
        )
    frame = frame.astype(np.int64)
    steps = np.diff(frame)
    back = np.flatnonzero(steps <= 0)
    if len(back):
        i = int(back[0])
        raise format_error(
            source,
            first_line + i + 1,
            f"expected frame numbers to increase; got frame {frame[i + 1]} after "
            f"frame {frame[i]} (a repeated or reordered row).",
        )
    back = np.flatnonzero(np.diff(time) < 0)
    if len(back):
        i = int(back[0])
        raise format_error(
            source,
            first_line + i + 1,
            f"expected times that do not decrease; got {float(time[i + 1])!r} s at "
            f"frame {frame[i + 1]} after {float(time[i])!r} s at frame {frame[i]} "
            "(time runs backwards).",
        )
    jumps = np.flatnonzero(steps != 1)
    if len(jumps):
        i = int(jumps[0])
        notes.append(
            f"{source}: frame numbers jump {len(jumps)} time(s) "
            f"({int((steps[jumps] - 1).sum())} frame numbers absent; first after "
            f"frame {frame[i]} on line {first_line + i}); the frames are kept as "
            "numbered."
        )
    return frame, time


def _check_metadata(header, frame, time, source, on_truncated):
    """Compare the frame count and the frame rate the metadata gives with the data.

    Fewer rows than ``Total Exported Frames`` is a file cut short (or trimmed):
    a note, or an error with ``on_truncated="raise"``. More rows, or times that
    do not advance at ``Export Frame Rate``, are notes.
    """
    n = len(frame)
    total = parse_number(header.meta, "Total Exported Frames", source, int)
    after = header.frame_line + 1 + n + header.n_cut
    if total is not None and n < total:
        cut = " and a cut row left out" if header.n_cut else ""
        message = (
            f"expected {total} data rows, as 'Total Exported Frames' says; got {n}"
            f"{cut}, so {total - n} frame(s) are missing (the file was cut short "
            "or trimmed)."
        )
        if on_truncated == "raise":
            raise format_error(
                source,
                after,
                f"{message} Pass on_truncated='warn' to read the rows there are.",
            )
        header.notes.append(
            f"{source}, line {after}: {message} The rows read are kept."
        )
    elif total is not None and n > total:
        header.notes.append(
            f"{source}: 'Total Exported Frames' says {total}; the file holds {n} "
            "data rows (edited?). All rows are read."
        )
    rate = parse_number(header.meta, "Export Frame Rate", source)
    rate = (
        rate
        if rate is not None
        else parse_number(header.meta, "Capture Frame Rate", source)
    )
    if rate is None or not rate > 0 or n < 3:
        return
    steps = np.diff(frame)
    per_frame = np.median(np.diff(time) / steps)
    if not (per_frame > 0 and abs(per_frame * rate - 1) > 0.01):
        return
    # Motive 3 rounds times to 1 ms, so at 360 Hz the steps read 0.002 or
    # 0.003 s and their median is 333 Hz: judge the rate by the times' slope
    # over the whole take, allowing for that rounding of its two ends.
    span = float(time[-1] - time[0])
    per_frame = span / float(frame[-1] - frame[0])
    if per_frame > 0 and abs(per_frame * rate - 1) > 0.01 + _TIME_ROUNDING / span:
        header.notes.append(
            f"{source}: the frame rate the metadata gives is {rate:g} Hz; the "
            f"times advance at {1 / per_frame:.6g} frames per second (from the "
            "first frame to the last). attrs['fs'] keeps the metadata's rate."
        )


def _select(assets, kind, names, source):
    if kind is not None:
        kinds = [kind] if isinstance(kind, str) else list(kind)
        present = list(dict.fromkeys(a.type for a in assets))
        lower = {k.lower() for k in kinds}
        missing = [k for k in kinds if k.lower() not in {p.lower() for p in present}]
        if missing:
            raise ValueError(
                f"kind={missing} names asset type(s) absent from {source}; it "
                f"holds {present}."
            )
        assets = [a for a in assets if a.type.lower() in lower]
    if names is not None:
        wanted = [names] if isinstance(names, str) else list(names)
        present = [a.key for a in assets]
        hits = [a for a in assets if a.key in wanted or a.name in wanted]
        found = {a.key for a in hits} | {a.name for a in hits}
        missing = [n for n in wanted if n not in found]
        if missing:
            raise ValueError(
                f"names={missing} are not assets of {source}"
                f"{' of kind ' + repr(kind) if kind is not None else ''}; it "
                f"holds {present}."
            )
        assets = hits
    return assets


_EXPECTED = "a Motive CSV export starting with 'Format Version,'"
_BINARY = "a .tak take, a C3D file, or a corrupted export?"


def _header_end(raw):
    """Offset after the Frame row, which ends the text checked as a whole.

    The data rows after it are checked cell by cell, so that a stray byte
    there is reported with its line and column.
    """
    frame = raw.find(b"\nFrame,", 0, 1 << 22)
    if frame < 0:
        return 1 << 16
    end = raw.find(b"\n", frame + 1)
    return len(raw) if end < 0 else end + 1


def _check_head(head, source):
    """Reject a binary pipe or device before reading it to its end.

    `head` is the first chunk of the stream and may end inside a line or a
    character, so its last byte is left to the check of the whole content.
    """
    limit = min(_header_end(head), len(head) - 1)
    check_text(head, source, _EXPECTED, limit=limit, binary_hint=_BINARY)


def _read_one(
    path_or_buffer, kind, names, length_units, trial, int_trial, on_truncated
):
    raw, source = read_bytes(path_or_buffer, use_mmap=True, head_check=_check_head)
    # A regular file is parsed by pandas from its path; anything else (a
    # buffer, a pipe) from the bytes read.
    path = os.fspath(path_or_buffer) if isinstance(raw, mmap.mmap) else None
    try:
        check_text(raw, source, _EXPECTED, limit=_header_end(raw), binary_hint=_BINARY)
        header = parse_header(raw, source, length_units)
        parsed, n_frames = _data_block(raw, header, source, path, on_truncated)
    finally:
        if isinstance(raw, mmap.mmap):
            try:
                raw.close()
            except BufferError:  # a view is still alive; the GC closes it
                pass
    notes = header.notes
    frame, time = _frames_and_time(parsed, header, source, notes)
    _check_metadata(header, frame, time, source, on_truncated)
    assets = _select(header.assets, kind, names, source)
    if not header.assets:
        notes.append(
            f"{source}: the export holds no assets (only Frame and Time "
            f"columns); its {n_frames} frames give an empty frame."
        )
    present = {c for a in assets for _, c in a.columns}
    columns = [c for c in _COLUMN_ORDER if c in present or c in ("x", "y", "z")]
    columns += sorted(present - set(columns))
    n_assets, n_cols = len(assets), len(columns)
    # Fill each tidy column (n_frames * n_assets values, frame-major) from the
    # file columns that hold it: one vectorised copy per file column, no loop
    # over rows. ``out`` is laid out as pandas stores a float block, so the
    # DataFrame below wraps it without another copy.
    file_columns = {}
    source_column = np.full((n_cols, n_assets), -1, dtype=np.intp)
    col_index = {c: k for k, c in enumerate(columns)}
    for a, asset in enumerate(assets):
        for j, column in asset.columns:
            source_column[col_index[column], a] = j
            file_columns[j] = parsed[j].to_numpy() if n_frames else np.empty(0)
    out = np.empty((n_cols, n_frames * n_assets))
    for k, column in enumerate(columns):
        target = out[k].reshape(n_frames, n_assets)
        # Copy in blocks of frames that stay in cache while the columns of all
        # assets are interleaved (twice as fast as whole-column copies).
        for lo in range(0, n_frames, _BLOCK):
            part = target[lo : lo + _BLOCK]
            for a in range(n_assets):  # loops over blocks and columns, not rows
                j = source_column[k, a]
                part[:, a] = file_columns[j][lo : lo + _BLOCK] if j >= 0 else np.nan
        if column in LENGTH_COLUMNS and header.divisor != 1.0:
            out[k] /= header.divisor
    values_df = pd.DataFrame(out.T, columns=columns, copy=False)
    code_type = np.int8 if n_assets < 127 else np.int32
    codes = np.tile(np.arange(n_assets, dtype=code_type), n_frames)
    front = {
        "trial": _constant(trial, n_frames * n_assets, int_trial),
        "frame": _repeat(frame, n_assets),
        "time": _repeat(time, n_assets),
    }
    if header.n_lead == 3:
        timecode = parsed[2].astype(object).to_numpy() if n_frames else []
        front["timecode"] = np.repeat(np.asarray(timecode, dtype=object), n_assets)
    for column, attr in (("marker", "key"), ("type", "type"), ("id", "id")):
        categories = pd.Index(
            list(dict.fromkeys(getattr(a, attr) for a in assets)), dtype=object
        )
        per_asset = categories.get_indexer([getattr(a, attr) for a in assets])
        per_asset = per_asset.astype(code_type)
        front[column] = pd.Categorical.from_codes(
            per_asset[codes] if n_assets else codes, categories=categories
        )
    # Inserting the leading columns leaves the float block as it is (concat
    # would copy it on pandas < 3).
    df = values_df
    for i, (column, values) in enumerate(front.items()):
        df.insert(i, column, values)
    df.attrs = _attrs(header, source, path_or_buffer, n_frames, assets)
    return df, notes


def _repeat(values, n):
    """``np.repeat(values, n)`` for 1-D `values`, by one broadcast copy."""
    out = np.empty((len(values), n), dtype=values.dtype)
    out[...] = values[:, None]
    return out.reshape(-1)


def _is_int(value):
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def _constant(value, n, as_int):
    if as_int:
        return np.zeros(n, dtype=np.int64) + value if value else np.zeros(n, np.int64)
    return pd.Categorical.from_codes(
        np.zeros(n, dtype=np.int64), categories=pd.Index([value], dtype=object)
    )


def _attrs(header, source, path_or_buffer, n_frames, assets):
    meta = header.meta
    start_text = meta.get("Capture Start Time", "")
    start = parse_start_time(start_text) if start_text else None
    if start is None and start_text:
        header.notes.append(
            f"{source}: could not read 'Capture Start Time' {start_text!r} as a "
            "date and time; attrs['capture_start_time'] keeps the text."
        )
        start = start_text
    capture = parse_number(meta, "Capture Frame Rate", source)
    export = parse_number(meta, "Export Frame Rate", source)
    attrs = {
        "fs": export if export is not None else capture,
        "capture_frame_rate": capture,
        "export_frame_rate": export,
        "take_name": meta.get("Take Name"),
        "take_notes": meta.get("Take Notes"),
        "capture_start_time": start,
        "capture_start_time_text": start_text or None,
        "capture_start_frame": parse_number(meta, "Capture Start Frame", source, int),
        "total_frames_in_take": parse_number(meta, "Total Frames in Take", source, int),
        "total_exported_frames": parse_number(
            meta, "Total Exported Frames", source, int
        ),
        "format_version": header.version,
        "length_units": header.unit,
        "rotation_type": header.rotation_type,
        "coordinate_space": meta.get("Coordinate Space"),
        "path": os.fspath(path_or_buffer)
        if isinstance(path_or_buffer, str | os.PathLike)
        else None,
        "n_frames": n_frames,
        "metadata": dict(meta),
    }
    if header.has_parent:
        attrs["parent"] = {a.key: a.parent for a in assets}
    return attrs


def _is_path_list(obj):
    return isinstance(obj, list | tuple) and all(
        isinstance(p, str | os.PathLike) for p in obj
    )


def read_motive(
    path_or_buffer,
    *,
    kind=None,
    names=None,
    length_units=None,
    trial=None,
    on_truncated="warn",
):
    """Read OptiTrack Motive CSV exports into a tidy frame.

    Reads the CSV files Motive 1.x to 3.x exports (format versions 1.21 to
    1.24): markers (labelled ``Subject:marker`` or ``Unlabeled 1036``), rigid
    bodies with quaternion or Euler rotations, rigid-body markers, and the
    per-asset ``Mean Marker Error``, ``Error Per Marker`` and
    ``Marker Quality`` columns. Header rows are found by their content, not
    their position, so files re-saved by Excel or R, files without the
    ``Type``/``Name``/``ID`` labels (1.21, 1.22), with a ``Parent`` row or a
    ``TimeCode`` column all read the same way.

    Parameters
    ----------
    path_or_buffer : str, path-like, file object, or list of str or path-like
        The export to read, or a list of exports to read as trials.
    kind : str or list of str, default=None
        Asset types to keep, as the ``Type`` row names them ("Marker",
        "Rigid Body", "Rigid Body Marker", ...), case-insensitive. ``None``
        keeps all.
    names : str or list of str, default=None
        Assets to keep, by their ``marker`` value or display name. ``None``
        keeps all.
    length_units : {"m", "cm", "mm", "in", "ft"}, default=None
        Unit of the file's lengths, needed only for files without a
        ``Length Units`` key (Motive 1.x exports edited by hand or re-saved).
        It must agree with the key where the key exists.
    trial : int, str, or list, default=None
        Value of the ``trial`` column: one per file. ``None`` means 0 for
        one file and ``0 .. n_files - 1`` for a list.
    on_truncated : {"warn", "raise"}, default="warn"
        What a file cut short does: one that ends inside a data row (the row
        lacks its line end), or holds fewer rows than its ``Total Exported
        Frames``. ``"warn"`` reads the complete rows, leaves the cut row out
        and warns how many frames are missing against the metadata;
        ``"raise"`` raises :class:`~sksew.exceptions.FormatError`.

    Returns
    -------
    df : pandas.DataFrame
        One row per frame and asset, frame after frame (assets in file order
        within a frame), with columns

        - ``trial`` : the trial value;
        - ``frame`` : int64, Motive's frame number, kept as written;
        - ``time`` : float64, seconds, as written in the file (it already
          follows the export rate when that differs from the capture rate);
        - ``timecode`` : str, only if the file has a ``TimeCode`` column;
        - ``marker`` : categorical, the asset's display name; where several
          assets share one, ``"name [type]"`` (or ``"name [type id]"`` for the
          same type), so every asset has its own value;
        - ``type``, ``id`` : categorical, the asset's type and Motive ID;
        - ``x, y, z`` : float64, position in metres in Motive's frame (Y up);
        - ``qx, qy, qz, qw`` : quaternion of rigid bodies (Rotation Type
          Quaternion); ``rx, ry, rz`` : Euler angles in degrees about X, Y and
          Z, applied in the order ``attrs["rotation_type"]`` gives;
        - ``mean_marker_error``, ``error_per_marker`` : metres;
          ``marker_quality`` : 0 to 1.

        Rotation and quality columns appear only when a kept asset has them,
        and are NaN for assets without them. Empty cells (occlusions) are NaN;
        every data row of the file gives a frame. `DataFrame.attrs` holds
        ``fs`` (export frame rate, Hz), ``capture_frame_rate``,
        ``export_frame_rate``, ``take_name``, ``capture_start_time`` (a
        Timestamp, or the text if it cannot be read), ``format_version``,
        ``length_units`` (as found, or None), ``rotation_type``,
        ``coordinate_space``, ``path``, ``n_frames`` and ``metadata`` (every
        key of the first line). For a list of files, a key whose value is the
        same in all files holds that value; otherwise a list, one per trial.

    Raises
    ------
    FormatError
        If a file does not follow the format; the message names the file, the
        line and what was expected. Also for a missing ``Length Units`` key
        without `length_units`, a number that is not finite (``inf``,
        ``1e400``), frame numbers or times that run backwards, and, with
        ``on_truncated="raise"``, a file cut short.
    ValueError
        If `kind`, `names` or `length_units` ask for what the file lacks.

    Warns
    -----
    UserWarning
        When frame numbers jump (counting the jumps), when display names are
        shared, when ``Capture Start Time`` cannot be read, for an untested
        format version, an unknown column kind, or a file without assets;
        when the rows disagree with ``Total Exported Frames`` or the times with
        the frame rate, and (``on_truncated="warn"``) for a file cut short.

    See Also
    --------
    write_motive : Write a tidy frame as a Motive export.
    to_trials : Turn the tidy frame into a trial collection.

    Notes
    -----
    A file that starts with a byte-order mark is rejected: Motive never
    writes one, and accepting it would hide that the file was re-encoded
    (Excel's "CSV UTF-8", which may also have changed numbers). Cells reading
    ``NA`` or ``NaN`` (R's ``write.csv``) count as empty; ``inf`` and numbers
    beyond the float64 range are errors. Values are the nearest float64 to
    the text, on every supported pandas. A pipe, device or stream is read up
    to ``sksew.io._common.MAX_STREAM_BYTES`` (1 GiB); see :ref:`bad-input`.

    Examples
    --------
    >>> import io
    >>> from sksew.io import read_motive
    >>> text = (
    ...     "Format Version,1.23,Take Name,demo,Export Frame Rate,120.000000,"
    ...     "Length Units,Millimeters\\n\\n"
    ...     ",Type,Marker,Marker,Marker\\n,Name,hand:tip,hand:tip,hand:tip\\n"
    ...     ',ID,"1","1","1"\\n,,Position,Position,Position\\n'
    ...     "Frame,Time (Seconds),X,Y,Z\\n"
    ...     "0,0.000000,10.0,20.0,30.0\\n1,0.008333,,,\\n")
    >>> df = read_motive(io.StringIO(text))
    >>> df[["frame", "time", "marker", "x", "y", "z"]]
       frame      time    marker     x     y     z
    0      0  0.000000  hand:tip  0.01  0.02  0.03
    1      1  0.008333  hand:tip   NaN   NaN   NaN
    >>> df.attrs["fs"], df.attrs["length_units"]
    (120.0, 'Millimeters')
    """
    if on_truncated not in _ON_TRUNCATED:
        raise ValueError(
            f"on_truncated must be one of {list(_ON_TRUNCATED)}; got {on_truncated!r}."
        )
    if _is_path_list(path_or_buffer):
        paths = list(path_or_buffer)
        if trial is None:
            trials = list(range(len(paths)))
        else:
            trials = list(trial) if isinstance(trial, list | tuple) else None
            if trials is None or len(trials) != len(paths):
                raise ValueError(
                    f"trial must be a list of {len(paths)} values, one per file; "
                    f"got {trial!r}."
                )
            if len(set(trials)) != len(trials):
                raise ValueError(f"trial values must be unique; got {trials}.")
        frames = []
        for path, t in zip(paths, trials, strict=True):
            df, notes = _read_one(
                path,
                kind,
                names,
                length_units,
                t,
                all(map(_is_int, trials)),
                on_truncated,
            )
            for note in notes:
                warnings.warn(note, UserWarning, stacklevel=2)
            frames.append(df)
        return concat_trials(frames)
    if isinstance(path_or_buffer, list | tuple):
        raise TypeError(
            "A list passed as path_or_buffer must hold only paths (str or path-like)."
        )
    trial = 0 if trial is None else trial
    df, notes = _read_one(
        path_or_buffer, kind, names, length_units, trial, _is_int(trial), on_truncated
    )
    for note in notes:
        warnings.warn(note, UserWarning, stacklevel=2)
    return df
