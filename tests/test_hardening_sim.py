"""simulate / simulate_batch under hostile requests (issue 9): budgets, honest status, interrupts, small items.

Written ahead of the simulate-side work (the lead's part of issue 9): every test here is marked xfail(strict=True)
so it flips to a failure, and is then unmarked, the moment the behaviour lands. The reproducers are the issue's.
Cases that hang today run on the NumPy backend under an alarm, so that today they fail in seconds instead of
hanging (a compiled loop would not see the alarm until it returns).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tracemalloc
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import omniadapt as oa
from omniadapt import DivergenceLimits, simulate, simulate_batch

LEAD = pytest.mark.xfail(reason="lead: simulate-side hardening, issue 9", strict=True)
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


def _refused(match: str, **kwargs):
    """simulate(**kwargs) must raise ValueError naming the argument and the limit, before any work."""
    args = dict(robot=ROBOT, controller=oa.paper_controller(), reference=REF, x0=X0, t_final=60.0,
                backend="numpy")
    args.update(kwargs)
    with bounded(2.0), pytest.raises(ValueError) as info:  # refusing takes milliseconds
        simulate(**args)
    text = str(info.value)
    assert match in text and "limit" in text, text
    return text


# --- 2, 3, 6: resource budgets before work -------------------------------------------------------------------------

@LEAD
@pytest.mark.parametrize("sample_time", [1e-12, 1e-9])
def test_tiny_sample_time_is_refused_up_front(sample_time):
    _refused("sample_time", mode="sampled", sample_time=sample_time)


@LEAD
def test_huge_plant_substeps_is_refused_up_front():
    _refused("plant_substeps", mode="sampled", plant_substeps=10**7)


@LEAD
@pytest.mark.parametrize(("kwargs", "name"), [({"t_final": 1e9}, "t_final"), ({"output_dt": 1e-9}, "output_dt")],
                         ids=["t_final=1e9", "output_dt=1e-9"])
def test_output_too_large_for_memory_is_refused_not_a_memory_error(kwargs, name):
    _refused(name, **kwargs)  # today: MemoryError, 745 GiB requested


@LEAD
def test_cli_huge_t_final_exits_2_naming_t_final_and_the_limit(tmp_path):
    (tmp_path / "s.toml").write_text("[simulation]\nt_final = 1e9\n")
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.run([sys.executable, "-m", "omniadapt", "simulate", "s.toml", "--out", "o"], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert "t_final" in proc.stderr and "limit" in proc.stderr, proc.stderr


@LEAD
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


# --- 5: honest status ----------------------------------------------------------------------------------------------

@LEAD
def test_sampled_pure_adaptive_that_loses_track_is_not_ok():
    """reproduce --mode sampled: the pure adaptive law 'ok' with 2.05 m of error and 4.2 kV on the wheels."""
    pure = oa.PureAdaptiveLinearizing(ROBOT.geometry, oa.paper_controller().gains)
    res = simulate(ROBOT, pure, REF, X0, 60.0, mode="sampled")
    assert res.metrics().final_error > 1.0  # the reproducer still reproduces: finite, far off the path
    assert res.status == "lost_track", (res.status, res.message)


@LEAD
def test_cli_lost_track_exits_3_and_says_so(tmp_path):
    # 10 s: the error passes 1 m at 3 s and stays above it (2.05 m at 60 s)
    (tmp_path / "s.toml").write_text('[controller]\nkind = "pure_adaptive"\n[simulation]\nmode = "sampled"\n'
                                     "t_final = 10.0\noutput_dt = 0.1\n")
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.run([sys.executable, "-m", "omniadapt", "simulate", "s.toml", "--out", "o"], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 3, proc.stderr
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["result"]["status"] == "lost_track"


@LEAD
def test_max_steps_is_a_rate_so_a_long_healthy_run_is_ok():
    """The proposed law takes ~150 steps per simulated second on Section IV. A budget of 1,500 steps per second
    (10x that) must let 60 s through; as a fixed total (today) it stops the run at 13.8 s, 'too many steps'."""
    res = simulate(ROBOT, oa.paper_controller(), REF, X0, 60.0, limits=DivergenceLimits(max_steps=1500))
    assert res.status == "ok", res.message


@LEAD
@pytest.mark.parametrize("method", ["RK45", "DOP853", "RK23"])
def test_exact_law_chattering_on_numpy_path_ends_with_a_message_naming_max_steps(method):
    """eps = 0 on the NumPy path ran 600 s and more. With the step budget it ends as diverged, naming the budget."""
    with bounded(60.0):  # 500 per second: 3x the healthy rate (~150), far below what chattering needs
        res = simulate(ROBOT, oa.paper_controller(eps=0.0), REF, X0, 60.0, backend="numpy", method=method,
                       limits=DivergenceLimits(max_steps=500))
    assert res.status == "diverged" and res.diverged_at < 60.0
    assert "max_steps" in res.message, res.message


@LEAD
def test_diverged_run_peak_voltage_is_the_value_that_tripped_the_limit():
    """Continuous pure adaptive: the run ends because |u| passed 1e6 V, but max_abs_voltage read 13,255."""
    pure = oa.PureAdaptiveLinearizing(ROBOT.geometry, oa.paper_controller().gains)
    res = simulate(ROBOT, pure, REF, X0, 60.0)
    assert res.status == "diverged"
    m = res.metrics()
    assert m.max_abs_voltage >= DivergenceLimits().voltage, m.max_abs_voltage
    assert res.t[-1] <= res.diverged_at  # the metrics cover only the time before divergence


@LEAD
def test_run_without_rows_has_no_peak_voltage():
    pure = oa.PureAdaptiveLinearizing(ROBOT.geometry, oa.paper_gains(a_hat0=np.zeros(3)))
    res = simulate(ROBOT, pure, REF, X0, 1.0)
    assert len(res.t) == 0
    v = res.metrics().max_abs_voltage
    assert v is None or np.isnan(v), v  # not 0.0: nothing was applied because nothing was recorded


@LEAD
def test_a_non_finite_reference_is_blamed_on_the_reference():
    """A reference that returns NaN was reported as "non-finite voltage (control singularity)"."""
    def broken(t):
        p, v, a = REF(t)
        return (p * np.nan if t >= 0.5 else p), v, a

    res = simulate(ROBOT, oa.paper_controller(), broken, X0, 2.0)
    assert res.status == "diverged" and res.diverged_at >= 0.5
    assert "reference" in res.message, res.message


# --- 7: smaller items ------------------------------------------------------------------------------------------------

@LEAD
def test_sample_time_in_continuous_mode_is_rejected():
    with pytest.raises(ValueError, match="sample_time"):
        simulate(ROBOT, oa.paper_controller(), REF, X0, 1.0, mode="continuous", sample_time=0.01)


@LEAD
@pytest.mark.parametrize("chunk", [-1, 0])
def test_batch_chunk_must_be_positive(chunk):
    with pytest.raises(ValueError, match="chunk"):
        simulate_batch(ROBOT, oa.paper_controller(), REF, X0, 0.1, n_runs=2, chunk=chunk)


@LEAD
def test_empty_batch_says_it_is_empty():
    with pytest.raises(ValueError) as info:
        simulate_batch([], oa.paper_controller(), REF, X0, 0.1)
    text = str(info.value)
    assert "controller kind" not in text and any(w in text for w in ("empty", "no runs", "at least one")), text


@LEAD
def test_huge_mass_writes_no_infinite_V(tmp_path):
    robot = replace(ROBOT, physics=replace(ROBOT.physics, m=1e300))
    try:
        res = simulate(robot, oa.paper_controller(), REF, X0, 0.5, mode="sampled")
    except ValueError as exc:  # refusing such a robot, naming m, is as good
        assert "m" in str(exc)
        return
    res.to_csv(tmp_path / "run.csv")
    assert "inf" not in (tmp_path / "run.csv").read_text().lower()


@LEAD
@pytest.mark.parametrize(("kwargs", "name"), [({"controller": None}, "controller"), ({"reference": 5}, "reference"),
                                              ({"reference": "circle"}, "reference")])
def test_no_controller_or_a_non_callable_reference_is_a_value_error(kwargs, name):
    args = dict(robot=ROBOT, controller=oa.paper_controller(), reference=REF, x0=X0, t_final=0.1)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        simulate(**args)
