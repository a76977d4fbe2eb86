"""Kinematics of Section II-A: the wheel matrix H(theta) of (9), its inverse (10), and the map (8).

A general layout (``Geometry.from_wheels``) has H(theta) = H(0) blockdiag(R(theta)^T, 1), H(0) from the wheels'
rolling constraints (``omniadapt.model.wheels``); the paper's (9) is the symmetric case, computed as printed.
"""

from __future__ import annotations

import numpy as np

from .._checks import finite_scalar, vector
from .robot import Geometry, Robot


def geometry_of(robot: Robot | Geometry) -> Geometry:
    """The known geometry of ``robot``: a :class:`Robot` is reduced to its geometry, a :class:`Geometry` kept.

    Functions that a controller calls take their geometry through this, so they cannot read the physics.

    Parameters
    ----------
    robot : Robot or Geometry
        A robot, or a geometry on its own.

    Returns
    -------
    Geometry

    Raises
    ------
    ValueError
        If ``robot`` is neither.
    """
    if isinstance(robot, Robot):
        return robot.geometry
    if isinstance(robot, Geometry):
        return robot
    raise ValueError(f"robot = {robot!r}: must be an omniadapt Robot or Geometry")


def wheel_matrix(theta: float, robot: Robot | Geometry) -> np.ndarray:
    """H(theta) of (9): row i is [sin(theta + alpha_i), -cos(theta + alpha_i), -l] (ERRATA 2); for a general
    layout, H(0) (``Geometry.body_rows``) with its first two columns turned by theta.

    Parameters
    ----------
    theta : float
        Heading [rad].
    robot : Robot or Geometry
        The robot; only its known geometry is read.

    Returns
    -------
    ndarray, shape (N, 3)
        With omega = H xi_dot / r the wheel speeds (8).
    """
    g = geometry_of(robot)
    theta = finite_scalar("theta", theta)
    if g.layout is not None:
        H = g.body_rows()
        c, s = np.cos(theta), np.sin(theta)
        kx, ky = H[:, 0].copy(), H[:, 1].copy()
        H[:, 0] = c * kx - s * ky  # R(theta) k_i: the body-frame k_i in the world frame
        H[:, 1] = s * kx + c * ky
        return H
    ang = theta + np.asarray(g.alpha)
    return np.column_stack([np.sin(ang), -np.cos(ang), np.full(ang.shape, -g.l)])


def wheel_matrix_rate(theta: float, robot: Robot | Geometry) -> np.ndarray:
    """dH/dtheta of (9): row i is [cos(theta + alpha_i), sin(theta + alpha_i), 0], shape (N, 3); for a general
    layout, [R'(theta) k_i, 0].

    Parameters
    ----------
    theta : float
        Heading [rad].
    robot : Robot or Geometry
        The robot; only its known geometry is read.

    Returns
    -------
    (N, 3) ndarray
    """
    g = geometry_of(robot)
    theta = finite_scalar("theta", theta)
    if g.layout is not None:
        H0 = g.body_rows()
        c, s = np.cos(theta), np.sin(theta)
        kx, ky = H0[:, 0], H0[:, 1]
        return np.column_stack([-s * kx - c * ky, c * kx - s * ky, np.zeros(len(kx))])
    ang = theta + np.asarray(g.alpha)
    return np.column_stack([np.cos(ang), np.sin(ang), np.zeros(ang.shape)])


def balanced_wheels(robot: Robot | Geometry) -> bool:
    """Whether H^T H does not depend on theta: sum_i e^(j alpha_i) = 0 and sum_i e^(2j alpha_i) = 0.

    Then H^T H = diag(N/2, N/2, N l^2) (H(theta) is H(0) times a rotation), so the wheels' spin inertia adds a
    constant mass (N/2) I_w / r^2 and yaw inertia N l^2 I_w / r^2 and no centripetal term. True for N >= 3 equally
    spaced wheels, the paper's among them (to round-off: 1e-12 per wheel).

    For a general layout, with z_i = k_ix + j k_iy and q_i the third entry of row i of H(0): sum_i z_i^2 = 0 and
    sum_i z_i q_i = 0 (the xy block of H(0)^T H(0) a multiple of I, its coupling to theta zero); then
    H^T H = diag(w, w, w_theta), :func:`wheel_gram`. Tolerance: 1e-12 per wheel, relative to the rows' size.

    Parameters
    ----------
    robot : Robot or Geometry
        The robot; only its known geometry is read.

    Returns
    -------
    bool
    """
    g = geometry_of(robot)
    if g.layout is not None:
        H0 = g.body_rows()
        z = H0[:, 0] + 1j * H0[:, 1]
        size = float(np.max(np.abs(z)))
        tol = 1e-12 * len(z) * size
        return bool(abs((z * z).sum()) <= tol * size and abs((z * H0[:, 2]).sum()) <= tol * np.max(np.abs(H0[:, 2])))
    al = np.asarray(g.alpha)
    tol = 1e-12 * al.size
    return bool(abs(np.exp(1j * al).sum()) <= tol and abs(np.exp(2j * al).sum()) <= tol)


def wheel_gram(robot: Robot | Geometry) -> np.ndarray:
    """W(0) = H(0)^T H(0), shape (3, 3): the wheels' share of M per unit I_w / r^2 at theta = 0. On balanced
    wheels W(theta) = W(0) = diag(w, w, w_theta), diag(N/2, N/2, N l^2) for the form (9) (given exactly there).

    Parameters
    ----------
    robot : Robot or Geometry
        The robot; only its known geometry is read.

    Returns
    -------
    (3, 3) ndarray
    """
    g = geometry_of(robot)
    if g.layout is None and balanced_wheels(g):
        n = g.n_wheels
        return np.diag([0.5 * n, 0.5 * n, n * g.l**2])
    H0 = g.body_rows()
    return H0.T @ H0


def wheel_matrix_inverse(theta: float, robot: Robot | Geometry) -> np.ndarray:
    """H^-1(theta) of (10), corrected per ERRATA 3; the Moore-Penrose pseudo-inverse when N != 3.

    For the paper's equally spaced wheels the closed form
    [[2/3 S_th, 2/3 S_th+2pi/3, 2/3 S_th-2pi/3], [-2/3 C_th, -2/3 C_th+2pi/3, -2/3 C_th-2pi/3], [-1/(3l)]*3]
    is used; for other angles with N = 3 the exact inverse, for N > 3 the pseudo-inverse (3, N).

    Parameters
    ----------
    theta : float
        Heading [rad].
    robot : Robot or Geometry
        The robot; only its known geometry is read.

    Returns
    -------
    (3, N) ndarray
    """
    g = geometry_of(robot)
    H = wheel_matrix(theta, g)
    if g.n_wheels != 3:
        return np.linalg.pinv(H)
    al = np.asarray(g.alpha)
    if g.layout is None and np.allclose(al, [0.0, 2 * np.pi / 3, -2 * np.pi / 3], atol=1e-15):
        ang = float(theta) + al
        return np.vstack([2.0 / 3.0 * np.sin(ang), -2.0 / 3.0 * np.cos(ang), np.full(3, -1.0 / (3.0 * g.l))])
    return np.linalg.inv(H)


def wheel_speeds(theta: float, xi_dot: np.ndarray, robot: Robot | Geometry) -> np.ndarray:
    """Wheel angular velocities omega = H(theta) xi_dot / r of (8), shape (N,) [rad/s].

    Parameters
    ----------
    theta : float
        Heading [rad].
    xi_dot : (3,) ndarray
        World-frame velocity [m/s, m/s, rad/s].
    robot : Robot or Geometry
        The robot; only its known geometry is read.

    Returns
    -------
    (N,) ndarray
        omega [rad/s].
    """
    g = geometry_of(robot)
    xi_dot = vector("xi_dot", xi_dot, 3)
    return wheel_matrix(theta, g) @ xi_dot / g.r


def body_velocity(theta: float, omega: np.ndarray, robot: Robot | Geometry) -> np.ndarray:
    """World-frame velocity xi_dot = r H^-1(theta) omega, the inverse of (8) (least squares for N > 3).

    Parameters
    ----------
    theta : float
        Heading [rad].
    omega : (N,) ndarray
        Wheel angular velocities [rad/s].
    robot : Robot or Geometry
        The robot; only its known geometry is read.

    Returns
    -------
    (3,) ndarray
        xi_dot [m/s, m/s, rad/s].
    """
    g = geometry_of(robot)
    omega = vector("omega", omega, g.n_wheels)
    return g.r * (wheel_matrix_inverse(theta, g) @ omega)
