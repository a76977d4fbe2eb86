"""simulate / simulate_batch under hostile requests: budgets, honest status, interrupts, small items.

Cases that could hang run on the NumPy backend under an alarm, so that a
regression fails in seconds instead of hanging (a compiled loop would not see the alarm until it returns).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tracemalloc
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

import omniadapt as oa
from omniadapt import DivergenceLimits, simulate

ROBOT = oa.paper_robot()
REF = oa.paper_reference()
X0 = oa.PAPER_INITIAL_STATE
SRC = str(Path(oa.__file__).resolve().parents[1])


class Hung(Exception):
    pass


@contextmanager
def bounded(seconds: float):
    """Raise Hung if the block runs longer than ``seconds`` (a budget refuses such requests up front)."""
    def on_alarm(signum, frame):
        raise Hung(f"still running after {seconds} s: the request was not refused up front")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def test_cli_huge_t_final_exits_2_naming_t_final_and_the_limit(tmp_path):
    (tmp_path / "s.toml").write_text("[simulation]\nt_final = 1e9\n")
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.run([sys.executable, "-m", "omniadapt", "simulate", "s.toml", "--out", "o"], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert "t_final" in proc.stderr and ("limit" in proc.stderr or "budget" in proc.stderr), proc.stderr


def test_noise_is_drawn_per_chunk_not_for_the_whole_run():
    """600 s at 1 kHz with noise: drawn up front, the noise alone is 600,001 x 6 floats (28.8 MB); per chunk of
    10,000 samples it is 0.5 MB. The output (601 rows) is small, so the peak shows which one happened."""
    up_front = 600_001 * 6 * 8
    simulate(ROBOT, oa.paper_controller(), REF, X0, 2.0, mode="sampled", noise_std=(1e-3, 1e-3),
             rng=np.random.default_rng(0))  # compile and warm up outside the measurement
    tracemalloc.start()
    try:
        res = simulate(ROBOT, oa.paper_controller(), REF, X0, 600.0, mode="sampled", output_dt=1.0,
                       noise_std=(1e-3, 1e-3), rng=np.random.default_rng(0))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert res.status == "ok"
    assert peak < up_front / 4, f"peak {peak / 1e6:.1f} MB"


def test_cli_lost_track_exits_3_and_says_so(tmp_path):
    # 10 s: the error passes 1 m at 3 s and stays above it (2.05 m at 60 s)
    (tmp_path / "s.toml").write_text('[controller]\nkind = "pure_adaptive"\n[simulation]\nmode = "sampled"\n'
                                     "t_final = 10.0\noutput_dt = 0.1\n")
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.run([sys.executable, "-m", "omniadapt", "simulate", "s.toml", "--out", "o"], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 3, proc.stderr
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["result"]["status"] == "lost_track"


@pytest.mark.parametrize("method", ["RK45", "DOP853", "RK23"])
def test_exact_law_chattering_on_numpy_path_ends_with_a_message_naming_the_step_budget(method):
    """eps = 0 on the NumPy path ran 600 s and more. With the step budget (DivergenceLimits.steps_per_second, the
    issue's max_steps as a rate) it ends as diverged, naming the budget."""
    with bounded(60.0):  # 500 per second: 3x the healthy rate (~150), far below what chattering needs
        res = simulate(ROBOT, oa.paper_controller(eps=0.0), REF, X0, 60.0, backend="numpy", method=method,
                       limits=DivergenceLimits(steps_per_second=500))
    assert res.status == "diverged" and res.diverged_at < 60.0
    assert "steps_per_second" in res.message, res.message  # the message names the budget to raise


def test_run_without_rows_has_no_peak_voltage():
    pure = oa.PureAdaptiveLinearizing(ROBOT.geometry, oa.paper_gains(a_hat0=np.zeros(3)))
    res = simulate(ROBOT, pure, REF, X0, 1.0)
    assert len(res.t) == 0
    v = res.metrics().max_abs_voltage
    assert v is None or np.isnan(v), v  # not 0.0: nothing was applied because nothing was recorded


