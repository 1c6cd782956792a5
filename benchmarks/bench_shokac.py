"""Time the ShokacChip readers against plain pandas/NumPy baselines.

Run by hand: ``python benchmarks/bench_shokac.py [--minutes 10] [--repeat 7]``.

* ``read_shokac`` on a log of 2 sensors at 1 kHz (``minutes * 60 * 2000``
  lines), against ``pandas.read_csv`` of the same file's data block (the
  ``#`` lines skipped, dtypes given), alternating the two after one untimed
  read of each; medians of CPU time (the machine is shared, so wall time is
  noisy) and of wall time, and a check that every value is the nearest
  double to its text.
* ``read_shokac_serial`` on the hub's hex stream of the same samples,
  against a baseline that only splits the lines and converts them with
  ``int(s, 16)`` in Python (what a per-line parser would do at best).
"""

import argparse
import csv
import io
import statistics
import time

import numpy as np
import pandas as pd

from sksew.io import read_shokac, read_shokac_serial, write_shokac


def _median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _alternate(fns, repeat):
    """Median (wall, CPU) seconds of each function, run in turn."""
    for fn in fns:
        fn()
    wall, cpu = [[] for _ in fns], [[] for _ in fns]
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            t0, c0 = time.perf_counter(), time.process_time()
            fn()
            wall[k].append(time.perf_counter() - t0)
            cpu[k].append(time.process_time() - c0)
    return [(statistics.median(w), statistics.median(c)) for w, c in zip(wall, cpu)]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()

    fs, sensors = 1000.0, ("thumb", "index")
    n = int(args.minutes * 60 * fs)
    rng = np.random.default_rng(0)
    k = np.repeat(np.arange(n), len(sensors))
    values = rng.integers(0, 1024, size=(len(k), 4))
    df = pd.DataFrame(
        {
            "time": k / fs,
            "sensor": np.tile(sensors, n),
            "fx": values[:, 0].astype(float),
            "fy": values[:, 1].astype(float),
            "fz": values[:, 2].astype(float),
            "seq": k,
            "temp": values[:, 3].astype(float),
        }
    )
    buf = io.StringIO()
    write_shokac(df, buf, fs=fs)
    log = buf.getvalue().encode()
    n_meta = sum(1 for line in log[:2000].split(b"\n") if line.startswith(b"#"))

    def plain():
        return pd.read_csv(
            io.BytesIO(log),
            skiprows=n_meta,
            dtype={"sensor": str, "seq": "int64"},
            quoting=csv.QUOTE_NONE,
        )

    got = read_shokac(io.BytesIO(log))
    exact = np.array_equal(got[["fx", "fy", "fz"]].to_numpy(), values[:, :3]) and (
        np.array_equal(got["time"].to_numpy(), df["time"].to_numpy())
    )
    (w_reader, t_reader), (w_plain, t_plain) = _alternate(
        [lambda: read_shokac(io.BytesIO(log)), plain], args.repeat
    )
    print(
        f"pandas {pd.__version__}; CSV log, {len(k)} lines ({len(log) / 1e6:.1f} "
        f"MB), values exact {'yes' if exact else 'NO'}: CPU read_shokac "
        f"{t_reader:.3f} s, pandas.read_csv {t_plain:.3f} s, ratio "
        f"{t_reader / t_plain:.2f}; wall {w_reader:.3f} s, {w_plain:.3f} s, ratio "
        f"{w_reader / w_plain:.2f} (medians of {args.repeat})"
    )

    ids = np.tile([1, 2], n)
    stream = "".join(
        f"{i:02X}{c % 65536:04X}{a:04X}{b:04X}{z:04X}{t:04X}\r\n"
        for i, c, (a, b, z, t) in zip(ids, k, values, strict=True)
    ).encode()

    def per_line():
        rows = []
        for line in stream.splitlines():
            rows.append(
                [int(line[j : j + w], 16) for j, w in ((0, 2), (2, 4), (6, 4), (10, 4))]
                + [int(line[14:18], 16), int(line[18:22], 16)]
            )
        return np.asarray(rows)

    t_serial = _median_time(
        lambda: read_shokac_serial(io.BytesIO(stream), fs=fs), args.repeat
    )
    t_loop = _median_time(per_line, max(1, args.repeat // 2))
    print(
        f"hub stream, {len(k)} lines ({len(stream) / 1e6:.1f} MB): "
        f"read_shokac_serial {t_serial:.3f} s, per-line Python int(.., 16) "
        f"{t_loop:.3f} s, ratio {t_serial / t_loop:.2f}"
    )


if __name__ == "__main__":
    main()
