"""Linear parametrisation of Section III: the parameter vector (23), the regressor (24) and the bound (25).

The wheels' spin inertia I_w (``Physics.I_w``, 0 in the paper, assumption (13)) enters (16) linearly, as
(I_w / r^2)(W psi_dot + V_w psi) in Y theta (W = H^T H and V_w of :mod:`omniadapt.model.dynamics`): a regressor
column of known geometry, :func:`wheel_inertia_column`. For balanced wheels (the paper's among them) that column
is (N/2) Y[:, 0] + N l^2 Y[:, 1] (w Y[:, 0] + w_theta Y[:, 1] for a balanced layout of
``Geometry.from_wheels``, H^T H = diag(w, w, w_theta)), divided by r^2, so (24) already
carries I_w: it is folded into theta_1 and theta_2 (:func:`parameter_vector`), and the paper's adaptive laws
estimate it with no change. For other layouts it is a separate column (``regressor(..., wheel_inertia=True)``),
which the seven-parameter laws do not have.
"""

from __future__ import annotations

import numpy as np

from .._checks import vector
from .dynamics import _check_robot, wheel_coriolis_matrix
from .kinematics import balanced_wheels, geometry_of, wheel_gram, wheel_matrix
from .robot import Geometry, Robot


def parameter_vector(robot: Robot, *, wheel_inertia: bool = False) -> np.ndarray:
    """theta = [m, J + m d^2, m d cos(phi), m d sin(phi), b_1, ..., b_N] of (23), shape (4 + N,).

    For the paper's three wheels that is the 7-vector of (23). With I_w > 0 on balanced wheels, I_w is folded in:
    theta_1 = m + (N/2) I_w / r^2 and theta_2 = J + m d^2 + N l^2 I_w / r^2 (the module docstring says why), so
    that ``regressor(...) @ parameter_vector(robot)`` is the model's M psi_dot + V psi - H^T I_b H xi_dot / r^2.
    On unbalanced wheels no 4 + N vector can say that: a ValueError, unless ``wheel_inertia=True``.

    ``wheel_inertia=True``: [m, J + m d^2, m d cos(phi), m d sin(phi), b_1, ..., b_N, I_w], shape (5 + N,), I_w
    apart, to go with ``regressor(..., wheel_inertia=True)`` on any layout.

    Parameters
    ----------
    robot : Robot
        The true robot: theta is built from its physics.
    wheel_inertia : bool
        Append I_w as a separate last entry (any layout) instead of folding it into theta_1 and theta_2.

    Returns
    -------
    (4 + N,) ndarray, or (5 + N,) with ``wheel_inertia``
    """
    rob = _check_robot(robot)
    p, g = rob.physics, rob.geometry
    md = p.m * p.d
    theta = [p.m, p.J + p.m * p.d**2, md * np.cos(p.phi), md * np.sin(p.phi), *p.b]
    if wheel_inertia:
        return np.array([*theta, p.I_w])
    if p.I_w:
        if not balanced_wheels(g):
            raise ValueError(f"I_w = {p.I_w!r} on wheels at alpha = {g.alpha!r}: H^T H depends on theta there, so "
                             "(24) needs a column for I_w; use parameter_vector(robot, wheel_inertia=True) with "
                             "regressor(..., wheel_inertia=True)")
        k = p.I_w / g.r**2
        W = wheel_gram(g)  # H^T H = diag(w, w, w_theta): diag(N/2, N/2, N l^2) for the form (9)
        theta[0] += W[0, 0] * k
        theta[1] += W[2, 2] * k
    return np.array(theta)


def wheel_inertia_column(
    xi: np.ndarray, xi_dot: np.ndarray, psi: np.ndarray, psi_dot: np.ndarray, robot: Robot | Geometry
) -> np.ndarray:
    """The regressor column of I_w: (W psi_dot + V_w psi) / r^2 with W = H^T H and V_w at the measured xi_dot
    (:func:`omniadapt.model.wheel_coriolis_matrix`), shape (3,). Known geometry only.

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
    (3,) ndarray
    """
    g = geometry_of(robot)
    xi = vector("xi", xi, 3)
    H = wheel_matrix(xi[2], g)
    W_psi_dot = H.T @ (H @ vector("psi_dot", psi_dot, 3))
    return (W_psi_dot + wheel_coriolis_matrix(xi[2], xi_dot, g) @ vector("psi", psi, 3)) / g.r**2


def regressor(
    xi: np.ndarray, xi_dot: np.ndarray, psi: np.ndarray, psi_dot: np.ndarray, robot: Robot | Geometry, *,
    wheel_inertia: bool = False,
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
    wheel_inertia : bool
        Append :func:`wheel_inertia_column`, the column of I_w (for ``parameter_vector(robot,
        wheel_inertia=True)``); without it, I_w is carried by columns 1 and 2 (balanced wheels only).

    Returns
    -------
    (3, 4 + N) ndarray, or (3, 5 + N) with ``wheel_inertia``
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
    if wheel_inertia:
        return np.column_stack([Y, wheel_inertia_column(xi, xi_dot, psi, psi_dot, g)])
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
