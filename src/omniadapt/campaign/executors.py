"""Executors: where the chunks of a campaign run. The seam between the campaign and any scheduler.

The contract (stable; a Dask executor codes against it)
-------------------------------------------------------
``run_chunk(job: ChunkJob) -> ChunkResult``
    A pure, module-level function: everything it needs travels in ``job`` (which pickles), nothing is read from
    or written to disk, and the result depends on ``job`` alone (not on the process, thread count or the order
    chunks run in). It never raises for a run's own failure: a run that cannot be built or whose simulation
    raises becomes a row with status ``"error"`` and the exception in ``message``. It may raise only for a bug in
    the chunk machinery itself.

``ChunkJob``, ``ChunkResult``
    Plain data that pickles; their docstrings give each field.

An executor whose chunk fails for good (e.g. it kills every worker that takes it) yields
``error_result(job, message)`` for it instead of raising.

An executor is any object with ``map(jobs) -> Iterator[ChunkResult]`` (yielding results as they complete, in
any order) and ``close()``. Only the parent process writes the store, one transaction per ChunkResult, so an
executor never touches it. Register a new kind in :data:`EXECUTORS` (name -> factory taking the keyword options
of ``run_campaign``) to make ``run_campaign(executor="name")`` and ``--executor name`` find it.

Two optional methods (an executor without them works as before):

- ``chunk_size(campaign, pending) -> int``: runs per chunk when ``--chunk`` is not given (``pending``: the
  ``(draw, controller)`` pairs still to run); the Dask executor measures the per-run cost on its workers here.
- ``request_stop()``: called by the runner's Ctrl-C handler. The executor then stops submitting, cancels what is
  in flight, yields the results that have already arrived (the runner commits each) and ends ``map``. Without
  it, the runner stops after the next result.
"""

from __future__ import annotations

import dataclasses
import os
import socket
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ..simulation.metrics import Metrics
from .spec import Campaign

METRIC_FIELDS = tuple(f.name for f in dataclasses.fields(Metrics) if f.name not in ("status", "diverged_at"))
SERIES_MODES = ("none", "diverged", "all")


@dataclass(frozen=True, eq=False)
class ChunkJob:
    """One chunk of a campaign: what :func:`run_chunk` needs, all of it in the job (which pickles).

    Parameters
    ----------
    campaign : Campaign
        The frozen campaign: plain data.
    chunk_id : int
        Unique within one ``run_campaign`` call.
    pairs : tuple of (int, str)
        The ``(draw, controller)`` runs of the chunk.
    params : mapping of int to mapping of str to float
        draw -> {parameter name: sampled value}, for every draw in ``pairs``.
    series : str
        Which runs send their time series back: ``"none"``, ``"diverged"`` or ``"all"``.
    """

    campaign: Campaign
    chunk_id: int
    pairs: tuple[tuple[int, str], ...]
    params: Mapping[int, Mapping[str, float]]
    series: str = "none"


@dataclass(frozen=True, eq=False)
class ChunkResult:
    """What :func:`run_chunk` returns for a :class:`ChunkJob`.

    Parameters
    ----------
    chunk_id : int
        The job's ``chunk_id``.
    rows : tuple of dict
        One dict per pair in the order of ``job.pairs``, with keys ``draw``, ``controller``, ``params``,
        ``status`` ("ok", "diverged", "lost_track" or "error"), ``diverged_at``, ``message``, ``kernel`` (the
        batch kernel that produced the row, e.g. "scalar"), ``noise_seed`` and every field of
        :class:`~omniadapt.Metrics` by name.
    series : dict
        {(draw, controller): {name: array}}, for the runs the job's ``series`` asks for.
    seconds : float
        Wall time of the chunk [s].
    worker : str
        host:pid that ran it ("" for an :func:`error_result`).
    """

    chunk_id: int
    rows: tuple[dict, ...]
    series: dict[tuple[int, str], dict[str, np.ndarray]] = field(default_factory=dict)
    seconds: float = 0.0
    worker: str = ""


class Executor(Protocol):
    def map(self, jobs: Iterable[ChunkJob]) -> Iterator[ChunkResult]: ...

    def close(self) -> None: ...


def run_chunk(job: ChunkJob) -> ChunkResult:
    """Run every (draw, controller) pair of ``job``: see the module docstring for the contract.

    Parameters
    ----------
    job : ChunkJob
        The chunk.

    Returns
    -------
    ChunkResult
        One row per pair of ``job.pairs``, in that order; a run that fails has status "error".

    Raises
    ------
    ValueError
        If ``job.series`` is not one of "none", "diverged", "all".
    """
    from .chunk import compute_chunk

    if job.series not in SERIES_MODES:
        raise ValueError(f"series = {job.series!r}: must be one of {', '.join(SERIES_MODES)}")
    t0 = time.perf_counter()
    rows, series = compute_chunk(job.campaign, job.pairs, job.params, job.series)
    return ChunkResult(chunk_id=job.chunk_id, rows=tuple(rows), series=series, seconds=time.perf_counter() - t0,
                       worker=f"{socket.gethostname()}:{os.getpid()}")


def series_mode(campaign: Campaign) -> str:
    """Which runs of a chunk send their series back, for the campaign's ``save_series``: "worst" needs the
    divergences now (the worst finished runs are replayed at the end)."""
    return {"none": "none", "worst": "diverged", "all": "all"}[campaign.save_series]


def whole_blocks(runs: int, n_controllers: int, block: int) -> int:
    """``runs`` rounded down to ``block`` runs per controller once a chunk holds that many (the SoA kernel's
    lanes across the threads that run it: a padding lane costs as much as a run), else to whole draws."""
    unit = block * n_controllers
    return runs - runs % unit if runs >= unit else max(n_controllers, runs - runs % n_controllers)


def error_result(job: ChunkJob, message: str) -> ChunkResult:
    """A ChunkResult whose every run has status "error" and ``message``: what an executor stores for a chunk that
    keeps failing (a worker that dies on it every time), so that no run is silently dropped; --resume retries
    them.

    Parameters
    ----------
    job : ChunkJob
        The chunk that failed.
    message : str
        Why it failed, stored in every row.

    Returns
    -------
    ChunkResult
    """
    from .chunk import error_outcome, make_row

    outcome = error_outcome(message)
    rows = tuple(make_row(int(d), c, dict(job.params[d]), job.campaign.noise_seed(d), outcome) for d, c in job.pairs)
    return ChunkResult(chunk_id=job.chunk_id, rows=rows, worker="")


class LocalExecutor:
    """Runs chunks one after another in this process; each chunk's batches use every core (the batch kernels'
    threads)."""

    def map(self, jobs: Iterable[ChunkJob]) -> Iterator[ChunkResult]:
        for job in jobs:
            yield run_chunk(job)

    def close(self) -> None:
        pass


def _local(**options: Any) -> LocalExecutor:
    if options:
        raise ValueError(f"executor 'local' takes no options (got {', '.join(sorted(options))}): scheduler and "
                         "workers are options of executor 'dask'")
    return LocalExecutor()


def _dask(**options: Any):
    try:  # Dask is an optional extra: only this executor imports it
        from .dask_executor import DaskExecutor
    except ImportError as exc:
        raise ValueError(f"executor 'dask' needs dask[distributed] ({exc}): pip install 'omniadapt[dask]'") from None
    return DaskExecutor(**options)


#: name -> factory(**options) for run_campaign(executor=name, **options).
EXECUTORS: dict[str, Callable[..., Any]] = {"local": _local, "dask": _dask}


def make_executor(executor: str | Executor, **options: Any) -> Executor:
    if not isinstance(executor, str):
        if not (hasattr(executor, "map") and hasattr(executor, "close")):
            raise ValueError(f"executor = {executor!r}: must be {' | '.join(map(repr, EXECUTORS))} or an object "
                             "with map(jobs) and close()")
        return executor
    if executor not in EXECUTORS:
        raise ValueError(f"executor = {executor!r}: accepted: {', '.join(EXECUTORS)}")
    return EXECUTORS[executor](**options)
