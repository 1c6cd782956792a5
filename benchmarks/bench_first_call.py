"""Time of the first call after ``pip install``: imports and first fits.

Every case runs in a fresh Python process, with numba's cache in a new
temporary directory (``NUMBA_CACHE_DIR``), so nothing compiled by an earlier
run or by the test suite is reused:

* ``import sksew`` and each subpackage (``sksew.io``, ``.preprocessing``,
  ``.segmentation``, ``.neighbors``, ``.metrics``, ``.datasets``,
  ``.plotting``), and the import of each subpackage's public names
  (``from sksew.neighbors import *``), warm: one untimed process first fills
  the numba cache and the OS file cache;
* the first GP-HSMM fit: ``GPHSMMSegmenter(n_classes=3, min_length=5,
  max_length=20)`` (every other setting at its default) on two 2-D trials of
  300 frames;
* the first DTW fit + predict: ``DTWNearestTemplate()`` fitted on 10 trials
  of 20 to 40 frames (2 channels) and predicting them (1-NN), then the same
  with ``n_neighbors=3`` (the full matrix), as ``bench_dtw.py``'s first-call
  line; the two calls are also shown apart. Both are small searches (at most
  ``sksew.metrics._dtw._SMALL_CELLS`` cells), computed pair by pair by one
  small kernel;
* ``dtwmedium``, the same calls on 40 trials of 50 to 100 frames, above that
  size: the pruned 1-NN kernel, then the lane kernel of the full matrix
  (each compiled on its first use).

Each fit case runs cold (empty cache: numba compiles every kernel the call
needs) and then warm (a second process that loads the kernels the cold run
cached). The time reported is the wall time of the call itself
(``time.perf_counter`` around it), with the process's CPU time beside it
(``time.process_time``: on a loaded machine it stays near the quiet wall
time while the wall time grows); the import of the estimator's module and
the making of the data are timed apart and shown in their own column. Each
figure is the median over ``--repeats`` rounds (each with a new cache
directory); the machine's load (``os.getloadavg``) is printed with them.

Usage::

    python benchmarks/bench_first_call.py               # all cases, 3 rounds
    python benchmarks/bench_first_call.py --repeats 5 --cases gphsmm dtw
    python benchmarks/bench_first_call.py --cases imports --importtime 15
    python benchmarks/bench_first_call.py --cases dtw dtwmedium --signatures

``--importtime N`` also prints, for each subpackage, the ``N`` modules with the
largest own import time (``python -X importtime``, warm) and the same summed by
top-level package, which is where a slow import is found. ``--signatures``
prints, after the cold GP-HSMM fit and DTW fit + predict, how many
specialisations each numba kernel holds (each one is a compilation on a cold
cache; more than one per kernel means a call site passes other types).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from collections import Counter

SUBPACKAGES = (
    "sksew",
    "sksew.io",
    "sksew.preprocessing",
    "sksew.segmentation",
    "sksew.neighbors",
    "sksew.metrics",
    "sksew.datasets",
    "sksew.plotting",
)

# Each snippet prints one JSON object: {"import": s, "call": s, ...}.
_IMPORT = """
import json, time
t0, c0 = time.perf_counter(), time.process_time()
import {mod}
t1 = time.perf_counter()
from {mod} import *
t2, c2 = time.perf_counter(), time.process_time()
print(json.dumps({{"import": t1 - t0, "names": t2 - t0, "names cpu": c2 - c0}}))
"""

_SIGNATURES = """
import importlib
from numba.core.registry import CPUDispatcher
sigs = {}
for name in ("sksew.segmentation._gphsmm_kernels", "sksew.metrics._dtw_kernels",
             "sksew.segmentation._regime_kernels"):
    mod = importlib.import_module(name)
    for attr, obj in vars(mod).items():
        if isinstance(obj, CPUDispatcher) and obj.signatures:
            sigs[name.rsplit(".", 1)[1] + "." + attr] = [str(s) for s in obj.signatures]
out["signatures"] = sigs
"""

_GPHSMM = """
import json, time, warnings
t0 = time.perf_counter()
import numpy as np
from sksew.segmentation import GPHSMMSegmenter
rng = np.random.default_rng(0)
t = np.arange(300) / 30.0
X = [np.column_stack([np.sin(2.0 * t + p), np.cos(3.0 * t + p)])
     + 0.05 * rng.normal(size=(300, 2)) for p in (0.0, 1.0)]
t1, c1 = time.perf_counter(), time.process_time()
warnings.simplefilter("ignore")
GPHSMMSegmenter(n_classes=3, min_length=5, max_length=20, random_state=0).fit(X)
t2, c2 = time.perf_counter(), time.process_time()
out = {{"import": t1 - t0, "call": t2 - t1, "call cpu": c2 - c1}}
{signatures}
print(json.dumps(out))
"""

_DTW = """
import json, time
t0 = time.perf_counter()
import numpy as np
from sksew.neighbors import DTWNearestTemplate
rng = np.random.default_rng(0)
X = [rng.normal(size=(int(n), 2)) for n in rng.integers(@LOW@, @HIGH@, @COUNT@)]
y = [0, 1] * (@COUNT@ // 2)
t1, c1 = time.perf_counter(), time.process_time()
DTWNearestTemplate().fit(X, y).predict(X)
tm, cm = time.perf_counter(), time.process_time()
DTWNearestTemplate(n_neighbors=3).fit(X, y).predict(X)
t2, c2 = time.perf_counter(), time.process_time()
out = {{"import": t1 - t0, "call": t2 - t1, "call cpu": c2 - c1,
        "1-NN": tm - t1, "1-NN cpu": cm - c1, "k-NN": t2 - tm, "k-NN cpu": c2 - cm}}
{signatures}
print(json.dumps(out))
"""


def _dtw_case(low, high, count):
    """The DTW snippet on ``count`` trials of ``low`` to ``high`` frames."""
    code = _DTW
    for key, value in (("@LOW@", low), ("@HIGH@", high), ("@COUNT@", count)):
        code = code.replace(key, str(value))
    return code


def run(code, cache_dir, *args):
    """Run ``code`` in a fresh interpreter with numba's cache in ``cache_dir``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    env.pop("NUMBA_DISABLE_JIT", None)
    out = subprocess.run(
        [sys.executable, *args, "-c", code],
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    if out.returncode:
        raise RuntimeError(f"case failed:\n{code}\n{out.stderr}")
    return out


def time_imports(repeats):
    """Median warm import times per subpackage: {mod: (import, names)}."""
    results = {}
    with tempfile.TemporaryDirectory() as cache:
        for mod in SUBPACKAGES:
            code = _IMPORT.format(mod=mod)
            run(code, cache)  # fills numba's cache and the file cache
            runs = [json.loads(run(code, cache).stdout) for _ in range(repeats)]
            results[mod] = tuple(
                statistics.median(r[key] for r in runs)
                for key in ("import", "names", "names cpu")
            )
    return results


def import_offenders(mod, top):
    """The ``top`` largest own import times (ms) of ``import mod``, and by package."""
    with tempfile.TemporaryDirectory() as cache:
        code = f"from {mod} import *"
        run(code, cache)
        err = run(code, cache, "-X", "importtime").stderr
    own, by_package = [], Counter()
    for line in err.splitlines():
        if not line.startswith("import time:") or "self [us]" in line:
            continue
        self_us, _, name = line[len("import time:") :].split("|")
        name = name.strip()
        own.append((int(self_us) / 1000, name))
        parts = name.split(".")
        by_package[".".join(parts[:2]) if parts[0] == "sksew" else parts[0]] += (
            int(self_us) / 1000
        )
    own.sort(reverse=True)
    return own[:top], by_package.most_common(top)


def time_fit(template, repeats, signatures):
    """Median cold and warm times of a fit case; cold run's kernel signatures."""
    cold, warm, sigs = [], [], None
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as cache:
            code = template.format(signatures=_SIGNATURES if signatures else "")
            res = json.loads(run(code, cache).stdout)
            sigs = res.pop("signatures", None)  # all compiled, callees too
            cold.append(res)
            warm.append(json.loads(run(template.format(signatures=""), cache).stdout))
    med = {
        f"{state} {key}": statistics.median(r[key] for r in runs)
        for state, runs in (("cold", cold), ("warm", warm))
        for key in runs[0]
    }
    return med, sigs


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--cases",
        nargs="+",
        choices=("imports", "gphsmm", "dtw", "dtwmedium"),
        default=["imports", "gphsmm", "dtw"],
    )
    parser.add_argument(
        "--importtime",
        type=int,
        default=0,
        metavar="N",
        help="print the N slowest modules of each subpackage's import",
    )
    parser.add_argument(
        "--signatures",
        action="store_true",
        help="print the numba specialisations each fit case compiles",
    )
    args = parser.parse_args(argv)
    print(f"python {sys.version.split()[0]}, load average {os.getloadavg()}")

    if "imports" in args.cases:
        print(f"\nwarm imports, median of {args.repeats} (s)")
        print(
            f"{'module':<22} {'import mod':>10} {'from mod import *':>18} {'(cpu)':>7}"
        )
        for mod, (imp, names, cpu) in time_imports(args.repeats).items():
            print(f"{mod:<22} {imp:>10.3f} {names:>18.3f} {cpu:>7.3f}")
        if args.importtime:
            for mod in SUBPACKAGES:
                own, by_package = import_offenders(mod, args.importtime)
                print(f"\nfrom {mod} import *: own import time (ms)")
                for ms, name in own:
                    print(f"  {ms:8.1f}  {name}")
                packages = ", ".join(f"{p} {ms:.0f}" for p, ms in by_package)
                print(f"  by package: {packages}")

    cases = {
        "gphsmm": ("first GP-HSMM fit", _GPHSMM),
        "dtw": ("first DTW fit+predict", _dtw_case(20, 40, 10)),
        "dtwmedium": ("  medium (40 x 50-100)", _dtw_case(50, 100, 40)),
    }
    rows = []
    for key in ("gphsmm", "dtw", "dtwmedium"):
        if key in args.cases:
            label, template = cases[key]
            med, sigs = time_fit(template, args.repeats, args.signatures)
            rows.append((label, med))
            if sigs is not None:
                print(f"\n{label}: numba specialisations after the cold call")
                for name, s in sorted(sigs.items()):
                    print(f"  {len(s)}  {name}")
                    if len(s) > 1:
                        for one in s:
                            print(f"       {one}")
    if rows:
        print(f"\nfirst calls in fresh processes, median of {args.repeats} (s)")
        print(
            f"{'case':<24} {'cold call':>9} {'(cpu)':>7} {'warm call':>9} "
            f"{'(cpu)':>7} {'import+data':>12}"
        )
        for label, med in rows:
            print(
                f"{label:<24} {med['cold call']:>9.3f} {med['cold call cpu']:>7.3f} "
                f"{med['warm call']:>9.3f} {med['warm call cpu']:>7.3f} "
                f"{med['warm import']:>12.3f}"
            )
            for part in ("1-NN", "k-NN"):  # the DTW case's two calls
                if f"cold {part}" in med:
                    print(
                        f"  of which {part:<15} {med[f'cold {part}']:>9.3f} "
                        f"{med[f'cold {part} cpu']:>7.3f} {med[f'warm {part}']:>9.3f} "
                        f"{med[f'warm {part} cpu']:>7.3f}"
                    )
    print(f"load average at the end {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
