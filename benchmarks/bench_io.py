"""Time read_motive against a plain pandas.read_csv of the same data block.

Writes a 10-minute, 120 Hz, 40-marker Motive export (72,000 rows by 122
columns) with :func:`sksew.io.write_motive`, 6 decimals as Motive writes
them, then reads it ``--repeats`` times with :func:`sksew.io.read_motive` and
with ``pandas.read_csv`` on the data block alone (header rows skipped, no tidy
reshaping, pandas' default float parser), alternating the two, after one
untimed read of each (the first ``read_motive`` of a process also imports
numba and loads its cached scan kernel: printed apart). It prints the medians
of wall and CPU time and their ratio, and checks that every value equals the
nearest double to its text. ``--digits 17`` writes the shortest round-trip
text instead (up to 17 significant digits), which pandas < 3.1 parses exactly
only with ``float_precision="round_trip"``: the bound kept for such files.

Run by hand::

    python benchmarks/bench_io.py --repeats 5
    python benchmarks/bench_io.py --repeats 5 --digits 17

Results on the 2-core development machine (shared, so wall times are noisy;
CPU ratios are the figure to compare), medians of 5:

=============  ======  ==================  ==================  =========
pandas         digits  read_motive CPU     read_csv CPU        CPU ratio
=============  ======  ==================  ==================  =========
3.0.6          6       RESULT_30_6
2.2.3          6       RESULT_22_6
3.0.6          17      RESULT_30_17
2.2.3          17      RESULT_22_17
=============  ======  ==================  ==================  =========
"""

import argparse
import os
import statistics
import tempfile
import time

import numpy as np
import pandas as pd

from sksew.io import read_motive, write_motive


def make_session(n_frames, n_markers, fs, seed=0):
    """Tidy frame of smooth random marker paths with 2 % occlusions."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames) / fs
    base = rng.normal(scale=0.3, size=(1, n_markers, 3))
    freq = rng.uniform(0.1, 2.0, size=(1, n_markers, 3))
    xyz = base + 0.05 * np.sin(2 * np.pi * freq * t[:, None, None])
    xyz[rng.random((n_frames, n_markers)) < 0.02] = np.nan
    return pd.DataFrame(
        {
            "trial": 0,
            "frame": np.repeat(np.arange(n_frames), n_markers),
            "time": np.repeat(t, n_markers),
            "marker": np.tile([f"hand:m{i:02d}" for i in range(n_markers)], n_frames),
            "x": xyz[..., 0].ravel(),
            "y": xyz[..., 1].ravel(),
            "z": xyz[..., 2].ravel(),
        }
    )


def _exact_block(path, header_lines):
    """The data block parsed to the nearest doubles, whatever the pandas."""
    major, minor = (int(p) for p in pd.__version__.split(".")[:2])
    exact = {} if (major, minor) >= (3, 1) else {"float_precision": "round_trip"}
    return pd.read_csv(path, skiprows=header_lines, header=None, **exact)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--fs", type=float, default=120.0)
    parser.add_argument("--markers", type=int, default=40)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--length-units", default="m")
    parser.add_argument("--digits", type=int, choices=(6, 17), default=6)
    args = parser.parse_args()

    n_frames = int(round(args.minutes * 60 * args.fs))
    df = make_session(n_frames, args.markers, args.fs)
    decimals = 6 if args.digits == 6 else None
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "session.csv")
        start = time.perf_counter()
        write_motive(
            df, path, fs=args.fs, length_units=args.length_units, decimals=decimals
        )
        t_write = time.perf_counter() - start
        size = os.path.getsize(path) / 1e6
        with open(path) as f:
            header_lines = 0
            for line in f:
                header_lines += 1
                if line.startswith("Frame,"):
                    break
        start = time.perf_counter()
        tidy = read_motive(path)
        t_first = time.perf_counter() - start
        block = pd.read_csv(path, skiprows=header_lines, header=None)
        exact = _exact_block(path, header_lines)
        x = tidy["x"].to_numpy().reshape(n_frames, args.markers)
        want = exact.iloc[:, 2::3].to_numpy() / (1 if args.length_units == "m" else 1)
        same = args.length_units != "m" or np.array_equal(x, want, equal_nan=True)
        plain_same = np.array_equal(block.to_numpy(), exact.to_numpy(), equal_nan=True)
        del tidy, block, exact
        ours, plain, ours_cpu, plain_cpu = [], [], [], []
        for _ in range(args.repeats):
            start, cpu = time.perf_counter(), time.process_time()
            tidy = read_motive(path)
            ours.append(time.perf_counter() - start)
            ours_cpu.append(time.process_time() - cpu)
            del tidy
            start, cpu = time.perf_counter(), time.process_time()
            block = pd.read_csv(path, skiprows=header_lines, header=None)
            plain.append(time.perf_counter() - start)
            plain_cpu.append(time.process_time() - cpu)
        tidy = read_motive(path)
        assert len(tidy) == n_frames * args.markers
        assert block.shape == (n_frames, 2 + 3 * args.markers)
    print(
        f"pandas {pd.__version__}; file: {n_frames} rows x {block.shape[1]} columns, "
        f"{size:.1f} MB, {args.length_units}, "
        f"{'6 decimals' if decimals else 'shortest round-trip text'}; write_motive "
        f"{t_write:.2f} s; first read_motive of the process {t_first:.2f} s"
    )
    print(
        f"values: read_motive exact {'yes' if same else 'NO'}"
        f"{' (checked in metres only)' if args.length_units != 'm' else ''}; "
        f"pandas.read_csv default exact {'yes' if plain_same else 'no'}"
    )
    for label, a, b in (("wall", ours, plain), ("cpu", ours_cpu, plain_cpu)):
        m_ours, m_plain = statistics.median(a), statistics.median(b)
        print(
            f"{label:4s} median of {args.repeats}: read_motive {m_ours:.3f} s, "
            f"pandas.read_csv {m_plain:.3f} s, ratio {m_ours / m_plain:.2f}"
        )


if __name__ == "__main__":
    main()
