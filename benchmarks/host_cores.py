"""Whether this machine's two CPUs are two cores: two loops, alone and two at once.

A threaded speed-up measures the host as much as the code. The two vCPUs of a
virtual machine may be the two hyperthreads of one physical core (SMT
siblings): they run at once, but they share the core's execution units, so
code that keeps those units busy runs at about half speed on each when both
run, and no split of its work across the two can beat one core by much. This
script tells which case a machine is in, with two compiled loops, each timed
alone and then as two copies at once (one per CPU, on sksew's kept threads,
:func:`sksew.utils._threads.run_blocks`), in turns, for a number of rounds:

* a **register chain**, one dependent multiply-add per step: it leaves the
  core's units idle most of the time, so two copies run at full speed on two
  cores and on SMT siblings alike. It checks that both CPUs do run at once
  (not one CPU shared in time);
* a **DTW-like loop**: four independent recurrences of a DTW cell (a squared
  difference plus the smaller of the cell and a neighbour loaded from a small
  private array), which keep the floating-point units as busy as sksew's DTW
  kernels do.

It prints, for each loop, the smallest and the median time alone, the
median time of the pair, and each thread's slow-down when both run: the
pair's median over the smallest time alone (in this process), that of a
thread with a whole core to itself. It is about 1 for both loops on two idle
cores; about 1 for the chain and near 2 for the DTW-like loop on SMT
siblings. (A loop alone also runs slower while the core's other hyperthread
is busy with someone else's work, which is why the smallest time is the
reference: on one host, the DTW-like loop took 6 or 10-12 ms alone, minutes
apart, and 12-13 ms two at once.) Run by hand::

    python benchmarks/host_cores.py --rounds 100

``bench_dtw.py --section threads`` prints the same probe above its table and
below it, and the DTW-like loop's slow-down before and after each row;
``--wait-for-cores`` makes each row wait until the probe reads two cores.
"""

import argparse
import statistics
import time

import numba
import numpy as np

from sksew.utils._threads import run_blocks


@numba.njit(nogil=True, cache=True)
def _register_chain(values, n_steps):
    x = values[0]
    for _ in range(n_steps):
        x = x * 1.0000001 + 1e-9
    return x


@numba.njit(nogil=True, cache=True)
def _dtw_like(values, n_steps):
    c0 = c1 = c2 = c3 = 0.0
    for i in range(n_steps):
        j = i & 255
        x = values[j]
        d0 = x - 0.1
        d1 = x - 0.3
        d2 = x - 0.6
        d3 = x - 0.9
        c0 = d0 * d0 + min(c0, values[(j + 1) & 255])
        c1 = d1 * d1 + min(c1, values[(j + 2) & 255])
        c2 = d2 * d2 + min(c2, values[(j + 3) & 255])
        c3 = d3 * d3 + min(c3, values[(j + 4) & 255])
    return c0 + c1 + c2 + c3


# Each loop and its steps per call: a few milliseconds each, the same on every
# run so that runs compare.
LOOPS = {
    "register chain": (_register_chain, 2_000_000),
    "DTW-like loop": (_dtw_like, 2_000_000),
}
# Each loop's smallest time alone in this process: a probe whose calls alone
# all fell while the core's other hyperthread was busy would otherwise take
# half a core for a whole one.
_FASTEST = {}


def probe(rounds=60):
    """Each loop's times alone and two at once, and the slow-down.

    Parameters
    ----------
    rounds : int, default=60
        Rounds of one call alone then two at once, per loop.

    Returns
    -------
    times : dict
        Loop name to ``(fastest, alone, pair, slow-down)``: the smallest
        wall time alone (of this probe and the earlier ones in this process),
        the median alone and the median two at once, in seconds, and
        ``pair / fastest``.
    """
    # Each thread its own values, in its own allocation.
    values = [np.random.default_rng(seed).random(256) for seed in range(2)]
    out = {}
    for name, (loop, n_steps) in LOOPS.items():
        loop(values[0], 10)
        run_blocks(lambda k: loop(values[k], 10), [(0,), (1,)], 2)
        alone, pair = [], []
        for _ in range(rounds):
            t0 = time.perf_counter()
            loop(values[0], n_steps)
            alone.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            run_blocks(lambda k: loop(values[k], n_steps), [(0,), (1,)], 2)
            pair.append(time.perf_counter() - t0)
        fastest = _FASTEST[name] = min(min(alone), _FASTEST.get(name, np.inf))
        p = statistics.median(pair)
        out[name] = (fastest, statistics.median(alone), p, p / fastest)
    return out


# The DTW-like loop's slow-down below which the two CPUs count as two cores.
TWO_CORES = 1.2


def wait_for_cores(limit, rounds=20, pause=10.0):
    """Probe until the two CPUs act as two cores, for at most ``limit`` seconds.

    Returns ``(slow-down, seconds waited)``: the DTW-like loop's last
    slow-down (below :data:`TWO_CORES` unless the time ran out).
    """
    start = time.perf_counter()
    while True:
        slow_down = probe(rounds)["DTW-like loop"][3]
        waited = time.perf_counter() - start
        if slow_down < TWO_CORES or waited + pause > limit:
            return slow_down, waited
        time.sleep(pause)


def verdict(times):
    """What the slow-downs of :func:`probe` say of the two CPUs, in a sentence."""
    chain = times["register chain"][3]
    busy = times["DTW-like loop"][3]
    if chain > 1.3:
        return "the two CPUs do not run at once (one CPU shared in time, or loaded)"
    if busy < TWO_CORES:
        return "two cores: the DTW-like loop runs as fast on both CPUs at once"
    if busy > 1.5:
        return (
            "one core's two hyperthreads (or busy cores): both CPUs run at once, "
            "but the DTW-like loop runs at about half speed on each, so a DTW "
            "search cannot run much faster on two threads than on one"
        )
    return "between the two: the DTW-like loop slows on both CPUs at once"


def summary(times):
    """Lines of :func:`probe`'s times and :func:`verdict`, for a report."""
    lines = [
        f"# {name}: alone {fast * 1e3:.2f} ms (median {a * 1e3:.2f}), two at once "
        f"{p * 1e3:.2f} ms, slow-down {s:.2f}"
        for name, (fast, a, p, s) in times.items()
    ]
    return lines + [f"# host: {verdict(times)}"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=100)
    args = parser.parse_args()
    print(time.strftime("# %Y-%m-%d %H:%M:%S"))
    print("\n".join(summary(probe(args.rounds))))


if __name__ == "__main__":
    main()
