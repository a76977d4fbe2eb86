"""How a run's motor torques split between moving the robot and pushing the wheels against each other (N > 3).

Only H^T tau moves the body ((16)-(17)); the part of tau in the null space of H^T is an internal force between the
wheels, which a rigid model ignores and a real robot's rollers carry (docs/n-wheel.md, "How the redundant input is
allocated").
"""

from __future__ import annotations

import numpy as np

from ..model import motor_torques, wheel_matrix


def internal_force_fraction(robot, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """||(I - H H^+) tau|| / ||tau|| at each row: the share of the motor torques (18) in the null space of H^T, with
    the true motors of ``robot`` (0 for three wheels, where that null space is {0}).

    Parameters
    ----------
    robot : Robot
        The true robot of the run: its motor constants give tau = a u - b omega.
    x : (n, 6) ndarray
        States [xi, xi_dot] (``SimResult.x``).
    u : (n, N) ndarray
        Applied voltages (``SimResult.u``).

    Returns
    -------
    (n,) ndarray
        In [0, 1]; 0 where tau = 0.
    """
    x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
    out = np.zeros(len(x))
    for k in range(len(x)):
        tau = motor_torques(x[k, :3], x[k, 3:], u[k], robot)
        H = wheel_matrix(x[k, 2], robot)
        along = H @ np.linalg.lstsq(H, tau, rcond=None)[0]  # the projection of tau onto range(H)
        norm = float(np.linalg.norm(tau))
        out[k] = float(np.linalg.norm(tau - along)) / norm if norm > 0.0 else 0.0
    return out
