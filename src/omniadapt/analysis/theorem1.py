"""Theorem 1 checked pointwise: V_dot of (31) along the true dynamics, and the lambda_0 finding (ERRATA 8)."""

from __future__ import annotations

import numpy as np

from ..controllers.base import tracking
from ..controllers.gains import theta_size
from ..model import Robot, forward_dynamics, lambda0, mass_matrix, parameter_vector, wheel_gram_rate, wheel_matrix


def mass_matrix_rate(theta: float, theta_dot: float, robot: Robot) -> np.ndarray:
    """dM/dt of (17): only the m d entries move, at rate theta_dot; with I_w > 0 also the wheels'
    (I_w / r^2) H^T H, at rate theta_dot (I_w / r^2) W' (zero for balanced wheels)."""
    p = robot.physics
    s, c = np.sin(theta + p.phi), np.cos(theta + p.phi)
    md = p.m * p.d
    rate = theta_dot * np.array([[0, 0, -md * c], [0, 0, -md * s], [-md * c, -md * s, 0]])
    if p.I_w:
        rate += theta_dot * p.I_w / robot.geometry.r**2 * wheel_gram_rate(theta, robot)
    return rate


def lyapunov_rate(robot: Robot, controller, t: float, x: np.ndarray, xc: np.ndarray, ref) -> tuple[float, float, float]:
    """(V_dot, -k_s ||S||^2, scale) at one state: V_dot of (31) from the true dynamics (20) under the controller's
    u and update laws (30). Theorem 1 claims V_dot <= -k_s ||S||^2 (36); ``scale`` is the sum of the magnitudes of
    the four terms of V_dot, the size of its round-off."""
    terms, bound = lyapunov_terms(robot, controller, t, x, xc, ref)
    return float(terms.sum()), bound, float(np.abs(terms).sum())


def lyapunov_terms(robot: Robot, controller, t: float, x: np.ndarray, xc: np.ndarray, ref) -> tuple[np.ndarray, float]:
    """The four terms of V_dot of (31), [S^T M S_dot, S^T M_dot S / 2, a_tilde^T Gamma_a^-1 a_hat_dot,
    theta_tilde^T Gamma_theta^-1 theta_hat_dot] (the first two are V_S_dot, the last two V_p_dot), and
    -k_s ||S||^2."""
    g = controller.gains
    xi_d, xi_d_dot, xi_d_ddot = (np.asarray(v, dtype=float) for v in ref)
    u = controller.output(t, x, xc, ref)
    xi_ddot = forward_dynamics(x[:3], x[3:], u, robot)
    e, e_dot = x[:3] - xi_d, x[3:] - xi_d_dot
    S = e_dot + g.Lam @ e
    S_dot = xi_ddot - xi_d_ddot + g.Lam @ e_dot
    dxc = controller.state_derivative(t, x, xc, ref)
    k = theta_size(robot.n_wheels)  # theta_hat (4 + N), then a_hat (N)
    a_tilde = xc[k:] - np.asarray(robot.physics.a)
    th_tilde = xc[:k] - parameter_vector(robot)
    terms = np.array([
        S @ mass_matrix(x[2], robot) @ S_dot,
        0.5 * S @ mass_matrix_rate(x[2], x[5], robot) @ S,
        a_tilde @ np.linalg.solve(g.Gamma_a, dxc[k:]),
        th_tilde @ np.linalg.solve(g.Gamma_theta, dxc[:k]),
    ])
    return terms, float(-g.k_s * (S @ S))


def robust_inequality(robot: Robot, controller, t: float, x: np.ndarray, xc: np.ndarray,
                      ref) -> tuple[float, float, float]:
    """(lhs, rhs, scale) of the inequality that the robust adaptation options keep (controllers/robust.py),

        c (V_S_dot + k_s ||S||^2) + V_p_dot <= c sigma / 2 (||x - x_hat0||^2 - ||x_tilde||^2),

    with V = V_S + V_p of (31), c the dead-zone factor max(0, 1 - eps/||S||) (1 without the dead zone), sigma the
    leakage, x = [theta, a] the true parameters, x_hat0 the initial estimates and x_tilde = x_hat - x. Without
    options it is (36). It holds wherever (36) holds for the law's update (30) (for the singularity-free law:
    outside the layer, lam0 obeying (25)), provided the true parameters lie a band inside any projection box."""
    terms, bound = lyapunov_terms(robot, controller, t, x, xc, ref)
    g = controller.gains
    if controller.deadzone:
        S = x[3:] - np.asarray(ref[1]) + g.Lam @ (x[:3] - np.asarray(ref[0]))
        n = float(np.linalg.norm(S))
        c = 0.0 if n <= g.eps else 1.0 - g.eps / n
    else:
        c = 1.0
    true = np.concatenate([parameter_vector(robot), robot.physics.a])
    x0 = np.concatenate([g.theta_hat0, g.a_hat0])
    rhs = c * controller.sigma / 2 * (np.sum((true - x0) ** 2) - np.sum((np.asarray(xc) - true) ** 2))
    lhs = c * (terms[0] + terms[1] - bound) + terms[2] + terms[3]
    return float(lhs), float(rhs), float(np.abs(terms).sum() + abs(bound) + abs(rhs))


def adverse_states(robot: Robot, rng: np.random.Generator, n: int, Lam: np.ndarray):
    """States where (25) matters most: S along the weakest eigenvector of H^T I_a H, |z| << delta so that
    rho_bar ~ 0 and u_r carries the loop, and theta_hat with Y theta_hat along S. Yields (x, xc, ref)."""
    for _ in range(n):
        xi = rng.uniform(-1, 1, 3)
        ref = (rng.uniform(-1, 1, 3), rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.2, 0.2, 3))
        H = wheel_matrix(xi[2], robot)
        weakest = np.linalg.eigh(H.T @ np.diag(robot.physics.a) @ H)[1][:, 0]
        S = rng.uniform(0.05, 1.0) * weakest
        xi_dot = S + ref[1] - Lam @ (xi - ref[0])  # S = xi_dot - xi_d_dot + Lam e
        x = np.concatenate([xi, xi_dot])
        Y = tracking(x, ref, Lam, robot.geometry).Y
        th = np.linalg.pinv(Y) @ (rng.uniform(0.1, 5.0) * S)
        yield x, np.concatenate([th, rng.uniform(-1e-4, 1e-4, 3)]), ref


def lambda0_finding(robot: Robot, controller, *, n_states: int = 200, seed: int = 0) -> dict[str, float]:
    """How the controller's lambda_0 compares with (25), and how often (36) then fails at adverse states."""
    rng = np.random.default_rng(seed)
    fails, worst = 0, -np.inf
    for x, xc, ref in adverse_states(robot, rng, n_states, controller.gains.Lam):
        V_dot, bound, scale = lyapunov_rate(robot, controller, 0.0, x, xc, ref)
        fails += V_dot > bound + 1e-6 * (1.0 + scale)
        worst = max(worst, (V_dot - bound) / abs(bound))
    lam_bound = lambda0(robot)
    return {"lambda0_used": controller.gains.lam0, "lambda0_bound": lam_bound,
            "violation_factor": controller.gains.lam0 / lam_bound,
            "adverse_states_checked": n_states, "adverse_states_violating_36": int(fails),
            # (V_dot + k_s ||S||^2) / (k_s ||S||^2) at its largest: > 0 breaks (36), > 1 would make V grow
            "max_excess_over_36": float(worst)}
