"""The kept thread pool that runs kernel blocks (sksew.utils._threads)."""

import multiprocessing
import threading
import time

import pytest

from sksew.utils import _threads
from sksew.utils._threads import run_blocks


@pytest.mark.parametrize("n_threads", [1, 2, 3, 8])
@pytest.mark.parametrize("n_blocks", [0, 1, 2, 7])
def test_results_come_back_in_block_order(n_threads, n_blocks):
    blocks = [(i, i + 3) for i in range(n_blocks)]
    got = run_blocks(lambda lo, hi: (lo, hi, lo * hi), blocks, n_threads)
    assert got == [(lo, hi, lo * hi) for lo, hi in blocks]


def test_every_block_is_computed_once_and_the_caller_takes_some():
    calls = []
    lock = threading.Lock()

    def func(i):
        time.sleep(0.002)
        with lock:
            calls.append((i, threading.get_ident()))
        return i

    blocks = [(i,) for i in range(20)]
    assert run_blocks(func, blocks, 2) == list(range(20))
    assert sorted(i for i, _ in calls) == list(range(20))
    threads = {t for _, t in calls}
    assert threading.get_ident() in threads
    assert len(threads) == 2


def _helper_threads(n_calls):
    """Idents of the threads other than the caller's in ``n_calls`` calls."""
    caller = threading.get_ident()
    seen = set()
    started = threading.Barrier(2, timeout=10)

    def func():
        # Both threads take a block (the barrier holds the first one back).
        started.wait()
        if threading.get_ident() != caller:
            seen.add(threading.get_ident())

    for _ in range(n_calls):
        run_blocks(func, [(), ()], 2)
        started.reset()
    return seen


def test_the_worker_threads_are_kept_between_calls():
    run_blocks(lambda: None, [(), ()], 2)
    before = threading.active_count()
    helpers = _helper_threads(5)
    # One kept worker served every call, and no thread was made.
    assert len(helpers) == 1
    assert threading.active_count() == before
    assert [t.name for t in threading.enumerate() if t.ident in helpers] == [
        "sksew-blocks"
    ]


def test_the_first_error_is_raised_and_the_rest_stop():
    done = []

    def func(i):
        if i == 1:
            raise ValueError(f"block {i} failed")
        time.sleep(0.002)
        done.append(i)
        return i

    with pytest.raises(ValueError, match="block 1 failed"):
        run_blocks(func, [(i,) for i in range(50)], 2)
    # The threads stopped claiming blocks once one failed.
    assert len(done) < 49


def test_an_error_in_a_pool_thread_reaches_the_caller():
    caller = threading.get_ident()

    def func(i):
        time.sleep(0.002)
        if threading.get_ident() != caller:
            raise RuntimeError("pool thread failed")
        return i

    with pytest.raises(RuntimeError, match="pool thread failed"):
        run_blocks(func, [(i,) for i in range(10)], 2)


def test_calls_from_the_pool_threads_themselves_finish():
    # A block that runs blocks of its own on the same (one-thread) pool: the
    # inner call must not wait for a pool thread that is busy with the outer.
    def inner(i):
        return i * 10

    def outer(i):
        return sum(run_blocks(inner, [(i,), (i + 1,), (i + 2,)], 2))

    assert run_blocks(outer, [(i,) for i in range(4)], 2) == [
        30,
        60,
        90,
        120,
    ]


def test_concurrent_callers_share_the_pool():
    out = {}

    def caller(k):
        out[k] = run_blocks(lambda i: i + k, [(i,) for i in range(30)], 2)

    callers = [threading.Thread(target=caller, args=(k,)) for k in range(4)]
    for t in callers:
        t.start()
    for t in callers:
        t.join()
    assert out == {k: [i + k for i in range(30)] for k in range(4)}


def _in_child(queue):
    queue.put(run_blocks(lambda i: i * i, [(i,) for i in range(6)], 2))


@pytest.mark.skipif(
    "fork" not in multiprocessing.get_all_start_methods(), reason="no fork here"
)
# Python >= 3.12 warns on fork in a process with threads (the pool's): here it
# is what is tested.
@pytest.mark.filterwarnings("ignore:This process .* is multi-threaded")
def test_a_forked_child_makes_its_own_pool():
    run_blocks(lambda: None, [(), ()], 2)  # the parent's pool exists
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_in_child, args=(queue,))
    child.start()
    got = queue.get(timeout=30)
    child.join(timeout=30)
    assert child.exitcode == 0
    assert got == [i * i for i in range(6)]


def test_a_thread_that_has_not_started_is_not_waited_for(monkeypatch):
    # The worker's wake-up is held back (as when its core is busy): the caller
    # does every block, withdraws the worker's job and returns before the
    # worker wakes; the worker, once awake, goes back to the idle list itself.
    run_blocks(lambda: None, [(), ()], 2)  # a kept worker exists
    late = []
    woken = threading.Event()

    def late_start(worker, job):
        def wake():
            worker._go.release()
            woken.set()

        late.append(worker)
        worker._job, worker._started = job, False
        threading.Timer(0.5, wake).start()

    monkeypatch.setattr(_threads._Worker, "start", late_start)
    calls = []
    got = run_blocks(lambda i: calls.append(i) or i, [(i,) for i in range(6)], 2)
    assert not woken.is_set()
    assert got == calls == list(range(6))
    assert late[0] not in _threads._IDLE  # not handed back by the caller
    monkeypatch.undo()
    assert woken.wait(10)
    deadline = time.monotonic() + 10
    while late[0] not in _threads._IDLE and time.monotonic() < deadline:
        time.sleep(0.01)
    assert late[0] in _threads._IDLE
    assert run_blocks(lambda i: i, [(i,) for i in range(4)], 2) == [0, 1, 2, 3]
