"""Structural properties P1, P2, the parametrisation (23)-(25) and physics of the model."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given
from scipy.integrate import solve_ivp

from omniadapt.model import (
    balanced_wheels,
    coriolis_matrix,
    forward_dynamics,
    friction_power,
    kinetic_energy,
    lambda0,
    mass_matrix,
    motor_power,
    paper_robot,
    parameter_vector,
    regressor,
    wheel_inertia_column,
    wheel_matrix,
)
from strategies import angle, pose, rate, robots, vec3


@given(theta=angle, robot=robots())
def test_P1_mass_matrix_symmetric_positive_definite(theta, robot):
    M = mass_matrix(theta, robot)
    np.testing.assert_array_equal(M, M.T)
    # The Schur complement of the m I block is J > 0: the smallest eigenvalue is positive, not just >= 0.
    assert np.linalg.eigvalsh(M)[0] > 0.0
    assert np.linalg.det(M) == pytest.approx(robot.physics.m**2 * robot.physics.J, rel=1e-9)


@given(theta=angle, theta_dot=rate, robot=robots())
def test_P2_Mdot_minus_2V_skew(theta, theta_dot, robot):
    h = 1e-6
    # Central difference of M along theta: truncation error h^2 |M'''| ~ 1e-12 * m d, round-off 1e-16/h * m d.
    Mdot = (mass_matrix(theta + h, robot) - mass_matrix(theta - h, robot)) / (2 * h) * theta_dot
    K = Mdot - 2 * coriolis_matrix(theta, theta_dot, robot)
    scale = robot.physics.m * max(robot.physics.d, 1e-3) * max(abs(theta_dot), 1e-3)
    np.testing.assert_allclose(K + K.T, 0.0, atol=1e-8 * scale)


@given(xi=pose, xi_dot=vec3, psi=vec3, psi_dot=vec3, robot=robots())
def test_regressor_identity(xi, xi_dot, psi, psi_dot, robot):
    """ERRATA 5: Y theta = M psi_dot + V psi - H^T I_b H xi_dot / r^2."""
    Y = regressor(xi, xi_dot, psi, psi_dot, robot)
    H = wheel_matrix(xi[2], robot)
    expected = (mass_matrix(xi[2], robot) @ psi_dot + coriolis_matrix(xi[2], xi_dot[2], robot) @ psi
                - H.T @ (np.asarray(robot.physics.b) * (H @ xi_dot)) / robot.geometry.r**2)
    # Friction terms reach |xi_dot| / r^2 ~ 1e4: compare at 1e-12 relative to the largest term.
    scale = 1.0 + np.max(np.abs(Y)) * np.max(np.abs(parameter_vector(robot)))
    np.testing.assert_allclose(Y @ parameter_vector(robot), expected, atol=1e-12 * scale)


@given(xi=pose, xi_dot=vec3, robot=robots(n_wheels=4), psi=vec3, psi_dot=vec3)
def test_regressor_identity_four_wheels(xi, xi_dot, robot, psi, psi_dot):
    Y = regressor(xi, xi_dot, psi, psi_dot, robot)
    assert Y.shape == (3, 8)
    H = wheel_matrix(xi[2], robot)
    expected = (mass_matrix(xi[2], robot) @ psi_dot + coriolis_matrix(xi[2], xi_dot[2], robot) @ psi
                - H.T @ (np.asarray(robot.physics.b) * (H @ xi_dot)) / robot.geometry.r**2)
    scale = 1.0 + np.max(np.abs(Y)) * np.max(np.abs(parameter_vector(robot)))
    np.testing.assert_allclose(Y @ parameter_vector(robot), expected, atol=1e-12 * scale)


@given(xi=pose, xi_dot=vec3, u=vec3, xd=vec3, xdd=vec3, xddd=vec3, robot=robots())
def test_error_dynamics_23(xi, xi_dot, u, xd, xdd, xddd, robot):
    """(23): M S_dot = H^T I_a u / r - V S + Y theta, with S = e_dot + Lam e and psi = -xi_d_dot + Lam e."""
    Lam = np.diag([2.0, 1.5, 3.0])
    xi_d, xi_d_dot, xi_d_ddot = xd, xdd, xddd
    e, e_dot = xi - xi_d, xi_dot - xi_d_dot
    S = e_dot + Lam @ e
    psi, psi_dot = -xi_d_dot + Lam @ e, -xi_d_ddot + Lam @ e_dot
    xi_ddot = forward_dynamics(xi, xi_dot, u, robot)
    S_dot = xi_ddot - xi_d_ddot + Lam @ e_dot
    M, V = mass_matrix(xi[2], robot), coriolis_matrix(xi[2], xi_dot[2], robot)
    H = wheel_matrix(xi[2], robot)
    rhs = (H.T @ (np.asarray(robot.physics.a) * u) / robot.geometry.r - V @ S
           + regressor(xi, xi_dot, psi, psi_dot, robot) @ parameter_vector(robot))
    scale = 1.0 + np.max(np.abs(rhs)) + np.max(np.abs(M @ S_dot))
    np.testing.assert_allclose(M @ S_dot, rhs, atol=1e-12 * scale)


def test_printed_24_sign_breaks_23():
    """With the printed -M psi_dot of (24), (23) fails: the erratum is needed and the test above can fail."""
    robot, rng = paper_robot(), np.random.default_rng(1)
    xi, xi_dot, psi, psi_dot = (rng.normal(size=3) for _ in range(4))
    Y = regressor(xi, xi_dot, psi, psi_dot, robot)
    printed = (-mass_matrix(xi[2], robot) @ psi_dot + coriolis_matrix(xi[2], xi_dot[2], robot) @ psi
               - wheel_matrix(xi[2], robot).T @ (np.asarray(robot.physics.b) * (wheel_matrix(xi[2], robot)
                                                                             @ xi_dot)) / 0.08**2)
    assert np.max(np.abs(Y @ parameter_vector(robot) - printed)) > 1.0


def test_regressor_cannot_see_the_physics():
    """Y reads only the geometry: any change of m, J, d, phi, a, b leaves it bit-identical."""
    robot, rng = paper_robot(), np.random.default_rng(2)
    args = [rng.normal(size=3) for _ in range(4)]
    other = replace(robot, physics=replace(robot.physics, m=3.0, J=1.0, d=0.4, phi=2.0, a=(1, 2, 3), b=(0, 0, 0)))
    np.testing.assert_array_equal(regressor(*args, robot), regressor(*args, other))
    np.testing.assert_array_equal(regressor(*args, robot), regressor(*args, robot.geometry))


def test_parameter_vector_of_paper_robot():
    m, d, J = 8.0, 0.15, 14.0
    c = m * d * math.cos(math.pi / 4)
    np.testing.assert_allclose(parameter_vector(paper_robot()), [m, J + m * d * d, c, c, 0.2, 0.1, 0.15],
                               rtol=1e-15)


def test_lambda0_of_paper_robot_and_theta_independence():
    robot = paper_robot()
    lam = lambda0(robot)
    assert lam == pytest.approx(0.0422, abs=5e-5)  # ERRATA 8 quotes 4 digits
    for theta in np.linspace(-4, 4, 17):
        H = wheel_matrix(theta, robot)
        assert np.linalg.eigvalsh(H.T @ np.diag(robot.physics.a) @ H)[0] == pytest.approx(lam, rel=1e-12)
    assert lam < 0.1  # the paper's lambda_0 violates (25)


def _integrate(robot, x0, u, t_final, rtol=1e-12):
    def f(t, x):
        return np.concatenate([x[3:], forward_dynamics(x[:3], x[3:], u, robot)])

    return solve_ivp(f, (0.0, t_final), x0, method="DOP853", rtol=rtol, atol=1e-12, dense_output=True)


def test_energy_conserved_without_input_and_friction():
    robot = paper_robot()
    robot = replace(robot, physics=replace(robot.physics, b=(0.0, 0.0, 0.0)))
    x0 = np.array([0.2, 0.3, 0.1, 0.4, -0.2, 1.5])
    sol = _integrate(robot, x0, np.zeros(3), 10.0)
    T = [kinetic_energy(x[:3], x[3:], robot) for x in sol.y.T]
    # DOP853 at rtol 1e-12 over ~100 steps: drift of a few 1e-11 relative at most.
    assert max(abs(t - T[0]) for t in T) < 1e-9 * T[0]
    # The motion is not trivial: the COM offset couples rotation into translation.
    assert np.ptp(sol.y[3]) > 0.1


@given(xi=pose, xi_dot=vec3, u=vec3)
def test_dissipation_equals_motor_loss(xi, xi_dot, u):
    """dT/dt = sum tau_i omega_i; with u = 0 that is -omega^T I_b omega."""
    robot = paper_robot()
    h = 1e-6
    xdd = forward_dynamics(xi, xi_dot, u, robot)
    # Exact directional derivative of T along (xi_dot, xi_ddot) by central differences: O(h^2) error.
    dT = (kinetic_energy(xi + h * xi_dot, xi_dot + h * xdd, robot)
          - kinetic_energy(xi - h * xi_dot, xi_dot - h * xdd, robot)) / (2 * h)
    scale = 1.0 + abs(motor_power(xi, xi_dot, u, robot))
    assert dT == pytest.approx(motor_power(xi, xi_dot, u, robot), abs=1e-5 * scale)
    xdd0 = forward_dynamics(xi, xi_dot, np.zeros(3), robot)
    dT0 = (kinetic_energy(xi + h * xi_dot, xi_dot + h * xdd0, robot)
           - kinetic_energy(xi - h * xi_dot, xi_dot - h * xdd0, robot)) / (2 * h)
    assert dT0 == pytest.approx(-friction_power(xi, xi_dot, robot), abs=1e-5 * (1 + friction_power(xi, xi_dot, robot)))


def test_energy_balance_along_a_motion():
    """T(t) - T(0) = int motor power dt, with friction and voltages on."""
    robot, u = paper_robot(), np.array([2.0, -1.0, 0.5])
    x0 = np.array([0.0, 0.0, 0.3, 0.2, 0.1, -0.5])
    sol = _integrate(robot, x0, u, 3.0)
    t = np.linspace(0, 3.0, 3001)
    X = sol.sol(t)
    P = np.array([motor_power(x[:3], x[3:], u, robot) for x in X.T])
    work = np.sum((P[1:] + P[:-1]) / 2 * np.diff(t))  # trapezoid: O(dt^2 |P''|) ~ 1e-6
    dT = kinetic_energy(X[:3, -1], X[3:, -1], robot) - kinetic_energy(X[:3, 0], X[3:, 0], robot)
    assert dT == pytest.approx(work, abs=1e-5)


def test_pure_rotation_decouples_when_com_is_centred():
    """d = 0 and equal motors: equal voltages spin the robot on the spot; with d > 0 it drifts."""
    base = paper_robot()
    centred = replace(base, physics=replace(base.physics, d=0.0, a=(0.2,) * 3, b=(0.1,) * 3))
    x0 = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.5])
    sol = _integrate(centred, x0, np.full(3, 3.0), 5.0)
    assert np.max(np.abs(sol.y[:2])) < 1e-10
    assert np.max(np.abs(sol.y[2])) > 1.0
    offset = replace(centred, physics=replace(centred.physics, d=0.15))
    sol = _integrate(offset, x0, np.full(3, 3.0), 5.0)
    assert np.max(np.abs(sol.y[:2])) > 1e-3


# ---------------------------------------------------------------------------------------------- wheel inertia
def _with_wheel_inertia(robot, I_w, alpha=None):
    geometry = robot.geometry if alpha is None else replace(robot.geometry, alpha=alpha)
    return replace(robot, geometry=geometry, physics=replace(robot.physics, I_w=I_w))


@given(theta=angle, robot=robots(wheel_inertia=True, unbalanced=True))
def test_P1_with_wheel_inertia(theta, robot):
    """I_w adds (I_w / r^2) H^T H, positive semi-definite: M stays symmetric and above the wheel-less M."""
    M = mass_matrix(theta, robot)
    np.testing.assert_array_equal(M, M.T)
    bare = mass_matrix(theta, _with_wheel_inertia(robot, 0.0))
    assert np.linalg.eigvalsh(M - bare)[0] > -1e-12 * np.max(np.abs(M))
    assert np.linalg.eigvalsh(M)[0] > 0.0


@given(xi=pose, xi_dot=vec3, robot=robots(wheel_inertia=True, unbalanced=True))
def test_P2_Mdot_minus_2V_skew_with_wheel_inertia(xi, xi_dot, robot):
    """With the wheels' V_w (Christoffel symbols of H^T H) M_dot - 2V stays skew on any layout, where V depends
    on the whole xi_dot."""
    h = 1e-6
    theta, theta_dot = xi[2], xi_dot[2]
    Mdot = (mass_matrix(theta + h, robot) - mass_matrix(theta - h, robot)) / (2 * h) * theta_dot
    K = Mdot - 2 * coriolis_matrix(theta, theta_dot, robot, xy_dot=xi_dot[:2])
    p, g = robot.physics, robot.geometry
    scale = (p.m * max(p.d, 1e-3) + p.I_w / g.r**2) * max(float(np.max(np.abs(xi_dot))), 1e-3)
    # The central difference's round-off, ~eps |M| / h per unit theta_dot (2e-9 on a 9-kg robot's M_11 with
    # h = 1e-6), comes on top; its truncation error, h^2 |d3M/dtheta3| / 6, is far below both.
    round_off = 8 * np.finfo(float).eps * float(np.max(np.abs(mass_matrix(theta, robot)))) / h * abs(theta_dot)
    np.testing.assert_allclose(K + K.T, 0.0, atol=1e-8 * scale + round_off)


def test_coriolis_needs_the_translation_rate_on_unbalanced_wheels():
    robot = _with_wheel_inertia(paper_robot(), 0.01, alpha=(0.0, 2.0, -2.3))
    with pytest.raises(ValueError, match="give xy_dot"):
        coriolis_matrix(0.3, 1.0, robot)
    balanced = _with_wheel_inertia(paper_robot(), 0.01)
    np.testing.assert_array_equal(coriolis_matrix(0.3, 1.0, balanced), coriolis_matrix(0.3, 1.0, paper_robot()))


def _dynamics_side(xi, xi_dot, psi, psi_dot, robot):
    """M psi_dot + V psi - H^T I_b H xi_dot / r^2, the right-hand side of Y theta (ERRATA 5)."""
    H = wheel_matrix(xi[2], robot)
    return (mass_matrix(xi[2], robot) @ psi_dot + coriolis_matrix(xi[2], xi_dot[2], robot, xy_dot=xi_dot[:2]) @ psi
            - H.T @ (np.asarray(robot.physics.b) * (H @ xi_dot)) / robot.geometry.r**2)


@given(xi=pose, xi_dot=vec3, psi=vec3, psi_dot=vec3, robot=robots(wheel_inertia=True))
def test_regressor_identity_with_wheel_inertia_folded(xi, xi_dot, psi, psi_dot, robot):
    """Balanced wheels: the paper's seven columns carry I_w, folded into theta_1 and theta_2; the I_w column is
    the matching combination of columns 1 and 2."""
    Y, theta = regressor(xi, xi_dot, psi, psi_dot, robot), parameter_vector(robot)
    scale = 1.0 + np.max(np.abs(Y)) * np.max(np.abs(theta))
    np.testing.assert_allclose(Y @ theta, _dynamics_side(xi, xi_dot, psi, psi_dot, robot), atol=1e-12 * scale)
    g = robot.geometry
    column = wheel_inertia_column(xi, xi_dot, psi, psi_dot, robot)
    np.testing.assert_allclose(column, (1.5 * Y[:, 0] + 3 * g.l**2 * Y[:, 1]) / g.r**2,
                               atol=1e-12 * (1.0 + np.max(np.abs(column))))


@given(xi=pose, xi_dot=vec3, psi=vec3, psi_dot=vec3, robot=robots(wheel_inertia=True, unbalanced=True))
def test_regressor_identity_with_wheel_inertia_column(xi, xi_dot, psi, psi_dot, robot):
    """Any layout: Y with the I_w column times [theta, I_w] is the dynamics with I_w; the seven columns alone
    cannot be (parameter_vector refuses)."""
    Y = regressor(xi, xi_dot, psi, psi_dot, robot, wheel_inertia=True)
    theta = parameter_vector(robot, wheel_inertia=True)
    assert Y.shape == (3, 8) and theta.shape == (8,) and theta[-1] == robot.physics.I_w
    np.testing.assert_array_equal(Y[:, :7], regressor(xi, xi_dot, psi, psi_dot, robot.geometry))
    scale = 1.0 + np.max(np.abs(Y)) * np.max(np.abs(theta))
    np.testing.assert_allclose(Y @ theta, _dynamics_side(xi, xi_dot, psi, psi_dot, robot), atol=1e-12 * scale)
    if not balanced_wheels(robot):  # a drawn shift of 0 on every wheel leaves the layout balanced
        with pytest.raises(ValueError, match="wheel_inertia=True"):
            parameter_vector(robot)


@given(xi=pose, xi_dot=vec3, u=vec3, xd=vec3, xdd=vec3, xddd=vec3,
       robot=robots(wheel_inertia=True, unbalanced=True))
def test_error_dynamics_23_with_wheel_inertia(xi, xi_dot, u, xd, xdd, xddd, robot):
    """(23) with I_w on any layout: M S_dot = H^T I_a u / r - V S + Y theta, Y and theta with the I_w column."""
    Lam = np.diag([2.0, 1.5, 3.0])
    e, e_dot = xi - xd, xi_dot - xdd
    S = e_dot + Lam @ e
    psi, psi_dot = -xdd + Lam @ e, -xddd + Lam @ e_dot
    S_dot = forward_dynamics(xi, xi_dot, u, robot) - xddd + Lam @ e_dot
    M, V = mass_matrix(xi[2], robot), coriolis_matrix(xi[2], xi_dot[2], robot, xy_dot=xi_dot[:2])
    H = wheel_matrix(xi[2], robot)
    rhs = (H.T @ (np.asarray(robot.physics.a) * u) / robot.geometry.r - V @ S
           + regressor(xi, xi_dot, psi, psi_dot, robot, wheel_inertia=True)
           @ parameter_vector(robot, wheel_inertia=True))
    scale = 1.0 + np.max(np.abs(rhs)) + np.max(np.abs(M @ S_dot))
    np.testing.assert_allclose(M @ S_dot, rhs, atol=1e-12 * scale)


def test_parameter_vector_folds_wheel_inertia_on_the_paper_layout():
    robot = paper_robot()
    k = 0.004 / 0.08**2
    folded = parameter_vector(_with_wheel_inertia(robot, 0.004))
    np.testing.assert_allclose(folded, parameter_vector(robot) + [1.5 * k, 3 * 0.3**2 * k, 0, 0, 0, 0, 0],
                               rtol=1e-15)
    np.testing.assert_array_equal(parameter_vector(_with_wheel_inertia(robot, 0.0)), parameter_vector(robot))


def test_energy_conserved_with_wheel_inertia_on_unbalanced_wheels():
    """No input, no friction: T with the wheels' spin is conserved, on a layout where H^T H depends on theta
    (so V_w is not zero and matters)."""
    robot = _with_wheel_inertia(paper_robot(), 0.01, alpha=(0.1, 2.3, -1.9))
    robot = replace(robot, physics=replace(robot.physics, b=(0.0, 0.0, 0.0)))
    x0 = np.array([0.2, 0.3, 0.1, 0.4, -0.2, 1.5])
    sol = _integrate(robot, x0, np.zeros(3), 5.0)
    T = [kinetic_energy(x[:3], x[3:], robot) for x in sol.y.T]
    assert max(abs(t - T[0]) for t in T) < 1e-9 * T[0]  # as without I_w: DOP853 at rtol 1e-12
    # Without V_w the same motion does not conserve T: the test can fail.
    from omniadapt.model import dynamics

    def no_wheel_coriolis(theta, theta_dot, rob, *, xy_dot=None):
        return coriolis_matrix(theta, theta_dot, _with_wheel_inertia(rob, 0.0))

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(dynamics, "coriolis_matrix", no_wheel_coriolis)
        bad = _integrate(robot, x0, np.zeros(3), 5.0)
    T_bad = [kinetic_energy(x[:3], x[3:], robot) for x in bad.y.T]
    assert max(abs(t - T_bad[0]) for t in T_bad) > 1e-4 * T_bad[0]


@given(xi=pose, xi_dot=vec3, u=vec3, robot=robots(wheel_inertia=True, unbalanced=True))
def test_dissipation_equals_motor_loss_with_wheel_inertia(xi, xi_dot, u, robot):
    """dT/dt = sum tau_i omega_i with T including the wheels' spin, on any layout."""
    h = 1e-6
    xdd = forward_dynamics(xi, xi_dot, u, robot)
    dT = (kinetic_energy(xi + h * xi_dot, xi_dot + h * xdd, robot)
          - kinetic_energy(xi - h * xi_dot, xi_dot - h * xdd, robot)) / (2 * h)
    scale = 1.0 + abs(motor_power(xi, xi_dot, u, robot)) + kinetic_energy(xi, xi_dot, robot)
    assert dT == pytest.approx(motor_power(xi, xi_dot, u, robot), abs=1e-5 * scale)
