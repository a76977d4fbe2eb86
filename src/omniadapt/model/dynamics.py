"""Lagrange dynamics with an offset centre of mass (12), (16)-(17), and the DC-motor law (18)-(20)."""

from __future__ import annotations

import numpy as np

from .._checks import finite_scalar, vector
from .kinematics import wheel_matrix
from .robot import Robot


def _check_robot(robot: Robot) -> Robot:
    if not isinstance(robot, Robot):
        raise ValueError(f"robot = {robot!r}: the dynamics need the true robot (an omniadapt Robot)")
    return robot


def mass_matrix(theta: float, robot: Robot) -> np.ndarray:
    """Inertia matrix M(theta) of (17), shape (3, 3), symmetric positive definite (P1).

    Parameters
    ----------
    theta : float
        Heading [rad].
    robot : Robot
        The true robot (geometry and physics).

    Returns
    -------
    (3, 3) ndarray
    """
    p = _check_robot(robot).physics
    theta = finite_scalar("theta", theta)
    s, c = np.sin(theta + p.phi), np.cos(theta + p.phi)
    md = p.m * p.d
    return np.array(
        [
            [p.m, 0.0, -md * s],
            [0.0, p.m, md * c],
            [-md * s, md * c, p.J + p.m * p.d**2],
        ]
    )


def coriolis_matrix(theta: float, theta_dot: float, robot: Robot) -> np.ndarray:
    """Centripetal matrix V(theta, theta_dot) of (17), shape (3, 3); M_dot - 2V is skew (P2).

    Parameters
    ----------
    theta : float
        Heading [rad].
    theta_dot : float
        Yaw rate [rad/s].
    robot : Robot
        The true robot (geometry and physics).

    Returns
    -------
    (3, 3) ndarray
    """
    p = _check_robot(robot).physics
    theta = finite_scalar("theta", theta)
    theta_dot = finite_scalar("theta_dot", theta_dot)
    s, c = np.sin(theta + p.phi), np.cos(theta + p.phi)
    md = p.m * p.d
    V = np.zeros((3, 3))
    V[0, 2] = -md * c * theta_dot
    V[1, 2] = -md * s * theta_dot
    return V


def motor_torques(xi: np.ndarray, xi_dot: np.ndarray, u: np.ndarray, robot: Robot) -> np.ndarray:
    """Wheel torques tau_i = a_i u_i - b_i omega_i of (18), shape (N,) [N m].

    Parameters
    ----------
    xi : (3,) ndarray
        Pose [x, y, theta] in the world frame [m, m, rad].
    xi_dot : (3,) ndarray
        Its rate [m/s, m/s, rad/s].
    u : (N,) ndarray
        Motor voltages [V].
    robot : Robot
        The true robot (geometry and physics).

    Returns
    -------
    (N,) ndarray
        The torques [N m], with omega = H xi_dot / r the wheel speeds (8).
    """
    p = _check_robot(robot).physics
    n = robot.n_wheels
    xi = vector("xi", xi, 3)
    xi_dot = vector("xi_dot", xi_dot, 3)
    u = vector("u", u, n)
    omega = wheel_matrix(xi[2], robot) @ xi_dot / robot.geometry.r  # (8)
    return np.asarray(p.a) * u - np.asarray(p.b) * omega


def forward_dynamics(xi: np.ndarray, xi_dot: np.ndarray, u: np.ndarray, robot: Robot) -> np.ndarray:
    """Acceleration xi_ddot from (20): M xi_ddot + [V + H^T I_b H / r^2] xi_dot = H^T I_a u / r.

    Parameters
    ----------
    xi, xi_dot : (3,) ndarray
        Pose [x, y, theta] and its rate in the world frame [m, m, rad], [m/s, m/s, rad/s].
    u : (N,) ndarray
        Motor voltages [V].
    robot : Robot
        The true robot (geometry and physics).

    Returns
    -------
    (3,) ndarray
        xi_ddot [m/s^2, m/s^2, rad/s^2], solved with a linear solve of M, never an explicit inverse.
    """
    xi = vector("xi", xi, 3)
    xi_dot = vector("xi_dot", xi_dot, 3)
    tau = motor_torques(xi, xi_dot, u, robot)  # (18)-(19)
    H = wheel_matrix(xi[2], robot)
    rhs = H.T @ tau / robot.geometry.r - coriolis_matrix(xi[2], xi_dot[2], robot) @ xi_dot  # (16)
    return np.linalg.solve(mass_matrix(xi[2], robot), rhs)


def kinetic_energy(xi: np.ndarray, xi_dot: np.ndarray, robot: Robot) -> float:
    """Kinetic energy T of (12) [J]: translation of the centre of mass plus rotation about it.

    Parameters
    ----------
    xi : (3,) ndarray
        Pose [x, y, theta] in the world frame [m, m, rad].
    xi_dot : (3,) ndarray
        Its rate [m/s, m/s, rad/s].
    robot : Robot
        The true robot (geometry and physics).

    Returns
    -------
    float
        T [J].
    """
    p = _check_robot(robot).physics
    xi = vector("xi", xi, 3)
    xi_dot = vector("xi_dot", xi_dot, 3)
    th, thd = xi[2], xi_dot[2]
    vx = xi_dot[0] - p.d * np.sin(th + p.phi) * thd  # (3)
    vy = xi_dot[1] + p.d * np.cos(th + p.phi) * thd
    return float(0.5 * (p.m * (vx * vx + vy * vy) + p.J * thd * thd))


def motor_power(xi: np.ndarray, xi_dot: np.ndarray, u: np.ndarray, robot: Robot) -> float:
    """Mechanical power the motors deliver to the platform, sum_i tau_i omega_i [W]; equals dT/dt.

    Parameters
    ----------
    xi : (3,) ndarray
        Pose [x, y, theta] in the world frame [m, m, rad].
    xi_dot : (3,) ndarray
        Its rate [m/s, m/s, rad/s].
    u : (N,) ndarray
        Motor voltages [V].
    robot : Robot
        The true robot (geometry and physics).

    Returns
    -------
    float
        The power [W].
    """
    xi = vector("xi", xi, 3)
    omega = wheel_matrix(xi[2], robot) @ vector("xi_dot", xi_dot, 3) / robot.geometry.r
    return float(motor_torques(xi, xi_dot, u, robot) @ omega)


def friction_power(xi: np.ndarray, xi_dot: np.ndarray, robot: Robot) -> float:
    """Power dissipated by the motor constants b, omega^T I_b omega [W] (>= 0).

    Parameters
    ----------
    xi : (3,) ndarray
        Pose [x, y, theta] in the world frame [m, m, rad].
    xi_dot : (3,) ndarray
        Its rate [m/s, m/s, rad/s].
    robot : Robot
        The true robot (geometry and physics).

    Returns
    -------
    float
        The power [W], >= 0.
    """
    xi = vector("xi", xi, 3)
    omega = wheel_matrix(xi[2], robot) @ vector("xi_dot", xi_dot, 3) / robot.geometry.r
    return float(omega @ (np.asarray(robot.physics.b) * omega))
