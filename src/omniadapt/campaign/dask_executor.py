"""The Dask executor: a campaign's chunks on a Dask cluster, from a laptop's LocalCluster to many machines.

It codes against the executor seam of ``omniadapt.campaign.executors``: each task is one ChunkJob run by
:func:`~omniadapt.campaign.run_chunk` on a worker; results come back as they complete
(``as_completed``) and only this process writes the store (the runner commits one transaction per result).

What Dask's own documentation and its users' trackers say we must get right, and what this module does:

- Task overhead is ~0.2-1 ms and the scheduler slows with 100k tiny tasks: a task carries a chunk of runs sized
  from the per-run cost measured on the workers, for about :data:`TASK_SECONDS` per task (``--chunk`` overrides),
  and at most :data:`IN_FLIGHT_PER_THREAD` tasks per worker thread are submitted ahead of the results.
- Numba compiles once per process, and compiling processes race on the cache: before any work, one worker per
  host compiles on a short run (``Client.run``); the first tasks, a block of real runs per worker, time the
  per-run cost.
  A LocalCluster's workers get ``NUMBA_NUM_THREADS=1`` (one thread each, so the processes do not oversubscribe
  the cores) and this process's ``NUMBA_CACHE_DIR``; a worker of any cluster splits its cores among its task
  threads.
- The scheduler keeps nothing: resume comes from the store (``--resume``).
- A worker that dies mid-task has its task re-run elsewhere by the scheduler (one result per task, so nothing
  is stored twice). A task that fails anyway (``KilledWorker`` after ``distributed.scheduler.allowed-failures``
  deaths, or an exception) is run again one run per task, so that a run that kills its worker takes only itself
  down; a run that fails alone is stored with status ``"error"`` and the reason, and ``--resume`` retries it.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import math
import os
import signal
import threading
import time
import uuid
from collections.abc import Iterable, Iterator
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

from .._checks import describe
from ..simulation.batch import runs_to_fill
from .distributions import CampaignError
from .executors import ChunkJob, ChunkResult, error_result, run_chunk, series_mode, whole_blocks
from .spec import Campaign

TASK_SECONDS = 2.0  # target wall time of one task: well above the ~1 ms task overhead, small enough to balance
# Client + scheduler CPU per task, measured at 6-8 ms on the loaded 2-core machine (benchmarks/run.py
# --only-dask). With T worker threads, tasks last at least 2 T x this, so that 1,000 workers get ~12-s tasks instead of
# swamping the one client with 500 results a second.
CLIENT_TASK_SECONDS = 0.006
TASKS_PER_THREAD = 8  # at least this many tasks per worker thread when the campaign allows: the idle tail of the
# last tasks is then ~1/16 of the campaign (about half a task per thread)
IN_FLIGHT_PER_THREAD = 2  # tasks submitted ahead per worker thread: bounded client and scheduler memory
CONNECT_TIMEOUT = 10.0  # seconds to reach a --scheduler before giving up (exit 2)
MAX_CONNECT_TIMEOUT = 3600.0  # seconds: a scheduler that has not answered within an hour is not starting
WORKER_TIMEOUT = 60.0  # seconds to wait for a first worker to join a --scheduler that has none
POLL = 0.005  # seconds between looks at the completed futures (and at a Ctrl-C): ~1 % of a core at most
# A LocalCluster's scheduler hands a worker one task at a time (the default 1.1 sends a second one ahead): when a
# run kills its worker, no innocent task queued there is blamed for the death (KilledWorker). The cost, one
# scheduler round trip between ~2-s tasks, is nothing.
LOCAL_CONFIG = {"distributed.scheduler.worker-saturation": 1.0}
# Dask logs a worker's death at ERROR with a traceback (the nanny: "Worker process died unexpectedly", "Nanny
# failed to start process"; comms closed under a task), and so do its workers about each other. For this executor
# a lost worker is expected: its task runs again, a failed start is one error; what Dask then logs at ERROR is
# noise on the terminal. Only CRITICAL passes while the executor is open. Our own errors are exceptions, never
# log records, so none is hidden.
DASK_LOG_LEVEL = logging.CRITICAL


def _versions() -> dict[str, str]:
    from .store import versions

    return versions()


def worker_numba_threads(worker=None) -> int:
    """Numba threads for one task on this worker: its cores shared among its task threads. ``worker``: the
    Worker, where get_worker() does not find it (a ``Client.run`` function receives it as ``dask_worker``)."""
    import numba

    try:
        if worker is None:
            from distributed import get_worker

            worker = get_worker()
        nthreads = worker.state.nthreads
    except (ImportError, ValueError, AttributeError):  # not on a worker (or an older distributed)
        nthreads = 1
    return max(1, numba.config.NUMBA_NUM_THREADS // max(1, nthreads))


def run_on_worker(job: ChunkJob) -> ChunkResult:
    """The task: :func:`run_chunk` with the worker's share of the Numba threads (thread-local in Numba, so set in
    the thread that runs the chunk)."""
    import numba

    numba.set_num_threads(worker_numba_threads())
    return run_chunk(job)


def worker_info() -> dict[str, Any]:
    """What a worker reports before it gets work: pid, library versions, Numba's thread count and cache dir."""
    import numba

    from .._numba_cache import cache_base

    return {"pid": os.getpid(), "versions": _versions(), "numba_threads": numba.config.NUMBA_NUM_THREADS,
            "numba_cache_dir": str(cache_base())}


def compile_job(job: ChunkJob) -> ChunkJob:
    """The runs of ``job``'s first draw over 1 % of the horizon (at least ten of the longest sample time): the
    same compiled kernels as the whole runs, for a fraction of their cost. Nothing of it is stored."""
    campaign = job.campaign
    sim = campaign.normalized["simulation"]
    t_final = float(sim.get("t_final", 60.0))
    ts = max([float(sim.get("sample_time", 1e-3))] +
             [p.dist.support()[1] for p in campaign.parameters if p.key == "sample_time"])
    short = {**campaign.normalized, "simulation": {**sim, "t_final": min(t_final, max(t_final / 100, 10 * ts))}}
    d0 = job.pairs[0][0]
    # series "all" when the campaign sends any back: a series is one simulate() run, another compiled loop
    return dataclasses.replace(job, campaign=dataclasses.replace(campaign, normalized=short),
                               pairs=tuple(p for p in job.pairs if p[0] == d0), params={d0: job.params[d0]},
                               series="none" if job.series == "none" else "all")


def compile_on_worker(job: ChunkJob, dask_worker=None) -> float:
    """Run :func:`compile_job` of ``job`` here (``Client.run`` passes the worker): the Numba kernels compiled or
    loaded from the cache (seconds)."""
    import numba

    numba.set_num_threads(worker_numba_threads(dask_worker))
    t0 = time.perf_counter()
    run_chunk(compile_job(job))
    return time.perf_counter() - t0


class LocalWorker(WorkerPlugin):
    """Worker plugin for a LocalCluster started here. Its processes share this terminal's process group, so a
    Ctrl-C reaches them too: they ignore it (this process stops them). Closed, they exit at once: they hold
    nothing (every result was fetched and committed here) and a graceful interpreter shutdown takes seconds
    (Numba, LLVM), which would keep a Ctrl-C waiting."""

    name = "omniadapt-local-worker"

    def setup(self, worker) -> None:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        # A worker shares this terminal: its lines (a closed comm, with a traceback, when this process stops the
        # cluster or another worker dies) would land among our messages (see DASK_LOG_LEVEL).
        logging.getLogger("distributed").setLevel(DASK_LOG_LEVEL)

    def teardown(self, worker) -> None:
        os._exit(0)


def probe_jobs(campaign: Campaign, pairs: list[tuple[int, str]], n: int) -> list[ChunkJob]:
    """Up to ``n`` jobs of one SoA block's draws each (:func:`_lanes`), the first draws among ``pairs``: the first
    tasks, one per worker, which time the per-run cost. A full block of the SoA kernel: one draw alone would time
    16 lanes' work as one run's and size the tasks 16 times too small."""
    lanes = _lanes()
    draws = sorted({d for d, _ in pairs})[:lanes * max(n, 1)]
    design = campaign.design()
    jobs = []
    for lo in range(0, len(draws), lanes):
        block = set(draws[lo:lo + lanes])
        jobs.append(ChunkJob(campaign=campaign, chunk_id=-1 - len(jobs), pairs=tuple(p for p in pairs if p[0] in block),
                             params=campaign.draw_params(block, design), series=series_mode(campaign)))
    return jobs


def without(job: ChunkJob, done: set[tuple[int, str]]) -> ChunkJob | None:
    """``job`` less the pairs in ``done`` (None if nothing is left)."""
    pairs = tuple(p for p in job.pairs if p not in done)
    if len(pairs) == len(job.pairs):
        return job
    if not pairs:
        return None
    return dataclasses.replace(job, pairs=pairs, params={d: job.params[d] for d in {d for d, _ in pairs}})


def chunk_for(per_run: float, n_controllers: int, n_pending: int, threads: int,
              task_seconds: float = TASK_SECONDS, max_chunk: int = 100_000) -> int:
    """Runs per task: about ``task_seconds`` of work at ``per_run`` seconds a run (longer on a big cluster, so
    that the one client spends at most half its time on per-task work), but small enough that every worker thread
    gets TASKS_PER_THREAD tasks; a multiple of ``n_controllers`` (whole draws), at least one draw."""
    task_seconds = max(task_seconds, 2.0 * threads * CLIENT_TASK_SECONDS)
    by_time = task_seconds / max(per_run, 1e-6)
    balance = math.ceil(n_pending / (TASKS_PER_THREAD * max(threads, 1)))
    return whole_blocks(int(min(by_time, balance, max_chunk)), n_controllers, _lanes())


def _lanes() -> int:
    """Runs that fill the SoA kernel on one thread (a task runs on one thread of its worker)."""
    return runs_to_fill("soa", threads=1)


def _connect_reason(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return text[:200]


class DaskExecutor:
    """Runs a campaign's chunks on a Dask cluster.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``); its workers run the chunks. Without it, a
        ``LocalCluster`` of ``workers`` processes with one thread each starts here and stops in :meth:`close`.
    workers : int, optional
        Worker processes of the LocalCluster (default: the core count). Not with ``scheduler``.
    connect_timeout : float
        Seconds to reach ``scheduler`` before giving up with a ValueError naming the address.
    worker_timeout : float
        Seconds to wait for a first worker when the scheduler has none.
    task_seconds : float
        Target wall time of one task when the runner asks :meth:`chunk_size`.
    task : callable, optional
        The task function (default :func:`run_on_worker`); a test hook, it must pickle and honour the seam.
    """

    def __init__(self, scheduler: str | None = None, workers: int | None = None, *,
                 connect_timeout: float = CONNECT_TIMEOUT, worker_timeout: float = WORKER_TIMEOUT,
                 task_seconds: float = TASK_SECONDS, task=None):
        import dask
        from distributed import Client, LocalCluster

        for name, value, most in (("--connect-timeout", connect_timeout, MAX_CONNECT_TIMEOUT),
                                  ("worker_timeout", worker_timeout, math.inf),
                                  ("task_seconds", task_seconds, math.inf)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < math.inf:
                raise ValueError(f"{name} {describe(value)}: must be a positive number of seconds")
            if value > most:  # a wait this long would look like a hang: say so at once
                raise ValueError(f"{name} {describe(value)}: at most {most:g} s (an hour); start the scheduler "
                                 "first, or check its address")
        max_workers = 4 * (os.cpu_count() or 1)
        if workers is not None:
            if scheduler is not None:
                raise ValueError(f"--workers {describe(workers)} starts a LocalCluster: with --scheduler "
                                 f"{scheduler} the cluster's own workers run the chunks (drop --workers)")
            if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= max_workers:
                raise ValueError(f"--workers {describe(workers)}: must be a whole number from 1 to {max_workers} "
                                 "(four per core here)")
        if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
            raise ValueError(f"--scheduler {scheduler!r}: must be an address such as tcp://host:8786")
        self.scheduler = scheduler
        self.task = task or run_on_worker
        self.task_seconds = float(task_seconds)
        self.cluster = None
        self.client = None
        self._token = uuid.uuid4().hex[:8]
        self._warmed = False
        self._probe: list = []  # (future, job) of the warm-up's blocks, not yet taken over by map
        self._n_sub = 0
        self._stop = False
        self._threads_at = (0.0, 1)
        self._no_worker_since: float | None = None
        self.worker_timeout = float(worker_timeout)
        self.warm_up: dict[str, dict] = {}  # compiling worker address -> {"first": seconds}: the last warm-up
        self.workers_info: dict[str, dict] = {}  # worker address -> worker_info(), checked at connection
        self._log_level = logging.getLogger("distributed").level  # restored in close()
        logging.getLogger("distributed").setLevel(DASK_LOG_LEVEL)
        try:
            if scheduler is None:
                n = workers or (os.cpu_count() or 1)
                env = {"NUMBA_NUM_THREADS": "1"}
                if os.environ.get("NUMBA_CACHE_DIR"):
                    env["NUMBA_CACHE_DIR"] = os.environ["NUMBA_CACHE_DIR"]
                try:
                    with dask.config.set(LOCAL_CONFIG):
                        self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, env=env,
                                                    dashboard_address="127.0.0.1:0", silence_logs=DASK_LOG_LEVEL)
                    self.client = Client(self.cluster, set_as_default=False)
                    self.client.register_plugin(LocalWorker())
                except Exception as exc:  # e.g. a worker process killed while it started ("Nanny failed to start")
                    raise ValueError(f"the LocalCluster of {n} Dask workers did not start ({type(exc).__name__}: "
                                     f"{_connect_reason(exc)}); run the command again (with --resume if the store "
                                     "exists), or use fewer --workers") from None
            else:
                try:
                    self.client = Client(scheduler, timeout=connect_timeout, set_as_default=False)
                except (OSError, TimeoutError, ValueError, TypeError) as exc:
                    raise ValueError(f"--scheduler {scheduler}: no Dask scheduler reachable there within "
                                     f"{connect_timeout:g} s ({_connect_reason(exc)}); start one with `dask "
                                     "scheduler`, or check the address") from None
                try:
                    self.client.wait_for_workers(1, timeout=worker_timeout)
                except TimeoutError:
                    raise ValueError(f"--scheduler {scheduler}: no worker joined within {worker_timeout:g} s; "
                                     f"start some with `dask worker {scheduler}`") from None
            self._check_workers()
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------------------------------- workers

    def _check_workers(self) -> None:
        """Refuse workers that cannot import omniadapt or run other library versions than this process (the
        store's manifest records this process's versions: mixed versions would mix bits)."""
        try:
            info = self.client.run(worker_info)
        except Exception as exc:
            raise ValueError(f"Dask workers of {self._where()} cannot run omniadapt ({type(exc).__name__}: "
                             f"{_connect_reason(exc)}); install the same omniadapt on every worker") from None
        here = _versions()
        for addr, wi in sorted(info.items()):
            diff = [f"{k} {wi['versions'].get(k)} (here {v})" for k, v in here.items() if wi["versions"].get(k) != v]
            if diff:
                raise ValueError(f"Dask worker {addr} runs {', '.join(diff)}: the store would mix results of "
                                 "different libraries; install the same versions on every worker")
        self.workers_info = info

    def _where(self) -> str:
        return f"scheduler {self.scheduler}" if self.scheduler else "the LocalCluster"

    def threads(self) -> int:
        """Worker threads in the cluster now, at least 1 (looked up at most once a second). Raises CampaignError
        once the scheduler is gone for good, or the cluster has had no worker for ``worker_timeout`` seconds:
        the chunks that arrived are committed, and --resume runs the rest."""
        at, n = self._threads_at
        now = time.monotonic()
        if now - at > 1.0:
            self._check_client()
            n = sum(self.client.nthreads().values()) if self.client.status == "running" else 0
            self._no_worker_since = None if n else (self._no_worker_since or now)
            if self._no_worker_since is not None and now - self._no_worker_since > self.worker_timeout:
                raise CampaignError(f"{self._where()} has had no worker for {self.worker_timeout:g} s: the chunks "
                                    "that arrived are stored; start workers and run again with --resume")
            n = max(1, n)
            self._threads_at = (now, n)
        return n

    def _check_client(self) -> None:
        if self.client.status not in ("running", "connecting"):  # the client gave up reconnecting
            raise CampaignError(f"lost the Dask scheduler of {self._where()} (the client could not reconnect): the "
                                "chunks that arrived are stored; run again with --resume")

    def warm(self, campaign: Campaign, pending: list[tuple[int, str]]) -> None:
        """Compile, then start the first tasks: one block of the first pending draws per worker.

        One worker per host, all hosts at once, compiles the Numba kernels (or loads them) on a short run
        (:func:`compile_job`, through ``Client.run``) and writes its host's cache before anything else runs, so
        no two processes of a host compile at once (the cache race). The blocks (:func:`probe_jobs`) are ordinary
        tasks: :meth:`map` takes them over like any other (faults, Ctrl-C), and the first to finish times the
        per-run cost for :meth:`chunk_size`."""
        from distributed.comm import get_address_host

        addrs = sorted(self.client.nthreads())
        hosts: dict[str, str] = {}
        for addr in addrs:
            hosts.setdefault(get_address_host(addr), addr)
        blocks = probe_jobs(campaign, pending, len(addrs))
        self._warmed = True
        if not blocks:
            return
        try:
            self.warm_up = {a: {"first": t} for a, t in
                            self.client.run(compile_on_worker, blocks[0], workers=list(hosts.values())).items()}
        except Exception as exc:  # e.g. a worker without a compiler cache it may write
            raise ValueError(f"warming the Dask workers of {self._where()} failed ({type(exc).__name__}: "
                             f"{_connect_reason(exc)})") from None
        self._probe = [(self._submit(b), b) for b in blocks]

    def _submit(self, job: ChunkJob):
        self._n_sub += 1
        return self.client.submit(self.task, job, key=f"omniadapt-{self._token}-{job.chunk_id}-{self._n_sub}",
                                  pure=False, retries=0)

    # ---------------------------------------------------------------------------------------------- seam

    def chunk_size(self, campaign: Campaign, pending: list[tuple[int, str]]) -> int:
        """Runs per task from the per-run cost measured on the workers: the first of the warm-up's blocks to
        finish (Ctrl-C, a lost cluster or blocks that all fail end the wait; the size is then a guess)."""
        if not pending:
            return len(campaign.controllers)
        self.warm(campaign, pending)
        per_run = 0.01
        while self._probe and not self._stop:
            done = [f for f, _ in self._probe if f.status == "finished"]
            if done:
                try:  # bounded: a worker that leaves now turns the future "lost" again
                    res = done[0].result(timeout=max(self.worker_timeout, 1.0))
                except Exception:  # lost, or failed on its rerun: keep waiting (threads() ends a dead cluster)
                    self.threads()
                    time.sleep(POLL)
                    continue
                per_run = res.seconds / max(len(res.rows), 1)
                break
            if all(f.status in ("error", "cancelled") for f, _ in self._probe):
                break
            self.threads()  # a scheduler gone for good, or no worker left, ends the wait
            time.sleep(POLL)
        return chunk_for(per_run, len(campaign.controllers), len(pending), self.threads(), self.task_seconds)

    def request_stop(self) -> None:
        """Ctrl-C (called by the runner's signal handler): cancel the tasks in flight, yield those that have
        arrived, end :meth:`map`."""
        self._stop = True

    def map(self, jobs: Iterable[ChunkJob]) -> Iterator[ChunkResult]:
        from distributed import as_completed

        jobs = iter(jobs)
        first = next(jobs, None)
        if first is None:
            return
        if not self._warmed:
            self.warm(first.campaign, list(first.pairs))
        live: dict = {}  # future -> (job, single)
        ac = as_completed(loop=self.client.loop, with_results=True, raise_errors=False)
        started = set()  # the pairs of the warm-up's blocks, already submitted: the runner's chunks lose them
        for fut, job in self._probe:
            live[fut] = (job, False)
            ac.add(fut)
            started |= set(job.pairs)
        self._probe = []
        jobs = (j for j in (without(job, started) for job in itertools.chain([first], jobs)) if j is not None)

        def submit(job: ChunkJob, single: bool) -> None:
            fut = self._submit(job)
            live[fut] = (job, single)
            ac.add(fut)

        def top_up() -> None:
            while not self._stop and len(live) < IN_FLIGHT_PER_THREAD * self.threads():
                job = next(jobs, None)
                if job is None:
                    return
                submit(job, False)

        try:
            top_up()
            while live:
                self._check_client()  # before a lost client's cancelled futures would be resubmitted
                ready = ac.next_batch(block=False)
                if not ready:
                    if self._stop:
                        break
                    self.threads()  # a scheduler gone for good, or no worker left, ends the wait
                    time.sleep(POLL)
                    continue
                for fut, result in ready:
                    job, single = live.pop(fut)
                    out = self._outcome(fut, result, job, single, submit)
                    fut.release()
                    if out is not None:
                        yield out
                top_up()
            if self._stop:  # what arrived while stopping is committed; the rest is cancelled
                arrived = [f for f in live if f.status == "finished"]
                for fut in arrived:
                    job, _ = live.pop(fut)
                    try:
                        yield fut.result(timeout=5)
                    except Exception:  # lost while stopping: --resume runs it
                        pass
        finally:
            if live:
                try:
                    self.client.cancel(list(live), force=True)
                except Exception:  # a client that has closed has nothing left to cancel (and must not mask why)
                    pass

    def _outcome(self, fut, result, job: ChunkJob, single: bool, submit) -> ChunkResult | None:
        """The result to commit for a completed future, or None after resubmitting a failed chunk run by run."""
        # Decided by what arrived, never by the future's status now: a result in hand stays valid after its
        # worker left (the future then reads "lost"), and asking a lost future for its exception would wait for a
        # recomputation that a cluster without workers never does.
        if isinstance(result, ChunkResult):
            return result
        if self._stop:  # stopping: only what arrived is committed; --resume runs the rest
            return None
        exc = result[1] if isinstance(result, tuple) and len(result) == 3 else result  # (type, exc, traceback)
        if fut.status == "cancelled" or "CancelledError" in type(exc).__name__:  # also FutureCancelledError
            reason = "cancelled by the Dask scheduler"
        elif isinstance(exc, BaseException):
            reason = f"{type(exc).__name__}: {_connect_reason(exc)}"
        else:
            reason = f"its result was lost (the future is {fut.status})"
        if len(job.pairs) > 1 and not single:
            for d, c in job.pairs:  # alone, a run that kills its worker or raises takes only itself down
                submit(ChunkJob(campaign=job.campaign, chunk_id=job.chunk_id, pairs=((d, c),),
                                params={d: job.params[d]}, series=job.series), True)
            return None
        return error_result(job, f"Dask task failed ({reason}); --resume runs it again")

    def close(self) -> None:
        client, cluster = self.client, self.cluster
        self.client = self.cluster = None
        if client is not None:
            try:
                client.close(timeout=5)
            except Exception:  # closing must not hide the result or the error that got us here
                pass
        if cluster is not None:
            try:
                cluster.close(timeout=5)
            except Exception:
                pass
        if self._log_level is not None:
            logging.getLogger("distributed").setLevel(self._log_level)
            self._log_level = None

    def __enter__(self) -> DaskExecutor:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
