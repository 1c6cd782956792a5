"""Kernel blocks in threads: kept worker threads, the caller working too.

The DTW kernels release the GIL, so their row blocks run in threads of this
process. A call takes milliseconds (a pruned 1-NN of hundreds of queries is
10-80 ms), so what it costs to start threads and to hand blocks out counts:

* The threads are made once and kept, idle between calls (:class:`_Worker`).
  Starting a thread pool per call cost 0.3-5 ms before the second thread took
  its first block, a third of a small search.
* A call hands an idle thread its work by releasing that thread's lock, and
  waits for it on another: two C locks, where a ``ThreadPoolExecutor``'s
  future, work queue and ``wait`` cost 0.1-0.2 ms a call (its Python runs
  with cold caches after a kernel, several times slower than when timed in a
  loop).
* The calling thread takes blocks too, rather than waiting for the others',
  and does not wait for a thread that has not started when every block is
  done.
* Each thread claims the next block from a shared counter when it is done with
  its last one, so blocks of uneven cost still share out and no thread waits
  for another's hand-off.

Threads busy with one call are not shared: a call made meanwhile (from another
thread, or from inside a block) takes idle threads or makes new ones, which
are then kept too: there are as many threads as calls have run at once (and
one more for a withdrawn thread not awake yet when the next call comes).
A process made by ``fork`` has none of its parent's threads: the idle list is
emptied in the child.
"""

import itertools
import os
import threading

# Idle workers, and the lock that guards the list (both remade in a child).
_IDLE = []
_IDLE_LOCK = threading.Lock()


def _after_fork_in_child():
    global _IDLE_LOCK
    _IDLE.clear()
    _IDLE_LOCK = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)


class _Worker:
    """A kept daemon thread that runs one job at a time.

    ``start(job)`` hands it ``job`` (a callable taking no argument) by
    releasing its ``_go`` lock; ``join()`` waits for the job on ``_done``.
    ``cancel()`` withdraws a job the thread has not started (it may be
    descheduled, or slow to wake): the caller need not wait for it, and the
    thread goes back to the idle list by itself when it wakes. A daemon
    thread, so that an idle one never holds up the interpreter's exit.
    """

    def __init__(self):
        self._go = threading.Lock()
        self._go.acquire()
        self._done = threading.Lock()
        self._done.acquire()
        self._job = None
        self._state_lock = threading.Lock()
        self._started = True  # whether the last job handed over has started
        threading.Thread(target=self._loop, name="sksew-blocks", daemon=True).start()

    def _loop(self):
        while True:
            self._go.acquire()
            with self._state_lock:
                job, self._job = self._job, None
                self._started = True
            if job is None:  # withdrawn before it started
                _give_back([self])
                continue
            try:
                job()
            finally:
                self._done.release()

    def start(self, job):
        self._job = job
        self._started = False
        self._go.release()

    def cancel(self):
        """Withdraw the job if it has not started; whether it was withdrawn."""
        with self._state_lock:
            if self._started:
                return False
            self._job = None
            return True

    def join(self):
        self._done.acquire()


def _take_workers(n):
    """``n`` idle workers, made when fewer are idle (kept after the call)."""
    with _IDLE_LOCK:
        taken = [_IDLE.pop() for _ in range(min(n, len(_IDLE)))]
    return taken + [_Worker() for _ in range(n - len(taken))]


def _give_back(workers):
    with _IDLE_LOCK:
        _IDLE.extend(workers)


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
        Threads, the caller included (``n_threads - 1`` kept workers).

    Returns
    -------
    results : list
        ``func(*block)`` for each block, in the order of ``blocks``, whichever
        thread computed it.

    Raises
    ------
    Exception
        The first exception raised by a call, whichever thread made it; the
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
    n_blocks = len(blocks)
    results = [None] * n_blocks
    # next() of an itertools.count is atomic under the GIL: no lock needed.
    claimed = itertools.count()
    errors = []

    def work():
        try:
            while not errors:
                i = next(claimed)
                if i >= n_blocks:
                    return
                results[i] = func(*blocks[i])
        except BaseException as exc:  # the others stop at their next claim
            errors.append(exc)

    workers = _take_workers(n_threads - 1)
    for worker in workers:
        worker.start(work)
    try:
        work()
    finally:
        # A thread that has not started yet (descheduled, or slow to wake)
        # would find no block left: withdraw its job rather than wait for it.
        started = [worker for worker in workers if not worker.cancel()]
        for worker in started:
            worker.join()
        _give_back(started)
    if errors:
        raise errors[0]
    return results
