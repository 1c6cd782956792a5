"""Kernel blocks in threads: one pool per process, the caller working too.

The DTW kernels release the GIL, so their row blocks run in threads of this
process. A call takes milliseconds (a pruned 1-NN of hundreds of queries is
10-80 ms), so what it costs to start threads and to hand blocks out counts:

* The threads are made once per process and kept (:func:`_pool`). Starting a
  thread pool per call cost 0.3-5 ms before the second thread took its first
  block, a third of a small search.
* The calling thread takes blocks too, rather than waiting for the pool's.
* Each thread claims the next block from a shared counter when it is done with
  its last one, so blocks of uneven cost still share out and no thread waits
  for another's hand-off.

A process made by ``fork`` does not have its parent's threads; the pools are
keyed by process id, so a child makes its own.
"""

import os
import threading
from concurrent.futures import ThreadPoolExecutor, wait

_POOLS = {}
_POOLS_LOCK = threading.Lock()


def _pool(n_threads):
    """The process's pool of ``n_threads`` worker threads, made on first use."""
    key = (os.getpid(), n_threads)
    with _POOLS_LOCK:
        pool = _POOLS.get(key)
        if pool is None:
            # Pools inherited through fork have no threads in this process.
            for stale in [k for k in _POOLS if k[0] != key[0]]:
                del _POOLS[stale]
            pool = ThreadPoolExecutor(n_threads, thread_name_prefix="sksew-blocks")
            _POOLS[key] = pool
    return pool


def run_blocks(func, blocks, n_threads):
    """``[func(*block) for block in blocks]``, computed by ``n_threads`` threads.

    Parameters
    ----------
    func : callable
        Called as ``func(*block)``; it should spend its time in code that
        releases the GIL.
    blocks : list of tuple
        Arguments of each call. Blocks are claimed in this order, each by the
        first thread that is free, so put the costly ones first.
    n_threads : int
        Threads, the caller included (``n_threads - 1`` come from the pool).

    Returns
    -------
    results : list
        ``func(*block)`` for each block, in the order of ``blocks``, whichever
        thread computed it.

    Raises
    ------
    Exception
        The first exception raised by a call (the caller's own first); the
        other threads stop claiming blocks and are waited for before it is
        raised.

    Examples
    --------
    >>> from sksew.utils._threads import run_blocks
    >>> run_blocks(lambda lo, hi: sum(range(lo, hi)), [(0, 5), (5, 10)], 2)
    [10, 35]
    """
    n_threads = min(n_threads, len(blocks))
    if n_threads <= 1:
        return [func(*block) for block in blocks]
    results = [None] * len(blocks)
    claimed = iter(range(len(blocks)))
    claim_lock = threading.Lock()
    failed = threading.Event()

    def work():
        while not failed.is_set():
            with claim_lock:
                i = next(claimed, None)
            if i is None:
                return
            try:
                results[i] = func(*blocks[i])
            except BaseException:
                failed.set()
                raise

    pool = _pool(n_threads - 1)
    helpers = [pool.submit(work) for _ in range(n_threads - 1)]
    try:
        work()
    finally:
        # A helper the pool has not started yet (its threads busy with another
        # call) would find no block left: cancel it rather than wait for it.
        wait([f for f in helpers if not f.cancel()])
    for f in helpers:
        if not f.cancelled() and f.exception() is not None:
            raise f.exception()
    return results
