"""Reader and writer of ShokacChip force logs (the sksew log format).

Touchence publishes no log format for the ShokacChip three-axis tactile sensor,
so sksew defines one (``docs/shokac.rst`` is its specification): a UTF-8 CSV
file that starts with ``# key: value`` metadata lines, then the header
``time_s,sensor,seq,x,y,z,temp``, then one line per sample.
"""

import csv
import io
import math
import os
import re
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from sksew.io._common import (
    check_text,
    concat_trials,
    excerpt,
    format_error,
    read_bytes,
    scan_floats,
)

__all__ = ["read_shokac", "write_shokac"]

FORMAT = "sksew-shokac/1"
HEADER = "time_s,sensor,seq,x,y,z,temp"
_COLUMNS = HEADER.split(",")
_FLOAT_COLUMNS = ["time_s", "x", "y", "z", "temp"]
_DTYPES = {
    "time_s": "float64",
    "sensor": "category",
    "seq": "int64",
    "x": "float64",
    "y": "float64",
    "z": "float64",
    "temp": "float64",
}
_AXES = ("x", "y", "z")
_UNITS = ("raw", "N")
_KNOWN_KEYS = ("format", "device", "sample_rate_hz", "units", "temp_units", "trial")
_KNOWN_KEYS += ("n_samples",)
_META_RE = re.compile(r"#\s*([A-Za-z_][A-Za-z0-9_.\-]*)\s*:\s?(.*)")
_INT_RE = re.compile(r"[+-]?\d+")


# ---------------------------------------------------------------------------
# Shared low-level helpers (also used by the serial-stream reader)


def _check_log_text(data, name, expected):
    """The text check of every reader; returns the bytes with CRLF made LF."""
    check_text(data, name, expected)
    return data.replace(b"\r\n", b"\n") if b"\r" in data else data


def _line_bounds(block):
    """Start and end (exclusive, without the newline) of each line of ``block``.

    ``block`` must end with a newline.
    """
    arr = np.frombuffer(block, dtype=np.uint8)
    ends = np.flatnonzero(arr == 10)
    starts = np.empty_like(ends)
    starts[:1] = 0
    starts[1:] = ends[:-1] + 1
    return arr, starts, ends


# ---------------------------------------------------------------------------
# Reading


def _parse_metadata(data, name):
    """Parse the ``#`` lines and the column header.

    Returns ``(meta, header_line, data_start)``: the metadata dict in file
    order, the 1-based line number of the column header and the byte offset of
    the first data line.
    """
    meta = {}
    lines = {}
    pos, line = 0, 1
    while True:
        end = data.find(b"\n", pos)
        if end < 0:
            what = "a '# key: value' metadata line or" if line > 1 else ""
            raise format_error(
                name,
                line,
                f"expected {what} the column header {HEADER!r} ended by a "
                f"newline; the file ends here (truncated?). Got "
                f"{excerpt(data[pos:])}.",
            )
        text = data[pos:end].decode("utf-8")
        if line == 1 and not text.startswith("#"):
            raise format_error(
                name,
                1,
                f"expected the first line '# format: {FORMAT}' of a ShokacChip "
                f"log; got {excerpt(text)}.",
            )
        if not text.startswith("#"):
            break
        match = _META_RE.fullmatch(text)
        if match is None:
            raise format_error(
                name,
                line,
                f"expected a '# key: value' metadata line; got {excerpt(text)}.",
            )
        key, value = match.group(1), match.group(2).strip()
        if key in meta:
            raise format_error(
                name,
                line,
                f"metadata key {key!r} must appear once; it already appeared on "
                f"line {lines[key]}.",
            )
        if line == 1 and key != "format":
            raise format_error(
                name,
                1,
                f"expected the first line '# format: {FORMAT}'; got {excerpt(text)}.",
            )
        meta[key] = value
        lines[key] = line
        pos, line = end + 1, line + 1
    if meta["format"] != FORMAT:
        raise format_error(
            name,
            1,
            f"expected format {FORMAT!r}; got {meta['format']!r} (a newer or "
            "foreign format).",
        )
    if text != HEADER:
        hint = ""
        for delimiter, word in ((";", "semicolon"), ("\t", "tab")):
            if delimiter in text:
                hint = f" The delimiter must be a comma, not a {word}."
        raise format_error(
            name,
            line,
            f"expected the column header {HEADER!r}; got {excerpt(text)}.{hint}",
        )
    return meta, lines, line, end + 1


def _metadata_to_attrs(meta, lines, name, path_or_buffer):
    def need(key):
        """Return the value of a required key, or raise naming it."""
        if key not in meta:
            raise format_error(
                name,
                1,
                f"the metadata must give '# {key}: ...'; the keys found are "
                f"{list(meta)}.",
            )
        return meta[key]

    fs_text = need("sample_rate_hz")
    try:
        fs = float(fs_text)
    except ValueError:
        fs = math.nan
    if not (math.isfinite(fs) and fs > 0):
        raise format_error(
            name,
            lines["sample_rate_hz"],
            f"sample_rate_hz must be a positive number (Hz); got {fs_text!r}.",
        )
    units = need("units")
    if units not in _UNITS:
        raise format_error(
            name,
            lines["units"],
            f"units must be one of {list(_UNITS)}; got {units!r}.",
        )
    n_samples = None
    if "n_samples" in meta:
        if not re.fullmatch(r"\d+", meta["n_samples"]):
            raise format_error(
                name,
                lines["n_samples"],
                f"n_samples must be a non-negative integer; got {meta['n_samples']!r}.",
            )
        n_samples = int(meta["n_samples"])
    serials, calibration, extra = {}, {}, {}
    for key, value in meta.items():
        if key in _KNOWN_KEYS:
            continue
        if key.startswith("serial."):
            serials[key[len("serial.") :]] = value
        elif key.startswith("calibration."):
            sensor, _, axis = key[len("calibration.") :].rpartition(".")
            if not sensor or axis not in _AXES:
                raise format_error(
                    name,
                    lines[key],
                    "expected a key 'calibration.<sensor>.<axis>' with axis one "
                    f"of {list(_AXES)}; got {key!r}.",
                )
            try:
                coef = [float(c) for c in value.replace(",", " ").split()]
            except ValueError:
                coef = []
            if not coef or not all(math.isfinite(c) for c in coef):
                raise format_error(
                    name,
                    lines[key],
                    "expected polynomial coefficients (highest power first, raw "
                    f"counts to newtons) separated by spaces; got {value!r}.",
                )
            calibration.setdefault(sensor, {})[axis] = coef
        else:
            extra[key] = value
    attrs = {
        "format_version": meta["format"],
        "device": meta.get("device"),
        "fs": fs,
        "units": units,
        "temp_units": meta.get("temp_units", "raw"),
        "serials": serials,
        "calibration": calibration,
        "calibrated": False,
        "n_samples": n_samples,
        "metadata": extra,
        "path": name if isinstance(path_or_buffer, str | os.PathLike) else None,
    }
    trial = meta.get("trial")
    if trial is not None and _INT_RE.fullmatch(trial):
        trial = int(trial)
    return attrs, trial


def _check_fields(block, name, first_line):
    """Return the error for the first line without 7 fields (None if none)."""
    arr, starts, ends = _line_bounds(block)
    commas = np.flatnonzero(arr == 44)
    n_fields = np.searchsorted(commas, ends) - np.searchsorted(commas, starts) + 1
    bad = np.flatnonzero(n_fields != len(_COLUMNS))
    if not len(bad):
        return None
    row = int(bad[0])
    text = block[starts[row] : ends[row]]
    got = "an empty line" if not text else f"{n_fields[row]} fields {excerpt(text)}"
    hint = (
        " Numbers must use '.' as decimal point, not ','."
        if n_fields[row] > len(_COLUMNS)
        else ""
    )
    return format_error(
        name,
        first_line + row,
        f"expected {len(_COLUMNS)} comma-separated fields ({HEADER}); got {got}.{hint}",
    )


def _diagnose(block, name, first_line, start_row=0):
    """Find the first cell that is not what its column needs; return the error.

    Lines before `start_row` (0-based) are known to be good and skipped.
    """
    if start_row:
        cut = 0
        for _ in range(start_row):
            cut = block.index(b"\n", cut) + 1
        block, first_line = block[cut:], first_line + start_row
    cells = pd.read_csv(
        io.BytesIO(block),
        header=None,
        names=_COLUMNS,
        dtype=str,
        keep_default_na=False,
        na_filter=False,
        quoting=csv.QUOTE_NONE,
    )
    for column in _COLUMNS:
        text = cells[column].to_numpy(dtype=object)
        if column == "sensor":
            continue
        if column == "seq":
            bad = ~pd.Series(text).str.fullmatch(r"\s*[+-]?\d+\s*").to_numpy(bool)
            # int64 holds 18 digits for sure; longer counters are checked one by one
            long = np.flatnonzero(~bad & (pd.Series(text).str.len() > 18).to_numpy())
            for row in long:
                bad[row] = not -(2**63) <= int(text[row]) < 2**63
            what = "an integer sample counter below 2**63"
        else:
            number = pd.to_numeric(pd.Series(text), errors="coerce").to_numpy()
            empty = pd.Series(text).str.strip().to_numpy(dtype=object) == ""
            bad = (np.isnan(number) & ~empty) | np.isinf(number)
            if column == "time_s":
                bad |= empty
            finite = ""
            if bad.any():
                try:  # a number beyond float64 may read as NaN in pandas < 3
                    value = float(text[np.flatnonzero(bad)[0]])
                except ValueError:
                    value = 0.0
                finite = "" if math.isfinite(value) else "finite "
            what = f"a {finite}number with a '.' decimal point" + (
                "" if column == "time_s" else " or an empty cell (NaN)"
            )
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            return format_error(
                name,
                first_line + row,
                f"column {column!r} must hold {what}; got {excerpt(text[row])}.",
            )
    return None


_EXPECTED = f"a ShokacChip log starting '# format: {FORMAT}'"
_ON_TRUNCATED = ("warn", "raise")


def _check_head(head, name):
    """Reject a binary pipe or device before reading it to its end."""
    check_text(head, name, _EXPECTED, limit=len(head) - 1)


def _read_one(path_or_buffer, trial, calibrated, on_truncated):
    data, name = read_bytes(path_or_buffer, head_check=_check_head)
    data = _check_log_text(data, name, _EXPECTED)
    meta, lines, header_line, start = _parse_metadata(data, name)
    attrs, file_trial = _metadata_to_attrs(meta, lines, name, path_or_buffer)
    first_line = header_line + 1
    block = data[start:]
    n_cut = 0
    if block and not block.endswith(b"\n"):
        n_lines = block.count(b"\n")
        tail = excerpt(block[block.rfind(b"\n") + 1 :])
        if on_truncated == "raise":
            raise format_error(
                name,
                first_line + n_lines,
                "expected a data line ended by a newline; the file ends inside the "
                f"line {tail} (truncated?). Pass on_truncated='warn' to read the "
                f"{n_lines} complete lines before it.",
            )
        warnings.warn(
            f"{name}, line {first_line + n_lines}: the file ends inside the line "
            f"{tail} (truncated?); it is left out and the {n_lines} complete lines "
            "before it are read.",
            UserWarning,
            stacklevel=3,
        )
        block, n_cut = block[: block.rfind(b"\n") + 1], 1
    # Fast check: 6 commas per line in total. A short line then has a long
    # partner, which pandas rejects; either way _check_fields finds the line.
    (n, n_commas, _), exact = scan_floats(block, 0, len(block))
    if n_commas != (len(_COLUMNS) - 1) * n:
        raise _check_fields(block, name, first_line)
    announced = attrs["n_samples"]
    if announced is not None and announced != n:
        if announced < n or on_truncated == "raise":
            hint = "" if announced < n else " Pass on_truncated='warn' to read them."
            raise format_error(
                name,
                lines["n_samples"],
                f"the header announces n_samples={announced} data lines; the file "
                f"holds {n} (truncated or edited?).{hint}",
            )
        cut = " and a cut line" if n_cut else ""
        warnings.warn(
            f"{name}, line {first_line + n + n_cut}: expected {announced} data "
            f"lines, as the header's n_samples says; got {n}{cut}, so "
            f"{announced - n} sample(s) are missing (the log was cut short). The "
            "lines read are kept.",
            UserWarning,
            stacklevel=3,
        )
    if n:
        try:
            with np.errstate(invalid="ignore", over="ignore"):  # pandas' casts
                raw = pd.read_csv(
                    io.BytesIO(block),
                    header=None,
                    names=_COLUMNS,
                    dtype=_DTYPES,
                    na_values=[""],
                    keep_default_na=False,
                    quoting=csv.QUOTE_NONE,
                    **exact,
                )
        except (ValueError, OverflowError) as exc:
            error = _check_fields(block, name, first_line) or _diagnose(
                block, name, first_line
            )
            if error is None:  # pragma: no cover - pandas found something we did not
                error = format_error(
                    name, first_line, f"could not parse the data: {exc}"
                )
            raise error from None
        if raw["seq"].dtype != np.int64:  # pandas widens to uint64 past 2**63
            raise _diagnose(block, name, first_line) or format_error(
                name, first_line, "column 'seq' must hold integers below 2**63."
            )
        if len(raw) != n:
            raise _check_fields(block, name, first_line) or format_error(
                name, first_line, f"expected {n} data rows; pandas read {len(raw)}."
            )
    else:
        raw = pd.DataFrame({c: pd.Series([], dtype=d) for c, d in _DTYPES.items()})
    _check_finite(raw, block, name, first_line)
    codes, order = _check_samples(raw, name, first_line, attrs["fs"])
    if calibrated:
        fx, fy, fz = _apply_calibration(raw, attrs, name)
        attrs["units"] = "N"
        attrs["calibrated"] = True
    else:
        fx, fy, fz = (raw[a].to_numpy() for a in _AXES)
    if trial is None:
        trial = 0 if file_trial is None else file_trial
    sensor = (
        raw["sensor"].astype(raw["sensor"].cat.categories.dtype)
        if n
        else pd.Series([], dtype=str)
    )
    frame = _cumcount(codes, order)
    df = pd.DataFrame(
        {
            "trial": _constant(trial, n),
            "frame": frame,
            "time": raw["time_s"].to_numpy(),
            "sensor": sensor,
            "fx": fx,
            "fy": fy,
            "fz": fz,
            "seq": raw["seq"].to_numpy(),
            "temp": raw["temp"].to_numpy(),
        },
        copy=False,  # no consolidation into new blocks: the columns are fresh
    )
    df.attrs = attrs
    return df


def _check_finite(raw, block, name, first_line):
    """Reject inf, 1e400 and the like in x, y, z and temp (NaN is an empty cell)."""
    rows = [
        np.flatnonzero(np.isinf(raw[c].to_numpy())) for c in ("x", "y", "z", "temp")
    ]
    rows = [int(r[0]) for r in rows if len(r)]
    if rows:
        error = _diagnose(block, name, first_line, start_row=min(rows))
        raise (
            error
            if error is not None
            else format_error(
                name, first_line + min(rows), "expected finite numbers; got inf."
            )
        )


def _check_samples(raw, name, first_line, fs):
    """Validate sensor names, times and per-sensor counters of parsed rows.

    ``raw["sensor"]`` is categorical. Returns the sensor code of each row and
    the row order that groups the rows by sensor (stable).
    """
    if not len(raw):
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.intp)
    sensor = raw["sensor"]
    codes = sensor.cat.codes.to_numpy()
    names = sensor.cat.categories
    missing = codes < 0
    if missing.any():
        row = int(np.flatnonzero(missing)[0])
        raise format_error(
            name,
            first_line + row,
            "column 'sensor' must name the sensor; got an empty cell.",
        )
    time = raw["time_s"].to_numpy()
    bad = ~np.isfinite(time)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise format_error(
            name,
            first_line + row,
            "column 'time_s' must hold a finite time in seconds; got "
            + ("an empty cell." if np.isnan(time[row]) else f"{float(time[row])!r}."),
        )
    seq = raw["seq"].to_numpy()
    if (seq < 0).any():
        row = int(np.flatnonzero(seq < 0)[0])
        raise format_error(
            name,
            first_line + row,
            f"column 'seq' must hold a non-negative sample counter; got {seq[row]}.",
        )
    order = _by_sensor(codes, len(names))
    same = codes[order][1:] == codes[order][:-1]
    dseq = np.diff(seq[order])
    bad = same & (dseq <= 0)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        prev, row = int(order[k]), int(order[k + 1])
        raise format_error(
            name,
            first_line + row,
            f"seq must increase from sample to sample of sensor "
            f"{names[codes[row]]!r}; got {seq[row]} after {seq[prev]} on line "
            f"{first_line + prev}.",
        )
    bad = same & (np.diff(time[order]) < 0)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        prev, row = int(order[k]), int(order[k + 1])
        raise format_error(
            name,
            first_line + row,
            f"time_s must not decrease from sample to sample of sensor "
            f"{names[codes[row]]!r}; got {float(time[row])!r} after "
            f"{float(time[prev])!r} on line {first_line + prev}.",
        )
    steps = np.diff(time[order])[same & (dseq > 0)] / dseq[same & (dseq > 0)]
    if len(steps) >= 2:
        per_sample = float(np.median(steps))
        if per_sample > 0 and abs(per_sample * fs - 1) > 0.01:
            warnings.warn(
                f"{name}: the header's sample_rate_hz is {fs:g} Hz; the times "
                f"advance at {1 / per_sample:.6g} samples per second (median). "
                "attrs['fs'] keeps the header's rate.",
                UserWarning,
                stacklevel=4,
            )
    gaps = same & (dseq > 1)
    if gaps.any():
        lost = int((dseq[gaps] - 1).sum())
        first = first_line + int(order[int(np.flatnonzero(gaps)[0])])
        message = (
            f"{name}: the sample counter seq skips {lost} sample(s) in "
            f"{int(gaps.sum())} gap(s) (first after line {first}"
        )
        if len(names) > 1:
            hit = [str(names[c]) for c in pd.unique(codes[order][1:][gaps])]
            message += (
                f", sensor(s) {hit}); the device lost them. The rows read are all "
                "kept; frame counts each sensor's own samples, so after the gap "
                f"the frames of {hit} no longer line up with the other sensors' "
                "(to_trials refuses to pair them)."
            )
        else:
            message += "); the device lost them. The rows read are all kept."
        warnings.warn(
            message,
            UserWarning,
            stacklevel=4,
        )
    return codes, order


def _by_sensor(codes, n_codes):
    """Stable order of rows grouping them by code: one pass per code if few."""
    if n_codes > 32:
        return np.argsort(codes, kind="stable")
    return np.concatenate([np.flatnonzero(codes == c) for c in range(n_codes)])


def _constant(value, n):
    """Column of ``n`` copies of ``value`` (int64 for ints, else pandas' choice)."""
    if isinstance(value, int | np.integer) and not isinstance(value, bool):
        return np.full(n, value, dtype=np.int64)
    return pd.Series([value]).iloc[np.zeros(n, dtype=np.intp)].reset_index(drop=True)


def _cumcount(codes, order=None):
    """Index of each row among the earlier rows with the same code.

    `order` is a stable order grouping the rows by code, if already known.
    """
    if not len(codes):
        return np.zeros(0, dtype=np.int64)
    order = np.argsort(codes, kind="stable") if order is None else order
    sorted_codes = codes[order]
    first = np.flatnonzero(np.r_[True, sorted_codes[1:] != sorted_codes[:-1]])
    rank = np.arange(len(codes), dtype=np.int64)
    rank -= np.repeat(first, np.diff(np.r_[first, len(codes)]))
    out = np.empty(len(codes), dtype=np.int64)
    out[order] = rank
    return out


def _apply_calibration(raw, attrs, name):
    if attrs["units"] != "raw":
        raise ValueError(
            f"calibrated=True needs raw counts; file {name!r} already holds "
            f"values in {attrs['units']!r}."
        )
    calibration = attrs["calibration"]
    sensor = raw["sensor"].to_numpy(dtype=object)
    present = list(pd.unique(sensor))
    missing = [
        f"{s}.{a}" for s in present for a in _AXES if a not in calibration.get(s, {})
    ]
    if missing:
        raise ValueError(
            "calibrated=True needs a '# calibration.<sensor>.<axis>: ...' line for "
            f"every sensor and axis; file {name!r} lacks {missing}."
        )
    out = []
    for axis in _AXES:
        values = raw[axis].to_numpy().copy()
        for s in present:
            rows = sensor == s
            values[rows] = np.polyval(calibration[s][axis], values[rows])
        out.append(values)
    return out


def read_shokac(path_or_buffer, *, trial=None, calibrated=False, on_truncated="warn"):
    """Read ShokacChip force logs into a tidy force frame.

    Reads the sksew ShokacChip log format (see the format specification in the
    documentation, page "ShokacChip logs"): ``# key: value`` metadata lines,
    the header ``time_s,sensor,seq,x,y,z,temp`` and one line per sample. The
    file is validated as a whole; anything that does not follow the format
    raises :class:`~sksew.exceptions.FormatError` naming the file, the line and
    what was expected there. No line is skipped.

    Parameters
    ----------
    path_or_buffer : str, os.PathLike, file-like or list of these
        Log file(s). A list reads several files as consecutive trials.
    trial : int, str or list, default=None
        Value of the ``trial`` column. ``None`` uses the file's ``# trial:``
        line, else 0; for a list of files, ``None`` numbers them 0, 1, ... and
        a list gives one value per file.
    calibrated : bool, default=False
        Whether to convert raw counts to newtons with the file's calibration
        polynomials (``# calibration.<sensor>.<axis>:`` lines). Without it,
        ``fx, fy, fz`` are the values as stored and ``attrs["units"]`` says
        which units they are in (``"raw"`` counts unless the file says
        ``N``). With it, every sensor and axis needs a calibration line and the
        file must hold raw counts, else a ``ValueError`` is raised.
    on_truncated : {"warn", "raise"}, default="warn"
        What a log cut short does: one that ends inside a data line, or holds
        fewer lines than its ``# n_samples:``. ``"warn"`` reads the complete
        lines, leaves the cut line out and warns how many samples are missing;
        ``"raise"`` raises :class:`~sksew.exceptions.FormatError`.

    Returns
    -------
    df : pandas.DataFrame
        One row per sample, in file order, with columns ``trial``, ``frame``
        (sample index of each sensor within its trial, from 0), ``time``
        (seconds, as stored), ``sensor``, ``fx, fy, fz`` (the x, y, z
        channels; raw counts unless calibrated), ``seq`` (the device's sample
        counter) and ``temp`` (raw temperature reading). Empty cells are NaN.
        ``df.attrs`` holds ``fs`` (Hz), ``units``, ``temp_units``, ``device``,
        ``serials`` (sensor to serial number), ``calibration`` (sensor to axis
        to coefficients), ``calibrated``, ``n_samples``,
        ``metadata`` (other keys, as text), ``format_version`` and ``path``
        (``None`` for a buffer); for a list of files, a key that differs
        between files holds the list of the files' values.

    Raises
    ------
    FormatError
        If a file does not follow the format, including numbers that are not
        finite (``inf``, ``1e400``) and, with ``on_truncated="raise"``, a log
        cut short.
    ValueError
        If ``calibrated=True`` and the calibration is missing or the values are
        not raw counts, or files of different units are read together.

    Warns
    -----
    UserWarning
        If the sample counter ``seq`` of a sensor skips values (samples the
        device lost); the warning counts them. If the times do not advance at
        ``sample_rate_hz``, and (``on_truncated="warn"``) for a log cut short.

    See Also
    --------
    write_shokac : Write a force frame in this format.
    read_shokac_serial : Parse a raw capture of the Touchence hub's stream.
    sksew.io.to_trials : Turn the frame into a trial collection.

    Notes
    -----
    ``frame`` is not stored in the file; it is re-derived as the per-sensor
    sample index, so several sensors sampled together line up frame by frame
    in :func:`~sksew.io.to_trials`. Values are the nearest float64 to the text
    on every supported pandas. A pipe, device or stream is read up to 1 GiB
    (``sksew.io._common.MAX_STREAM_BYTES``); see :ref:`bad-input`.

    Examples
    --------
    >>> import io
    >>> from sksew.io import read_shokac
    >>> log = io.StringIO(
    ...     "# format: sksew-shokac/1\\n"
    ...     "# sample_rate_hz: 100\\n"
    ...     "# units: raw\\n"
    ...     "time_s,sensor,seq,x,y,z,temp\\n"
    ...     "0.0,thumb,0,512,510,530,401\\n"
    ...     "0.01,thumb,1,515,509,,401\\n"
    ... )
    >>> df = read_shokac(log)
    >>> df[["frame", "time", "sensor", "fx", "fz"]]
       frame  time sensor     fx     fz
    0      0  0.00  thumb  512.0  530.0
    1      1  0.01  thumb  515.0    NaN
    >>> df.attrs["units"], df.attrs["fs"]
    ('raw', 100.0)
    """
    if on_truncated not in _ON_TRUNCATED:
        raise ValueError(
            f"on_truncated must be one of {list(_ON_TRUNCATED)}; got {on_truncated!r}."
        )
    if isinstance(path_or_buffer, list | tuple):
        sources = list(path_or_buffer)
        if not sources:
            raise ValueError("path_or_buffer must name at least one file; got [].")
        trials = list(range(len(sources))) if trial is None else trial
        if not isinstance(trials, list | tuple | np.ndarray) or len(trials) != len(
            sources
        ):
            raise ValueError(
                f"trial must be None or a list of one value per file "
                f"({len(sources)} files); got {trial!r}."
            )
        frames = [
            _read_one(source, t, calibrated, on_truncated)
            for source, t in zip(sources, trials, strict=True)
        ]
        units = {f.attrs["units"] for f in frames}
        if len(units) > 1:
            raise ValueError(
                f"All files must hold values in the same units; got {sorted(units)}."
            )
        return concat_trials(frames)
    return _read_one(path_or_buffer, trial, calibrated, on_truncated)


# ---------------------------------------------------------------------------
# Writing


def _is_calibration(calibration):
    """Whether ``calibration`` is ``{sensor: {axis: finite coefficients}}``."""
    if not isinstance(calibration, dict):
        return False
    for axes in calibration.values():
        if not isinstance(axes, dict) or not set(axes) <= set(_AXES):
            return False
        for coef in axes.values():
            try:
                values = np.asarray(coef, dtype=np.float64)
            except (TypeError, ValueError):
                return False
            if values.ndim != 1 or not len(values) or not np.isfinite(values).all():
                return False
    return True


def _check_meta_value(key, value):
    text = str(value)
    if "\n" in text or "\r" in text:
        raise ValueError(f"Metadata {key!r} must be one line of text; got {text!r}.")
    return text


def write_shokac(
    df,
    path_or_buffer,
    *,
    fs=None,
    units=None,
    device=None,
    serials=None,
    calibration=None,
    temp_units=None,
    metadata=None,
):
    """Write a tidy force frame as a ShokacChip log.

    Writes the sksew ShokacChip log format that :func:`read_shokac` reads:
    metadata lines, the header ``time_s,sensor,seq,x,y,z,temp`` and one line
    per row of ``df``, in row order. Floats are written with the shortest
    text that reads back to the same float64, and NaN as an empty cell, so
    ``read_shokac`` gives back the same values exactly.

    Parameters
    ----------
    df : pandas.DataFrame
        Force frame of one trial with columns ``time`` (seconds), ``sensor``,
        ``fx, fy, fz`` and optionally ``seq`` (non-negative integer counter,
        increasing per sensor; default: ``frame`` if present, else the
        per-sensor row index), ``temp`` (default: empty) and ``trial`` (one
        value, written as ``# trial:``).
    path_or_buffer : str, os.PathLike or file-like
        Destination path, or a text or binary buffer with ``write``.
    fs : float, default=None
        Sample rate in Hz. ``None`` uses ``df.attrs["fs"]``.
    units : {"raw", "N"}, default=None
        Units of ``fx, fy, fz``. ``None`` uses ``df.attrs["units"]``, else
        ``"raw"``.
    device : str, default=None
        Device description. ``None`` uses ``df.attrs["device"]``.
    serials : dict of str to str, default=None
        Serial number of each sensor. ``None`` uses ``df.attrs["serials"]``.
    calibration : dict, default=None
        ``{sensor: {"x": coefs, "y": coefs, "z": coefs}}``: polynomial
        coefficients (highest power first) from raw counts to newtons. ``None``
        uses ``df.attrs["calibration"]``.
    temp_units : str, default=None
        Units of ``temp``. ``None`` uses ``df.attrs["temp_units"]``, else
        ``"raw"``.
    metadata : dict of str to str, default=None
        Further ``# key: value`` lines. ``None`` uses ``df.attrs["metadata"]``.

    Returns
    -------
    None
        The log is written to ``path_or_buffer``.

    Raises
    ------
    ValueError
        If a required column or ``fs`` is missing, ``df`` holds several
        trials, a sensor name cannot be stored, times are not finite or ``seq``
        does not increase per sensor.

    See Also
    --------
    read_shokac : Read the log back.

    Examples
    --------
    >>> import io
    >>> import pandas as pd
    >>> from sksew.io import read_shokac, write_shokac
    >>> df = pd.DataFrame({"time": [0.0, 0.01], "sensor": "thumb",
    ...                    "fx": [512.0, 515.0], "fy": 510.0, "fz": 530.0})
    >>> buf = io.StringIO()
    >>> write_shokac(df, buf, fs=100.0)
    >>> print(buf.getvalue())  # doctest: +NORMALIZE_WHITESPACE
    # format: sksew-shokac/1
    # sample_rate_hz: 100.0
    # units: raw
    # temp_units: raw
    # n_samples: 2
    time_s,sensor,seq,x,y,z,temp
    0.0,thumb,0,512.0,510.0,530.0,
    0.01,thumb,1,515.0,510.0,530.0,
    >>> _ = buf.seek(0)
    >>> read_shokac(buf)["fx"].tolist()
    [512.0, 515.0]
    """
    if not isinstance(df, pd.DataFrame):
        raise TypeError(f"df must be a pandas DataFrame; got {type(df).__name__}.")
    attrs = df.attrs
    missing = [c for c in ("time", "sensor", "fx", "fy", "fz") if c not in df.columns]
    if missing:
        raise ValueError(
            f"df must have columns time, sensor, fx, fy, fz; it lacks {missing}."
        )
    fs = attrs.get("fs") if fs is None else fs
    if fs is None:
        raise ValueError("fs= (sample rate in Hz) is required; df.attrs has no 'fs'.")
    fs = float(fs)
    if not (math.isfinite(fs) and fs > 0):
        raise ValueError(f"fs must be a positive sample rate in Hz; got {fs!r}.")
    units = attrs.get("units", "raw") if units is None else units
    if units not in _UNITS:
        raise ValueError(f"units must be one of {list(_UNITS)}; got {units!r}.")
    device = attrs.get("device") if device is None else device
    serials = attrs.get("serials") or {} if serials is None else serials
    if calibration is None:
        calibration = attrs.get("calibration") or {}
        if not _is_calibration(calibration):
            warnings.warn(
                "df.attrs['calibration'] is not {sensor: {axis: coefficients}} with "
                f"axes in {list(_AXES)}; it is not written to the log (got "
                f"{calibration!r}). Pass calibration= to write one.",
                UserWarning,
                stacklevel=2,
            )
            calibration = {}
    elif not _is_calibration(calibration):
        raise ValueError(
            "calibration must be {sensor: {axis: coefficients}} with axes in "
            f"{list(_AXES)} and finite coefficients; got {calibration!r}."
        )
    temp_units = attrs.get("temp_units", "raw") if temp_units is None else temp_units
    metadata = attrs.get("metadata") or {} if metadata is None else metadata

    trial = None
    if "trial" in df.columns:
        values = pd.unique(df["trial"])
        if len(values) > 1:
            raise ValueError(
                "A ShokacChip log holds one trial; df holds trials "
                f"{list(values)[:5]}. Write one file per trial, e.g. "
                "`for t, part in df.groupby('trial'): write_shokac(part, ...)`."
            )
        trial = values[0] if len(values) else None

    sensor = df["sensor"]
    if sensor.isna().any():
        raise ValueError("Column 'sensor' must name every sample's sensor; got NaN.")
    names = pd.unique(sensor.astype(str))
    for s in names:
        if s == "" or any(ch in s for ch in ',"\n\r'):
            raise ValueError(
                "Sensor names must be non-empty and free of commas, quotes and "
                f"newlines; got {s!r}."
            )
    time = df["time"].to_numpy(dtype=np.float64)
    if not np.isfinite(time).all():
        raise ValueError("Column 'time' must be finite (seconds); got NaN or inf.")
    codes = pd.factorize(sensor)[0]
    if "seq" in df.columns:
        seq = df["seq"].to_numpy()
    elif "frame" in df.columns:
        seq = df["frame"].to_numpy()
    else:
        seq = _cumcount(codes)
    if len(seq) and (
        not np.all(np.isfinite(seq.astype(np.float64)))
        or np.any(seq.astype(np.float64) != np.round(seq.astype(np.float64)))
    ):
        raise ValueError("seq must hold integers; got non-integer values.")
    seq = seq.astype(np.int64)
    order = np.argsort(codes, kind="stable")
    same = codes[order][1:] == codes[order][:-1]
    if len(seq) and ((seq < 0).any() or (same & (np.diff(seq[order]) <= 0)).any()):
        raise ValueError(
            "seq must be non-negative and increase from sample to sample of each "
            "sensor."
        )

    lines = [f"# format: {FORMAT}"]
    if device is not None:
        lines.append(f"# device: {_check_meta_value('device', device)}")
    lines.append(f"# sample_rate_hz: {fs!r}")
    lines.append(f"# units: {units}")
    lines.append(f"# temp_units: {_check_meta_value('temp_units', temp_units)}")
    if trial is not None:
        lines.append(f"# trial: {_check_meta_value('trial', trial)}")
    lines.append(f"# n_samples: {len(df)}")
    for s, serial in serials.items():
        lines.append(f"# serial.{s}: {_check_meta_value('serial', serial)}")
    for s, axes in calibration.items():
        for axis in _AXES:
            if axis in axes:
                coef = " ".join(repr(float(c)) for c in axes[axis])
                lines.append(f"# calibration.{s}.{axis}: {coef}")
    for key, value in metadata.items():
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.\-]*", str(key)) or key in (
            _KNOWN_KEYS
        ):
            raise ValueError(
                "metadata keys must be identifiers (letters, digits, '_', '.', "
                f"'-') other than {list(_KNOWN_KEYS)}; got {key!r}."
            )
        lines.append(f"# {key}: {_check_meta_value(key, value)}")
    lines.append(HEADER)

    body = pd.DataFrame(
        {
            "time_s": time,
            "sensor": sensor.astype(str).to_numpy(dtype=object),
            "seq": seq,
            "x": df["fx"].to_numpy(dtype=np.float64),
            "y": df["fy"].to_numpy(dtype=np.float64),
            "z": df["fz"].to_numpy(dtype=np.float64),
            "temp": (
                df["temp"].to_numpy(dtype=np.float64)
                if "temp" in df.columns
                else np.full(len(df), np.nan)
            ),
        }
    )
    text = (
        "\n".join(lines)
        + "\n"
        + body.to_csv(
            header=False,
            index=False,
            na_rep="",
            lineterminator="\n",
            quoting=csv.QUOTE_NONE,
        )
    )
    if isinstance(path_or_buffer, str | os.PathLike):
        Path(path_or_buffer).write_bytes(text.encode("utf-8"))
    elif hasattr(path_or_buffer, "write"):
        if isinstance(path_or_buffer, io.TextIOBase):
            path_or_buffer.write(text)
        else:
            try:
                path_or_buffer.write(text.encode("utf-8"))
            except TypeError:
                path_or_buffer.write(text)
    else:
        raise TypeError(
            "path_or_buffer must be a path or a file-like object with write(); "
            f"got {type(path_or_buffer).__name__}."
        )
