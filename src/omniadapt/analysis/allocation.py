"""How a run's motor torques split between moving the robot and pushing the wheels against each other (N > 3).

Only H^T tau moves the body ((16)-(17)); the part of tau in the null space of H^T is an internal force between the
wheels, which a rigid model ignores and a real robot's rollers carry (docs/n-wheel.md, "How the redundant input is
allocated").
"""

from __future__ import annotations

import numpy as np

from ..model import motor_torques, wheel_matrix


def internal_force_fraction(result) -> np.ndarray:
    """||(I - H H^+) tau|| / ||tau|| at each recorded row: the share of the motor torques (18) in the null space of
    H^T, with the true motors of the run's robot (0 for three wheels, where that null space is {0}).

    Parameters
    ----------
    result : SimResult
        A run; its robot's true motor constants give tau = a u - b omega.

    Returns
    -------
    (n,) ndarray
        In [0, 1]; 0 where tau = 0.
    """
    robot = result.robot
    out = np.zeros(len(result.t))
    for k in range(len(result.t)):
        xi, xi_dot = result.x[k, :3], result.x[k, 3:]
        tau = motor_torques(xi, xi_dot, result.u[k], robot)
        H = wheel_matrix(xi[2], robot)
        along = H @ np.linalg.lstsq(H, tau, rcond=None)[0]  # the projection of tau onto range(H)
        norm = float(np.linalg.norm(tau))
        out[k] = float(np.linalg.norm(tau - along)) / norm if norm > 0.0 else 0.0
    return out
