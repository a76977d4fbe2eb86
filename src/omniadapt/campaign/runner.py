"""Running a campaign: pending pairs in chunks, through an executor, each result committed by this process.

Reproducibility: a run's sampled values are row ``draw`` of the campaign's design and its noise seed is
``noise_seed(seed, draw)``; neither depends on the chunk size, the executor or what ran before, so a resumed or
re-chunked campaign stores the same bits.
"""

from __future__ import annotations

import _thread
import signal
import sys
import threading
from pathlib import Path

import numpy as np

from .._files import replace_durably
from ..scenario import parse_robot
from ..simulation.batch import runs_to_fill, serving_kernel
from .distributions import CampaignError
from .executors import ChunkJob, make_executor, series_mode
from .spec import Campaign, load_campaign
from .store import STORE_NAME, CampaignStore

SERIES_DIR = "series"
MAX_CHUNK = 100_000
WORST_SERIES = 10  # save_series = "worst": this many worst runs per controller, plus every divergence
SAMPLES_PER_CHUNK = 3_000_000  # the first chunk: ~0.5 s of batch work on the scalar kernel, on two threads
SOA_SPEEDUP = 4  # the SoA kernel does 5-7x the scalar kernel's runs/s (benchmarks/RESULTS.md): its first chunk is
# this many times larger, for about the same time
PYTHON_STEP_COST = 600  # a sample of a plant stepped from Python (MuJoCo: ~0.1 CPU-s per simulated second at
# 1 kHz) costs about this many scalar-kernel samples on two threads: its first chunk is one run
CHUNK_SECONDS = 1.0  # later chunks are sized from the measured cost to about this: Ctrl-C waits for one chunk
MAX_AUTO_CHUNK = 8192  # runs: a chunk's rows and series stay small in memory
GRACE_SECONDS = 0.5  # after a first Ctrl-C, the chunk in flight gets this long to finish and be committed; then it
# is abandoned (--resume runs it again), so that a chunk of slow runs (MuJoCo) cannot keep the process waiting


class CampaignInterrupted(KeyboardInterrupt):
    """Ctrl-C: the chunk in flight was committed; ``done`` of ``total`` runs are stored.

    Parameters
    ----------
    out_dir : Path
        The folder of the store.
    done : int
        Runs stored.
    total : int
        Runs of the campaign.
    """

    def __init__(self, out_dir: Path, done: int, total: int):
        super().__init__(f"stopped after {done} of {total} runs")
        self.out_dir, self.done, self.total = out_dir, done, total


def default_chunk(campaign: Campaign) -> int:
    """Runs per chunk: about SAMPLES_PER_CHUNK samples of work, in whole units of :func:`chunk_unit` (so that
    every batch call fills the kernel that runs it)."""
    sim = campaign.normalized["simulation"]
    t_final = float(sim.get("t_final", 60.0))
    step = sim.get("sample_time", 1e-3) if sim.get("mode") == "sampled" else 1e-3
    for p in campaign.parameters:
        if p.key == "sample_time":
            step = p.dist.support()[0]
    # scalar-kernel samples of work per run: on the SoA kernel a run costs 1/SOA_SPEEDUP of its samples
    kernel = campaign_kernel(campaign)
    cost = {"soa": 1 / SOA_SPEEDUP, "scalar": 1.0, "simulate": PYTHON_STEP_COST}[kernel]
    work = max(t_final / step, 1.0) * cost
    n, unit = len(campaign.controllers), chunk_unit(campaign)
    # At least one block per controller: a batch call then fills every thread's SoA lanes (a smaller first chunk
    # leaves threads idle); on the scalar kernel that is still about a second for 100-s runs on two threads.
    runs = int(np.clip(SAMPLES_PER_CHUNK / work, unit, max(512 * n, unit)))
    return whole_units(runs, unit)


def campaign_kernel(campaign: Campaign) -> str:
    """The batch kernel that sizes the campaign's chunks, as simulation answers it
    (:func:`omniadapt.simulation.batch.serving_kernel`; :func:`~omniadapt.simulation.batch.runs_to_fill` its
    unit)."""
    from .. import registry
    from .build import campaign_chains

    n = campaign.normalized
    kernels = [registry.CONTROLLERS[c].kernel for c in campaign.controllers]
    return serving_kernel(kernels, n["simulation"].get("mode", "continuous"), analytic=n.get("plant") is None,
                          chains=campaign_chains(campaign), geometry=parse_robot(n["robot"]).geometry)


def chunk_unit(campaign: Campaign) -> int:
    """The smallest chunk: runs filling the SoA kernel once for each controller on the compiled loops (the
    runs of a controller share a batch call, and an SoA-served controller then leaves no lane idle); one run on
    a plant stepped from Python, whose runs go one at a time anyway."""
    if campaign_kernel(campaign) == "simulate":
        return runs_to_fill("simulate")
    return _block() * len(campaign.controllers)


def whole_units(runs: int, unit: int) -> int:
    """``runs`` rounded down to whole units, and at least one."""
    return max(unit, runs - runs % unit)


def next_chunk(runs: int, seconds: float, n_controllers: int, unit: int | None = None) -> int:
    """The size of the next chunk from the last one's cost: about CHUNK_SECONDS of work, in whole units (default:
    one SoA block per controller, see :func:`chunk_unit`), never fewer. A chunk is whole units, so its cost per
    unit is what a full kernel costs, and the size recovers after a slow chunk (under load) instead of settling
    on chunks that leave lanes idle. Chunking never changes a result, only how long Ctrl-C waits."""
    unit = _block() * n_controllers if unit is None else unit
    want = runs * CHUNK_SECONDS / max(seconds, 1e-3)
    return whole_units(int(np.clip(want, unit, max(MAX_AUTO_CHUNK, unit))), unit)


def _block() -> int:
    """Runs per controller that fill the SoA kernel once in this process: its lanes on every batch thread."""
    return runs_to_fill("soa")


def series_path(out_dir: Path, draw: int, controller: str) -> Path:
    return Path(out_dir) / SERIES_DIR / f"draw{draw:06d}_{controller}.npz"


def write_series(out_dir: Path, key: tuple[int, str], arrays: dict) -> None:
    """One run's series as compressed .npz, written to a temporary name and renamed (never half a file)."""
    path = series_path(out_dir, *key)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".npz.tmp")
    try:
        with tmp.open("wb") as fh:
            np.savez_compressed(fh, **arrays)
        replace_durably(tmp, path)
    except OSError as exc:  # a full disk: no half file; the chunk it belongs to is not committed
        tmp.unlink(missing_ok=True)
        raise CampaignError(f"{path}: cannot be written ({exc.strerror or exc}); the chunks committed before are "
                            "kept: free some space, then run again with --resume") from None


class _Stop:
    """First Ctrl-C: finish and commit the chunk in flight, then stop; a chunk still running GRACE_SECONDS later
    is abandoned as by a second Ctrl-C. Second: stop at once (the store still holds whole chunks only)."""

    def __init__(self, on_request=None) -> None:
        self.requested = False
        self.on_request = on_request  # the executor's request_stop, if it has one
        self._old = None
        self._grace: threading.Timer | None = None

    def _handler(self, signum, frame) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        if self.on_request is not None:
            self.on_request()
            print("\nomniadapt: stopping: committing the chunks that have arrived (Ctrl-C again to stop now)",
                  file=sys.stderr)
            return
        print("\nomniadapt: stopping after the chunk in flight (Ctrl-C again to stop now)", file=sys.stderr)
        # The second Ctrl-C, by itself, once the grace has passed: Python runs this handler again in the main
        # thread, between two steps of whatever loop runs (MuJoCo's is stepped from Python).
        self._grace = threading.Timer(GRACE_SECONDS, _thread.interrupt_main, args=(signal.SIGINT,))
        self._grace.daemon = True
        self._grace.start()

    def __enter__(self) -> _Stop:
        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc) -> None:
        if self._grace is not None:
            self._grace.cancel()
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)


def run_campaign(campaign: Campaign | str | Path, out_dir: str | Path, *, resume: bool = False,
                 executor="local", chunk: int | None = None, progress: bool | None = None,
                 draws: int | None = None, **executor_options) -> CampaignStore:
    """Run ``campaign`` into ``out_dir``/campaign.sqlite and return its store.

    Parameters
    ----------
    campaign : Campaign, str or Path
        The campaign, or the path of a campaign file.
    out_dir : str or Path
        The folder of the store (created if missing).
    resume : bool
        Continue the store in ``out_dir``: run only the (draw, controller) pairs it lacks (and retry its "error"
        rows). Without it, an existing store is refused (and left untouched).
    executor : "local", "dask" or an executor object
        Where the chunks run (see ``omniadapt.campaign.executors``).
    chunk : int, optional
        Runs per chunk (one chunk is one task and one transaction); default: the executor's ``chunk_size``
        if it has one (the Dask executor measures the per-run cost), else ``default_chunk``.
    progress : bool, optional
        Show the progress bar (default: when stderr is a terminal).
    draws : int, optional
        Run only draws ``0 .. draws - 1`` (a prefix of the design: what ``--until`` adds to); default: all.
    **executor_options
        Passed to the executor's factory: ``scheduler=None, workers=None`` (and ``connect_timeout``) for
        ``executor="dask"``; see ``omniadapt.campaign.dask_executor.DaskExecutor``.

    Returns
    -------
    CampaignStore
        The store in ``out_dir``.

    Raises
    ------
    CampaignInterrupted
        On Ctrl-C, after the chunk in flight is committed.
    CampaignError
        For a bad campaign or ``chunk``, a store in ``out_dir`` without ``resume``, or one of another campaign.
    """
    if not isinstance(campaign, Campaign):
        campaign = load_campaign(campaign)
    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, int) or not 1 <= chunk <= MAX_CHUNK):
        raise CampaignError(f"--chunk {chunk!r}: must be a whole number from 1 to {MAX_CHUNK:,}")
    out = Path(out_dir)
    store = None
    if (out / STORE_NAME).exists():
        if not resume:
            raise CampaignError(f"{out / STORE_NAME} exists: add --resume to continue that campaign, or choose "
                                "another --out")
        store = CampaignStore(out, writable=True)  # locked: a second run on it is refused here
        try:
            store.check_matches(campaign)
        except BaseException:
            store.close()
            raise
    try:
        ex = make_executor(executor, **executor_options)  # before a new store is made: a bad executor leaves no file
    except BaseException:
        if store is not None:
            store.close()
        raise
    try:
        ex = make_executor(executor, **executor_options)  # before a new store is made: a bad one leaves no file
        if store is None:
            store = CampaignStore.create(out, campaign)
        stopped = _run_pending(campaign, store, ex, executor if isinstance(executor, str) else type(executor).__name__,
                               chunk, progress, draws)
        if stopped is not None:
            raise CampaignInterrupted(out, *stopped)
        if campaign.save_series == "worst":
            finalize_series(store)
    except BaseException:
        if store is not None:
            store.close()  # and its lock: this process writes no more
        raise
    finally:
        ex.close()
    return store


def _run_pending(campaign: Campaign, store: CampaignStore, ex, ex_name: str, size: int | None,
                 progress: bool | None, draws: int | None = None) -> tuple[int, int] | None:
    """Run the store's pending pairs (of draws below ``draws``, if given); (done, total) if Ctrl-C stopped it first,
    else None."""
    from tqdm import tqdm

    limit = campaign.runs if draws is None else min(int(draws), campaign.runs)
    pending = [pair for pair in store.pending() if pair[0] < limit]
    adaptive = size is None and not hasattr(ex, "chunk_size")  # the local executor: sized as it goes
    # Ctrl-C is caught from here: the Dask executor's chunk_size already runs the first tasks
    with _Stop(getattr(ex, "request_stop", None)) as stop:
        unit = chunk_unit(campaign)
        if size is None:
            size = ex.chunk_size(campaign, pending) if hasattr(ex, "chunk_size") else default_chunk(campaign)
        sizes = [size]
        design = campaign.design()
        series = series_mode(campaign)

        def jobs():  # lazy: the local executor asks for a chunk after the previous one, at the size then current
            i, lo = 0, 0
            while lo < len(pending):
                take = sizes[-1]
                if adaptive and len(pending) - lo - take < max(take // 2, unit):  # a short tail joins this chunk
                    take = len(pending) - lo  # (no half-empty batch call)
                pairs = pending[lo:lo + take]
                yield ChunkJob(campaign=campaign, chunk_id=i, pairs=tuple(pairs), series=series,
                               params=campaign.draw_params(sorted({d for d, _ in pairs}), design))
                i, lo = i + 1, lo + len(pairs)

        total = limit * len(campaign.controllers)
        done = total - len(pending)
        stored = store.count()  # errors start at 0: stored error rows are pending again (resume retries them)
        diverged, lost, errors = stored.get("diverged", 0), stored.get("lost_track", 0), 0
        bar = tqdm(total=total, initial=done, unit="run", disable=(None if progress is None else not progress),
                   dynamic_ncols=True, smoothing=0.05, desc="campaign")
        bar.set_postfix(diverged=diverged, lost=lost, errors=errors)
        try:
            for result in ex.map(jobs()):
                for key, arrays in result.series.items():
                    write_series(store.out_dir, key, arrays)
                store.write_chunk(result, ex_name)
                done += len(result.rows)
                diverged += sum(r["status"] == "diverged" for r in result.rows)
                lost += sum(r["status"] == "lost_track" for r in result.rows)
                errors += sum(r["status"] == "error" for r in result.rows)
                bar.update(len(result.rows))
                bar.set_postfix(diverged=diverged, lost=lost, errors=errors)
                if adaptive:
                    sizes.append(next_chunk(len(result.rows), result.seconds, len(campaign.controllers), unit))
                if stop.requested and stop.on_request is None:
                    break
        finally:
            bar.close()
    return (done, total) if stop.requested and done < total else None


def worst_runs(rows: list[dict], n: int = WORST_SERIES) -> list[dict]:
    """The ``n`` runs with the largest final error among those that reached t_final (ties: lower draw first)."""
    finished = [r for r in rows if r["status"] not in ("error", "diverged") and r["final_error"] is not None
                and r["final_error"] == r["final_error"]]
    return sorted(finished, key=lambda r: (-r["final_error"], r["draw"]))[:n]


def finalize_series(store: CampaignStore) -> None:
    """save_series = "worst": write the series of each controller's worst runs (replayed: same bits), and remove
    series of finished runs that are no longer among them. Divergences were written as their chunks ran."""
    from .build import RunBuilder
    from .chunk import series_arrays, simulate_run

    campaign = store.campaign
    builder = RunBuilder(campaign)
    keep = set()
    rows = store.runs()
    for ctrl in campaign.controllers:
        for r in worst_runs([r for r in rows if r["controller"] == ctrl]):
            key = (r["draw"], ctrl)
            keep.add(key)
            if not series_path(store.out_dir, *key).exists():
                spec = builder.build(r["params"], ctrl, r["noise_seed"])
                write_series(store.out_dir, key, series_arrays(simulate_run(spec)))
    keep |= {(r["draw"], r["controller"]) for r in rows if r["status"] == "diverged"}
    folder = store.out_dir / SERIES_DIR
    for r in rows:
        path = series_path(store.out_dir, r["draw"], r["controller"])
        if (r["draw"], r["controller"]) not in keep and path.exists() and folder.exists():
            path.unlink()
