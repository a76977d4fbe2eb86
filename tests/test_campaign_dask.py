"""The Dask executor on a real LocalCluster of 2 worker processes: the same store as the local executor, a worker
killed mid-task, a chunk that keeps failing, an unreachable scheduler and Ctrl-C (real subprocesses).

Kept small: 2 controllers x 40 draws of 6-s runs, one module-wide cluster.
"""

from __future__ import annotations

import json
import logging
import os
import shlex
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import dask
import pytest
import tomli_w
from distributed import Client, LocalCluster

from commands import default_signals
from omniadapt.campaign import CampaignError, ChunkJob, open_store, parse_campaign, run_campaign
from omniadapt.campaign.dask_executor import (
    CLIENT_TASK_SECONDS,
    LOCAL_CONFIG,
    TASKS_PER_THREAD,
    DaskExecutor,
    LocalWorker,
    chunk_for,
    compile_job,
    probe_jobs,
    run_on_worker,
    without,
)
from omniadapt.campaign.summary import summarize
from test_campaign_interrupt import _env, _stored  # the same subprocess environment and store probe

CAMPAIGN = {
    "controllers": ["proposed", "oracle"], "runs": 40, "seed": 21, "save_series": "none",
    "simulation": {"t_final": 6.0, "mode": "sampled", "noise_std": [0.001, 0.01]},  # per-draw noise seeds too
    "uncertain": {"m": {"dist": "uniform", "low": 5.0, "high": 11.0},
                  "d": {"dist": "uniform", "low": 0.0, "high": 0.3}},
}
TOTAL = 80
POISON = (5, "oracle")  # kills its worker whenever it runs
BROKEN = (9, "proposed")  # raises in the chunk machinery whenever it runs


def _rows(out: Path) -> list[dict]:
    with open_store(out) as store:
        return store.runs()


def _same(a: list[dict], b: list[dict]) -> bool:
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def _own_cluster(workers: int = 1):
    """A LocalCluster as the executor makes its own: one thread per process, one task per worker at a time."""
    with dask.config.set(LOCAL_CONFIG):
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               env={"NUMBA_NUM_THREADS": "1"}, dashboard_address="127.0.0.1:0",
                               silence_logs=logging.CRITICAL)
    return cluster


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """The local executor's store of CAMPAIGN (the reference) and a LocalCluster of 2 single-thread processes."""
    root = tmp_path_factory.mktemp("dask")
    (root / "c.toml").write_text(tomli_w.dumps(CAMPAIGN))
    run_campaign(parse_campaign(CAMPAIGN), root / "ref", chunk=8, progress=False).close()
    cluster = _own_cluster(2)
    client = Client(cluster, set_as_default=False)
    client.register_plugin(LocalWorker())  # quick teardown, as the executor's own cluster
    yield root, _rows(root / "ref"), cluster, client
    client.close()
    cluster.close()


def poisoned(job):
    """A task that dies with its worker on POISON and raises on BROKEN, else runs the chunk."""
    if POISON in job.pairs:
        os._exit(13)
    if BROKEN in job.pairs:
        raise RuntimeError("chunk machinery broke")
    return run_on_worker(job)


def test_worker_killed_mid_task_every_pair_once_and_the_local_executor_bits(setup):
    """Acceptance: SIGKILL a worker process (pid from Client.run(os.getpid)) while the scheduler says it holds a
    task. The task runs again elsewhere; the store has every pair exactly once, identical to the local executor's."""
    root, ref, cluster, client = setup
    out = root / "killed"
    killed: dict = {}

    def killer():
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not killed:
            pids = client.run(os.getpid)
            for addr, keys in client.processing().items():
                if not keys or addr not in pids or _stored(out) == 0:
                    continue
                os.kill(pids[addr], signal.SIGSTOP)  # frozen: its task cannot finish before the kill
                time.sleep(0.3)  # messages it sent before the freeze reach the scheduler
                keys = client.processing().get(addr, ())
                if keys:
                    os.kill(pids[addr], signal.SIGKILL)
                    killed.update(addr=addr, pid=pids[addr], keys=list(keys))
                    return
                os.kill(pids[addr], signal.SIGCONT)
            time.sleep(0.005)

    thread = threading.Thread(target=killer, daemon=True)
    thread.start()
    executor = DaskExecutor(scheduler=cluster.scheduler_address)
    run_campaign(parse_campaign(CAMPAIGN), out, executor=executor, chunk=4, progress=False).close()
    thread.join(timeout=60)
    assert killed, "no worker was killed while holding a task (the campaign ran too fast?)"
    rows = _rows(out)
    assert len({(r["draw"], r["controller"]) for r in rows}) == len(rows) == TOTAL
    assert _same(rows, ref)
    # The killed worker's task ran again: the scheduler moved it to processing twice.
    story = cluster.scheduler.story(killed["keys"][0])
    assert sum(1 for t in story if len(t) > 2 and t[2] == "processing") >= 2, story


def test_chunks_sized_by_the_warm_up_give_the_local_executor_bits(setup):
    """Without --chunk the first tasks are one SoA block per worker, and the first to finish sizes the rest:
    every pair once, the same bits as the local executor."""
    root, ref, cluster, client = setup
    out = root / "sized"
    client.wait_for_workers(2, timeout=60)  # an earlier test's killed worker may still be restarting
    run_campaign(parse_campaign(CAMPAIGN), out, executor="dask", scheduler=cluster.scheduler_address,
                 progress=False).close()
    rows = _rows(out)
    assert len({(r["draw"], r["controller"]) for r in rows}) == len(rows) == TOTAL and _same(rows, ref)
    with open_store(out) as store:
        chunks = [n for (n,) in store._con.execute("SELECT runs FROM chunks ORDER BY chunk")]
    # 2 workers: the first tasks are a block of 16 draws each (the first to finish is committed first)
    assert chunks[0] == 32 and chunks.count(32) == 2 and sum(chunks) == TOTAL, chunks


def test_a_chunk_that_keeps_failing_is_stored_as_errors_then_resumed(setup):
    """A chunk whose task kills every worker it lands on (KilledWorker) or raises is run again one run per task:
    only the guilty run is stored as "error" with the reason; the report counts it apart; --resume retries it."""
    root, ref, cluster, client = setup
    out = root / "poisoned"
    old = cluster.scheduler.allowed_failures
    cluster.scheduler.allowed_failures = 0  # the first death of a task's worker blames the task
    try:
        ex = DaskExecutor(scheduler=cluster.scheduler_address, task=poisoned)
        run_campaign(parse_campaign(CAMPAIGN), out, executor=ex, chunk=8, progress=False).close()
    finally:
        cluster.scheduler.allowed_failures = old
    rows = _rows(out)
    assert len({(r["draw"], r["controller"]) for r in rows}) == len(rows) == TOTAL
    errors = {(r["draw"], r["controller"]): r["message"] for r in rows if r["status"] == "error"}
    assert set(errors) == {POISON, BROKEN}, errors
    assert "KilledWorker" in errors[POISON] and "RuntimeError: chunk machinery broke" in errors[BROKEN]
    assert _same([r for r in rows if r["status"] != "error"],
                 [r for r in ref if (r["draw"], r["controller"]) not in errors])
    with open_store(out) as store:
        counts = summarize(store)["controllers"]
    assert counts["oracle"]["error"] == counts["proposed"]["error"] == 1
    assert counts["oracle"]["runs"] == 40 and counts["oracle"]["diverged"] == 0
    run_campaign(parse_campaign(CAMPAIGN), out, resume=True, executor="dask", scheduler=cluster.scheduler_address,
                 progress=False).close()
    assert _same(_rows(out), ref)


def test_chunk_size_from_the_measured_cost():
    """About TASK_SECONDS of work per task, whole draws, and whole 16-lane SoA blocks per controller once a task
    holds one (a padding lane costs as much as a run), but enough tasks for every worker thread."""
    assert chunk_for(0.01, 2, 1_000_000, 4) == 192  # 2 s / 10 ms = 200, down to 6 blocks of 2 x 16
    assert chunk_for(0.01, 3, 1_000_000, 4) == 192  # 200 down to whole blocks of 3 controllers (4 x 48)
    assert chunk_for(0.01, 2, 2048, 4) == 2048 // (TASKS_PER_THREAD * 4) == 64  # the balance bound
    assert chunk_for(10.0, 4, 10_000, 4) == 4  # a run longer than a task: one draw
    assert chunk_for(0.1, 2, 10**6, 4) == 20  # under one block of 2 x 16: whole draws only
    assert chunk_for(1e-9, 1, 10**9, 1, max_chunk=5000) == 4992  # 5000 down to whole blocks of 16
    # 1,000 threads: tasks of 2 x 1,000 x CLIENT_TASK_SECONDS, so that the one client keeps up
    want = int(2 * 1000 * CLIENT_TASK_SECONDS / 0.01)
    assert chunk_for(0.01, 2, 10**9, 1000) == want - want % 32 > 200


def test_the_warm_up_compiles_on_a_short_run_and_its_timed_blocks_are_not_run_again():
    """The warm-up compiles on one draw over 1 % of the horizon (the same kernels, and simulate()'s loop too when
    the campaign sends series back), then the first tasks are one SoA block of real runs per worker, which time
    the per-run cost: the runner's chunks lose those pairs (none runs twice)."""
    campaign = parse_campaign(CAMPAIGN)
    pending = [(d, c) for d in range(40) for c in campaign.controllers]
    blocks = probe_jobs(campaign, pending, 3)  # one per worker: 16 draws each, the last 8 of the 40
    assert [b.pairs for b in blocks] == [tuple(pending[:32]), tuple(pending[32:64]), tuple(pending[64:])]
    assert len({b.chunk_id for b in blocks}) == 3 and blocks[0].series == "none"
    assert [b.pairs for b in probe_jobs(campaign, pending[6:], 1)] == [tuple(pending[6:38])]
    probe = blocks[0]
    short = compile_job(probe)
    assert short.pairs == ((0, "proposed"), (0, "oracle")) and list(short.params) == [0]
    sim, short_sim = campaign.normalized["simulation"], short.campaign.normalized["simulation"]
    assert short_sim["t_final"] == max(6.0 / 100, 10 * 1e-3) and {**short_sim, "t_final": 6.0} == sim
    assert campaign.normalized["simulation"]["t_final"] == 6.0  # the campaign itself is untouched
    worst = parse_campaign({**CAMPAIGN, "save_series": "worst"})
    assert compile_job(probe_jobs(worst, pending, 1)[0]).series == "all"
    done = set(probe.pairs)
    assert without(probe, done) is None
    job = ChunkJob(campaign=campaign, chunk_id=3, pairs=tuple(pending[28:36]),
                   params={d: probe.params.get(d, {}) for d in range(14, 18)})
    rest = without(job, done)
    assert rest.pairs == tuple(pending[32:36]) and set(rest.params) == {16, 17} and rest.chunk_id == 3
    assert without(rest, done) is rest


def test_bad_executor_options_leave_no_store(tmp_path):
    campaign = parse_campaign(CAMPAIGN)
    for options, match in (({"workers": 0}, "--workers 0"), ({"workers": 2, "scheduler": "tcp://x:1"}, "drop"),
                           ({"scheduler": ""}, "--scheduler"), ({"connect_timeout": -1, "scheduler": "tcp://x:1"},
                                                                "--connect-timeout -1: must be a positive"),
                           ({"connect_timeout": 1e300, "scheduler": "tcp://x:1"},
                            "--connect-timeout 1e\\+300: at most")):
        with pytest.raises(ValueError, match=match):
            run_campaign(campaign, tmp_path / "x", executor="dask", **options)
    with pytest.raises(ValueError, match="executor 'local' takes no options"):
        run_campaign(campaign, tmp_path / "x", workers=2)
    assert not (tmp_path / "x").exists()


def test_a_scheduler_without_workers_is_refused_in_bounded_time(tmp_path):
    with LocalCluster(n_workers=0, processes=False, dashboard_address="127.0.0.1:0") as empty:
        with pytest.raises(ValueError, match="no worker joined within 0.5 s"):
            run_campaign(parse_campaign(CAMPAIGN), tmp_path / "x", executor="dask", scheduler=empty.scheduler_address,
                         worker_timeout=0.5)
    assert not (tmp_path / "x").exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("loss", ["scheduler", "workers"])
def test_a_cluster_that_goes_away_ends_the_campaign_in_bounded_time_and_resume_completes_it(setup, loss):
    """The scheduler dies (the client gives up reconnecting after connect_timeout), or every worker leaves for
    worker_timeout: a CampaignError naming the cause within seconds, what arrived stays stored, and --resume on
    another cluster completes the store with the local executor's bits."""
    root, ref, module_cluster, _ = setup
    out = root / f"vanished-{loss}"
    cluster = _own_cluster()
    # Each case's own timeout is the short one: closing the whole cluster also removes its workers.
    ex = DaskExecutor(scheduler=cluster.scheduler_address, connect_timeout=2 if loss == "scheduler" else 10,
                      worker_timeout=2 if loss == "workers" else 30)

    lost_at = []  # when the cluster went away: the bound is on the time from there, not on the start-up before

    def remove():
        deadline = time.monotonic() + 600
        while _stored(out) == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        lost_at.append(time.monotonic())
        if loss == "scheduler":
            cluster.close()
        else:
            cluster.scale(0)

    thread = threading.Thread(target=remove, daemon=True)
    thread.start()
    try:
        with pytest.raises(CampaignError, match="lost the Dask scheduler" if loss == "scheduler" else
                           "has had no worker for 2 s") as err:
            run_campaign(parse_campaign(CAMPAIGN), out, executor=ex, chunk=2, progress=False)
        assert "--resume" in str(err.value) and lost_at and time.monotonic() - lost_at[0] < 60
    finally:
        thread.join(timeout=60)
        cluster.close()
    assert 0 < _stored(out) < TOTAL
    run_campaign(parse_campaign(CAMPAIGN), out, resume=True, executor="dask",
                 scheduler=module_cluster.scheduler_address, progress=False).close()
    assert _same(_rows(out), ref)


def test_unreachable_scheduler_exits_2_with_one_line(setup):
    root = setup[0]
    address = f"tcp://127.0.0.1:{_free_port()}"  # nothing listens there
    done = subprocess.run([sys.executable, "-m", "omniadapt", "campaign", "run", "c.toml", "--out", "u",
                           "--executor", "dask", "--scheduler", address, "--connect-timeout", "1"],
                          cwd=root, env=_env(), capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and address in done.stderr and "Traceback" not in done.stderr, done.stderr
    assert not (root / "u").exists()


def test_ctrl_c_cancels_commits_what_arrived_and_prints_the_resume_command(setup):
    """Ctrl-C to the whole process group, as a terminal sends it (the LocalCluster's workers get it too): exit 130,
    whole chunks only, no traceback, the exact resume command. Resuming completes the store to the local bits (on
    the module's cluster, to spare a second LocalCluster start)."""
    root, ref, cluster = setup[:3]
    out = root / "ctrl-c"
    proc = subprocess.Popen([sys.executable, "-m", "omniadapt", "campaign", "run", "c.toml", "--out", str(out),
                             "--executor", "dask", "--workers", "2", "--chunk", "2"], cwd=root, env=_env(),
                            text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
                            preexec_fn=default_signals)
    deadline = time.monotonic() + 180
    while _stored(out) < 2 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.002)
    assert proc.poll() is None, proc.communicate()[1]
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    first = _stored(out)
    assert 2 <= first < TOTAL and first % 2 == 0, first  # whole chunks only
    assert "Traceback" not in err, err
    line = next(ln for ln in err.splitlines() if ln.startswith("resume with: "))
    assert line == (f"resume with: omniadapt campaign run c.toml --out {shlex.quote(str(out))} --resume "
                    "--executor dask --workers 2 --chunk 2")
    run_campaign(parse_campaign(CAMPAIGN), out, resume=True, executor="dask", scheduler=cluster.scheduler_address,
                 chunk=2, progress=False).close()
    assert _same(_rows(out), ref)


def test_the_local_executor_imports_no_dask():
    code = ("import sys\n"
            "from omniadapt.campaign import parse_campaign\n"
            "from omniadapt.campaign.executors import make_executor\n"
            "import omniadapt.cli.main\n"
            "make_executor('local').close()\n"
            "assert not {'dask', 'distributed'} & set(sys.modules), sorted(m for m in sys.modules if 'dask' in m)\n")
    done = subprocess.run([sys.executable, "-c", code], env=_env(), capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


class _LostFuture:
    """A future whose worker left after its result arrived: Dask then reads it "lost", and asking it for its
    exception would wait for a recomputation (forever, on a cluster without workers)."""

    status = "lost"

    def exception(self, *args, **kwargs):
        raise AssertionError("_outcome asked a lost future for its exception: that call can wait forever")


def test_an_outcome_is_decided_by_what_arrived_not_by_the_futures_status_now():
    from omniadapt.campaign.executors import ChunkResult

    campaign = parse_campaign(CAMPAIGN)
    ex = object.__new__(DaskExecutor)  # no cluster: _outcome reads only _stop
    ex._stop = False
    job = ChunkJob(campaign=campaign, chunk_id=0, pairs=((0, "proposed"),),
                   params=campaign.draw_params([0], campaign.design()), series="none")
    arrived = ChunkResult(chunk_id=0, rows=(), worker="w")
    assert ex._outcome(_LostFuture(), arrived, job, True, None) is arrived
    failed = ex._outcome(_LostFuture(), (OSError, OSError("connection reset"), None), job, True, None)
    assert failed.rows[0]["status"] == "error" and "OSError: connection reset" in failed.rows[0]["message"]
    lost = ex._outcome(_LostFuture(), None, job, True, None)
    assert lost.rows[0]["status"] == "error" and "lost" in lost.rows[0]["message"]


def test_a_worker_that_dies_while_the_cluster_starts_is_one_line(tmp_path):
    """A worker process that dies during its start-up (a preload that exits: Dask's "Nanny failed to start"):
    exit 2 with one line, none of Dask's tracebacks, and no store."""
    (tmp_path / "die.py").write_text("import os\n\n\ndef dask_setup(worker):\n    os._exit(1)\n")
    (tmp_path / "c.toml").write_text(tomli_w.dumps({**CAMPAIGN, "runs": 2}))
    env = {**_env(), "DASK_DISTRIBUTED__WORKER__PRELOAD": json.dumps([str(tmp_path / "die.py")])}
    done = subprocess.run([sys.executable, "-m", "omniadapt", "campaign", "run", "c.toml", "--out", "out",
                           "--executor", "dask", "--workers", "1"], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr
    assert "the LocalCluster of 1 Dask workers did not start" in done.stderr and "--workers" in done.stderr
    assert not (tmp_path / "out" / "campaign.sqlite").exists()
