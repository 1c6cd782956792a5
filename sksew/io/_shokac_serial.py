"""The Touchence USB hub's ASCII stream: file captures and a live pyserial reader.

Each line of the stream carries one sample of one ShokacChip sensor, as
hexadecimal digits: a sensor id, a sample counter, then the 10-bit X, Y, Z and
temperature readings, 4 digits each (see ``docs/shokac.rst``). Parsing is
vectorised with NumPy: the lines are cut out of the byte buffer by their
newline positions and decoded through a lookup table, with no Python loop
over lines.
"""

import os
import warnings

import numpy as np
import pandas as pd

from sksew.io._common import excerpt, format_error, read_bytes
from sksew.io._shokac import _check_log_text

__all__ = ["ShokacSerialReader", "read_shokac_serial", "stream_shokac"]

_HEX = np.full(256, -1, dtype=np.int8)
for _i, _c in enumerate(b"0123456789ABCDEF"):
    _HEX[_c] = _i
for _i, _c in enumerate(b"abcdef"):
    _HEX[_c] = 10 + _i
_SEPARATORS = b" ,\t\r"
_MAX_10BIT = 0x3FF
_ON_ERROR = ("raise", "warn")
_VALUES = ("x", "y", "z", "temp")


def _check_layout(fs, id_digits, counter_digits, on_error):
    fs = float(fs)
    if not (np.isfinite(fs) and fs > 0):
        raise ValueError(f"fs must be a positive sample rate in Hz; got {fs!r}.")
    for name, value in (("id_digits", id_digits), ("counter_digits", counter_digits)):
        if not isinstance(value, int | np.integer) or not 1 <= value <= 8:
            raise ValueError(f"{name} must be an int from 1 to 8; got {value!r}.")
    if on_error not in _ON_ERROR:
        raise ValueError(
            f"on_error must be one of {list(_ON_ERROR)}; got {on_error!r}."
        )
    return fs


def _sensor_names(sensors, id_digits):
    """Map sensor ids (int) to names; ids absent from ``sensors`` keep hex names."""
    mapping = {}
    for key, name in (sensors or {}).items():
        ident = int(key, 16) if isinstance(key, str) else int(key)
        mapping[ident] = str(name)
    return lambda ident: mapping.get(ident, f"{ident:0{id_digits}X}")


def _decode_lines(block, id_digits, counter_digits):
    """Decode every line of ``block`` (bytes ending with a newline).

    Returns ``(line_index, fields, bad_index, reason, n_lines)``: the 0-based
    index of each well-formed line and its decoded fields ``(n, 6)`` int64
    (id, counter, x, y, z, temp); the index of each malformed line, the reason
    code of every line (0 for good or blank lines) and the number of lines.
    Blank lines are neither good nor malformed.
    """
    # Separators may sit between fields: drop them (newlines stay, so line
    # numbers do not change).
    clean = block.translate(None, _SEPARATORS)
    arr = np.frombuffer(clean, dtype=np.uint8)
    ends = np.flatnonzero(arr == 10)
    starts = np.empty_like(ends)
    starts[:1] = 0
    starts[1:] = ends[:-1] + 1
    length = ends - starts
    width = id_digits + counter_digits + 16
    blank = length == 0
    right_len = length == width
    rows = np.flatnonzero(right_len)
    if len(rows) == len(ends) and len(arr) == len(ends) * (width + 1):
        chars = arr.reshape(-1, width + 1)[:, :width]  # every line well cut: a view
    else:
        chars = arr[starts[rows, None] + np.arange(width)]
    digits = _HEX[chars]
    is_hex = digits.min(axis=1, initial=0) >= 0
    by_column = np.ascontiguousarray(digits.T)
    fields_t = np.zeros((6, len(rows)), dtype=np.int64)
    column = 0
    for j, w in enumerate((id_digits, counter_digits, 4, 4, 4, 4)):
        value = fields_t[j]
        for _ in range(w):  # a loop over the digits of a field, not over lines
            value *= 16
            value += by_column[column]
            column += 1
    fields = fields_t.T
    in_range = (fields_t[2:] <= _MAX_10BIT).all(axis=0)
    good = is_hex & in_range
    reason = np.zeros(len(ends), dtype=np.int8)  # 0 ok/blank, 1 length, 2 hex, 3 range
    reason[~right_len & ~blank] = 1
    reason[rows[~is_hex]] = 2
    reason[rows[is_hex & ~in_range]] = 3
    return rows[good], fields[good], np.flatnonzero(reason > 0), reason, len(ends)


def _line_text(block, k):
    """Line ``k`` (0-based) of ``block``, for an error message."""
    pos = 0
    for _ in range(k):
        pos = block.index(b"\n", pos) + 1
    return block[pos : block.index(b"\n", pos)]


class _StreamState:
    """Counter unwrapping and per-sensor frame numbering across chunks.

    Parameters
    ----------
    counter_digits : int
        Hex digits of the counter, which wraps at ``16 ** counter_digits``.
    """

    def __init__(self, counter_digits):
        self.modulus = 16**counter_digits
        self.anchor = None  # unwrapped counter of the first sample of the stream
        self.last = {}  # sensor id -> (raw counter, unwrapped seq, n frames)

    def apply(self, ids, counters):
        """Unwrap the counters of one chunk and number its frames.

        Parameters
        ----------
        ids : ndarray of shape (n,)
            Sensor id of each sample, in stream order.
        counters : ndarray of shape (n,)
            Raw counter of each sample.

        Returns
        -------
        seq : ndarray of shape (n,)
            Unwrapped counters.
        frame : ndarray of shape (n,)
            Per-sensor sample index (repeated samples excluded).
        repeated : ndarray of shape (n,)
            Whether a sample repeats its sensor's previous counter.
        n_lost : int
            Samples missing in counter gaps.
        n_gaps : int
            Number of gaps.
        """
        m = self.modulus
        n = len(ids)
        seq = np.empty(n, dtype=np.int64)
        frame = np.empty(n, dtype=np.int64)
        repeated = np.zeros(n, dtype=bool)
        n_lost = n_gaps = 0
        if n == 0:
            return seq, frame, repeated, n_lost, n_gaps
        if self.anchor is None:
            self.anchor = int(counters[0])
        for ident in pd.unique(ids):  # a loop over sensors, not samples
            rows = np.flatnonzero(ids == ident)
            c = counters[rows]
            if ident in self.last:
                prev_c, prev_seq, n_frames = self.last[ident]
                d = np.diff(np.concatenate([[prev_c], c])) % m
                base = prev_seq
            else:
                # First sample of this sensor: the unwrapped counter nearest to
                # the stream's first counter, so sensors sharing a counter align.
                first = self.anchor + ((int(c[0]) - self.anchor + m // 2) % m) - m // 2
                d = np.concatenate([[0], np.diff(c) % m])
                base, n_frames = first, 0
            s = base + np.cumsum(d)
            dup = d == 0
            if ident not in self.last:
                dup[0] = False
            kept = ~dup
            gaps = kept & (d > 1)
            n_gaps += int(gaps.sum())
            n_lost += int((d[gaps] - 1).sum())
            seq[rows] = s
            frame[rows] = n_frames - 1 + np.cumsum(kept)
            repeated[rows] = dup
            self.last[ident] = (int(c[-1]), int(s[-1]), n_frames + int(kept.sum()))
        return seq, frame, repeated, n_lost, n_gaps


_REASONS = {
    1: "expected {width} hex digits (id {id_digits}, counter {counter_digits}, then "
    "4 each for X, Y, Z, temperature)",
    2: "expected only hexadecimal digits 0-9, A-F",
    3: "expected 10-bit values (at most 0x3FF) for X, Y, Z and temperature",
    4: "expected the sample counter to advance; it repeats the previous sample's",
}


class _Parser:
    """Turn blocks of stream bytes into force frames, keeping state across blocks.

    Parameters
    ----------
    fs, sensors, id_digits, counter_digits, on_error, trial : see read_shokac_serial
        As in :func:`read_shokac_serial`.
    name : str
        Name of the stream in messages.
    """

    def __init__(
        self, *, fs, sensors, id_digits, counter_digits, on_error, trial, name
    ):
        self.fs = _check_layout(fs, id_digits, counter_digits, on_error)
        self.id_digits = id_digits
        self.counter_digits = counter_digits
        self.on_error = on_error
        self.trial = trial
        self.name = name
        self.names = _sensor_names(sensors, id_digits)
        self.state = _StreamState(counter_digits)
        self.lines_done = 0
        self.n_skipped = 0
        self.n_lost = 0

    def _message(self, code, line, text):
        what = _REASONS[code].format(
            width=self.id_digits + self.counter_digits + 16,
            id_digits=self.id_digits,
            counter_digits=self.counter_digits,
        )
        return f"{what}; got {excerpt(text)}."

    def parse(self, block, stacklevel=3):
        """Parse ``block`` (complete lines, ending with a newline).

        Parameters
        ----------
        block : bytes
            Complete lines of the stream.
        stacklevel : int, default=3
            Stack level of the warnings.

        Returns
        -------
        df : pandas.DataFrame
            Force frame of the block's samples.
        """
        rows, fields, bad, reason, n_lines = _decode_lines(
            block, self.id_digits, self.counter_digits
        )
        first = self.lines_done + 1
        self.lines_done += n_lines
        if len(bad) and self.on_error == "raise":
            k = int(bad[0])
            raise format_error(
                self.name,
                first + k,
                self._message(int(reason[k]), first + k, _line_text(block, k)),
            )
        ids, counters = fields[:, 0], fields[:, 1]
        seq, frame, repeated, n_lost, n_gaps = self.state.apply(ids, counters)
        if repeated.any():
            k = int(rows[np.flatnonzero(repeated)[0]])
            if self.on_error == "raise":
                raise format_error(
                    self.name,
                    first + k,
                    self._message(4, first + k, _line_text(block, k)),
                )
            bad = np.union1d(bad, rows[repeated])
            reason[rows[repeated]] = 4
        if len(bad):
            k = int(bad[0])
            self.n_skipped += len(bad)
            warnings.warn(
                f"{self.name}: skipped {len(bad)} malformed line(s) of the "
                f"stream (lines {', '.join(str(first + int(b)) for b in bad[:5])}"
                f"{', ...' if len(bad) > 5 else ''}); line {first + k}: "
                + self._message(int(reason[k]), first + k, _line_text(block, k)),
                UserWarning,
                stacklevel=stacklevel,
            )
        if n_lost:
            self.n_lost += n_lost
            warnings.warn(
                f"{self.name}: the sample counter skips {n_lost} sample(s) in "
                f"{n_gaps} gap(s); the hub lost them. The samples read are all kept.",
                UserWarning,
                stacklevel=stacklevel,
            )
        keep = ~repeated
        fields, seq, frame = fields[keep], seq[keep], frame[keep]
        ids = fields[:, 0]
        unique_ids = pd.unique(ids)
        labels = pd.Series([self.names(int(i)) for i in unique_ids], dtype=str)
        sensor = labels.iloc[:0]
        if len(ids):
            order = np.argsort(unique_ids)
            code = order[np.searchsorted(unique_ids[order], ids)]
            sensor = labels.take(code).reset_index(drop=True)
        n = len(ids)
        anchor = self.state.anchor if self.state.anchor is not None else 0
        df = pd.DataFrame(
            {
                "trial": pd.Series([self.trial] * n)
                if n
                else pd.Series([], dtype=np.int64),
                "frame": frame,
                "time": (seq - anchor) / self.fs,
                "sensor": sensor,
                "fx": fields[:, 2].astype(np.float64),
                "fy": fields[:, 3].astype(np.float64),
                "fz": fields[:, 4].astype(np.float64),
                "seq": seq,
                "temp": fields[:, 5].astype(np.float64),
            }
        )
        df.attrs = self.attrs()
        return df

    def attrs(self):
        """Return the stream's metadata and running counters as a dict."""
        return {
            "fs": self.fs,
            "units": "raw",
            "temp_units": "raw",
            "calibrated": False,
            "source": "touchence-serial",
            "counter_bits": 4 * self.counter_digits,
            "n_lines": self.lines_done,
            "n_lines_skipped": self.n_skipped,
            "n_samples_lost": self.n_lost,
        }


def read_shokac_serial(
    path_or_buffer,
    *,
    fs,
    sensors=None,
    trial=0,
    id_digits=2,
    counter_digits=4,
    on_error="raise",
):
    """Parse a raw capture of the Touchence USB hub's serial stream.

    Each line holds one sample of one sensor as hexadecimal digits: the
    sensor id (``id_digits``), the sample counter (``counter_digits``), then
    X, Y, Z and temperature as 4 digits each, 10-bit values (0x000 to 0x3FF).
    Spaces, commas or tabs between fields are allowed; lines end in ``\\n`` or
    ``\\r\\n``; blank lines are ignored. For example ``0100A201FF020001C0018A``
    is sensor 0x01, counter 0x00A2, X=0x01FF, Y=0x0200, Z=0x01C0,
    temperature=0x018A.

    Parameters
    ----------
    path_or_buffer : str, os.PathLike or file-like
        Capture of the stream (bytes as received).
    fs : float
        Sample rate of each sensor in Hz, which turns counters into times.
    sensors : dict, default=None
        Names for sensor ids, e.g. ``{1: "thumb", 2: "index"}`` (keys are ints
        or hex strings). Ids not named keep their hex id (``"01"``).
    trial : int or str, default=0
        Value of the ``trial`` column.
    id_digits : int, default=2
        Hex digits of the sensor id.
    counter_digits : int, default=4
        Hex digits of the counter; it wraps around at ``16 ** counter_digits``.
    on_error : {"raise", "warn"}, default="raise"
        What a malformed line does (wrong number of digits, a non-hex
        character, a value above 0x3FF, or a counter that repeats the
        previous sample of its sensor): ``"raise"`` raises
        :class:`~sksew.exceptions.FormatError` naming the first such line;
        ``"warn"`` skips every such line with one ``UserWarning`` that counts
        them and names the first, and ``attrs["n_lines_skipped"]`` counts them.

    Returns
    -------
    df : pandas.DataFrame
        Force frame as :func:`read_shokac` gives it: ``trial, frame, time,
        sensor, fx, fy, fz, seq, temp``, one row per sample in stream order.
        ``fx, fy, fz, temp`` are raw counts (``attrs["units"] == "raw"``).
        ``seq`` is the counter unwrapped across wrap-arounds, ``frame`` the
        sample index of each sensor, ``time = (seq - seq0) / fs`` in seconds
        with ``seq0`` the counter of the capture's first sample. ``attrs``
        holds ``fs``, ``units``, ``counter_bits``, ``n_lines``,
        ``n_lines_skipped``, ``n_samples_lost`` and ``path``.

    Raises
    ------
    FormatError
        If the capture is empty, binary or not UTF-8, or, with
        ``on_error="raise"``, a line is malformed.

    Warns
    -----
    UserWarning
        If the counter of a sensor skips values (samples lost by the hub), or
        lines were skipped with ``on_error="warn"``; both count what they
        report.

    See Also
    --------
    ShokacSerialReader : Read the stream live from a serial port.
    read_shokac : Read a ShokacChip log.

    Notes
    -----
    Each sensor's counter is unwrapped on its own: a step of ``d`` modulo
    ``16 ** counter_digits`` advances ``seq`` by ``d``, so samples lost in a
    gap are counted (and warned about) and a wrap-around is seamless. A
    sensor's first counter is placed within half a counter period of the
    capture's first counter, so sensors that share the hub's counter stay
    aligned in time. Touchence does not publish this stream format; the
    layout here is sksew's reading of it, and ``id_digits`` and
    ``counter_digits`` adapt it to other digit counts.

    Examples
    --------
    >>> import io
    >>> from sksew.io import read_shokac_serial
    >>> capture = io.BytesIO(b"01FFFF01FF020001C0018A\\r\\n"
    ...                      b"0100000200020101C1018A\\r\\n")
    >>> df = read_shokac_serial(capture, fs=1000.0, sensors={1: "thumb"})
    >>> df[["frame", "time", "sensor", "fx", "seq"]]
       frame   time sensor     fx    seq
    0      0  0.000  thumb  511.0  65535
    1      1  0.001  thumb  512.0  65536
    """
    data, name = read_bytes(path_or_buffer)
    if b"\n" not in data and b"\r" in data:
        data = data.replace(b"\r", b"\n")  # a stream whose lines end in "\r" only
    data = _check_log_text(data, name, "the hub's ASCII stream of hex digits")
    if not data.endswith(b"\n"):
        data += b"\n"  # a capture may stop inside its last line: judged below
    parser = _Parser(
        fs=fs,
        sensors=sensors,
        id_digits=id_digits,
        counter_digits=counter_digits,
        on_error=on_error,
        trial=trial,
        name=name,
    )
    df = parser.parse(data)
    df.attrs = {
        **parser.attrs(),
        "path": name if isinstance(path_or_buffer, str | os.PathLike) else None,
    }
    return df


class ShokacSerialReader:
    """Read the Touchence hub's stream live from a serial port, in chunks.

    Each chunk is a force frame as :func:`read_shokac_serial` gives it; the
    counter unwrapping, frame numbers and times continue from chunk to chunk,
    so the concatenated chunks equal :func:`read_shokac_serial` of the whole
    stream. A line split between two reads is kept until its end arrives.
    Needs pyserial (``pip install sksew[serial]``) when ``port`` is a name.

    Parameters
    ----------
    port : str or serial.Serial
        Port name or pyserial URL (``"/dev/ttyUSB0"``, ``"COM3"``,
        ``"loop://"``), opened with ``serial.serial_for_url`` and closed by
        :meth:`close`; or an open port-like object with ``read(n)`` (and
        optionally ``in_waiting``), which is left open.
    fs : float
        Sample rate of each sensor in Hz.
    baudrate : int, default=115200
        Baud rate when opening ``port`` by name (USB virtual COM ports ignore
        it).
    chunk_size : int, default=256
        Largest number of lines per chunk.
    timeout : float, default=1.0
        Seconds a read waits for data when opening ``port`` by name; a read
        that gets nothing within it ends the iteration.
    sensors : dict, default=None
        Names for sensor ids, as in :func:`read_shokac_serial`.
    trial : int or str, default=0
        Value of the ``trial`` column.
    id_digits : int, default=2
        Hex digits of the sensor id.
    counter_digits : int, default=4
        Hex digits of the counter.
    on_error : {"warn", "raise"}, default="warn"
        What a malformed line does, as in :func:`read_shokac_serial`. The
        default warns, because a port opened mid-stream starts inside a line.

    See Also
    --------
    stream_shokac : Generator over the chunks of a port.
    read_shokac_serial : Parse a capture file of the same stream.

    Examples
    --------
    >>> import serial  # doctest: +SKIP
    >>> from sksew.io import ShokacSerialReader
    >>> with ShokacSerialReader("/dev/ttyUSB0", fs=1000.0) as reader:  # doctest: +SKIP
    ...     for chunk in reader:
    ...         print(chunk[["time", "sensor", "fz"]].tail(1))
    """

    def __init__(
        self,
        port,
        *,
        fs,
        baudrate=115200,
        chunk_size=256,
        timeout=1.0,
        sensors=None,
        trial=0,
        id_digits=2,
        counter_digits=4,
        on_error="warn",
    ):
        if not isinstance(chunk_size, int | np.integer) or chunk_size < 1:
            raise ValueError(f"chunk_size must be a positive int; got {chunk_size!r}.")
        if isinstance(port, str):
            try:
                import serial
            except ImportError as exc:
                raise ImportError(
                    "Reading a serial port needs pyserial: pip install sksew[serial]"
                ) from exc
            self._port = serial.serial_for_url(port, baudrate=baudrate, timeout=timeout)
            self._owned = True
            name = port
        elif hasattr(port, "read"):
            self._port, self._owned = port, False
            name = (
                getattr(port, "name", None) or getattr(port, "port", None) or "<port>"
            )
        else:
            raise TypeError(
                "port must be a port name or URL (str) or an open serial port with "
                f"read(); got {type(port).__name__}."
            )
        self.chunk_size = int(chunk_size)
        self._parser = _Parser(
            fs=fs,
            sensors=sensors,
            id_digits=id_digits,
            counter_digits=counter_digits,
            on_error=on_error,
            trial=trial,
            name=str(name),
        )
        self._buffer = b""

    @property
    def attrs(self):
        """Stream metadata and running counters (lines, skipped, lost), a dict."""
        return self._parser.attrs()

    def read_chunk(self):
        """Read up to ``chunk_size`` complete lines and parse them.

        Returns
        -------
        chunk : pandas.DataFrame or None
            Force frame of the lines read (possibly empty if all were
            skipped), or ``None`` if the port delivered no complete line
            within its timeout.
        """
        while self._buffer.count(b"\n") < self.chunk_size:
            waiting = getattr(self._port, "in_waiting", 0) or 1
            data = self._port.read(waiting)
            if not data:
                break
            self._buffer += data
        newlines = np.flatnonzero(np.frombuffer(self._buffer, dtype=np.uint8) == 10)
        if not len(newlines):
            return None
        cut = int(newlines[min(self.chunk_size, len(newlines)) - 1]) + 1
        block, self._buffer = self._buffer[:cut], self._buffer[cut:]
        if b"\x00" in block or not _is_ascii(block):
            block = _clean_binary(block)
        return self._parser.parse(block, stacklevel=3)

    def __iter__(self):
        """Yield chunks until the port delivers nothing within its timeout."""
        while True:
            chunk = self.read_chunk()
            if chunk is None:
                break
            yield chunk
        if self._buffer:
            n = len(self._buffer)
            self._buffer = b""
            self._parser.n_skipped += 1
            warnings.warn(
                f"{self._parser.name}: the stream stopped inside a line; skipped "
                f"its {n} byte(s).",
                UserWarning,
                stacklevel=2,
            )

    def close(self):
        """Close the port if this reader opened it."""
        if self._owned:
            self._port.close()

    def __enter__(self):
        """Return the reader itself, for ``with``."""
        return self

    def __exit__(self, *exc_info):
        """Close the port if this reader opened it."""
        self.close()


def _is_ascii(block):
    try:
        block.decode("ascii")
    except UnicodeDecodeError:
        return False
    return True


def _clean_binary(block):
    """Replace non-ASCII bytes so the line they are in is malformed, not fatal."""
    arr = np.frombuffer(block, dtype=np.uint8).copy()
    arr[(arr > 127) | (arr == 0)] = ord("?")
    return arr.tobytes()


def stream_shokac(port, *, fs, **kwargs):
    """Yield force-frame chunks from a ShokacChip hub on a serial port.

    A generator over :class:`ShokacSerialReader` that closes the port when
    it ends.

    Parameters
    ----------
    port : str or serial.Serial
        Port name, pyserial URL or open port, as in :class:`ShokacSerialReader`.
    fs : float
        Sample rate of each sensor in Hz.
    **kwargs : dict
        Further arguments of :class:`ShokacSerialReader` (``baudrate``,
        ``chunk_size``, ``timeout``, ``sensors``, ``on_error``, ...).

    Yields
    ------
    chunk : pandas.DataFrame
        Force frame of up to ``chunk_size`` samples.

    See Also
    --------
    ShokacSerialReader : The reader behind this generator.

    Examples
    --------
    >>> from sksew.io import stream_shokac
    >>> for chunk in stream_shokac("/dev/ttyUSB0", fs=1000.0):  # doctest: +SKIP
    ...     print(len(chunk))
    """
    with ShokacSerialReader(port, fs=fs, **kwargs) as reader:
        yield from reader
