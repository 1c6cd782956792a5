"""The header of a Motive CSV export: metadata row, asset rows, Frame row.

The header rows are found by their content, not their position (see
``docs/motive.rst``). :func:`parse_header` returns a :class:`MotiveHeader`:
the metadata, the assets and their file columns, and where the data rows
start.
"""

import csv
import dataclasses
import re

import pandas as pd

from sksew.io._common import LENGTH_UNITS, format_error, length_unit

__all__ = [
    "LENGTH_COLUMNS",
    "MotiveHeader",
    "parse_header",
    "parse_number",
    "parse_start_time",
]

_KNOWN_VERSIONS = ("1.21", "1.22", "1.23", "1.24")
# Length units Motive writes, by code of sksew.io._common.LENGTH_UNITS.
_MOTIVE_UNITS = ("m", "cm", "mm", "in", "ft")
# Per-asset columns with one value and an empty axis cell -> output column.
_SCALAR_CATEGORIES = {
    "mean marker error": "mean_marker_error",
    "error per marker": "error_per_marker",
    "marker quality": "marker_quality",
}
LENGTH_COLUMNS = {"x", "y", "z", "mean_marker_error", "error_per_marker"}
_HEADER_LABELS = ("type", "name", "id", "parent")
_MAX_HEADER_LINES = 64
_NUMBER = re.compile(r"^[-+]?\d")
_AM = {"am", "a.m.", "a.m", "de.", "de", "上午", "午前", "오전", "vorm."}
_PM = {"pm", "p.m.", "p.m", "du.", "du", "下午", "午後", "오후", "nachm."}
_START_TIME = re.compile(
    r"^\s*(?P<date>\d{4}-\d{1,2}-\d{1,2})[ T]+"
    r"(?P<h>\d{1,2})[.:](?P<m>\d{2})[.:](?P<s>\d{2})(?:[.,:](?P<f>\d{1,6}))?"
    r"\s*(?P<suffix>.*?)\s*$"
)


@dataclasses.dataclass
class MotiveHeader:
    """What the header of an export says.

    Attributes
    ----------
    meta : dict of str to str
        Keys and values of the metadata row.
    version : str
        ``Format Version``.
    assets : list of _Asset
        Assets in file order, each with its file columns.
    n_fields : int
        Cells of the Frame row (and of every data row).
    n_lead : int
        Leading columns: 2 (Frame, Time) or 3 (with TimeCode).
    n_used : int
        Columns a header row names (Excel may pad rows with empty ones).
    frame_line : int
        Line number of the Frame row.
    data_start : int
        Byte offset of the first data row.
    unit : str or None
        ``Length Units`` as found.
    divisor : float
        What length values are divided by to give metres.
    rotation_type : str or None
        ``Rotation Type`` as found.
    has_parent : bool
        Whether the header has a Parent row.
    notes : list of str
        Warnings to issue.
    n_cut : int
        Data rows left out because the file ends inside them (0 or 1).
    """

    meta: dict
    version: str
    assets: list
    n_fields: int
    n_lead: int
    n_used: int
    frame_line: int
    data_start: int
    unit: str | None
    divisor: float
    rotation_type: str | None
    has_parent: bool
    notes: list
    n_cut: int = 0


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
            raise format_error(
                source,
                number,
                f"expected UTF-8 text; got the byte 0x{chunk[exc.start]:02x} at "
                f"character {exc.start + 1}.",
            ) from None
        if number == 1:
            _check_first_line(text, source)
        try:
            cells = _split_cells(text) if text else []
        except csv.Error as exc:
            raise format_error(
                source, number, f"expected comma-separated cells; {exc}."
            )
        lines.append((number, cells))
        first = cells[0].strip() if cells else ""
        if first == "Frame":
            return lines, pos
        if number > 1 and _NUMBER.match(first):
            raise format_error(
                source,
                number,
                "expected the 'Frame,Time (Seconds)' row above the first data "
                f"row; got the data row {text[:40]!r} first.",
            )
    if len(lines) >= _MAX_HEADER_LINES:
        where = f"within the first {_MAX_HEADER_LINES} lines"
    else:
        where = "anywhere in the file (was it cut short?)"
    raise format_error(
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
        raise format_error(
            source,
            1,
            "expected comma-separated cells ('Format Version,1.23,...'); the "
            f"delimiter here is {got!r}. Re-export from Motive or save as "
            "comma-separated CSV.",
        )
    raise format_error(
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
                raise format_error(
                    source,
                    1,
                    f"expected a key in cell {i + 1} of the metadata row; got an "
                    f"empty cell before the value {value!r}.",
                )
            continue
        meta[key] = value
    return meta


def parse_number(meta, key, source, kind=float):
    """The number of metadata key `key` (None if absent or empty)."""
    text = meta.get(key, "")
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        raise format_error(source, 1, f"expected a number for {key!r}; got {text!r}.")
    if kind is int:
        if not value.is_integer():
            raise format_error(
                source, 1, f"expected a whole number for {key!r}; got {text!r}."
            )
        return int(value)
    return value


def parse_start_time(text):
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
        wanted = length_unit(length_units)
        if wanted not in _MOTIVE_UNITS:
            raise ValueError(
                "length_units must be one of 'm', 'cm', 'mm', 'in', 'ft' (or "
                f"'Meters', 'Centimeters', ...); got {length_units!r}."
            )
        if found is not None:
            if length_unit(found) != wanted:
                raise ValueError(
                    f"{source} says 'Length Units,{found}'; got "
                    f"length_units={length_units!r}. Leave length_units=None for "
                    "files that state their unit."
                )
        return found, _divisor(wanted)
    if found is None:
        return None, None
    unit = length_unit(found)
    if unit not in _MOTIVE_UNITS:
        raise format_error(
            source,
            1,
            "expected 'Length Units' to be Meters, Centimeters, Millimeters, "
            "Inches or Feet; "
            f"got {found!r}.",
        )
    return found, _divisor(unit)


def _divisor(unit):
    """What a file value is divided by to give metres (1000.0 for mm)."""
    return 1 / LENGTH_UNITS[unit]["metres"]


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
            raise format_error(
                source,
                number,
                "expected a header row (Type, Name, ID, Parent or the "
                f"Position/Rotation row) with an empty first cell; got {first!r}.",
            )
        if label in _HEADER_LABELS:
            if label in found:
                raise format_error(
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
        raise format_error(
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
                raise format_error(
                    source,
                    line,
                    f"expected a {needed.title()} row (',{needed.title()},...') "
                    "above this line; found none.",
                )
        if category is None:
            raise format_error(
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
                raise format_error(
                    source,
                    number,
                    f"expected at most {n_fields} cells, as in the Frame row on "
                    f"line {frame_line}; got {len(cells)} (first extra "
                    f"{extra[0]!r}).",
                )
        out[key] = (number, (cells + [""] * n_fields)[:n_fields])
    return out


def parse_header(raw, source, length_units):
    """Parse the header rows of the export `raw` (bytes); see MotiveHeader."""
    lines, data_start = _header_lines(raw, source)
    meta = _metadata(lines[0][1], source)
    version = meta.get("Format Version", "")
    try:
        float(version)
    except ValueError:
        raise format_error(
            source, 1, f"expected a number for 'Format Version'; got {version!r}."
        )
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
        raise format_error(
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
                raise format_error(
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
                raise format_error(
                    source,
                    frame_line,
                    f"expected X, Y or Z under Position in column {j + 1}; got "
                    f"{axis!r}.",
                )
            column = axis.lower()
        elif cat == "rotation":
            if axis not in ("X", "Y", "Z", "W"):
                raise format_error(
                    source,
                    frame_line,
                    f"expected X, Y, Z or W under Rotation in column {j + 1}; "
                    f"got {axis!r}.",
                )
            rotation_axes.setdefault(id(asset), set()).add(axis)
            column = "rotation:" + axis.lower()
        elif cat in _SCALAR_CATEGORIES:
            if axis:
                raise format_error(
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
            raise format_error(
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
                raise format_error(
                    source,
                    frame_line,
                    f"expected each column of {asset.name!r} ({asset.type}) "
                    f"once; {column!r} repeats in column {j + 1}.",
                )
            seen.add(column)
    _disambiguate(list(assets.values()), notes, source)
    found_unit, divisor = _resolve_unit(meta, length_units, source)
    needs_unit = any(c in LENGTH_COLUMNS for a in assets.values() for _, c in a.columns)
    if divisor is None and needs_unit:
        raise format_error(
            source,
            1,
            "expected a 'Length Units' key (Meters, Centimeters or Millimeters) "
            "in the metadata row; this file has none, so its unit is unknown. "
            "Pass length_units='m', 'cm' or 'mm' to say which unit it uses.",
        )
    return MotiveHeader(
        meta=meta,
        version=version,
        assets=list(assets.values()),
        n_fields=n_fields,
        n_lead=n_lead,
        n_used=n_used,
        frame_line=frame_line,
        data_start=data_start,
        unit=found_unit,
        divisor=1.0 if divisor is None else divisor,
        rotation_type=rotation_type,
        has_parent="parent" in rows,
        notes=notes,
    )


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
