"""Profile the pruned 1-NN kernels under ``perf``, with numba's functions named.

``perf`` sees numba's compiled code as anonymous addresses. This script
compiles the kernels in a fresh cache (so that their LLVM modules are in
memory), writes ``/tmp/perf-<pid>.map`` naming each compiled function, then
calls ``DTWNearestTemplate.predict`` back to back for a while::

    perf record -F 4000 -D 25000 -o perf.data \\
        python benchmarks/profile_dtw.py ItalyPowerDemand --seconds 35
    perf report -i perf.data --no-children --sort symbol

``-D`` (milliseconds) leaves the imports and the compile out of the samples.
The datasets are those of ``bench_dtw.py`` (aeon's bundled UCR sets), or
``few:T:Q:L``: its synthetic few-templates trials, ``T`` templates and ``Q``
queries of ``L`` frames (``--section few``).
"""

import argparse
import os
import re
import sys
import tempfile
import time


def write_perf_map(dispatchers):
    """``/tmp/perf-<pid>.map`` lines for every function the dispatchers compiled."""
    entries = set()
    for disp in dispatchers:
        for cres in disp.overloads.values():
            library = cres.library
            module = getattr(library, "_final_module", None)
            if module is None:  # loaded from numba's cache: no module to read
                continue
            for fn in module.functions:
                if fn.is_declaration:
                    continue
                address = library.get_pointer_to_function(fn.name)
                if address:
                    entries.add((address, fn.name))
    entries = sorted(entries)
    with open(f"/tmp/perf-{os.getpid()}.map", "w") as out:
        for (address, name), following in zip(entries, entries[1:] + [None]):
            size = following[0] - address if following else 1 << 16
            found = re.search(r"_dtw_kernels\d+(\w+?)B\d", name)
            label = found.group(1) if found else name[:40]
            if name.startswith("_ZN7cpython"):
                label = "wrapper of " + label
            out.write(f"{address:x} {min(size, 1 << 20):x} {label}\n")
    return len(entries)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset")
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--n-jobs", type=int, default=None)
    args = parser.parse_args(argv)
    # Compiled here, not loaded from the cache, so that the modules are kept.
    os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="sksew-profile-")
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import numpy as np
    from bench_dtw import _few_trials, load

    from sksew.metrics import _dtw_kernels
    from sksew.neighbors import DTWNearestTemplate

    if args.dataset.startswith("few:"):
        n_templates, n_queries, length = map(int, args.dataset.split(":")[1:])
        rng = np.random.default_rng(0)
        train, y = _few_trials(rng, n_templates, length)
        test, _ = _few_trials(rng, n_queries, length)
    else:
        (train, y), (test, _) = load(args.dataset)
    clf = DTWNearestTemplate(n_jobs=args.n_jobs).fit(train, y)
    clf.predict(test)
    n = write_perf_map(
        [
            _dtw_kernels.nearest_template,
            _dtw_kernels.nearest_template_lanes,
            _dtw_kernels.cdist_block,
        ]
    )
    print(f"perf map: {n} functions; predicting for {args.seconds} s", file=sys.stderr)
    start = time.perf_counter()
    calls = 0
    while time.perf_counter() - start < args.seconds:
        clf.predict(test)
        calls += 1
    print(f"{calls} predict calls", file=sys.stderr)


if __name__ == "__main__":
    main()
