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

from sksew.io._common import check_text, excerpt, format_error, read_bytes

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
_EXPECTED = "the hub's ASCII stream of hex digits"
_MAX_LINE = 256  # bytes; a hub line is 22 to 40: a longer one is not the stream


def _line_ends(data):
    """LF for every line end: CRLF, LF or a lone CR (hubs that end lines in CR)."""
    if b"\r" in data:
        data = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    return data


def _check_head(head, name):
    """Reject a binary device (``/dev/zero``) before reading it to its end."""
    check_text(_line_ends(head), name, _EXPECTED, limit=len(head) - 1)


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

    A counter is judged against its sensor's neighbours: sample k is a
    corrupted counter (one bad digit, say) when the steps into and out of it
    add up to a whole counter period or more, ``(c[k] - c[k-1]) % m +
    (c[k+1] - c[k]) % m >= m``, while a real wrap-around or a loss of samples
    adds up to less. Such a sample is left out (a malformed line) and the
    counter goes on from its neighbours, so one bad digit neither shifts the
    later times by a counter period nor reports 65536 lost samples. The last
    sample of a sensor in a chunk is judged when the next chunk arrives.

    Parameters
    ----------
    counter_digits : int
        Hex digits of the counter, which wraps at ``16 ** counter_digits``.
    """

    def __init__(self, counter_digits):
        self.modulus = 16**counter_digits
        self.anchor = None  # unwrapped counter of the first sample of the stream
        # sensor id -> [(raw counter, unwrapped seq) of the last two kept
        # samples, oldest first], number of frames
        self.last = {}
        self.n_repaired = 0  # emitted samples found corrupt afterwards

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
            Per-sensor sample index (samples left out excluded).
        repeated : ndarray of shape (n,)
            Whether a sample repeats its sensor's previous counter.
        corrupt : ndarray of shape (n,)
            Whether a sample's counter disagrees with both its neighbours.
        n_lost : int
            Samples missing in counter gaps.
        n_gaps : int
            Number of gaps.
        """
        m = self.modulus
        n = len(ids)
        seq = np.zeros(n, dtype=np.int64)
        frame = np.zeros(n, dtype=np.int64)
        repeated = np.zeros(n, dtype=bool)
        corrupt = np.zeros(n, dtype=bool)
        n_lost = n_gaps = 0
        if n == 0:
            return seq, frame, repeated, corrupt, n_lost, n_gaps
        if self.anchor is None:
            self.anchor = int(counters[0])
        for ident in pd.unique(ids):  # a loop over sensors, not samples
            rows = np.flatnonzero(ids == ident)
            history, n_frames = self.last.get(ident, ([], 0))
            c_all = np.concatenate(
                [np.asarray([h[0] for h in history], dtype=np.int64), counters[rows]]
            )
            h = len(history)
            out_of_line = np.zeros(len(c_all), dtype=bool)
            if len(c_all) >= 3:
                into = (c_all[1:-1] - c_all[:-2]) % m
                out = (c_all[2:] - c_all[1:-1]) % m
                out_of_line[1:-1] = (into + out >= m) & (into > 0) & (out > 0)
            out_of_line[: max(h - 1, 0)] = False  # judged with the chunk before
            if h and out_of_line[h - 1]:
                # The sample emitted last was corrupt: go on from the one before.
                self.n_repaired += 1
                history = history[:-1]
            bad = out_of_line[h:]
            corrupt[rows] = bad
            kept_rows = rows[~bad]
            c = counters[kept_rows]
            if history:
                prev_c, prev_seq = history[-1]
                d = np.diff(np.concatenate([[prev_c], c])) % m
                base = prev_seq
            else:
                # First sample of this sensor: the unwrapped counter nearest to
                # the stream's first counter, so sensors sharing a counter align.
                first = self.anchor + ((int(c[0]) - self.anchor + m // 2) % m) - m // 2
                d = np.concatenate([[0], np.diff(c) % m])
                base = first
            s = base + np.cumsum(d)
            dup = d == 0
            if not history:
                dup[0] = False
            kept = ~dup
            gaps = kept & (d > 1)
            n_gaps += int(gaps.sum())
            n_lost += int((d[gaps] - 1).sum())
            seq[kept_rows] = s
            frame[kept_rows] = n_frames - 1 + np.cumsum(kept)
            repeated[kept_rows] = dup
            new = [(int(x), int(y)) for x, y in zip(c[kept], s[kept], strict=True)]
            self.last[ident] = ((history + new)[-2:], n_frames + int(kept.sum()))
        return seq, frame, repeated, corrupt, n_lost, n_gaps


_REASONS = {
    1: "expected {width} hex digits (id {id_digits}, counter {counter_digits}, then "
    "4 each for X, Y, Z, temperature)",
    2: "expected only hexadecimal digits 0-9, A-F",
    3: "expected 10-bit values (at most 0x3FF) for X, Y, Z and temperature",
    4: "expected the sample counter to advance; it repeats the previous sample's",
    5: "expected a sample counter in line with the sensor's samples before and "
    "after it; it is a whole counter period off (a corrupted digit?)",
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
        repaired = self.state.n_repaired
        seq, frame, repeated, corrupt, n_lost, n_gaps = self.state.apply(ids, counters)
        for mask, code in ((repeated, 4), (corrupt, 5)):
            if mask.any():
                k = int(rows[np.flatnonzero(mask)[0]])
                if self.on_error == "raise":
                    raise format_error(
                        self.name,
                        first + k,
                        self._message(code, first + k, _line_text(block, k)),
                    )
                bad = np.union1d(bad, rows[mask])
                reason[rows[mask]] = code
        if self.state.n_repaired > repaired:
            warnings.warn(
                f"{self.name}: the last sample of a sensor in the previous chunk had "
                "a counter a whole counter period off (a corrupted digit?); its time "
                "is wrong, the later times are not.",
                UserWarning,
                stacklevel=stacklevel,
            )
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
        keep = ~repeated & ~corrupt
        fields, seq, frame = fields[keep], seq[keep], frame[keep]
        self._warn_saturated(fields, rows[keep], first, stacklevel)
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

    def _warn_saturated(self, fields, lines, first, stacklevel):
        """Warn about samples whose X, Y or Z sits at a rail of the 10-bit range.

        A reading of 0x000 or 0x3FF is where the sensor's converter clips, so
        the force there may be larger than the value says.
        """
        at_rail = (fields[:, 2:5] == 0) | (fields[:, 2:5] == _MAX_10BIT)
        hit = at_rail.any(axis=1)
        if not hit.any():
            return
        j = int(np.flatnonzero(hit)[0])
        axes = [a for a, col in zip("XYZ", at_rail.T, strict=True) if col.any()]
        sensors = sorted({self.names(int(i)) for i in fields[hit, 0]})
        warnings.warn(
            f"{self.name}: {int(hit.sum())} sample(s) of sensor(s) {sensors} read "
            f"{'/'.join(axes)} at the end of the 10-bit range (0x000 or 0x3FF; first "
            f"on line {first + int(lines[j])}): the sensor saturated there, so the "
            "force may be larger than it reads. The samples are kept.",
            UserWarning,
            stacklevel=stacklevel,
        )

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
    Spaces, commas or tabs between fields are allowed; lines end in ``\\n``,
    ``\\r\\n`` or ``\\r`` (mixed too); blank lines are ignored. For example
    ``0100A201FF020001C0018A`` is sensor 0x01, counter 0x00A2, X=0x01FF,
    Y=0x0200, Z=0x01C0, temperature=0x018A.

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
        character, a value above 0x3FF, a counter that repeats the previous
        sample of its sensor, or one a whole counter period off from the
        samples before and after it, as a corrupted digit makes it):
        ``"raise"`` raises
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
    sample whose steps in and out add up to a whole counter period or more
    has a corrupted counter: it is a malformed line, and the counter goes on
    from its neighbours. A device or pipe is read up to 1 GiB; a binary one
    (``/dev/zero``) is rejected at its first bytes. A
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
    data, name = read_bytes(path_or_buffer, head_check=_check_head)
    data = _line_ends(data)
    check_text(data, name, _EXPECTED)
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
    stream. A line split between two reads is kept until its end arrives;
    lines end in LF, CRLF or CR. Each read is bounded (``chunk_size`` lines of
    at most 256 bytes), so a port that sends no line end cannot hold a call
    or fill the memory. :meth:`flush` and :meth:`close` hand out the complete
    lines still buffered; after a disconnect, :meth:`read_chunk` returns the
    lines read before it, then raises the port's error. Needs pyserial
    (``pip install sksew[serial]``) when ``port`` is a name.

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
        self._buffer = bytearray()
        self._n_lines = 0  # complete lines in the buffer
        self._cr = False  # the last byte read was a CR (its LF may follow)
        self._error = None  # the port's error, raised once the lines are out

    @property
    def attrs(self):
        """Stream metadata and running counters (lines, skipped, lost), a dict."""
        return self._parser.attrs()

    def _append(self, data):
        """Add bytes read, every line end made LF (a CRLF may be split)."""
        if self._cr:
            data = b"\r" + data
        self._cr = data.endswith(b"\r")
        if self._cr:
            data = data[:-1]
        data = _line_ends(data)
        self._buffer += data
        self._n_lines += data.count(b"\n")

    def _drop_long_tail(self):
        """Skip a line without an end that is longer than any line of the hub."""
        tail = len(self._buffer) - (self._buffer.rfind(b"\n") + 1)
        if tail <= _MAX_LINE:
            return
        del self._buffer[len(self._buffer) - tail :]
        self._parser.n_skipped += 1
        self._parser.lines_done += 1
        warnings.warn(
            f"{self._parser.name}: skipped {tail} bytes without a line end (line "
            f"{self._parser.lines_done}); a line of the hub's stream has at most "
            f"{_MAX_LINE}. Is the port sending this stream, at this baud rate?",
            UserWarning,
            stacklevel=3,
        )

    def _parse_lines(self, n_lines):
        """Parse and remove the first `n_lines` complete lines of the buffer."""
        cut, pos = 0, 0
        for _ in range(n_lines):
            pos = self._buffer.index(b"\n", pos) + 1
        cut = pos
        block = bytes(self._buffer[:cut])
        del self._buffer[:cut]
        self._n_lines -= n_lines
        if b"\x00" in block or not _is_ascii(block):
            block = _clean_binary(block)
        return self._parser.parse(block, stacklevel=4)

    def read_chunk(self):
        """Read up to ``chunk_size`` complete lines and parse them.

        Each call reads at most ``chunk_size`` lines' worth of bytes (256 per
        line), so it returns on a stream that sends no line end; such bytes
        are skipped with a warning once they exceed the longest line of the
        hub. When the port fails (a disconnect), the complete lines already
        read are returned first and the port's error is raised by the next
        call.

        Returns
        -------
        chunk : pandas.DataFrame or None
            Force frame of the lines read (possibly empty if all were
            skipped), or ``None`` if the port delivered no complete line
            within its timeout.

        Raises
        ------
        OSError
            The port's error (``serial.SerialException`` is an ``OSError``),
            once the lines read before it have been returned.
        """
        if self._error is not None and not self._n_lines:
            error, self._error = self._error, None
            raise error
        budget = self.chunk_size * _MAX_LINE
        while self._error is None and self._n_lines < self.chunk_size and budget > 0:
            waiting = getattr(self._port, "in_waiting", 0) or 1
            try:
                data = self._port.read(max(1, min(waiting, budget)))
            except OSError as exc:  # a disconnect: hand out what was read first
                self._error = exc
                break
            if not data:
                if self._cr:  # a CR that no LF followed within the timeout
                    self._cr = False
                    self._buffer += b"\n"
                    self._n_lines += 1
                break
            budget -= len(data)
            self._append(bytes(data))
        self._drop_long_tail()
        if not self._n_lines:
            if budget <= 0 or self._error is not None:
                return self._parser.parse(b"", stacklevel=3)  # no line yet
            return None
        return self._parse_lines(min(self.chunk_size, self._n_lines))

    def flush(self):
        """Parse every complete line still buffered; skip a partial last line.

        Returns
        -------
        chunk : pandas.DataFrame or None
            Force frame of the buffered lines, or ``None`` if there were none.
        """
        if self._cr:
            self._cr = False
            self._buffer += b"\n"
            self._n_lines += 1
        chunk = self._parse_lines(self._n_lines) if self._n_lines else None
        if self._buffer:
            n = len(self._buffer)
            self._buffer.clear()
            self._parser.n_skipped += 1
            warnings.warn(
                f"{self._parser.name}: the stream stopped inside a line; skipped "
                f"its {n} byte(s).",
                UserWarning,
                stacklevel=2,
            )
        return chunk

    def __iter__(self):
        """Yield chunks until the port delivers nothing within its timeout."""
        while True:
            chunk = self.read_chunk()
            if chunk is None:
                break
            yield chunk
        last = self.flush()
        if last is not None:
            yield last

    def close(self):
        """Close the port if this reader opened it; return the buffered lines.

        Returns
        -------
        chunk : pandas.DataFrame or None
            What :meth:`flush` returns: the complete lines still buffered.
        """
        chunk = self.flush()
        if self._owned:
            self._port.close()
        return chunk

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
