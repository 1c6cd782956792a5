"""Time read_motive against a plain pandas.read_csv of the same data block.

Writes a 10-minute, 120 Hz, 40-marker Motive export (72,000 rows by 122
columns) with :func:`sksew.io.write_motive`, then reads it ``--repeats`` times
with :func:`sksew.io.read_motive` and with ``pandas.read_csv`` on the data block
alone (header rows skipped, no tidy reshaping), alternating the two, and prints
the medians and their ratio.

Run by hand::

    python benchmarks/bench_io.py --repeats 5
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


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--fs", type=float, default=120.0)
    parser.add_argument("--markers", type=int, default=40)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--length-units", default="mm")
    args = parser.parse_args()

    n_frames = int(round(args.minutes * 60 * args.fs))
    df = make_session(n_frames, args.markers, args.fs)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "session.csv")
        start = time.perf_counter()
        write_motive(df, path, fs=args.fs, length_units=args.length_units, decimals=6)
        t_write = time.perf_counter() - start
        size = os.path.getsize(path) / 1e6
        with open(path) as f:
            header_lines = 0
            for line in f:
                header_lines += 1
                if line.startswith("Frame,"):
                    break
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
        f"file: {n_frames} rows x {block.shape[1]} columns, {size:.1f} MB, "
        f"{args.length_units}, 6 decimals; write_motive {t_write:.2f} s"
    )
    for label, a, b in (("wall", ours, plain), ("cpu", ours_cpu, plain_cpu)):
        m_ours, m_plain = statistics.median(a), statistics.median(b)
        print(
            f"{label:4s} median of {args.repeats}: read_motive {m_ours:.3f} s, "
            f"pandas.read_csv {m_plain:.3f} s, ratio {m_ours / m_plain:.2f}"
        )


if __name__ == "__main__":
    main()
