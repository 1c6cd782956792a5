"""ezc3d in a child process, so that a file that crashes it cannot crash Python.

``read_c3d`` validates the header and the parameter section before ezc3d sees
a file, but a check of every way a parameter section can mislead ezc3d's C++
parser cannot be shown complete: an outside fuzz found one corrupt byte that
ends the interpreter with SIGSEGV, and corrupted heaps show up reads later. So
ezc3d runs in a worker process (started once, reused), and its death is a
:class:`~sksew.exceptions.FormatError` of the file it was reading.

The worker runs this file with :func:`runpy.run_path` (it imports neither
the caller's ``__main__`` nor the ``sksew`` package, only NumPy and ezc3d).
Requests and replies are pickles framed by their length, on the worker's
stdin and on a copy of its stdout (whatever the C++ code prints goes to
stderr). A worker is restarted after a read that failed, and a read during
which the worker died is tried once more in a fresh worker, so that a file
that spoilt the worker's memory without crashing it is not blamed on the next
one.
"""

import atexit
import os
import pickle
import select
import subprocess
import sys
import threading

import numpy as np

__all__ = ["WorkerDied", "load", "load_isolated", "serve"]

_GROUPS = ("POINT", "TRIAL", "SUBJECTS", "MANUFACTURER")


class WorkerDied(RuntimeError):
    """The worker process ended (a crash) or did not answer in time."""


def _plain(value):
    """A parameter value as numpy array or list, free of ezc3d objects."""
    if isinstance(value, np.ndarray):
        return np.array(value)
    if isinstance(value, list | tuple):
        return [str(v) if isinstance(v, str) else v for v in value]
    return value


def load(path):
    """Read `path` with ezc3d in this process; return plain data.

    Parameters
    ----------
    path : str
        A C3D file.

    Returns
    -------
    data : dict
        ``points`` (3, n_points, n_frames) float64, ``residuals``
        (n_points, n_frames) float64, ``frame_rate``, ``first_frame`` and
        ``parameters`` (group -> parameter -> value) of the groups sksew uses.
    """
    import ezc3d

    c3d = ezc3d.c3d(path, extract_forceplat_data=False)
    parameters = {}
    for group in _GROUPS:
        if group in c3d["parameters"]:
            parameters[group] = {
                key: _plain(value["value"])
                for key, value in c3d["parameters"][group].items()
                if key != "__METADATA__"
            }
    return {
        "points": np.asarray(c3d["data"]["points"], dtype=np.float64)[:3].copy(),
        "residuals": np.asarray(
            c3d["data"]["meta_points"]["residuals"], dtype=np.float64
        )[0].copy(),
        "frame_rate": float(c3d["header"]["points"]["frame_rate"]),
        "first_frame": int(c3d["header"]["points"]["first_frame"]),
        "parameters": parameters,
    }


def _write_frame(stream, obj):
    blob = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(len(blob).to_bytes(8, "little"))
    stream.write(blob)
    stream.flush()


def _read_exact(read, n):
    parts, got = [], 0
    while got < n:
        part = read(n - got)
        if not part:
            return None
        parts.append(part)
        got += len(part)
    return b"".join(parts)


def serve():
    """Run the worker loop: read a path, answer ``("ok", data)`` or an error."""
    replies = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # the C++ code's prints must not break the replies
    requests = sys.stdin.buffer
    while True:
        size = _read_exact(requests.read, 8)
        if size is None:
            return
        path = pickle.loads(_read_exact(requests.read, int.from_bytes(size, "little")))
        try:
            reply = ("ok", load(path))
        except Exception as exc:  # sent back and raised by the caller
            reply = ("error", type(exc).__name__, str(exc))
        _write_frame(replies, reply)


class _Worker:
    """One worker process, started on first use and again after a death."""

    def __init__(self):
        self._process = None
        self._lock = threading.Lock()

    def _start(self):
        code = f"import runpy, sys; runpy.run_path(sys.argv[1], run_name={_RUN_NAME!r})"
        self._process = subprocess.Popen(
            [sys.executable, "-c", code, os.path.abspath(__file__)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
        )

    def _stop(self):
        if self._process is not None:
            self._process.kill()
            self._process.wait()
            self._process = None

    def call(self, path, timeout):
        """Send `path`; return the reply. Restart after errors, retry a death."""
        with self._lock:
            try:
                reply = self._call(path, timeout)
            except WorkerDied as exc:
                if "did not finish" in str(exc):
                    raise
                reply = self._call(path, timeout)  # a fresh worker
            if reply[0] != "ok":
                self._stop()
            return reply

    def _call(self, path, timeout):
        if self._process is None or self._process.poll() is not None:
            self._start()
        process = self._process
        try:
            _write_frame(process.stdin, os.fspath(path))
        except (BrokenPipeError, OSError):
            self._stop()
            raise WorkerDied("the worker process could not be reached") from None
        fd = process.stdout.fileno()
        ready, _, _ = select.select([fd], [], [], timeout)
        if not ready:
            self._stop()
            raise WorkerDied(f"ezc3d did not finish within {timeout:.0f} s")
        size = _read_exact(process.stdout.read, 8)
        blob = (
            None
            if size is None
            else _read_exact(process.stdout.read, int.from_bytes(size, "little"))
        )
        if blob is None:
            code = process.wait()
            self._process = None
            raise WorkerDied(f"ezc3d ended the worker process (exit code {code})")
        return pickle.loads(blob)

    def close(self):
        with self._lock:
            if self._process is not None:
                self._process.stdin.close()
                try:
                    self._process.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    self._process.kill()
                self._process = None


_RUN_NAME = "__sksew_c3d_worker__"
_WORKER = _Worker()
atexit.register(_WORKER.close)


def load_isolated(path, timeout):
    """:func:`load` in the worker process.

    Raises
    ------
    WorkerDied
        If the worker crashed or did not answer within `timeout` seconds.
    OSError, RuntimeError, ValueError
        As ezc3d raised them in the worker (as RuntimeError with its message
        for other exception types).
    """
    reply = _WORKER.call(path, timeout)
    if reply[0] == "ok":
        return reply[1]
    _, kind, message = reply
    raise {"OSError": OSError, "ValueError": ValueError}.get(kind, RuntimeError)(
        message
    )


if __name__ == _RUN_NAME:
    serve()
