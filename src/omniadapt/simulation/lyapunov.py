"""The Lyapunov function V of (31), evaluated with the true parameters (only the simulator knows them)."""

from __future__ import annotations

import numpy as np

from ..controllers.base import state_index
from ..controllers.gains import AdaptiveGains, theta_size
from ..model import Robot, balanced_wheels, parameter_vector


def lyapunov_series(robot: Robot, controller, x: np.ndarray, xc: np.ndarray, xi_d: np.ndarray,
                    xi_d_dot: np.ndarray) -> np.ndarray | None:
    """V(t) = (S^T M S + a_tilde^T Gamma_a^-1 a_tilde + theta_tilde^T Gamma_theta^-1 theta_tilde)/2 (31).

    The sliding surface needs the controller's Lam (its ``gains.Lam``, or ``Lam``); the estimate terms are
    added for the states named theta_hat_* and a_hat_* (STATE_NAMES). None for a controller without a sliding
    surface, or where V overflows a float (absurd physical parameters). The wheels' spin inertia I_w adds
    (I_w / r^2) |H S|^2 / 2 to S^T M S / 2; on unbalanced wheels with I_w > 0 a seven-parameter law has no true
    theta (:func:`~omniadapt.model.parameter_vector`), so V is None there for a law with estimates.
    """
    gains = getattr(controller, "gains", None)
    Lam = gains.Lam if isinstance(gains, AdaptiveGains) else getattr(controller, "Lam", None)
    if Lam is None:
        return None
    S = x[:, 3:] - xi_d_dot + (x[:, :3] - xi_d) @ np.asarray(Lam).T
    p = robot.physics
    md = p.m * p.d
    ang = x[:, 2] + p.phi
    with np.errstate(over="ignore", invalid="ignore"):
        # S^T M S with M of (17), expanded so that a whole run is one vectorised expression.
        V = 0.5 * (p.m * (S[:, 0] ** 2 + S[:, 1] ** 2) + (p.J + p.m * p.d**2) * S[:, 2] ** 2
                   + 2.0 * md * S[:, 2] * (-np.sin(ang) * S[:, 0] + np.cos(ang) * S[:, 1]))
        if p.I_w:
            g = robot.geometry
            if g.layout is None:
                wheel = x[:, 2, None] + np.asarray(g.alpha)  # H S of (9), every sample and wheel at once
                HS = np.sin(wheel) * S[:, :1] - np.cos(wheel) * S[:, 1:2] - g.l * S[:, 2:]
            else:  # H(theta) = H(0) blockdiag(R(theta)^T, 1): turn S into the body frame instead
                c, s = np.cos(x[:, 2]), np.sin(x[:, 2])
                S_body = np.column_stack([c * S[:, 0] + s * S[:, 1], -s * S[:, 0] + c * S[:, 1], S[:, 2]])
                HS = S_body @ g.body_rows().T
            V += 0.5 * p.I_w / g.r**2 * np.einsum("ni,ni->n", HS, HS)
        th, a = state_index(controller, "theta_hat_"), state_index(controller, "a_hat_")
        n = robot.n_wheels
        if isinstance(gains, AdaptiveGains) and len(th) == theta_size(n) and len(a) == n:
            if p.I_w and not balanced_wheels(robot):
                return None
            th_err = xc[:, th] - parameter_vector(robot)
            a_err = xc[:, a] - np.asarray(robot.physics.a)
            V += 0.5 * np.einsum("ni,ni->n", th_err, np.linalg.solve(gains.Gamma_theta, th_err.T).T)
            V += 0.5 * np.einsum("ni,ni->n", a_err, np.linalg.solve(gains.Gamma_a, a_err.T).T)
    return V if np.all(np.isfinite(V)) else None
