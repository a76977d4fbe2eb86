"""omniadapt's plant, controllers and closed loop as python-control systems, against simulate."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from omniadapt import (
    PAPER_INITIAL_STATE,
    CertaintyEquivalenceAdaptive,
    ComputedTorqueOracle,
    InverseKinematicsPID,
    paper_controller,
    paper_gains,
    paper_reference,
    paper_robot,
    simulate,
)
from omniadapt.model import forward_dynamics, parameter_vector

ct = pytest.importorskip("control", reason="python-control is an optional extra: pip install 'omniadapt[control]'")

from omniadapt.interop.control import STATE, U, closed_loop, controller_system, plant_system  # noqa: E402

HORIZON = 5.0


@pytest.fixture(scope="module")
def section4():
    return paper_robot(), paper_controller(), paper_reference()


def test_signals_are_named_and_connected(section4):
    robot, ctrl, ref = section4
    plant, c = plant_system(robot), controller_system(ctrl, ref)
    assert plant.input_labels == list(U) and plant.output_labels == list(STATE) and plant.nstates == 6
    assert c.input_labels == list(STATE) and c.output_labels == list(U) and c.nstates == ctrl.n_states
    loop = closed_loop(robot, ctrl, ref)
    assert loop.ninputs == 0 and loop.output_labels == [*STATE, *U] and loop.nstates == 6 + ctrl.n_states
    # the closed loop's right-hand side is the plant's and the controller's, joined
    x, xc = np.array(PAPER_INITIAL_STATE), ctrl.initial_state()
    r = ref(0.7)
    u = ctrl.output(0.7, x, xc, r)
    want = np.concatenate([x[3:], forward_dynamics(x[:3], x[3:], u, robot), ctrl.state_derivative(0.7, x, xc, r)])
    np.testing.assert_array_equal(loop.dynamics(0.7, np.concatenate([x, xc]), []), want)
    np.testing.assert_array_equal(loop.output(0.7, np.concatenate([x, xc]), []), np.concatenate([x, u]))


def test_continuous_closed_loop_matches_simulate(section4):
    robot, ctrl, ref = section4
    t = np.arange(501) * 0.01
    resp = ct.input_output_response(closed_loop(robot, ctrl, ref), t, 0.0, [PAPER_INITIAL_STATE, ctrl.initial_state()],
                                    solve_ivp_kwargs=dict(method="RK45", rtol=1e-8, atol=1e-10))
    res = simulate(robot, ctrl, ref, PAPER_INITIAL_STATE, HORIZON, output_dt=0.01)  # RK45, rtol 1e-8, atol 1e-10
    assert res.status == "ok"
    # Both integrate the same right-hand side with Dormand-Prince 5(4) at the same tolerances; the fast path's
    # own integrator differs by round-off in its step sequence, so agreement is at the 1e-8 tolerance, not ulps.
    np.testing.assert_allclose(resp.states[:6].T, res.x, rtol=0, atol=1e-6)
    np.testing.assert_allclose(resp.states[6:].T, res.xc, rtol=0, atol=1e-6)
    np.testing.assert_allclose(resp.outputs[6:].T, res.u_cmd, rtol=0, atol=1e-6 * np.max(np.abs(res.u_cmd)))
    assert np.max(np.abs(res.x[-1, :3] - ref(HORIZON)[0])) < 0.05  # a loop that tracks, not a trivial one


@pytest.mark.parametrize("make, T", [
    (lambda r: paper_controller(r.geometry), 0.01),
    # its projection in the discrete update; at T = 0.01 this law diverges (t = 0.42 s), at 0.005 it does not
    (lambda r: CertaintyEquivalenceAdaptive(r.geometry, paper_gains()), 0.005),
    (lambda r: InverseKinematicsPID(r.geometry), 0.01),  # any controller, not only the adaptive laws
    (lambda r: ComputedTorqueOracle(r, Lam=2.0, k_s=2.0), 0.01),  # no states: a static system
], ids=["proposed", "certainty_equivalence", "pid", "oracle"])
def test_sampled_closed_loop_matches_sampled_simulate(make, T):
    robot, ref = paper_robot(), paper_reference()
    ctrl = make(robot)
    t = np.arange(int(round(HORIZON / T)) + 1) * T
    resp = ct.input_output_response(closed_loop(robot, ctrl, ref, dt=T), t, 0.0,
                                    [PAPER_INITIAL_STATE, ctrl.initial_state()])
    res = simulate(robot, ctrl, ref, PAPER_INITIAL_STATE, HORIZON, mode="sampled", sample_time=T, output_dt=T)
    assert res.status == "ok"
    # the same update rule (u held, one RK4 step, Euler + projection for xc): equal to round-off
    np.testing.assert_allclose(resp.states[:6].T, res.x, rtol=0, atol=1e-6)
    np.testing.assert_allclose(resp.states[6:].T.reshape(len(t), -1), res.xc, rtol=0, atol=1e-6)
    np.testing.assert_allclose(resp.outputs[6:].T, res.u_cmd, rtol=0, atol=1e-6 * np.max(np.abs(res.u_cmd)))


def test_linearisation_on_the_circle(section4):
    """The frozen-time Jacobian at t = 0 on the circle (S = 0) with the estimates at the true theta and a.

    Derivation: at S = 0 the law's u = u_a + u_r is zero and every estimate enters it multiplied by S or H S
    (u_a = -r rho(z)/z S w with rho(z)/z ~ z/delta^2, z = H S a_hat; u_r ~ ||Y theta_hat|| H S / eps inside the
    layer), and a_hat_dot ~ rho(z)/z (H S) S w is quadratic in S. So the ten estimate columns of A vanish, and
    the a_hat rows too: ten eigenvalues at 0, and the other six those of the 6 x 6 plant block.
    """
    robot, ctrl, ref = section4
    xi_d, xi_d_dot, _ = ref(0.0)
    xc = np.concatenate([parameter_vector(robot), robot.physics.a])
    z0 = np.concatenate([xi_d, xi_d_dot, xc])
    lin = ct.linearize(closed_loop(robot, ctrl, ref), z0, [], t=0.0)
    A = lin.A

    # independent central differences of omniadapt's own closed-loop right-hand side
    def f(z):
        x, c = z[:6], z[6:]
        u = ctrl.output(0.0, x, c, ref(0.0))
        return np.concatenate([x[3:], forward_dynamics(x[:3], x[3:], u, robot), ctrl.state_derivative(0.0, x, c,
                                                                                                       ref(0.0))])
    h = 1e-6
    A_fd = np.column_stack([(f(z0 + h * e) - f(z0 - h * e)) / (2 * h) for e in np.eye(16)])
    np.testing.assert_allclose(A, A_fd, rtol=0, atol=1e-4 * np.max(np.abs(A_fd)))  # forward vs central, h = 1e-6
    assert np.max(np.abs(A[:, 6:])) < 1e-6 * np.max(np.abs(A))  # the estimate columns vanish
    assert np.max(np.abs(A[13:, :])) < 1e-6 * np.max(np.abs(A))  # and the a_hat rows
    assert np.max(np.abs(A[6:13, :6])) > 1e-3  # theta_hat_dot = Gamma_theta Y^T S is linear in S
    ev = np.linalg.eigvals(A)
    assert np.sum(np.abs(ev) < 1e-6) == 10
    np.testing.assert_allclose(np.sort_complex(ev[np.abs(ev) >= 1e-6]), np.sort_complex(np.linalg.eigvals(A[:6, :6])),
                               rtol=1e-8)
    assert np.all(ev.real < 1e-6)  # the plant block is stable there: its slowest pole is well left of 0
    assert np.max(ev.real[np.abs(ev) >= 1e-6]) < -0.5


def test_bad_arguments():
    robot, ctrl, ref = paper_robot(), paper_controller(), paper_reference()
    with pytest.raises(ValueError, match="dt = -0.1"):
        closed_loop(robot, ctrl, ref, dt=-0.1)
    with pytest.raises(ValueError, match="substeps"):
        plant_system(robot, 0.01, substeps=0)
    with pytest.raises(ValueError, match="must be an omniadapt Robot or AnalyticPlant"):
        plant_system(robot.geometry)


@pytest.mark.parametrize("dt", [0.0, 0.01])
def test_python_control_refuses_a_plant_with_motor_currents(dt):
    """plant_system's states are [xi, xi_dot]: with inductance the continuous form failed on a broadcast, and the
    discrete one restarted the currents at 0 A every sample (0.057 m/s after 10 samples where the plant reaches
    0.090 m/s); both are refused in one line."""
    robot = dataclasses.replace(paper_robot(), physics=dataclasses.replace(
        paper_robot().physics, inductance=(5e-3,) * 3, resistance=(1.0,) * 3))
    with pytest.raises(ValueError, match="plant_system: the motors have inductance") as exc:
        plant_system(robot, dt)
    assert "\n" not in str(exc.value)
    plant_system(paper_robot(), dt)  # without inductance, as before
