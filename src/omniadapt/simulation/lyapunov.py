"""The Lyapunov function V of (31), evaluated with the true parameters (only the simulator knows them)."""

from __future__ import annotations

import numpy as np

from ..controllers import ComputedTorqueOracle
from ..controllers.gains import AdaptiveGains
from ..model import Robot, parameter_vector


def lyapunov_series(robot: Robot, controller, x: np.ndarray, xc: np.ndarray, xi_d: np.ndarray,
                    xi_d_dot: np.ndarray) -> np.ndarray | None:
    """V(t) = (S^T M S + a_tilde^T Gamma_a^-1 a_tilde + theta_tilde^T Gamma_theta^-1 theta_tilde)/2 (31).

    For the oracle only S^T M S / 2 (it has no estimates); None for controllers without a sliding surface.
    """
    gains = getattr(controller, "gains", None)
    if isinstance(gains, AdaptiveGains):
        Lam = gains.Lam
    elif isinstance(controller, ComputedTorqueOracle):
        Lam = controller.Lam
    else:
        return None
    S = x[:, 3:] - xi_d_dot + (x[:, :3] - xi_d) @ Lam.T
    p = robot.physics
    md = p.m * p.d
    ang = x[:, 2] + p.phi
    # S^T M S with M of (17), expanded so that a whole run is one vectorised expression.
    V = 0.5 * (p.m * (S[:, 0] ** 2 + S[:, 1] ** 2) + (p.J + p.m * p.d**2) * S[:, 2] ** 2
               + 2.0 * md * S[:, 2] * (-np.sin(ang) * S[:, 0] + np.cos(ang) * S[:, 1]))
    if isinstance(gains, AdaptiveGains) and xc.shape[1] == 10:
        th_err = xc[:, :7] - parameter_vector(robot)
        a_err = xc[:, 7:] - np.asarray(robot.physics.a)
        V += 0.5 * np.einsum("ni,ni->n", th_err, np.linalg.solve(gains.Gamma_theta, th_err.T).T)
        V += 0.5 * np.einsum("ni,ni->n", a_err, np.linalg.solve(gains.Gamma_a, a_err.T).T)
    return V
