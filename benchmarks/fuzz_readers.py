"""Mutate valid files by the thousand and count what every sksew reader answers.

Seeds: a Motive export and a ShokacChip log written by sksew, the real Motive
exports of ``tests/data/motive`` (and ``../shared/data/motive`` when present),
a hub stream capture, and a 20-marker C3D file. Mutations: a cut at a random
byte, a repeated or dropped line, a corrupted byte, a dropped cell, a cell
replaced by ``inf``, ``-Infinity``, ``1e400``, a 400-digit number, ``nan`` or
nothing, CR-only line ends, a corrupted hex digit (hub stream) and 1 to 3
corrupted bytes of the parameter section (C3D). Every outcome must be a
``FormatError``, a clear ``ValueError``, or a frame that loses nothing: all
complete rows of a file (a row the file ends inside may be left out, with a
warning), every sample of a log, every hub line counted as read or skipped,
every C3D frame. Anything else (another exception, a silent loss, a crash of
the interpreter) is a violation; the script exits 1 if it saw one.

Run by hand::

    python benchmarks/fuzz_readers.py --n 2000 --seed 0

and compare the counts with the table in ``docs/bad_input.rst``.
"""

import argparse
import collections
import io
import random
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from sksew.exceptions import FormatError
from sksew.io import (
    read_c3d,
    read_motive,
    read_shokac,
    read_shokac_serial,
    write_c3d,
    write_motive,
    write_shokac,
)

ROOT = Path(__file__).resolve().parents[1]
SPECIAL = [b"inf", b"-Infinity", b"1e400", b"9" * 400, b"nan", b""]


# --- seeds ------------------------------------------------------------------------


def _motive_seeds():
    rng = np.random.default_rng(0)
    n, markers = 40, ["hand:tip", "hand:wrist", "needle"]
    df = pd.DataFrame(
        {
            "frame": np.repeat(np.arange(n), len(markers)),
            "time": np.repeat(np.arange(n) / 120, len(markers)),
            "marker": np.tile(markers, n),
            "x": rng.normal(size=n * len(markers)),
            "y": rng.normal(size=n * len(markers)),
            "z": rng.normal(size=n * len(markers)),
        }
    )
    df.loc[rng.random(len(df)) < 0.1, ["x", "y", "z"]] = np.nan
    buf = io.StringIO()
    write_motive(df, buf, fs=120.0, length_units="mm", decimals=6)
    seeds = {"written": (buf.getvalue().encode(), None)}
    for folder in (ROOT / "tests" / "data" / "motive", ROOT.parent / "shared" / "data"):
        for path in sorted(folder.rglob("*.csv")) if folder.exists() else []:
            if path.stat().st_size < 400_000 and path.name not in seeds:
                units = "cm" if path.name.startswith("rbm") else None
                seeds[path.name] = (path.read_bytes(), units)
    return seeds


def _shokac_seed():
    rng = np.random.default_rng(1)
    n = 30
    k = np.repeat(np.arange(n), 2)
    values = rng.integers(0, 1024, size=(2 * n, 4)).astype(float)
    values[rng.random(values.shape) < 0.1] = np.nan
    df = pd.DataFrame(
        {
            "time": k / 100.0,
            "sensor": np.tile(["thumb", "index"], n),
            "fx": values[:, 0],
            "fy": values[:, 1],
            "fz": values[:, 2],
            "seq": k + 7,
            "temp": values[:, 3],
        }
    )
    buf = io.StringIO()
    write_shokac(df, buf, fs=100.0, device="ShokacChip")
    return buf.getvalue().encode()


def _serial_seed():
    rng = np.random.default_rng(2)
    lines = []
    for k in range(40):
        for s in (1, 2):
            v = rng.integers(0, 0x400, size=4)
            lines.append(
                f"{s:02X}{(0xFFE0 + k) % 0x10000:04X}" + "".join(f"{x:04X}" for x in v)
            )
    return ("\r\n".join(lines) + "\r\n").encode()


def _c3d_seed(tmp):
    n, m = 6, 20
    df = pd.DataFrame(
        {
            "frame": np.repeat(np.arange(n), m),
            "marker": np.tile([f"m{i:02d}" for i in range(m)], n),
            "x": np.repeat(np.arange(n, dtype=float), m) / 1000,
            "y": 0.0,
            "z": 0.0,
        }
    )
    path = Path(tmp) / "seed.c3d"
    write_c3d(df, path, fs=100.0)
    return path.read_bytes()


# --- mutations --------------------------------------------------------------------


def _mutate_text(data, rnd):
    lines = data.split(b"\n")
    kind = rnd.choice(
        ["cut", "repeat_line", "drop_line", "byte", "drop_cell", "special", "cr_only"]
    )
    if kind == "cut":
        return kind, data[: rnd.randrange(len(data) + 1)]
    if kind in ("repeat_line", "drop_line"):
        i = rnd.randrange(len(lines))
        lines[i:i] = [lines[i]] if kind == "repeat_line" else []
        if kind == "drop_line":
            del lines[i]
        return kind, b"\n".join(lines)
    if kind == "byte":
        d = bytearray(data)
        d[rnd.randrange(len(d))] = rnd.randrange(256)
        return kind, bytes(d)
    if kind == "cr_only":
        return kind, data.replace(b"\r\n", b"\r").replace(b"\n", b"\r")
    i = rnd.randrange(len(lines))
    cells = lines[i].split(b",")
    j = rnd.randrange(len(cells))
    if kind == "drop_cell":
        del cells[j]
    else:
        cells[j] = rnd.choice(SPECIAL) + (b"\r" if cells[j].endswith(b"\r") else b"")
    lines[i] = b",".join(cells)
    return kind, b"\n".join(lines)


def _mutate_serial(data, rnd):
    if rnd.random() < 0.4:
        d = bytearray(data)
        line_starts = [0] + [i + 1 for i, b in enumerate(data[:-1]) if b == 10]
        pos = rnd.choice(line_starts) + rnd.randrange(2, 6)  # a counter digit
        d[pos] = ord(rnd.choice("0123456789ABCDEF"))
        return "counter_digit", bytes(d)
    return _mutate_text(data, rnd)


def _mutate_c3d(data, rnd):
    d = bytearray(data)
    start = (d[0] - 1) * 512
    end = start + d[start + 2] * 512
    for _ in range(rnd.randint(1, 3)):
        d[rnd.randrange(start, end)] = rnd.randrange(256)
    return "parameter_bytes", bytes(d)


# --- what a reader may answer -----------------------------------------------------


def _complete_rows_motive(data):
    lines = data.split(b"\n")
    start = next(
        (i for i, line in enumerate(lines) if line.startswith(b"Frame,")), None
    )
    if start is None:
        return None, False
    rows = lines[start + 1 :]
    while rows and not rows[-1].strip(b", \t\r"):
        rows.pop()
    cut = not data.rstrip(b" \t").endswith((b"\n", b"\r")) and bool(rows)
    return len(rows), cut


def _judge_motive(data, units):
    df = read_motive(io.BytesIO(data), length_units=units)
    n_rows, cut = _complete_rows_motive(data)
    n = df.attrs["n_frames"]
    n_assets = df["marker"].nunique()
    whole = len(df) == n * n_assets and df["frame"].is_monotonic_increasing
    if whole and (n == n_rows or (cut and n == n_rows - 1)):
        return "frame, cut row left out" if n != n_rows else "frame, nothing lost"
    return "VIOLATION: frame loses rows"


def _judge_shokac(data):
    df = read_shokac(io.BytesIO(data))
    header = data.find(b"time_s,sensor")
    complete = data.count(b"\n", header) - 1
    if len(df) == complete:
        return (
            "frame, nothing lost"
            if data.endswith(b"\n")
            else "frame, cut line left out"
        )
    return "VIOLATION: frame loses samples"


def _judge_serial(data):
    df = read_shokac_serial(io.BytesIO(data), fs=100.0, on_error="warn")
    text = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    n_lines = sum(1 for line in text.split(b"\n") if line.strip(b" ,\t"))
    if len(df) + df.attrs["n_lines_skipped"] == n_lines:
        skipped = df.attrs["n_lines_skipped"]
        return "frame, lines skipped and counted" if skipped else "frame, nothing lost"
    return "VIOLATION: lines neither read nor counted"


def _judge_c3d(data):
    df = read_c3d(io.BytesIO(data))
    if len(df) == df.attrs["n_frames"] * df["marker"].nunique():
        return "frame, every frame"
    return "VIOLATION: frames lost"


def _outcome(judge, *args):
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            return judge(*args)
    except FormatError as exc:
        if "worker process" in str(exc):
            return "FormatError (ezc3d's worker died)"
        return "FormatError"
    except ValueError as exc:
        return "ValueError" if str(exc) else "VIOLATION: ValueError without message"
    except Exception as exc:  # noqa: BLE001 - counted, that is the point
        return f"VIOLATION: {type(exc).__name__}: {str(exc)[:80]}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2000, help="mutations per reader")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--readers", nargs="*", help="readers to fuzz (default: all four)"
    )
    parser.add_argument("--save", help="folder to save the inputs of violations in")
    args = parser.parse_args()

    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        c3d = _c3d_seed(tmp)
    motive = _motive_seeds()
    shokac = _shokac_seed()
    readers = {
        "read_motive": lambda rnd: (
            lambda name: (_judge_motive, *_pair(motive[name], rnd))
        )(rnd.choice(sorted(motive))),
        "read_shokac": lambda rnd: (_judge_shokac, _mutate_text(shokac, rnd)),
        "read_shokac_serial": lambda rnd: (_judge_serial, _mutate_serial(SERIAL, rnd)),
        "read_c3d": lambda rnd: (_judge_c3d, _mutate_c3d(c3d, rnd)),
    }
    violations = 0
    for reader, draw in readers.items():
        if args.readers and reader not in args.readers:
            continue
        rnd = random.Random(f"{args.seed}:{reader}")
        counts, kinds = collections.Counter(), collections.Counter()
        t0 = time.perf_counter()
        for i in range(args.n):
            judge, (kind, data), *extra = draw(rnd)
            result = _outcome(judge, data, *extra)
            counts[result] += 1
            kinds[kind] += 1
            if result.startswith("VIOLATION"):
                violations += 1
                if args.save:
                    Path(args.save).mkdir(parents=True, exist_ok=True)
                    (Path(args.save) / f"{reader}_{i}.bin").write_bytes(data)
        seconds = time.perf_counter() - t0
        print(f"{reader}: {args.n} mutations in {seconds:.0f} s ({dict(kinds)})")
        for result, count in counts.most_common():
            print(f"    {count:6d}  {result}")
    print(f"violations: {violations}")
    return 1 if violations else 0


def _pair(seed, rnd):
    data, units = seed
    return _mutate_text(data, rnd), units


SERIAL = _serial_seed()

if __name__ == "__main__":
    raise SystemExit(main())
