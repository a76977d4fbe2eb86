"""How a campaign is cut into chunks, on a fake clock (no timing): chunks never leave the kernel's lanes idle and
the size recovers after a slow chunk; a MuJoCo campaign commits one run at a time; a first Ctrl-C abandons a chunk
that is still running after the grace."""

from __future__ import annotations

import dataclasses
import math
import signal
import threading
import tomllib
from pathlib import Path

import pytest

from omniadapt.campaign import error_result, open_store, parse_campaign, run_campaign, runner
from omniadapt.simulation.batch import runs_to_fill

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "campaigns"
PER_BLOCK = 0.02  # [CPU-s] the fake cost of one SoA block (its lanes on every thread) of one controller


def _example(name: str, **changes):
    with (EXAMPLES / f"{name}.toml").open("rb") as fh:
        return parse_campaign({**tomllib.load(fh), **changes})


class FakeClock:
    """An executor whose chunks cost PER_BLOCK per started block of each controller's runs (a padding lane costs
    as much as a run), in wall time multiplied by the machine's load at that moment of the fake clock."""

    def __init__(self, campaign, load, block=None, per_block=PER_BLOCK):
        self.block, self.per_block = block or runner._block(), per_block
        self.controllers = campaign.controllers
        self.load, self.now, self.cpu, self.sizes = load, 0.0, 0.0, []

    def map(self, jobs):
        for job in jobs:
            per = [sum(c == ctrl for _, c in job.pairs) for ctrl in self.controllers]
            cpu = self.per_block * sum(math.ceil(n / self.block) for n in per)
            wall = cpu * self.load(self.now)
            self.now += wall
            self.cpu += cpu
            self.sizes.append(len(job.pairs))
            yield dataclasses.replace(error_result(job, "stands in for a run"), seconds=wall)

    def close(self):
        pass


def _run(campaign, tmp_path, name, load, chunk=None, **cost) -> FakeClock:
    ex = FakeClock(campaign, load, **cost)
    run_campaign(campaign, tmp_path / name, executor=ex, chunk=chunk, progress=False).close()
    with open_store(tmp_path / name) as store:
        assert sum(store.count().values()) == campaign.n_runs
    return ex


def test_chunks_never_fall_below_a_full_kernel_and_recover_after_a_slow_chunk(tmp_path):
    """The motor-and-COM campaign on a machine whose load goes to 40 and stays there: its CPU time with the
    default chunking stays within 15 % of --chunk 128's (one block per controller), where chunks that shrank to
    one draw would cost a full block each. With a load that passes, the chunks grow back."""
    campaign = _example("motor_and_com_uncertainty", runs=2000)  # 8,000 runs: several steady chunks
    n = len(campaign.controllers)
    unit = runner.chunk_unit(campaign)
    assert unit == runs_to_fill("soa") * n  # 128 on two threads: 16 lanes each, 4 controllers

    auto = _run(campaign, tmp_path, "auto", lambda t: 40.0 if t >= 1.0 else 1.0)
    fixed = _run(campaign, tmp_path, "fixed", lambda t: 40.0 if t >= 1.0 else 1.0, chunk=unit)
    assert min(auto.sizes) >= unit and all(size % unit == 0 for size in auto.sizes[:-1]), auto.sizes
    assert auto.cpu <= 1.15 * fixed.cpu, (auto.cpu, fixed.cpu, auto.sizes)

    spike = _run(campaign, tmp_path, "spike", lambda t: 40.0 if 1.0 <= t < 20.0 else 1.0)
    steady = runner.next_chunk(unit, PER_BLOCK * n, n, unit)
    assert steady > unit  # at load 1 a chunk is several blocks per controller ...
    slow = spike.sizes.index(unit, spike.sizes.index(steady))  # ... the load brings it down to one ...
    assert max(spike.sizes[slow:]) >= steady, spike.sizes  # ... and it grows back once the load is gone


def test_next_chunk_after_a_slow_chunk_is_one_full_block_per_controller():
    n, unit = 4, 4 * runner._block()
    assert runner.next_chunk(1024, 100.0, n, unit) == unit  # not 4 runs: the kernel's lanes stay full
    assert runner.next_chunk(unit, 0.1, n, unit) == 10 * unit  # and the measured cost of full blocks sizes the next


def test_a_mujoco_campaign_commits_one_run_at_a_time(tmp_path):
    pytest.importorskip("mujoco")
    campaign = _example("mujoco_friction", runs=3)
    assert runner.campaign_kernel(campaign) == "simulate" and runner.chunk_unit(campaign) == 1
    assert runner.default_chunk(campaign) == 1  # a 40-s MuJoCo run is some 4 CPU-s: one is a chunk
    ex = _run(campaign, tmp_path, "mujoco", lambda t: 1.0, block=1, per_block=4.0)
    assert ex.sizes == [1] * campaign.n_runs


class _GraceOver:
    """threading.Timer whose interval has passed the moment it starts."""

    def __init__(self, interval, function, args=()):
        self.function, self.args, self.daemon = function, args, False

    def start(self):
        self.function(*self.args)

    def cancel(self):
        pass


def test_a_first_ctrl_c_abandons_a_chunk_still_running_after_the_grace(monkeypatch):
    """The chunk in flight here is a Python loop (as MuJoCo's is) that would run on: once the grace has passed,
    the first Ctrl-C stops it as a second one would."""
    monkeypatch.setattr(threading, "Timer", _GraceOver)
    steps = 0
    with pytest.raises(KeyboardInterrupt):
        with runner._Stop() as stop:
            signal.raise_signal(signal.SIGINT)  # the first Ctrl-C
            while steps < 10_000_000:
                steps += 1
    assert stop.requested and steps < 10_000_000


def test_a_first_ctrl_c_lets_a_chunk_that_ends_in_time_be_committed(monkeypatch):
    started = []

    class Never(_GraceOver):
        def start(self):
            started.append(True)

    monkeypatch.setattr(threading, "Timer", Never)
    with runner._Stop() as stop:
        signal.raise_signal(signal.SIGINT)
        for _ in range(1000):
            pass
    assert stop.requested and started == [True]
