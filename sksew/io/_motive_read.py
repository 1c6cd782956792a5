"""Reader of OptiTrack Motive CSV exports (format versions 1.21 to 1.24)."""

import csv
import io
import mmap
import os
import re
import warnings

import numpy as np
import pandas as pd

from sksew.exceptions import FormatError
from sksew.io._csv import EXACT_FLOATS

__all__ = ["read_motive"]

_KNOWN_VERSIONS = ("1.21", "1.22", "1.23", "1.24")
# Length unit -> divisor that turns a file value into metres.
_UNITS = {
    "meters": 1.0,
    "centimeters": 100.0,
    "millimeters": 1000.0,
    "inches": 1 / 0.0254,
    "feet": 1 / 0.3048,
}
_UNIT_ALIASES = {
    "m": "meters",
    "meter": "meters",
    "meters": "meters",
    "metres": "meters",
    "cm": "centimeters",
    "centimeter": "centimeters",
    "centimeters": "centimeters",
    "centimetres": "centimeters",
    "mm": "millimeters",
    "millimeter": "millimeters",
    "millimeters": "millimeters",
    "millimetres": "millimeters",
    "in": "inches",
    "inch": "inches",
    "inches": "inches",
    "ft": "feet",
    "foot": "feet",
    "feet": "feet",
}
# Per-asset columns with one value and an empty axis cell -> output column.
_SCALAR_CATEGORIES = {
    "mean marker error": "mean_marker_error",
    "error per marker": "error_per_marker",
    "marker quality": "marker_quality",
}
_LENGTH_COLUMNS = {"x", "y", "z", "mean_marker_error", "error_per_marker"}
# Order of value columns in the output frame.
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
_HEADER_LABELS = ("type", "name", "id", "parent")
_MAX_HEADER_LINES = 64
_BLOCK = 4096  # frames per block when interleaving asset columns
_NUMBER = re.compile(r"^[-+]?\d")
_NA_VALUES = ["", "NA", "NaN", "nan"]
_AM = {"am", "a.m.", "a.m", "de.", "de", "上午", "午前", "오전", "vorm."}
_PM = {"pm", "p.m.", "p.m", "du.", "du", "下午", "午後", "오후", "nachm."}
_START_TIME = re.compile(
    r"^\s*(?P<date>\d{4}-\d{1,2}-\d{1,2})[ T]+"
    r"(?P<h>\d{1,2})[.:](?P<m>\d{2})[.:](?P<s>\d{2})(?:[.,:](?P<f>\d{1,6}))?"
    r"\s*(?P<suffix>.*?)\s*$"
)


def _fail(source, line, message):
    raise FormatError(f"{source}, line {line}: {message}")


def _read_bytes(path_or_buffer):
    """Return the content (bytes, or a read-only mmap of a file) and a name."""
    if isinstance(path_or_buffer, str | os.PathLike):
        with open(path_or_buffer, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            if size == 0:
                return b"", os.fspath(path_or_buffer)
            # A map, not a copy: the data block is parsed by pandas from the path.
            return mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ), os.fspath(
                path_or_buffer
            )
    read = getattr(path_or_buffer, "read", None)
    if read is None:
        raise TypeError(
            "path_or_buffer must be a path, a file object, or a list of paths; "
            f"got {type(path_or_buffer).__name__}."
        )
    content = read()
    name = str(getattr(path_or_buffer, "name", "<buffer>"))
    if isinstance(content, str):
        content = content.encode("utf-8")
    return bytes(content), name


def _count_bytes(raw, start, end, values, chunk=1 << 18):
    """Count each byte value of `values` in ``raw[start:end]``, chunk by chunk."""
    counts = [0] * len(values)
    arr = np.frombuffer(raw, dtype=np.uint8, count=end - start, offset=start)
    for lo in range(0, len(arr), chunk):
        part = arr[lo : lo + chunk]
        for i, v in enumerate(values):
            counts[i] += int(np.count_nonzero(part == v))
        del part
    del arr  # release the buffer so a map can be closed
    return counts


def _check_raw(raw, source):
    """Reject empty, BOM-prefixed and binary input before any parsing."""
    if not raw[:65536].strip() and not bytes(raw).strip():
        _fail(
            source,
            1,
            "expected a Motive CSV export starting with 'Format Version,'; "
            "the file is empty.",
        )
    if raw[:3].startswith((b"\xef\xbb\xbf", b"\xff\xfe", b"\xfe\xff")):
        _fail(
            source,
            1,
            "expected 'Format Version' at the very start of the file; got a "
            "byte-order mark (Motive writes none; Excel's 'CSV UTF-8' adds one). "
            "Save the file as plain 'CSV (Comma delimited)', or remove the mark.",
        )
    # NUL bytes later in the file make a data cell non-numeric, which the data
    # checks report with its line and column.
    nul = raw.find(b"\x00", 0, min(len(raw), 1 << 16))
    if nul >= 0:
        _fail(
            source,
            raw[:nul].count(b"\n") + 1,
            "expected text (a Motive CSV export); got a NUL byte, so this is a "
            "binary file (a .tak take, a C3D file, or a corrupted export?).",
        )


def _split_cells(text):
    return next(csv.reader([text]))


def _header_lines(raw, source):
    """Decode lines up to and including the Frame row.

    Returns the list of ``(line_number, cells)`` and the byte offset of the
    first data row.
    """
    lines = []
    pos = 0
    for number in range(1, _MAX_HEADER_LINES + 1):
        if pos >= len(raw):
            break
        end = raw.find(b"\n", pos)
        end = len(raw) if end < 0 else end
        chunk = raw[pos:end]
        pos = end + 1
        try:
            text = chunk.decode("utf-8").rstrip("\r")
        except UnicodeDecodeError as exc:
            _fail(
                source,
                number,
                f"expected UTF-8 text; got the byte 0x{chunk[exc.start]:02x} at "
                f"character {exc.start + 1}.",
            )
        if number == 1:
            _check_first_line(text, source)
        try:
            cells = _split_cells(text) if text else []
        except csv.Error as exc:
            _fail(source, number, f"expected comma-separated cells; {exc}.")
        lines.append((number, cells))
        first = cells[0].strip() if cells else ""
        if first == "Frame":
            return lines, pos
        if number > 1 and _NUMBER.match(first):
            _fail(
                source,
                number,
                "expected the 'Frame,Time (Seconds)' row above the first data "
                f"row; got the data row {text[:40]!r} first.",
            )
    if len(lines) >= _MAX_HEADER_LINES:
        where = f"within the first {_MAX_HEADER_LINES} lines"
    else:
        where = "anywhere in the file (was it cut short?)"
    _fail(
        source,
        len(lines) + 1,
        f"expected the 'Frame,Time (Seconds)' row that ends the header; found "
        f"none {where}.",
    )


def _check_first_line(text, source):
    if text.startswith("Format Version,"):
        return
    if text.startswith("Format Version"):
        got = text[len("Format Version") : len("Format Version") + 1]
        _fail(
            source,
            1,
            "expected comma-separated cells ('Format Version,1.23,...'); the "
            f"delimiter here is {got!r}. Re-export from Motive or save as "
            "comma-separated CSV.",
        )
    _fail(
        source,
        1,
        "expected a Motive CSV export whose first line starts with "
        f"'Format Version,'; got {text[:40]!r}.",
    )


def _metadata(cells, source):
    """Key/value pairs of the first line (Excel may append empty cells)."""
    while cells and not cells[-1].strip():
        cells = cells[:-1]
    meta = {}
    for i in range(0, len(cells), 2):
        key = cells[i].strip()
        value = cells[i + 1].strip() if i + 1 < len(cells) else ""
        if not key:
            if value:
                _fail(
                    source,
                    1,
                    f"expected a key in cell {i + 1} of the metadata row; got an "
                    f"empty cell before the value {value!r}.",
                )
            continue
        meta[key] = value
    return meta


def _number(meta, key, source, kind=float):
    text = meta.get(key, "")
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        _fail(source, 1, f"expected a number for {key!r}; got {text!r}.")
    if kind is int:
        if not value.is_integer():
            _fail(source, 1, f"expected a whole number for {key!r}; got {text!r}.")
        return int(value)
    return value


def _parse_start_time(text):
    """Parse Motive's ``Capture Start Time`` (``2020-02-20 10.36.04.679 AM``).

    Returns a Timestamp, or ``None`` if the text cannot be read.
    """
    match = _START_TIME.match(text)
    if match is None:
        return None
    hour, minute, second = (int(match[k]) for k in ("h", "m", "s"))
    suffix = match["suffix"].strip().lower()
    if suffix in _AM:
        if not 1 <= hour <= 12:
            return None
        hour = 0 if hour == 12 else hour
    elif suffix in _PM:
        if not 1 <= hour <= 12:
            return None
        hour = 12 if hour == 12 else hour + 12
    elif suffix:
        return None
    frac = match["f"] or "0"
    micro = int(frac.ljust(6, "0")[:6])
    try:
        day = pd.Timestamp(match["date"])
        return day + pd.Timedelta(
            hours=hour, minutes=minute, seconds=second, microseconds=micro
        )
    except (ValueError, OverflowError):
        return None


def _resolve_unit(meta, length_units, source):
    """Return (unit name as found, divisor to metres)."""
    found = meta.get("Length Units")
    if length_units is not None:
        if not isinstance(length_units, str) or (
            length_units.strip().lower() not in _UNIT_ALIASES
        ):
            raise ValueError(
                "length_units must be one of 'm', 'cm', 'mm', 'in', 'ft' (or "
                f"'Meters', 'Centimeters', ...); got {length_units!r}."
            )
        wanted = _UNIT_ALIASES[length_units.strip().lower()]
        if found is not None:
            have = _UNIT_ALIASES.get(found.lower())
            if have != wanted:
                raise ValueError(
                    f"{source} says 'Length Units,{found}'; got "
                    f"length_units={length_units!r}. Leave length_units=None for "
                    "files that state their unit."
                )
        return found, _UNITS[wanted]
    if found is None:
        return None, None
    unit = _UNIT_ALIASES.get(found.lower())
    if unit is None:
        _fail(
            source,
            1,
            "expected 'Length Units' to be Meters, Centimeters, Millimeters, "
            "Inches or Feet; "
            f"got {found!r}.",
        )
    return found, _UNITS[unit]


class _Asset:
    """One asset (marker, rigid body, ...) and its file columns.

    Parameters
    ----------
    type_, name, id_, parent : str
        The asset's cells of the Type, Name, ID and Parent rows.
    """

    __slots__ = ("type", "name", "id", "parent", "columns", "key")

    def __init__(self, type_, name, id_, parent):
        self.type, self.name, self.id, self.parent = type_, name, id_, parent
        self.columns = []  # (file column index, output column name)
        self.key = name


def _assign_header_rows(rows, n_fields, n_assets_cols, frame_line, source, notes):
    """Find the Type/Name/ID/Parent rows and the category row by content."""
    found = {}
    # The blank separator after the metadata row (``,,,,`` once re-saved).
    body = list(rows)
    while body and not any(c.strip() for c in body[0][1]):
        if n_assets_cols == 0 and len(body) <= 4:
            break
        body.pop(0)
    category = None
    if body:
        number, cells = body[-1]
        label = cells[1].strip().lower() if len(cells) > 1 else ""
        first = cells[0].strip() if cells else ""
        if label not in _HEADER_LABELS and not first:
            category = body.pop()
    unlabelled = []
    for number, cells in body:
        label = cells[1].strip().lower() if len(cells) > 1 else ""
        first = cells[0].strip() if cells else ""
        if first:
            _fail(
                source,
                number,
                "expected a header row (Type, Name, ID, Parent or the "
                f"Position/Rotation row) with an empty first cell; got {first!r}.",
            )
        if label in _HEADER_LABELS:
            if label in found:
                _fail(
                    source,
                    number,
                    f"expected one {label.title()} row; it repeats line "
                    f"{found[label][0]}.",
                )
            found[label] = (number, cells)
        elif label:
            notes.append(
                f"{source}, line {number}: header row {cells[1].strip()!r} is not "
                "one sksew knows (Type, Name, ID, Parent); ignored."
            )
        else:
            unlabelled.append((number, cells))
    slots = [k for k in _HEADER_LABELS if k not in found]
    if len(unlabelled) > len(slots):
        number = unlabelled[len(slots)][0]
        _fail(
            source,
            number,
            "expected at most the Type, Name, ID and Parent rows between the "
            "metadata row and the Position/Rotation row; got one more row.",
        )
    for slot, row in zip(slots, unlabelled, strict=False):
        found[slot] = row
    if n_assets_cols:
        line = category[0] if category else frame_line
        for needed in ("type", "name"):
            if needed not in found:
                _fail(
                    source,
                    line,
                    f"expected a {needed.title()} row (',{needed.title()},...') "
                    "above this line; found none.",
                )
        if category is None:
            _fail(
                source,
                frame_line,
                "expected the row of Position/Rotation labels just above the "
                "Frame row; found none.",
            )
    out = {}
    for key, (number, cells) in list(found.items()) + (
        [("category", category)] if category else []
    ):
        if len(cells) > n_fields:
            extra = [c for c in cells[n_fields:] if c.strip()]
            if extra:
                _fail(
                    source,
                    number,
                    f"expected at most {n_fields} cells, as in the Frame row on "
                    f"line {frame_line}; got {len(cells)} (first extra "
                    f"{extra[0]!r}).",
                )
        out[key] = (number, (cells + [""] * n_fields)[:n_fields])
    return out


def _parse_header(raw, source, length_units):
    lines, data_start = _header_lines(raw, source)
    meta = _metadata(lines[0][1], source)
    version = meta.get("Format Version", "")
    try:
        float(version)
    except ValueError:
        _fail(source, 1, f"expected a number for 'Format Version'; got {version!r}.")
    notes = []
    if version not in _KNOWN_VERSIONS:
        notes.append(
            f"{source}: Format Version {version} is not one of the tested "
            f"versions {', '.join(_KNOWN_VERSIONS)}; read as 1.23."
        )
    frame_line, frame_cells = lines[-1]
    frame_cells = [c.strip() for c in frame_cells]
    n_fields = len(frame_cells)
    if n_fields < 2 or not frame_cells[1].startswith("Time"):
        _fail(
            source,
            frame_line,
            "expected 'Frame,Time (Seconds)' (or 'Frame,Time'); got "
            f"{','.join(frame_cells[:2])!r}.",
        )
    n_lead = 3 if n_fields > 2 and frame_cells[2].lower() == "timecode" else 2
    rows = _assign_header_rows(
        lines[1:-1], n_fields, n_fields - n_lead, frame_line, source, notes
    )
    # Excel pads every row to its widest one (often the metadata row): such
    # trailing columns are empty in every header row and hold no asset.
    n_used = n_fields
    while (
        n_used > n_lead
        and not any(
            rows[key][1][n_used - 1].strip()
            for key in ("type", "name", "category")
            if key in rows
        )
        and not frame_cells[n_used - 1]
    ):
        n_used -= 1
    assets = {}
    rotation_axes = {}
    for j in range(n_lead, n_used):
        type_ = rows["type"][1][j].strip()
        name = rows["name"][1][j].strip()
        id_ = rows["id"][1][j].strip() if "id" in rows else ""
        parent = rows["parent"][1][j].strip() if "parent" in rows else ""
        category = rows["category"][1][j].strip()
        axis = frame_cells[j]
        for what, value, row in (
            ("an asset type", type_, "type"),
            ("an asset name", name, "name"),
            ("a column kind (Position, Rotation, ...)", category, "category"),
        ):
            if not value:
                _fail(
                    source,
                    rows[row][0],
                    f"expected {what} in column {j + 1} (above the "
                    f"{axis or 'empty'!r} cell of the Frame row); got an empty "
                    "cell.",
                )
        asset = assets.get((type_, name, id_))
        if asset is None:
            asset = assets[(type_, name, id_)] = _Asset(type_, name, id_, parent)
        cat = category.lower()
        if cat == "position":
            if axis not in ("X", "Y", "Z"):
                _fail(
                    source,
                    frame_line,
                    f"expected X, Y or Z under Position in column {j + 1}; got "
                    f"{axis!r}.",
                )
            column = axis.lower()
        elif cat == "rotation":
            if axis not in ("X", "Y", "Z", "W"):
                _fail(
                    source,
                    frame_line,
                    f"expected X, Y, Z or W under Rotation in column {j + 1}; "
                    f"got {axis!r}.",
                )
            rotation_axes.setdefault(id(asset), set()).add(axis)
            column = "rotation:" + axis.lower()
        elif cat in _SCALAR_CATEGORIES:
            if axis:
                _fail(
                    source,
                    frame_line,
                    f"expected an empty cell under {category!r} in column "
                    f"{j + 1}; got {axis!r}.",
                )
            column = _SCALAR_CATEGORIES[cat]
        else:
            column = re.sub(r"\W+", "_", cat).strip("_") or "value"
            if axis:
                column += "_" + axis.lower()
            notes.append(
                f"{source}, line {rows['category'][0]}: unknown column kind "
                f"{category!r} for {name!r}; kept as column {column!r} "
                "without unit conversion."
            )
        asset.columns.append((j, column))
    rotation_type = meta.get("Rotation Type") or None
    for asset in assets.values():
        axes = rotation_axes.get(id(asset))
        if axes is None:
            continue
        if axes not in ({"X", "Y", "Z", "W"}, {"X", "Y", "Z"}):
            _fail(
                source,
                frame_line,
                "expected Rotation columns X, Y, Z, W (quaternion) or X, Y, Z "
                f"(Euler) for {asset.name!r}; got {sorted(axes)}.",
            )
        prefix = "q" if "W" in axes else "r"
        key_says_quaternion = (rotation_type or "").lower() == "quaternion"
        if rotation_type is not None and key_says_quaternion != (prefix == "q"):
            # The columns describe themselves; trust them over the key.
            notes.append(
                f"{source}, line {frame_line}: 'Rotation Type,{rotation_type}' "
                f"disagrees with the Rotation columns {sorted(axes)} of "
                f"{asset.name!r}; read them as "
                f"{'a quaternion' if prefix == 'q' else 'Euler angles'}."
            )
        asset.columns = [
            (j, prefix + c.split(":")[1] if c.startswith("rotation:") else c)
            for j, c in asset.columns
        ]
    for asset in assets.values():
        seen = set()
        for j, column in asset.columns:
            if column in seen:
                _fail(
                    source,
                    frame_line,
                    f"expected each column of {asset.name!r} ({asset.type}) "
                    f"once; {column!r} repeats in column {j + 1}.",
                )
            seen.add(column)
    _disambiguate(list(assets.values()), notes, source)
    found_unit, divisor = _resolve_unit(meta, length_units, source)
    needs_unit = any(
        c in _LENGTH_COLUMNS for a in assets.values() for _, c in a.columns
    )
    if divisor is None and needs_unit:
        _fail(
            source,
            1,
            "expected a 'Length Units' key (Meters, Centimeters or Millimeters) "
            "in the metadata row; this file has none, so its unit is unknown. "
            "Pass length_units='m', 'cm' or 'mm' to say which unit it uses.",
        )
    return {
        "meta": meta,
        "version": version,
        "assets": list(assets.values()),
        "n_fields": n_fields,
        "n_lead": n_lead,
        "n_used": n_used,
        "frame_line": frame_line,
        "data_start": data_start,
        "unit": found_unit,
        "divisor": 1.0 if divisor is None else divisor,
        "rotation_type": rotation_type,
        "has_parent": "parent" in rows,
        "notes": notes,
    }


def _disambiguate(assets, notes, source):
    """Give assets sharing a display name distinct ``marker`` keys."""
    by_name = {}
    for asset in assets:
        by_name.setdefault(asset.name, []).append(asset)
    shared = [group for group in by_name.values() if len(group) > 1]
    for group in shared:
        types = [a.type for a in group]
        for asset in group:
            if types.count(asset.type) > 1:
                asset.key = f"{asset.name} [{asset.type} {asset.id}]"
            else:
                asset.key = f"{asset.name} [{asset.type}]"
    if shared:
        example = shared[0][0].key
        notes.append(
            f"{source}: {len(shared)} display name(s) are shared by assets of "
            f"different type or ID; their 'marker' values carry the type (and "
            f"ID), e.g. {example!r}."
        )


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


def _data_block(raw, header, source, path):
    """Parse the data rows with one vectorised call and check every row.

    Returns the parsed frame (columns 0 .. n_fields - 1) and the row count.
    """
    start, n_fields = header["data_start"], header["n_fields"]
    end = _data_extent(raw, start)
    if end <= start:
        return None, 0
    newlines, n_commas, n_cr = _count_bytes(raw, start, end, (10, 44, 13))
    n_rows = newlines + 1
    if n_cr not in (0, newlines):  # pandas would split rows at a lone CR
        lone = re.search(rb"\r(?!\n)", bytes(raw[start:end]))
        if lone is not None:
            line = (
                header["frame_line"]
                + 1
                + bytes(raw[start : start + lone.start()]).count(b"\n")
            )
            _fail(
                source,
                line,
                "expected rows ending in LF or CRLF; got a carriage return (CR) "
                "inside the row.",
            )
    # pandas < 3.1 ends a cell at a NUL byte and drops the rest ("1\x005" reads
    # as 1), so a NUL in the data block is located before parsing.
    nul = raw.find(b"\x00", start, end)
    if nul >= 0:
        line_start = max(raw.rfind(b"\n", start, nul) + 1, start)
        column = bytes(raw[line_start:nul]).count(b",")
        arr = np.frombuffer(bytes(raw[start:end]), dtype=np.uint8)
        _locate_bad_cell(arr, header, source, column)
    failure = None
    parsed = None
    try:
        parsed = pd.read_csv(
            io.BytesIO(raw) if path is None else path,
            skiprows=header["frame_line"],
            nrows=n_rows,
            header=None,
            na_values=_NA_VALUES,
            keep_default_na=False,
            engine="c",
            **EXACT_FLOATS,
        )
    except (ValueError, pd.errors.ParserError) as exc:
        failure = exc
    if (
        failure is not None
        or n_commas != n_rows * (n_fields - 1)
        or parsed.shape != (n_rows, n_fields)
    ):
        arr = np.frombuffer(bytes(raw[start:end]), dtype=np.uint8)
        _check_row_lengths(arr, header, source)
        high = np.flatnonzero(arr >= 128)
        if len(high):
            line = (
                header["frame_line"] + 1 + int(np.count_nonzero(arr[: high[0]] == 10))
            )
            _fail(source, line, "expected numbers; got a non-ASCII byte.")
        _fail(
            source,
            header["frame_line"] + 1,
            f"expected {n_rows} rows of {n_fields} cells; the parser failed: "
            f"{failure or 'row count differs'}.",
        )
    skip = 2 if header["n_lead"] == 3 else -1
    for j, dtype in enumerate(parsed.dtypes):
        if j != skip and dtype.kind not in "iuf":
            arr = np.frombuffer(bytes(raw[start:end]), dtype=np.uint8)
            _locate_bad_cell(arr, header, source, j)
    for j in range(header["n_used"], n_fields):
        filled = np.flatnonzero(parsed[j].notna().to_numpy())
        if len(filled):
            _fail(
                source,
                header["frame_line"] + 1 + int(filled[0]),
                f"expected an empty cell in column {j + 1}, which no header row "
                f"names; got {parsed[j].iloc[filled[0]]!r}.",
            )
    return parsed, n_rows


def _check_row_lengths(arr, header, source):
    """Error path: name the first row whose cell count is wrong."""
    n_fields = header["n_fields"]
    first_line = header["frame_line"] + 1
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
        _fail(
            source, line, "expected a data row (frame, time, values); got a blank line."
        )
    hint = ""
    if counts[i] > n_fields:
        hint = " A decimal comma ('1,5') or a stray comma would do this."
    elif i == len(counts) - 1:
        hint = " The file looks cut short."
    if counts[i] == 1 and (";" in text or "\t" in text):
        hint = " The cells seem separated by ';' or tabs, not commas."
    _fail(
        source,
        line,
        f"expected {n_fields} comma-separated cells, as in the Frame row on "
        f"line {header['frame_line']}; got {int(counts[i])}.{hint}",
    )


def _locate_bad_cell(arr, header, source, column):
    """Error path: name the first cell of `column` that is not a number."""
    na = set(_NA_VALUES)
    lines = arr.tobytes().decode("utf-8", "replace").split("\n")
    what = "frame number" if column == 0 else "time" if column == 1 else "number"
    for i, line in enumerate(lines):
        cells = line.rstrip("\r").split(",")
        cell = cells[column] if column < len(cells) else ""
        if cell in na:
            continue
        try:
            float(cell)
        except ValueError:
            _fail(
                source,
                header["frame_line"] + 1 + i,
                f"expected a {what} or an empty cell in column {column + 1}; got "
                f"{cell!r}.",
            )
    _fail(
        source,
        header["frame_line"] + 1,
        f"expected a {what} or an empty cell in every row of column {column + 1}.",
    )


def _frames_and_time(parsed, header, source, notes):
    first_line = header["frame_line"] + 1
    if parsed is None:
        return np.empty(0, dtype=np.int64), np.empty(0)
    frame = parsed[0].to_numpy(dtype=np.float64)
    time = parsed[1].to_numpy(dtype=np.float64)
    for column, (values, what) in enumerate(
        ((frame, "a frame number"), (time, "a time in seconds"))
    ):
        bad = np.flatnonzero(~np.isfinite(values))
        if len(bad):
            _fail(
                source,
                first_line + int(bad[0]),
                f"expected {what} in column {column + 1}; got "
                f"{'an empty cell' if np.isnan(values[bad[0]]) else values[bad[0]]}.",
            )
    bad = np.flatnonzero(frame != np.round(frame))
    if len(bad):
        _fail(
            source,
            first_line + int(bad[0]),
            f"expected a whole frame number in column 1; got {frame[bad[0]]!r}.",
        )
    frame = frame.astype(np.int64)
    steps = np.diff(frame)
    back = np.flatnonzero(steps <= 0)
    if len(back):
        i = int(back[0])
        _fail(
            source,
            first_line + i + 1,
            f"expected frame numbers to increase; got frame {frame[i + 1]} after "
            f"frame {frame[i]} (a repeated or reordered row).",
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


def _read_one(path_or_buffer, kind, names, length_units, trial, int_trial):
    raw, source = _read_bytes(path_or_buffer)
    path = (
        os.fspath(path_or_buffer)
        if isinstance(path_or_buffer, str | os.PathLike)
        else None
    )
    try:
        _check_raw(raw, source)
        header = _parse_header(raw, source, length_units)
        parsed, n_frames = _data_block(raw, header, source, path)
    finally:
        if isinstance(raw, mmap.mmap):
            try:
                raw.close()
            except BufferError:  # a view is still alive; the GC closes it
                pass
    notes = header["notes"]
    frame, time = _frames_and_time(parsed, header, source, notes)
    assets = _select(header["assets"], kind, names, source)
    if not header["assets"]:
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
        if column in _LENGTH_COLUMNS and header["divisor"] != 1.0:
            out[k] /= header["divisor"]
    values_df = pd.DataFrame(out.T, columns=columns, copy=False)
    code_type = np.int8 if n_assets < 127 else np.int32
    codes = np.tile(np.arange(n_assets, dtype=code_type), n_frames)
    front = {
        "trial": _constant(trial, n_frames * n_assets, int_trial),
        "frame": _repeat(frame, n_assets),
        "time": _repeat(time, n_assets),
    }
    if header["n_lead"] == 3:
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
    # Neither the dict constructor (copy=False) nor concat copies the columns.
    df = pd.concat([pd.DataFrame(front, copy=False), values_df], axis=1)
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
    meta = header["meta"]
    start_text = meta.get("Capture Start Time", "")
    start = _parse_start_time(start_text) if start_text else None
    if start is None and start_text:
        header["notes"].append(
            f"{source}: could not read 'Capture Start Time' {start_text!r} as a "
            "date and time; attrs['capture_start_time'] keeps the text."
        )
        start = start_text
    capture = _number(meta, "Capture Frame Rate", source)
    export = _number(meta, "Export Frame Rate", source)
    attrs = {
        "fs": export if export is not None else capture,
        "capture_frame_rate": capture,
        "export_frame_rate": export,
        "take_name": meta.get("Take Name"),
        "take_notes": meta.get("Take Notes"),
        "capture_start_time": start,
        "capture_start_time_text": start_text or None,
        "capture_start_frame": _number(meta, "Capture Start Frame", source, int),
        "total_frames_in_take": _number(meta, "Total Frames in Take", source, int),
        "total_exported_frames": _number(meta, "Total Exported Frames", source, int),
        "format_version": header["version"],
        "length_units": header["unit"],
        "rotation_type": header["rotation_type"],
        "coordinate_space": meta.get("Coordinate Space"),
        "path": os.fspath(path_or_buffer)
        if isinstance(path_or_buffer, str | os.PathLike)
        else None,
        "n_frames": n_frames,
        "metadata": dict(meta),
    }
    if header["has_parent"]:
        attrs["parent"] = {a.key: a.parent for a in assets}
    return attrs


def _is_path_list(obj):
    return isinstance(obj, list | tuple) and all(
        isinstance(p, str | os.PathLike) for p in obj
    )


def read_motive(
    path_or_buffer, *, kind=None, names=None, length_units=None, trial=None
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
        without `length_units`.
    ValueError
        If `kind`, `names` or `length_units` ask for what the file lacks.

    Warns
    -----
    UserWarning
        When frame numbers jump (counting the jumps), when display names are
        shared, when ``Capture Start Time`` cannot be read, for an untested
        format version, an unknown column kind, or a file without assets.

    See Also
    --------
    write_motive : Write a tidy frame as a Motive export.
    to_trials : Turn the tidy frame into a trial collection.

    Notes
    -----
    A file that starts with a byte-order mark is rejected: Motive never
    writes one, and accepting it would hide that the file was re-encoded
    (Excel's "CSV UTF-8", which may also have changed numbers). Cells reading
    ``NA`` or ``NaN`` (R's ``write.csv``) count as empty.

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
                path, kind, names, length_units, t, all(map(_is_int, trials))
            )
            for note in notes:
                warnings.warn(note, UserWarning, stacklevel=2)
            frames.append(df)
        return _concat(frames)
    if isinstance(path_or_buffer, list | tuple):
        raise TypeError(
            "A list passed as path_or_buffer must hold only paths (str or path-like)."
        )
    trial = 0 if trial is None else trial
    df, notes = _read_one(
        path_or_buffer, kind, names, length_units, trial, _is_int(trial)
    )
    for note in notes:
        warnings.warn(note, UserWarning, stacklevel=2)
    return df


def _concat(frames):
    if not frames:
        raise ValueError("path_or_buffer must hold at least one path; got none.")
    cat_cols = ["marker", "type", "id"]
    if isinstance(frames[0]["trial"].dtype, pd.CategoricalDtype):
        cat_cols.append("trial")
    for column in cat_cols:
        union = pd.Index(
            list(dict.fromkeys(c for f in frames for c in f[column].cat.categories)),
            dtype=object,
        )
        for f in frames:
            f[column] = f[column].cat.set_categories(union)
    attrs_list = [f.attrs for f in frames]
    out = pd.concat(frames, ignore_index=True)
    attrs = {}
    for key in dict.fromkeys(k for a in attrs_list for k in a):
        values = [a.get(key) for a in attrs_list]
        same = all(_same(values[0], v) for v in values[1:])
        attrs[key] = values[0] if same else values
    out.attrs = attrs
    return out


def _same(a, b):
    try:
        return bool(a == b) if not isinstance(a, dict) else a == b
    except (TypeError, ValueError):
        return False
