"""Lagrange dynamics with an offset centre of mass (12), (16)-(17), and the DC-motor law (18)-(20).

The wheels' spin inertia I_w (``Physics.I_w``, rotor included), which the paper neglects (assumption (13)), adds
T_w = 1/2 I_w sum_i omega_i^2 = 1/2 (I_w / r^2) xi_dot^T W xi_dot to (12), with omega = H xi_dot / r of (8) and
W(theta) = H^T H. The Lagrange equations then keep the form (16), M xi_ddot + V xi_dot = H^T tau / r, with

    M = M_(17) + (I_w / r^2) W,   V = V_(17) + (I_w / r^2) V_w,
    V_w = 1/2 [theta_dot W' + (W' xi_dot) e3^T - e3 (W' xi_dot)^T],   W' = dW/dtheta = H'^T H + H^T H',

V_w from the Christoffel symbols of W (only theta appears in W), so that M_dot - 2V stays skew (P2). For balanced
wheels (:func:`~omniadapt.model.kinematics.balanced_wheels`, the paper's among them) W = diag(N/2, N/2, N l^2) is
constant and V_w = 0; otherwise V_w depends on the whole xi_dot, not only on theta_dot.
"""

from __future__ import annotations

import numpy as np

from .._checks import finite_scalar, vector
from .kinematics import balanced_wheels, wheel_matrix, wheel_matrix_rate
from .robot import Geometry, Robot


def _check_robot(robot: Robot) -> Robot:
    if not isinstance(robot, Robot):
        raise ValueError(f"robot = {robot!r}: the dynamics need the true robot (an omniadapt Robot)")
    return robot


def mass_matrix(theta: float, robot: Robot) -> np.ndarray:
    """Inertia matrix M(theta) of (17) plus the wheels' (I_w / r^2) H^T H, shape (3, 3), symmetric positive
    definite (P1). With I_w = 0 (the paper's (13)) exactly (17).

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
    M = np.array(
        [
            [p.m, 0.0, -md * s],
            [0.0, p.m, md * c],
            [-md * s, md * c, p.J + p.m * p.d**2],
        ]
    )
    if p.I_w:
        H = wheel_matrix(theta, robot)
        M += p.I_w / robot.geometry.r**2 * (H.T @ H)  # T_w = 1/2 I_w |H xi_dot / r|^2, omega of (8)
    return M


def wheel_gram_rate(theta: float, robot: Robot | Geometry) -> np.ndarray:
    """W' = d(H^T H)/dtheta = H'^T H + H^T H', shape (3, 3): the rate of the wheels' share of M per unit
    I_w / r^2 (zero for balanced wheels).

    Parameters
    ----------
    theta : float
        Heading [rad].
    robot : Robot or Geometry
        The robot; only its known geometry is read.

    Returns
    -------
    (3, 3) ndarray
    """
    H, dH = wheel_matrix(theta, robot), wheel_matrix_rate(theta, robot)
    return dH.T @ H + H.T @ dH


def wheel_coriolis_matrix(theta: float, xi_dot: np.ndarray, robot: Robot | Geometry) -> np.ndarray:
    """V_w of the module docstring, the wheels' centripetal matrix per unit I_w / r^2, shape (3, 3):
    1/2 [theta_dot W' + (W' xi_dot) e3^T - e3 (W' xi_dot)^T] (Christoffel symbols of W = H^T H).

    Parameters
    ----------
    theta : float
        Heading [rad].
    xi_dot : (3,) ndarray
        [x_dot, y_dot, theta_dot] [m/s, m/s, rad/s].
    robot : Robot or Geometry
        The robot; only its known geometry is read.

    Returns
    -------
    (3, 3) ndarray
    """
    xi_dot = vector("xi_dot", xi_dot, 3)
    dW = wheel_gram_rate(theta, robot)
    g = dW @ xi_dot
    V = 0.5 * xi_dot[2] * dW
    V[:, 2] += 0.5 * g
    V[2, :] -= 0.5 * g
    return V


def coriolis_matrix(theta: float, theta_dot: float, robot: Robot, *, xy_dot=None) -> np.ndarray:
    """Centripetal matrix V of (17) plus the wheels' (I_w / r^2) V_w, shape (3, 3); M_dot - 2V is skew (P2).

    ``xy_dot`` = (x_dot, y_dot) is needed only when I_w > 0 on unbalanced wheels: there V_w depends on the
    whole xi_dot (module docstring). With I_w = 0 exactly V(theta, theta_dot) of (17).

    Parameters
    ----------
    theta : float
        Heading [rad].
    theta_dot : float
        Yaw rate [rad/s].
    robot : Robot
        The true robot (geometry and physics).
    xy_dot : (2,) ndarray, optional
        [x_dot, y_dot] [m/s]; needed only with I_w > 0 on unbalanced wheels.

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
    if p.I_w and not balanced_wheels(robot):
        if xy_dot is None:
            raise ValueError("coriolis_matrix: give xy_dot = (x_dot, y_dot): with I_w > 0 and unbalanced wheels "
                             "(alpha) the wheels' centripetal matrix depends on the whole xi_dot")
        xi_dot = np.append(vector("xy_dot", xy_dot, 2), theta_dot)
        V += p.I_w / robot.geometry.r**2 * wheel_coriolis_matrix(theta, xi_dot, robot)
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
    return _acceleration(xi, xi_dot, motor_torques(xi, xi_dot, u, robot), robot)  # (18)-(19)


def _acceleration(xi: np.ndarray, xi_dot: np.ndarray, tau: np.ndarray, robot: Robot) -> np.ndarray:
    """xi_ddot of (16) for the wheel torques ``tau``."""
    H = wheel_matrix(xi[2], robot)
    rhs = H.T @ tau / robot.geometry.r - coriolis_matrix(xi[2], xi_dot[2], robot, xy_dot=xi_dot[:2]) @ xi_dot  # (16)
    return np.linalg.solve(mass_matrix(xi[2], robot), rhs)


def motor_current_rate(xi: np.ndarray, xi_dot: np.ndarray, current: np.ndarray, u: np.ndarray,
                       robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """The wheel torques and the currents' rates of motors with inductance (docs/actuation.md).

    Each motor is L_i di_i/dt = u_i - R_i i_i - k_e,i omega_i with tau_i = k_t,i i_i, where k_t = a R and
    k_e = b / a make its quasi-static limit (L -> 0, i = (u - k_e omega) / R) the torque law (18),
    tau = a u - b omega. A motor with L_i = 0 follows (18) itself, its current's rate 0.

    Parameters
    ----------
    xi, xi_dot : (3,) ndarray
        Pose and its rate [m, m, rad], [m/s, m/s, rad/s].
    current : (N,) ndarray
        Motor currents i [A].
    u : (N,) ndarray
        Motor voltages [V].
    robot : Robot
        The true robot, with ``physics.inductance`` and ``resistance``.

    Returns
    -------
    tau : (N,) ndarray
        Wheel torques [N m].
    di_dt : (N,) ndarray
        Rates of the currents [A/s].
    """
    p = _check_robot(robot).physics
    a, b = np.asarray(p.a), np.asarray(p.b)
    L, R = np.asarray(p.inductance), np.asarray(p.resistance)
    omega = wheel_matrix(xi[2], robot) @ xi_dot / robot.geometry.r  # (8)
    inductive = L > 0.0
    tau = np.where(inductive, a * R * current, a * u - b * omega)  # k_t i; (18) where L = 0
    di_dt = np.where(inductive, (u - R * current - b / a * omega) / np.where(inductive, L, 1.0), 0.0)
    return tau, di_dt


def inductive_dynamics(x: np.ndarray, u: np.ndarray, robot: Robot) -> np.ndarray:
    """d/dt [xi, xi_dot, i] of the robot whose motors have inductance (:func:`motor_current_rate`).

    Parameters
    ----------
    x : (6 + N,) ndarray
        [xi, xi_dot, i]: pose, its rate and the motor currents [A].
    u : (N,) ndarray
        Motor voltages [V].
    robot : Robot
        The true robot.

    Returns
    -------
    (6 + N,) ndarray
    """
    xi, xi_dot = x[:3], x[3:6]
    tau, di_dt = motor_current_rate(xi, xi_dot, x[6:], u, robot)
    return np.concatenate([xi_dot, _acceleration(xi, xi_dot, tau, robot), di_dt])


def kinetic_energy(xi: np.ndarray, xi_dot: np.ndarray, robot: Robot) -> float:
    """Kinetic energy T of (12) [J]: translation of the centre of mass plus rotation about it, plus the wheels'
    spin 1/2 I_w sum_i omega_i^2.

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
    T = 0.5 * (p.m * (vx * vx + vy * vy) + p.J * thd * thd)
    if p.I_w:
        omega = wheel_matrix(th, robot) @ xi_dot / robot.geometry.r  # (8)
        T += 0.5 * p.I_w * float(omega @ omega)
    return float(T)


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
