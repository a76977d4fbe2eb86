"""Linear parametrisation of Section III: the parameter vector (23), the regressor (24) and the bound (25)."""

from __future__ import annotations

import numpy as np

from .._checks import vector
from .dynamics import _check_robot
from .kinematics import geometry_of, wheel_matrix
from .robot import Geometry, Robot


def parameter_vector(robot: Robot) -> np.ndarray:
    """theta = [m, J + m d^2, m d cos(phi), m d sin(phi), b_1, ..., b_N] of (23), shape (4 + N,).

    For the paper's three wheels that is the 7-vector of (23).

    Parameters
    ----------
    robot : Robot
        The true robot: theta is built from its physics.

    Returns
    -------
    (4 + N,) ndarray
    """
    p = _check_robot(robot).physics
    md = p.m * p.d
    return np.array([p.m, p.J + p.m * p.d**2, md * np.cos(p.phi), md * np.sin(p.phi), *p.b])


def regressor(
    xi: np.ndarray, xi_dot: np.ndarray, psi: np.ndarray, psi_dot: np.ndarray, robot: Robot | Geometry
) -> np.ndarray:
    """Regressor Y of (24), corrected per ERRATA 5: Y theta = M psi_dot + V psi - H^T I_b H xi_dot / r^2.

    Only the known geometry (r, l, alpha) is read: a :class:`Robot` is reduced to its geometry first, so the
    result cannot depend on m, J, d, phi, a or b. V is evaluated at the measured theta_dot.

    Parameters
    ----------
    xi, xi_dot : (3,) ndarray
        Measured pose and rate [m, m, rad], [m/s, m/s, rad/s].
    psi, psi_dot : (3,) ndarray
        psi = -xi_d_dot + Lam e and its derivative (23).
    robot : Robot or Geometry
        The robot; only its known geometry is read.

    Returns
    -------
    (3, 4 + N) ndarray
    """
    g = geometry_of(robot)
    xi = vector("xi", xi, 3)
    xi_dot = vector("xi_dot", xi_dot, 3)
    psi = vector("psi", psi, 3)
    psi_dot = vector("psi_dot", psi_dot, 3)
    th, thd = xi[2], xi_dot[2]
    s, c = np.sin(th), np.cos(th)
    Y = np.zeros((3, 4 + g.n_wheels))
    # M psi_dot: m d sin(th + phi) = (m d C_phi) s + (m d S_phi) c, m d cos(th + phi) = (m d C_phi) c - (m d S_phi) s.
    Y[0, 0] = psi_dot[0]
    Y[1, 0] = psi_dot[1]
    Y[2, 1] = psi_dot[2]
    Y[0, 2] = -s * psi_dot[2]
    Y[0, 3] = -c * psi_dot[2]
    Y[1, 2] = c * psi_dot[2]
    Y[1, 3] = -s * psi_dot[2]
    Y[2, 2] = -s * psi_dot[0] + c * psi_dot[1]
    Y[2, 3] = -c * psi_dot[0] - s * psi_dot[1]
    # V psi: only column 3 of V is nonzero, -m d [C_(th+phi), S_(th+phi), 0] theta_dot.
    Y[0, 2] -= c * thd * psi[2]
    Y[0, 3] += s * thd * psi[2]
    Y[1, 2] -= s * thd * psi[2]
    Y[1, 3] -= c * thd * psi[2]
    # -H^T I_b H xi_dot / r^2 = -sum_i b_i H_i^T (H_i xi_dot) / r^2.
    H = wheel_matrix(th, g)
    Y[:, 4:] = -(H.T * (H @ xi_dot)) / g.r**2
    return Y


def lambda0(robot: Robot) -> float:
    """Smallest eigenvalue of H^T I_a H, the largest valid lambda_0 of (25).

    It does not depend on theta: H(theta) = H(0) R(theta), so H^T I_a H is similar to its value at 0
    (ERRATA 8). 0.0422 for the paper's robot, whose printed lambda_0 = 0.1 therefore violates (25).
    Negative if some a_i < 0.

    Parameters
    ----------
    robot : Robot
        The true robot: the bound needs its motor constants a.

    Returns
    -------
    float
    """
    r = _check_robot(robot)
    H = wheel_matrix(0.0, r)
    return float(np.linalg.eigvalsh(H.T @ (np.asarray(r.physics.a)[:, None] * H))[0])
