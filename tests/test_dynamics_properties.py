"""Structural properties P1, P2, the parametrisation (23)-(25) and physics of the model."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given
from scipy.integrate import solve_ivp

from omniadapt.model import (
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
