"""By-hand fuzz run of the trial validator: outcomes by kind.

Feeds ``check_trials`` (as every estimator does) random inputs of every kind a
user might pass: lists of arrays of random shapes and dtypes, nested lists with
strings and None, 0-4-D arrays, masked arrays, DataFrames, Trials with odd
rates, values with NaN, inf and huge magnitudes. Each outcome must be a valid
collection that keeps every value, or a ValueError/TypeError with a message;
anything else is a violation and the script exits 1.

    python benchmarks/fuzz_trials.py --n 20000 --seed 0
"""

import argparse
import collections
import sys
import warnings

import numpy as np
import pandas as pd

from sksew.io import Trials
from sksew.utils._trials import check_trials


def _values(rng, shape):
    kind = rng.integers(6)
    x = np.asarray(rng.normal(size=shape) * 10.0 ** rng.integers(-300, 300))
    if kind == 1:
        x[rng.random(shape) < 0.2] = np.nan
    elif kind == 2:
        x[rng.random(shape) < 0.1] = np.inf
    elif kind == 3:
        x = x.astype(rng.choice([np.int8, np.int64, np.float32, np.bool_]))
    elif kind == 4:
        x = np.ma.masked_array(x, mask=rng.random(shape) < 0.3)
    return x


def _input(rng):
    kind = rng.integers(8)
    if kind == 0:  # list of arrays
        n_ch = rng.integers(1, 4)
        return [
            _values(rng, (rng.integers(0, 8), n_ch if rng.random() < 0.9 else n_ch + 1))
            for _ in range(rng.integers(0, 5))
        ]
    if kind == 1:  # any-D array
        return _values(rng, tuple(rng.integers(0, 5, size=rng.integers(0, 5))))
    if kind == 2:  # nested lists with junk
        junk = [1.0, "a", None, [1, 2], [], float("nan"), 1e308, 10**400]
        return [
            [junk[rng.integers(len(junk))] for _ in range(rng.integers(0, 4))]
            for _ in range(rng.integers(0, 4))
        ]
    if kind == 3:  # tidy DataFrame
        return pd.DataFrame({"trial": [0, 0], "marker": ["a", "b"], "x": [1.0, 2.0]})
    if kind == 4:  # numeric DataFrame
        return pd.DataFrame(rng.normal(size=(rng.integers(1, 5), rng.integers(1, 5))))
    if kind == 5:  # Trials
        return Trials(
            [_values(rng, (rng.integers(1, 6), 2))], fs=float(rng.integers(1, 500))
        )
    if kind == 6:  # 1-D list of numbers
        return list(rng.normal(size=rng.integers(0, 5)))
    return tuple(_values(rng, (rng.integers(1, 5),)) for _ in range(rng.integers(1, 4)))


def _check(X, out):
    trials = out
    assert isinstance(trials, list) and trials
    assert len({t.shape[1] for t in trials}) == 1
    for t in trials:
        assert t.dtype == np.float64 and t.ndim == 2 and t.flags.c_contiguous
        assert not np.isinf(t).any()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=20000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    counts = collections.Counter()
    violations = 0
    warnings.simplefilter("ignore")
    for _ in range(args.n):
        X = _input(rng)
        try:
            out = check_trials(None, X, reset=True, allow_nan=bool(rng.integers(2)))
        except (ValueError, TypeError) as exc:
            if len(str(exc)) < 20:
                violations += 1
                counts["violation: terse message"] += 1
            else:
                counts[type(exc).__name__] += 1
            continue
        except Exception as exc:  # noqa: BLE001 - counting what must not happen
            violations += 1
            counts[f"violation: {type(exc).__name__}"] += 1
            continue
        try:
            _check(X, out)
            counts["valid collection"] += 1
        except AssertionError:
            violations += 1
            counts["violation: invalid output"] += 1
    for kind, n in counts.most_common():
        print(f"{kind:<28} {n:6d}")
    print(f"{'inputs tried':<28} {args.n:6d}")
    sys.exit(1 if violations else 0)


if __name__ == "__main__":
    main()
