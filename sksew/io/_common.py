"""What the readers share: bytes in, the text check, one error format, joining
files into trials, and the table of length units.

Every reader takes a path or a buffer through :func:`read_bytes`, rejects what
is not text with :func:`check_text` (text readers), raises the errors
:func:`format_error` words (``{source}, line {N}: ...``), and joins several
files with :func:`concat_trials`. Length units are looked up in
:data:`LENGTH_UNITS` through :func:`length_unit`.
"""

import codecs
import io
import mmap
import os
import re
import stat

import numpy as np
import pandas as pd

from sksew.exceptions import FormatError

__all__ = [
    "EXACT_FLOATS",
    "LENGTH_UNITS",
    "MAX_STREAM_BYTES",
    "check_text",
    "concat_trials",
    "count_bytes",
    "excerpt",
    "find_lone_cr",
    "format_error",
    "length_unit",
    "line_of",
    "lone_cr_error",
    "read_bytes",
    "same_value",
    "scan_floats",
    "source_name",
]

# ---------------------------------------------------------------------------
# pandas options


def _exact_float_options(version):
    """``read_csv`` options that parse floats to the nearest double.

    pandas 3.1 parses exactly by default and deprecates ``float_precision``;
    earlier versions need ``float_precision="round_trip"``, or a written value
    can read back one unit in the last place off.
    """
    major, minor = (int(part) for part in re.match(r"(\d+)\.(\d+)", version).groups())
    return {} if (major, minor) >= (3, 1) else {"float_precision": "round_trip"}


EXACT_FLOATS = _exact_float_options(pd.__version__)

# pandas' default float parser (``float_precision=None``, "high") gathers the
# digits of a cell into a double and divides by a power of ten once. With at
# most 15 digits and no exponent both numbers are exact doubles (< 2**53 and
# <= 1e15), so the one rounding of the division gives the nearest double: the
# result is exact, and 2-4 times as fast as "round_trip" on pandas < 3.1.
FAST_DIGITS = 15
_CHUNK_SCAN = 1 << 18  # bytes per chunk: the temporaries stay in cache


def count_bytes(raw, start, end, values, chunk=_CHUNK_SCAN):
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


def _has_long_number(part, exponent):
    """Whether `part` (uint8) has a run of 16 digits and points, or (if
    `exponent`, the chunk holds an e or E) an exponent after a digit."""
    number = (part - np.uint8(46)) < 12  # "." "/" "0" .. "9"; "/" errs on the safe side
    if exponent:
        e = (part[1:] | np.uint8(32)) == 101  # "e" or "E"
        if np.any(number[:-1] & e):  # "1e5", "2.E3"
            return True
    run = number  # after the loop, run[i]: part[i : i + 16] are digits or points
    for k in (1, 2, 4, 8):
        run = run[:-k] & run[k:]
    return bool(run.any())


def scan_floats(raw, start, end, chunk=_CHUNK_SCAN):
    """Count the line ends of a data block and choose its float parser.

    Parameters
    ----------
    raw : bytes or mmap.mmap
        The content.
    start, end : int
        The data block is ``raw[start:end]``.
    chunk : int, default=262144
        Bytes per chunk of the scan.

    Returns
    -------
    counts : tuple of int
        Number of LF bytes, commas and CR bytes in the block.
    options : dict
        ``read_csv`` keyword arguments that parse every float of the block
        to the nearest double: none where pandas' default parser is exact
        (pandas >= 3.1, or no run of more than :data:`FAST_DIGITS` digits and
        points, and no exponent), else :data:`EXACT_FLOATS`.
    """
    n_lf = n_comma = n_cr = 0
    check = bool(EXACT_FLOATS)  # pandas >= 3.1 parses exactly by default
    long = False
    arr = np.frombuffer(raw, dtype=np.uint8, count=end - start, offset=start)
    for lo in range(0, len(arr), chunk):
        part = arr[lo : lo + chunk]
        n_lf += int(np.count_nonzero(part == 10))
        n_comma += int(np.count_nonzero(part == 44))
        n_cr += int(np.count_nonzero(part == 13))
        if check and not long:
            # Overlap the next chunk by 16 bytes: a run may cross the border.
            hi = min(start + lo + chunk + 16, end)
            exponent = raw.find(b"e", start + lo, hi) >= 0 or (
                raw.find(b"E", start + lo, hi) >= 0
            )
            long = _has_long_number(arr[lo : lo + chunk + 16], exponent)
        del part
    del arr  # release the buffer so a map can be closed
    fast = not check or not long
    return (n_lf, n_comma, n_cr), {} if fast else EXACT_FLOATS


# ---------------------------------------------------------------------------
# Errors


def format_error(source, line, message):
    """Return the :class:`~sksew.exceptions.FormatError` of a reader.

    Parameters
    ----------
    source : str
        The file as the caller named it, or ``"<buffer>"``.
    line : int or str
        1-based line number (``"line N"``), or a place in a binary file such as
        ``"byte 12"`` or ``"POINT:LABELS"``.
    message : str
        What was expected and what was got, and how to fix it.

    Returns
    -------
    error : FormatError
        The exception, to be raised by the caller.
    """
    where = f"line {line}" if isinstance(line, int | np.integer) else str(line)
    return FormatError(f"{source}, {where}: {message}")


# ---------------------------------------------------------------------------
# Bytes in

MAX_STREAM_BYTES = 1 << 30
"""Most bytes read from a source of unknown size (a pipe, a device, a socket or
a file object that is not a regular file): 1 GiB. A larger stream (or an
endless one such as ``/dev/zero``) raises ``ValueError``; save it to a file."""
_CHUNK = 1 << 16


def source_name(path_or_buffer):
    """The name of a source in messages: the path as given, else ``<buffer>``."""
    if isinstance(path_or_buffer, str | os.PathLike):
        return os.fspath(path_or_buffer)
    name = getattr(path_or_buffer, "name", None)
    if isinstance(name, os.PathLike):
        name = os.fspath(name)
    return name if isinstance(name, str) and name else "<buffer>"


def _regular_size(fileno):
    """Size of the regular file behind `fileno`, or None for a pipe or device."""
    try:
        info = os.fstat(fileno)
    except (OSError, TypeError, ValueError):
        return None
    return info.st_size if stat.S_ISREG(info.st_mode) else None


def _read_stream(read, name, head_check, max_bytes):
    """Read a source of unknown size in chunks, checking its first chunk."""
    parts, total = [], 0
    while True:
        part = read(_CHUNK)
        if part is None:  # a non-blocking stream with no data yet
            break
        if isinstance(part, str):
            part = part.encode("utf-8")
        if not isinstance(part, bytes | bytearray | memoryview):
            raise TypeError(
                "path_or_buffer.read() must return bytes or str; got "
                f"{type(part).__name__}."
            )
        if not part:
            break
        if not parts and head_check is not None:
            head_check(bytes(part[:_CHUNK]), name)
        parts.append(bytes(part))
        total += len(part)
        if total > max_bytes:
            raise ValueError(
                f"{name}: read more than {max_bytes} bytes without reaching its end; "
                f"a pipe, device or stream is read up to {max_bytes} bytes (is it an "
                "endless device such as /dev/zero?). Save the data to a file and "
                "read the file."
            )
    return b"".join(parts)


def read_bytes(
    path_or_buffer, *, use_mmap=False, head_check=None, max_bytes=MAX_STREAM_BYTES
):
    """Return the content of a path or a buffer, and its name for messages.

    Parameters
    ----------
    path_or_buffer : str, os.PathLike or file-like
        A path, or an object with ``read()`` returning bytes or str (str is
        encoded as UTF-8).
    use_mmap : bool, default=False
        Whether to return a read-only memory map of a non-empty regular file
        instead of a copy.
    head_check : callable, default=None
        ``head_check(first_bytes, name)``, called on the first chunk of a
        source of unknown size (pipe, device, stream) before the rest is read,
        so that a binary or endless device is rejected at once.
    max_bytes : int, default=MAX_STREAM_BYTES
        Most bytes read from a source of unknown size.

    Returns
    -------
    content : bytes or mmap.mmap
        The bytes.
    name : str
        The path as given, the buffer's ``name``, or ``"<buffer>"``.
    """
    name = source_name(path_or_buffer)
    if isinstance(path_or_buffer, str | os.PathLike):
        with open(path_or_buffer, "rb") as f:
            size = _regular_size(f.fileno())
            if size is None:
                return _read_stream(f.read, name, head_check, max_bytes), name
            if use_mmap and size > 0:
                return mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ), name
            return f.read(), name
    read = getattr(path_or_buffer, "read", None)
    if read is None:
        raise TypeError(
            "path_or_buffer must be a path (str or os.PathLike) or a file-like "
            f"object with read(); got {type(path_or_buffer).__name__}."
        )
    fileno = getattr(path_or_buffer, "fileno", None)
    try:
        size = _regular_size(fileno()) if fileno is not None else None
    except (OSError, ValueError, AttributeError):  # io.BytesIO has no descriptor
        size = None
    in_memory = isinstance(path_or_buffer, io.BytesIO | io.StringIO)
    if size is not None or in_memory:
        content = read()
        if isinstance(content, str):
            content = content.encode("utf-8")
        if not isinstance(content, bytes | bytearray | memoryview):
            raise TypeError(
                "path_or_buffer.read() must return bytes or str; got "
                f"{type(content).__name__}."
            )
        return bytes(content), name
    return _read_stream(read, name, head_check, max_bytes), name


# ---------------------------------------------------------------------------
# The text check


def excerpt(text, width=60):
    """``repr`` of `text` (str or bytes), cut to `width` characters."""
    text = text if isinstance(text, str) else bytes(text).decode("utf-8", "replace")
    return repr(text if len(text) <= width else text[:width] + "...")


def line_of(data, pos):
    """1-based line number of byte offset `pos` of `data`."""
    return data[:pos].count(b"\n") + 1  # a slice: mmap has no count()


def find_lone_cr(data, start=0, end=None):
    """Offset of the first CR of ``data[start:end]`` not followed by LF, or -1."""
    end = len(data) if end is None else end
    pos = data.find(b"\r", start, end)
    while pos >= 0:
        if pos + 1 >= len(data) or data[pos + 1] != 10:
            return pos
        pos = data.find(b"\r", pos + 2, end)
    return -1


def lone_cr_error(source, line, pos):
    """The error for a carriage return that ends no line."""
    return format_error(
        source,
        line,
        "expected lines ending in LF or CRLF ('\\n' or '\\r\\n'); got a lone "
        f"carriage return (CR) at offset {pos}.",
    )


def check_text(data, source, expected, *, limit=None, binary_hint="binary file?"):
    """Reject input that is not UTF-8 text with LF or CRLF line ends.

    Checks, in this order: an empty (or blank) file, a UTF-8 or UTF-16
    byte-order mark, a NUL byte, bytes that are not UTF-8, and a carriage
    return that ends no line. Each raises the :class:`FormatError` of the line
    it is on.

    Parameters
    ----------
    data : bytes or mmap.mmap
        The content.
    source : str
        Name of the source in messages.
    expected : str
        What the file should be, e.g. ``"a ShokacChip log starting '# format:
        sksew-shokac/1'"``.
    limit : int, default=None
        Check NUL bytes, UTF-8 and line ends in the first `limit` bytes only
        (``None``: all). A reader that checks its data cells itself (and names
        the cell of a stray byte) passes the size of its header.
    binary_hint : str, default="binary file?"
        What a NUL byte suggests the file is, in the message.

    Raises
    ------
    FormatError
        For the first problem found.
    """
    head = data[: min(len(data), 1 << 16)]
    if not head.strip() and not bytes(data).strip():
        raise format_error(
            source,
            1,
            f"expected {expected}; got an empty file (the file is empty or holds "
            "only blank lines).",
        )
    if head.startswith(codecs.BOM_UTF8):
        raise format_error(
            source,
            1,
            f"expected {expected} at the very start of the file; got a UTF-8 "
            "byte-order mark (BOM), as Excel's 'CSV UTF-8' adds. Save the file as "
            "plain CSV (UTF-8 without BOM), or remove the mark.",
        )
    if head.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
        raise format_error(
            source,
            1,
            f"expected UTF-8 text ({expected}); got a UTF-16 byte-order mark. Save "
            "the file as UTF-8.",
        )
    end = len(data) if limit is None else min(len(data), limit)
    nul = data.find(b"\x00", 0, end)
    if nul >= 0:
        raise format_error(
            source,
            line_of(data, nul),
            f"expected UTF-8 text ({expected}); got a NUL byte at offset {nul}, so "
            f"this is a binary file ({binary_hint}).",
        )
    part = data[:end]
    if not part.isascii():
        try:
            part.decode("utf-8")
        except UnicodeDecodeError as exc:
            # A character cut by `limit` is not an error.
            cut = end < len(data) and exc.reason == "unexpected end of data"
            if not cut:
                raise format_error(
                    source,
                    line_of(data, exc.start),
                    f"expected UTF-8 text ({expected}); got the byte "
                    f"0x{data[exc.start]:02X} at offset {exc.start} (binary file, or "
                    "another encoding?).",
                ) from None
    cr = find_lone_cr(data, 0, end)
    if cr >= 0:
        raise lone_cr_error(source, line_of(data, cr), cr)


# ---------------------------------------------------------------------------
# Several files as trials


def same_value(a, b):
    """Whether two attrs values are equal (arrays and dicts included)."""
    if a is b:
        return True
    try:
        if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
            return bool(np.array_equal(a, b))
        if isinstance(a, float) and isinstance(b, float) and a != a and b != b:
            return True  # NaN is the same value in every file
        return bool(a == b)
    except (TypeError, ValueError):
        return False


def concat_trials(frames):
    """Stack the frames of several files, one trial each, into one frame.

    Categorical columns get the union of the files' categories (in order of
    first appearance). ``attrs`` holds every key found in any file: its value
    where all files agree (:func:`same_value`), else the list of the files'
    values (``None`` where a file lacks the key).

    Parameters
    ----------
    frames : list of pandas.DataFrame
        At least one frame.

    Returns
    -------
    df : pandas.DataFrame
        The frames one after the other, index 0 .. n - 1.
    """
    if not frames:
        raise ValueError("path_or_buffer must name at least one file; got none.")
    for column in frames[0].columns:
        if all(
            column in f and isinstance(f[column].dtype, pd.CategoricalDtype)
            for f in frames
        ):
            union = pd.Index(
                list(
                    dict.fromkeys(c for f in frames for c in f[column].cat.categories)
                ),
                dtype=object,
            )
            for f in frames:
                f[column] = f[column].cat.set_categories(union)
    attrs_list = [f.attrs for f in frames]
    out = pd.concat(frames, ignore_index=True)
    attrs = {}
    for key in dict.fromkeys(k for a in attrs_list for k in a):
        values = [a.get(key) for a in attrs_list]
        same = all(key in a for a in attrs_list) and all(
            same_value(values[0], v) for v in values[1:]
        )
        attrs[key] = values[0] if same else values
    out.attrs = attrs
    return out


# ---------------------------------------------------------------------------
# Length units

LENGTH_UNITS = {
    "m": {"metres": 1.0, "name": "Meters"},
    "dm": {"metres": 0.1, "name": "Decimeters"},
    "cm": {"metres": 0.01, "name": "Centimeters"},
    "mm": {"metres": 0.001, "name": "Millimeters"},
    "in": {"metres": 0.0254, "name": "Inches"},
    "ft": {"metres": 0.3048, "name": "Feet"},
}
"""Length unit code -> metres per unit and the name Motive writes."""

_ALIASES = {
    "m": ("m", "meter", "meters", "metre", "metres"),
    "dm": ("dm", "decimeter", "decimeters", "decimetre", "decimetres"),
    "cm": ("cm", "centimeter", "centimeters", "centimetre", "centimetres"),
    "mm": ("mm", "millimeter", "millimeters", "millimetre", "millimetres"),
    "in": ("in", "inch", "inches"),
    "ft": ("ft", "foot", "feet"),
}
_UNIT_OF = {alias: code for code, names in _ALIASES.items() for alias in names}


def length_unit(text):
    """The code (key of :data:`LENGTH_UNITS`) of a unit name, or None.

    Accepts the codes, Motive's names (``"Millimeters"``) and the usual
    spellings, case-insensitively and ignoring surrounding blanks.
    """
    if not isinstance(text, str):
        return None
    return _UNIT_OF.get(text.strip().lower())
