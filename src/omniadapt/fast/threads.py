"""The threads that run batches of compiled loops: one pool per process, kept between calls.

The batch kernels (the SoA blocks, and the scalar loops one run at a time) are compiled ``nogil`` and called from
these threads, rather than compiled again as ``parallel=True`` loops: a parallel loop inlines and compiles its
whole body a second time (measured: 82-88 CPU-s of cold compile with them, 47-59 without).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, wait

import numba
import numpy as np

_POOL: dict = {}  # process id -> its ThreadPoolExecutor: see thread_pool
_POOL_LOCK = threading.Lock()


def thread_pool() -> ThreadPoolExecutor:
    """The process's threads, kept between calls (starting them cost about 2 ms per call, a tenth of a 256-run
    batch of 20-s runs). One pool per process, as large as Numba's thread count can be: a call submits as many
    pieces of work as it uses threads, so calls from several threads, each with its own thread count, share it
    (their work queues) and none ever shuts it down under another. A forked child makes its own."""
    pid = os.getpid()
    pool = _POOL.get(pid)
    if pool is None:
        with _POOL_LOCK:
            pool = _POOL.get(pid)
            if pool is None:
                _POOL.clear()  # a parent's pool: its threads do not exist in this process
                pool = _POOL[pid] = ThreadPoolExecutor(numba.config.NUMBA_NUM_THREADS,
                                                       thread_name_prefix="omniadapt-batch")
    return pool


def _after_fork_in_child() -> None:
    global _POOL_LOCK
    _POOL_LOCK = threading.Lock()  # another thread may have held it at the fork
    _POOL.clear()


os.register_at_fork(after_in_child=_after_fork_in_child)


def spans(m: int, n_threads: int) -> list[tuple[int, int]]:
    """range(m) cut into n_threads consecutive spans (lo, hi) of nearly equal length."""
    cuts = np.linspace(0, m, n_threads + 1).round().astype(int)
    return [(int(lo), int(hi)) for lo, hi in zip(cuts[:-1], cuts[1:], strict=True)]


def each_item(work: Callable[[int], None], m: int) -> None:
    """``work(j)`` for j in range(m), spread over numba.get_num_threads() threads of the pool (here, when one).

    ``work`` must release the GIL while it computes (a ``nogil`` compiled call). On Ctrl-C or an error the
    threads stop after the item each is on (one compiled call: milliseconds), and this returns only then, so no
    thread writes into the caller's arrays afterwards."""
    n_threads = min(numba.get_num_threads(), m)
    if n_threads <= 1:
        for j in range(m):
            work(j)
        return
    stop = threading.Event()

    def span(lo: int, hi: int) -> None:
        for j in range(lo, hi):
            if stop.is_set():
                return
            work(j)

    pool = thread_pool()
    futures = []
    try:
        for lo, hi in spans(m, n_threads):
            futures.append(pool.submit(span, lo, hi))
        for f in futures:
            f.result()
    finally:
        stop.set()
        wait(futures)
