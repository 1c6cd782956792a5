"""Instructions of the pruned 1-NN on one thread and on two, counted by callgrind.

Wall-clock speed-ups on a shared virtual machine move with what the host runs
beside it (``bench_dtw.py --section threads`` shows its ``kernel pair``, two
copies of the compiled search at once, anywhere from 1.2x to 1.96x within
minutes). An instruction count does not: valgrind's callgrind counts the
instructions every thread executes, the same whatever the load. What two
threads add to the work of one (blocks claimed, buffers and a kernel call
per thread, the hand-offs) shows in the ratio of the two counts; what the
host gives the two threads is left out, as it should be for that question.

For each dataset and ``n_jobs`` in 1 and 2, a fresh process under
``valgrind --tool=callgrind --instr-atstart=no`` fits ``DTWNearestTemplate``
once and predicts once uncounted (imports, numba's cache), then counts
``--repeats`` calls of ``predict`` on the test split (``callgrind_control
-i on`` and ``off`` around them, so the start-up, slow under valgrind, is
run but not counted). Printed per ``predict``: the instructions in
millions, the ratio of the two counts, and how many threads ran a kernel
(under valgrind, threads take turns on one core, so that the second one does
claim blocks is checked, not assumed).

Run by hand (valgrind from the OS, e.g. Debian's ``valgrind``; the data ship
with aeon, the ``bench`` extra); each process takes 1-3 minutes, two at a
time::

    python benchmarks/count_dtw_threads.py --repeats 2
"""

import argparse
import concurrent.futures
import json
import os
import pickle
import shutil
import subprocess
import sys
import tempfile

from bench_dtw import MATRIX_DATASETS, PRUNED_KERNELS, _recorded_calls, load


def _count_predicts(data_path, n_jobs, repeats):
    """In the counted process: fit, predict once, then count ``repeats`` predicts."""
    with open(data_path, "rb") as f:
        (train, y_train), (test, _) = pickle.load(f)
    from sksew.neighbors import DTWNearestTemplate

    clf = DTWNearestTemplate(n_jobs=n_jobs).fit(train, y_train)
    clf.predict(test)

    def instrument(state):
        subprocess.run(
            ["callgrind_control", "-i", state, str(os.getpid())],
            check=True,
            stdout=subprocess.DEVNULL,
        )

    def counted():
        instrument("on")
        for _ in range(repeats):
            clf.predict(test)
        instrument("off")

    # The kernel calls timed and noted by thread (a few hundred instructions
    # a call, counted too).
    _, _, calls = _recorded_calls(counted, PRUNED_KERNELS)
    print(json.dumps({"threads": len({thread for thread, *_ in calls})}))


def _counted(data_path, n_jobs, repeats, out_dir):
    """Run one counted process; ``(instructions, threads that ran a kernel)``."""
    out = os.path.join(out_dir, f"callgrind.{os.path.basename(data_path)}.{n_jobs}")
    cmd = [
        "valgrind", "--tool=callgrind", "--instr-atstart=no",
        f"--callgrind-out-file={out}", sys.executable, __file__,
        "--count-predicts", data_path, str(n_jobs), str(repeats),
    ]  # fmt: skip
    run = subprocess.run(cmd, capture_output=True, text=True, check=True)
    threads = json.loads(run.stdout.strip().splitlines()[-1])["threads"]
    with open(out) as f:
        total = next(int(line.split()[1]) for line in f if line.startswith("totals:"))
    return total, threads


def instructions_table(names, repeats):
    """Per dataset: instructions per predict on one and two threads, their ratio."""
    print(
        f"{'dataset':<17} {'n_jobs=1 (M)':>12} {'n_jobs=2 (M)':>12} {'2 / 1':>7} "
        f"{'threads':>7}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        paths = {}
        for name in names:
            paths[name] = os.path.join(tmp, name)
            with open(paths[name], "wb") as f:
                pickle.dump(load(name), f)
        with concurrent.futures.ThreadPoolExecutor(2) as pool:
            counts = {
                (name, n_jobs): pool.submit(_counted, paths[name], n_jobs, repeats, tmp)
                for name in names
                for n_jobs in (1, 2)
            }
            for name in names:
                (one, _), (two, threads) = (
                    counts[name, n_jobs].result() for n_jobs in (1, 2)
                )
                print(
                    f"{name:<17} {one / repeats / 1e6:>12.2f} "
                    f"{two / repeats / 1e6:>12.2f} {two / one:>7.4f} {threads:>7}",
                    flush=True,
                )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--datasets", nargs="+", default=list(MATRIX_DATASETS))
    parser.add_argument("--count-predicts", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.count_predicts:
        path, n_jobs, repeats = args.count_predicts
        _count_predicts(path, int(n_jobs), int(repeats))
        return 0
    for tool in ("valgrind", "callgrind_control"):
        if shutil.which(tool) is None:
            parser.error(
                f"{tool} not found: install valgrind (Debian: apt install valgrind)"
            )
    instructions_table(args.datasets, args.repeats)
    return 0


if __name__ == "__main__":
    sys.exit(main())
