"""Divergence limits: the documented defaults, each limit tripping on its own (with the right time and reason),
and the time at which Fig. 5's pure adaptive law blows up, against an independent integration.

Messages are being unified across the backends, so they are not pinned word for word: a run is checked by its
status, its diverged_at and the *category* of its reason (which limit tripped).
"""

from __future__ import annotations

import re
from dataclasses import fields

import numpy as np
import pytest
from scipy.integrate import RK45, solve_ivp

import closed_loop
from omniadapt import (
    PAPER_INITIAL_STATE,
    DivergenceLimits,
    PureAdaptiveLinearizing,
    paper_controller,
    paper_gains,
    paper_reference,
    paper_robot,
    simulate,
)

BACKENDS = ["numba", "numpy"]
CATEGORIES = {  # which limit a message names
    "voltage": r"voltage",
    "state": r"\bstate\b",
    "min_step": r"step size|collapsed",
    "steps_per_second": r"solver steps",
}


def category(message: str) -> str:
    found = [name for name, pattern in CATEGORIES.items() if re.search(pattern, message)]
    assert len(found) == 1, f"message {message!r} names {found or 'no limit'}"
    return found[0]


def test_documented_defaults():
    d = DivergenceLimits()
    assert (d.state, d.voltage, d.min_step) == (1e6, 1e6, 1e-10)
    # The step budget (steps_per_second) and the lost-track bound are not pinned here.
    assert {f.name for f in fields(DivergenceLimits)} >= {"state", "voltage", "min_step", "steps_per_second"}


@pytest.fixture(scope="module")
def unlimited():
    """Section IV with the proposed law, every limit at its default, on a 1 ms grid: when |u| and |x| cross."""
    robot, ctrl = paper_robot(), paper_controller()
    return {(mode, backend): simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, 1.5, mode=mode,
                                      backend=backend, output_dt=1e-3)
            for mode in ("continuous", "sampled") for backend in BACKENDS}


def _crossing(t, signal, level):
    """First time a sampled signal exceeds level, linearly interpolated between grid points."""
    k = int(np.argmax(signal > level))
    assert k > 0 and signal[k] > level
    return t[k - 1] + (level - signal[k - 1]) / (signal[k] - signal[k - 1]) * (t[k] - t[k - 1])


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("mode", ["continuous", "sampled"])
@pytest.mark.parametrize(("limit", "level"), [("voltage", 15.0), ("state", 0.45)])
def test_each_limit_trips_on_its_own(unlimited, mode, backend, limit, level):
    """The proposed law on Section IV peaks at 20.1 V and tracks a 0.5 m circle: a 15 V voltage limit, or a
    0.45 state limit (|x| or |y| beyond 0.45 m), stops it where the unlimited run crosses that level.

    Sampled: the limit is checked at every sample, so diverged_at is the first sample beyond the level, exactly.
    Continuous: it is checked at the solver's stage points, so it trips inside the first step whose stages pass
    the level: the crossing lies between the last accepted state (kept as the last row) and diverged_at, one
    step apart (steps are 2-10 ms here at rtol 1e-8; measured lag of diverged_at behind the crossing 2 ms)."""
    full = unlimited[(mode, backend)]
    signal = np.max(np.abs(full.u_cmd if limit == "voltage" else full.x), axis=1)
    res = simulate(paper_robot(), paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 1.5, mode=mode,
                   backend=backend, output_dt=1e-3, limits=DivergenceLimits(**{limit: level}))
    assert res.status == "diverged"
    assert category(res.message) == limit
    if mode == "sampled":
        k = int(np.argmax(signal > level))
        assert res.diverged_at == pytest.approx(full.t[k], abs=1e-12)
        # Every sample before the one that tripped is kept. (A voltage trip also records the tripping sample; a
        # state trip, found after the plant step, does not.)
        assert len(res.t) == (k + 1 if limit == "voltage" else k)
        grid = len(res.t)
    else:
        cross = _crossing(full.t, signal, level)
        assert res.t[-1] - 1e-6 <= cross <= res.diverged_at + 1e-6
        assert res.diverged_at - res.t[-1] < 0.02
        # The grid rows before the last accepted state, then that state itself.
        grid = len(res.t) - 1
        assert grid == int(np.sum(full.t < res.t[-1] - 1e-12))
    # What was computed before is kept, unchanged: those rows are the unlimited run's.
    np.testing.assert_array_equal(res.t[:grid], full.t[:grid])
    np.testing.assert_allclose(res.x[:grid], full.x[:grid], rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.u[:grid], full.u[:grid], rtol=0, atol=1e-10)


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_a_run_that_diverges_at_its_first_evaluation_keeps_its_initial_row(mode):
    """A 0.5 V limit trips at t = 0 (the proposed law asks 1.57 V there): both backends keep the initial state as
    the one row, with its voltage, and give the same metrics (the compiled continuous loop had returned no row)."""
    runs = {be: simulate(paper_robot(), paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 0.5, mode=mode,
                         backend=be, limits=DivergenceLimits(voltage=0.5)) for be in BACKENDS}
    fast, slow = runs["numba"], runs["numpy"]
    assert fast.status == slow.status == "diverged" and fast.diverged_at == slow.diverged_at == 0.0
    assert len(fast.t) == len(slow.t) == 1
    np.testing.assert_array_equal(fast.x, slow.x)
    np.testing.assert_allclose(fast.u, slow.u, rtol=1e-12)
    mf, ms = fast.metrics(), slow.metrics()
    assert mf.rms_error == ms.rms_error and mf.max_abs_voltage == pytest.approx(ms.max_abs_voltage, rel=1e-12)


def _rk45_steps(n: int) -> list[float]:
    """Where SciPy's RK45 ends its first n steps on Section IV at the default tolerances (rtol 1e-8, atol 1e-10)."""
    ctrl = paper_controller()
    f = closed_loop.rhs(paper_robot(), ctrl, paper_reference())
    solver = RK45(f, 0.0, np.concatenate([PAPER_INITIAL_STATE, ctrl.initial_state()]), 1.0, rtol=1e-8, atol=1e-10)
    out = []
    for _ in range(n):
        solver.step()
        out.append(float(solver.t))
    return out


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(("limit", "value"), [("min_step", 1e-2), ("steps_per_second", 1.0), ("steps_per_second", 5.0)])
def test_solver_limits_trip_on_their_own(backend, limit, value):
    """min_step above the first step size stops the run after its first step (SciPy's RK45 on the same problem
    ends it at 2.7 ms). A budget of s steps per simulated second stops it after the first step k with
    k > s (t_k + 1 s): for s = 1 the 2nd step, for s = 5 the 6th. Each with that limit named."""
    steps = _rk45_steps(8)
    if limit == "min_step":
        expected = steps[0]
    else:
        expected = next(t for k, t in enumerate(steps, start=1) if k > value * (t + 1.0))
    res = simulate(paper_robot(), paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 1.0,
                   backend=backend, limits=DivergenceLimits(**{limit: value}))
    assert res.status == "diverged" and category(res.message) == limit
    assert res.diverged_at == pytest.approx(expected, rel=1e-12)
    assert res.t[0] == 0.0 and res.t[-1] == res.diverged_at  # the initial row ... the last accepted state


def test_defaults_do_not_trip_on_section4(unlimited):
    for res in unlimited.values():
        assert res.status == "ok"


@pytest.fixture(scope="module")
def pure_singular_time():
    """When (H S)_2 a_hat_2 of the pure law reaches 0 on Section IV, by an independent DOP853 integration at
    rtol 1e-12 of the same closed loop (no omniadapt.simulate): it creeps towards the singular set and stops
    when the step falls below the spacing of floats, at t* = 0.0126154868 s (measured)."""
    robot = paper_robot()
    ctrl = PureAdaptiveLinearizing(robot.geometry, paper_gains())
    ref = paper_reference()
    z0 = np.concatenate([PAPER_INITIAL_STATE, ctrl.initial_state()])
    sol = solve_ivp(closed_loop.rhs(robot, ctrl, ref), (0.0, 0.1), z0, method="DOP853",
                    rtol=1e-12, atol=1e-14)
    assert sol.status == -1  # the integrator cannot pass the singularity
    x_end, xc_end = sol.y[:6, -1], sol.y[6:, -1]
    z = ctrl.diagnostics(sol.t[-1], x_end, xc_end, ref(sol.t[-1]))["z"]
    assert np.min(np.abs(z)) < 1e-8  # it stopped at the singular set z_i = 0, not elsewhere
    return float(sol.t[-1])


@pytest.mark.parametrize("backend", BACKENDS)
def test_pure_adaptive_diverges_at_its_singular_time(backend, pure_singular_time):
    """Fig. 5: the pure law's voltage passes the 1e6 V limit at the singular time t* ~ 0.0126 s.

    Tolerance 1e-6 s: near t* |u| grows like 1/z with z -> 0 so fast (|u| > 8e6 V within 1e-15 s of t*) that the
    trip time equals t* to the integration accuracy; measured |diverged_at - t*| = 9e-10 s at rtol 1e-8. The
    reason must be the voltage limit: with the limit raised (e.g. to 1e12) the run instead stops on a collapsed
    step a fraction of a nanosecond later, which this category check tells apart."""
    robot = paper_robot()
    res = simulate(robot, PureAdaptiveLinearizing(robot.geometry, paper_gains()), paper_reference(),
                   PAPER_INITIAL_STATE, 10.0, backend=backend)
    assert pure_singular_time == pytest.approx(0.0126, abs=1e-4)  # the measured 0.0126 s
    assert res.status == "diverged"
    assert category(res.message) == "voltage"
    assert res.diverged_at == pytest.approx(pure_singular_time, abs=1e-6)
    assert res.t[-1] <= res.diverged_at and np.all(np.isfinite(res.u))
