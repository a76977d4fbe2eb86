"""The compiled fast path agrees with the NumPy reference: one right-hand side, one controller step, short runs."""

from __future__ import annotations

import numpy as np
import pytest

from omniadapt import (
    PAPER_INITIAL_STATE,
    CertaintyEquivalenceAdaptive,
    Circle,
    ComputedTorqueOracle,
    FigureEight,
    InverseKinematicsPID,
    PureAdaptiveLinearizing,
    QuinticMove,
    RotatingCircle,
    WaypointSpline,
    paper_controller,
    paper_gains,
    paper_reference,
    paper_robot,
    simulate,
)
from omniadapt.fast import ControllerStep, kernels, loops
from omniadapt.fast.encode import robot_params
from omniadapt.fast.registry import controller_params, reference_params
from omniadapt.model import Geometry, Physics, Robot, forward_dynamics

# Same formulas, different operation order (e.g. sin(theta + alpha) vs closed-form inverses): agreement to a
# few ulps of the largest term. 1e-10 relative (the bar) leaves orders of magnitude of room.
REL = 1e-10


def controllers(robot):
    g = paper_gains()
    return {
        "proposed": paper_controller(robot.geometry),
        "proposed_exact": paper_controller(robot.geometry, eps=0.0),
        "pure": PureAdaptiveLinearizing(robot.geometry, g),
        "ce": CertaintyEquivalenceAdaptive(robot.geometry, g),
        "oracle": ComputedTorqueOracle(robot, Lam=np.array([2.0, 1.0, 3.0]), k_s=2.0),
        "pid": InverseKinematicsPID(robot.geometry, kd=0.3),
    }


def _close(a, b, rel=REL):
    a, b = np.asarray(a, float), np.asarray(b, float)
    np.testing.assert_allclose(a, b, rtol=rel, atol=rel * (1.0 + np.max(np.abs(b), initial=0.0)))


def test_plant_rhs_matches_forward_dynamics(rng):
    for _ in range(200):
        robot = Robot(Geometry(r=rng.uniform(0.03, 0.2), l=rng.uniform(0.1, 0.5), alpha=tuple(rng.uniform(-3, 3, 3))),
                      Physics(m=rng.uniform(1, 20), J=rng.uniform(0.5, 20), d=rng.uniform(0, 0.4),
                              phi=rng.uniform(-3, 3), a=tuple(rng.uniform(0.05, 1, 3)), b=tuple(rng.uniform(0, 1, 3))))
        x, u = rng.normal(size=6), rng.normal(size=3) * 5
        out = np.empty(6)
        kernels.plant_rhs(robot_params(robot), x, u, out)
        _close(out, np.concatenate([x[3:], forward_dynamics(x[:3], x[3:], u, robot)]))


@pytest.mark.parametrize("name", ["proposed", "proposed_exact", "pure", "ce", "oracle", "pid"])
def test_controller_step_matches_reference(name, rng):
    robot = paper_robot()
    ctrl = controllers(robot)[name]
    step = ControllerStep(ctrl)
    for _ in range(200):
        x = rng.normal(size=6)
        xc = ctrl.initial_state() + rng.normal(size=ctrl.n_states)
        ref = (rng.normal(size=3), rng.normal(size=3), rng.normal(size=3))
        u, dxc = step(rng.uniform(0, 60), x, xc, np.concatenate(ref))
        _close(u, ctrl.output(0.0, x, xc, ref))
        _close(dxc, ctrl.state_derivative(0.0, x, xc, ref))
        diags = ctrl.diagnostics(0.0, x, xc, ref)
        assert tuple(diags) == step.diagnostic_names
        expected = np.concatenate([diags[k] for k in step.diagnostic_names])
        _close(step.diag[: len(expected)], expected)


def test_proposed_step_at_the_singular_set_is_finite():
    """z = (H S)_i a_hat_i = 0 exactly and the series branch of rho(x)/x, in both paths."""
    ctrl = paper_controller()
    step = ControllerStep(ctrl)
    ref = paper_reference()(0.0)
    x = np.concatenate([ref[0], ref[1]])  # e = 0, S = 0
    xc = ctrl.initial_state()
    u, _ = step(0.0, x, xc, np.concatenate(ref))
    assert np.all(np.isfinite(u))
    _close(u, ctrl.output(0.0, x, xc, ref))


@pytest.mark.parametrize("reference", [
    paper_reference(), Circle(radius=0.3, omega=-0.5, center=(1.0, -2.0), phase=0.4, heading=0.2),
    RotatingCircle(heading_rate=0.3), FigureEight(amplitude=0.8, omega=0.3), QuinticMove(t0=1.0, duration=4.0),
    WaypointSpline(),
], ids=lambda r: type(r).__name__)
def test_reference_kernels_match(reference):
    kern, R = reference_params(reference)
    evaluate = loops.reference_eval_for(kern.family)
    t = np.linspace(-1.0, 40.0, 997)
    p, v, a = reference.evaluate(t)
    out = np.empty(9)
    for i, ti in enumerate(t):
        evaluate(kern.index, R, ti, out)
        _close(out, np.concatenate([p[i], v[i], a[i]]))


@pytest.mark.parametrize("name", ["proposed", "pure", "ce", "oracle", "pid"])
@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_short_runs_agree(name, mode):
    """Both loops implement the same algorithm (continuous: scipy's RK45 step control, reproduced), so short
    runs agree to round-off growth: 1e-8 relative over 0.5 s of a closed loop with time constants ~0.1 s.

    The pure adaptive law sampled at 1 kHz is violently unstable near its singular set (round-off grows ~1e4
    per 10 ms from t ~ 0.03 s): it is compared over the 0.03 s before that growth, where the bar still means
    something.

    The CE projection (at a_hat_i = a_min) and the PID's clip at u_limit switch the right-hand side
    discontinuously. In continuous mode both
    paths make that switch on values that differ by round-off, so their step sequences part and agreement drops
    to the integration accuracy at a discontinuity (measured 4e-6): compared at 1e-5, without equal counts."""
    robot = paper_robot()
    ctrl = controllers(robot)[name]
    horizon = 0.03 if (name == "pure" and mode == "sampled") else 0.5
    kw = dict(mode=mode, t_final=horizon, output_dt=0.01 if horizon > 0.1 else 0.001)
    fast = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, backend="numba", **kw)
    ref = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, backend="numpy", **kw)
    assert fast.status == ref.status
    assert fast.backend == "numba" and ref.backend == "numpy"
    n = min(len(fast.t), len(ref.t))
    assert abs(len(fast.t) - len(ref.t)) <= 1
    assert n > 0
    _close(fast.t[:n], ref.t[:n], rel=1e-12)
    switching = name in ("ce", "pid") and mode == "continuous"
    rel = 1e-5 if switching else 1e-8
    _close(fast.x[:n], ref.x[:n], rel=rel)
    _close(fast.xc[:n], ref.xc[:n], rel=rel)
    _close(fast.u_cmd[:n], ref.u_cmd[:n], rel=100 * rel)  # u is ~1/a_hat times the state: less well conditioned
    if fast.status == "diverged":
        assert fast.diverged_at == pytest.approx(ref.diverged_at, rel=1e-6)
    if mode == "continuous" and not switching:
        assert fast.stats["rhs_evaluations"] == ref.stats["rhs_evaluations"]


def test_sampled_with_noise_and_saturation_agree():
    robot, ctrl = paper_robot(), paper_controller()
    kw = dict(mode="sampled", t_final=0.3, u_max=2.0, noise_std=(1e-3, 1e-2))
    a = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, rng=np.random.default_rng(5),
                 backend="numba", **kw)
    b = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, rng=np.random.default_rng(5),
                 backend="numpy", **kw)
    _close(a.x, b.x, rel=1e-8)
    assert np.max(np.abs(a.u)) <= 2.0
    assert np.max(np.abs(a.u_cmd)) > 2.0  # saturation was active


def test_unsupported_combinations_fall_back():
    robot = paper_robot()
    custom = lambda t: paper_reference()(t)  # a user's own callable: no kernel
    res = simulate(robot, paper_controller(), custom, PAPER_INITIAL_STATE, 0.05)
    assert res.backend == "numpy"
    with pytest.raises(ValueError, match="backend='numba' does not support"):
        simulate(robot, paper_controller(), custom, PAPER_INITIAL_STATE, 0.05, backend="numba")
    res = simulate(robot, paper_controller(), paper_reference(), PAPER_INITIAL_STATE, 0.05, method="DOP853")
    assert res.backend == "numpy"
    assert controller_params(object()) is None


def test_long_runs_agree_by_metrics():
    """20 s of Section IV: the chattering-free default layer keeps both paths together (measured: states
    agree to ~1e-9), so the metrics agree far inside the 1e-6 relative bar set here."""
    robot, ctrl = paper_robot(), paper_controller()
    fast = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, 20.0, backend="numba")
    ref = simulate(robot, ctrl, paper_reference(), PAPER_INITIAL_STATE, 20.0, backend="numpy")
    a, b = fast.metrics().as_dict(), ref.metrics().as_dict()
    for key in ("rms_error", "max_error", "final_error", "control_energy", "max_abs_voltage", "total_variation"):
        np.testing.assert_allclose(a[key], b[key], rtol=1e-6, err_msg=key)
    assert a["settling_time"] == pytest.approx(b["settling_time"], abs=0.011)  # one output step

