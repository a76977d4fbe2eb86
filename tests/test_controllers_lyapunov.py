"""Theorem 1 pointwise: V_dot of (31) along the true dynamics (20), and where the paper's lambda_0 breaks it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from omniadapt.controllers import (
    AdaptiveGains,
    CertaintyEquivalenceAdaptive,
    SingularityFreeAdaptive,
    paper_gains,
)
from omniadapt.model import forward_dynamics, lambda0, mass_matrix, paper_robot, parameter_vector
from strategies import pose, robots, vec3


def mass_matrix_rate(theta, theta_dot, robot):
    """dM/dt of (17), differentiated by hand: only the m d entries move, at rate theta_dot."""
    p = robot.physics
    s, c = np.sin(theta + p.phi), np.cos(theta + p.phi)
    md = p.m * p.d
    return theta_dot * np.array([[0, 0, -md * c], [0, 0, -md * s], [-md * c, -md * s, 0]])


def lyapunov_rate(robot, ctrl, t, x, xc, ref):
    """V_dot of (31) from the true dynamics; returns (V_dot, -k_s ||S||^2, scale of the summed terms)."""
    g = ctrl.gains
    xi_d, xi_d_dot, xi_d_ddot = ref
    u = ctrl.output(t, x, xc, ref)
    xi_ddot = forward_dynamics(x[:3], x[3:], u, robot)
    e, e_dot = x[:3] - xi_d, x[3:] - xi_d_dot
    S = e_dot + g.Lam @ e
    S_dot = xi_ddot - xi_d_ddot + g.Lam @ e_dot
    dxc = ctrl.state_derivative(t, x, xc, ref)
    a_tilde = xc[7:] - np.asarray(robot.physics.a)
    th_tilde = xc[:7] - parameter_vector(robot)
    terms = np.array([
        S @ mass_matrix(x[2], robot) @ S_dot,
        0.5 * S @ mass_matrix_rate(x[2], x[5], robot) @ S,
        a_tilde @ np.linalg.solve(g.Gamma_a, dxc[7:]),
        th_tilde @ np.linalg.solve(g.Gamma_theta, dxc[:7]),
    ])
    return terms.sum(), -g.k_s * (S @ S), np.abs(terms).sum()


estimates = st.tuples(*[st.floats(-20, 20)] * 7).map(np.array)
a_estimates = st.tuples(*[st.floats(-1, 1)] * 3).map(np.array)
ref_triples = st.tuples(pose, vec3, vec3)


@given(robot=robots(), x=st.tuples(pose, vec3).map(np.concatenate), th=estimates, a_hat=a_estimates,
       ref=ref_triples, t=st.floats(0, 100), eps=st.sampled_from([0.0, 0.01]),
       gamma=st.floats(0.01, 10.0), k_s=st.floats(0.1, 10.0))
def test_theorem1_inequality_36_when_lambda0_is_valid(robot, x, th, a_hat, ref, t, eps, gamma, k_s):
    gains = replace(paper_gains(), lam0=0.999 * lambda0(robot), eps=eps, k_s=k_s,
                    Gamma_a=np.array([gamma, 2 * gamma, 0.5 * gamma]), Gamma_theta=np.full(7, gamma))
    ctrl = SingularityFreeAdaptive(robot.geometry, gains)
    xc = np.concatenate([th, a_hat])
    S = x[3:] - ref[1] + gains.Lam @ (x[:3] - ref[0])
    assume(np.linalg.norm(S) >= max(eps, 1e-6))  # outside the boundary layer the law is the exact (28)
    V_dot, bound, scale = lyapunov_rate(robot, ctrl, t, x, xc, ref)
    # The four terms cancel to leave the bound; their sum carries ~1e-15 relative round-off of each.
    assert V_dot <= bound + 1e-10 * (1.0 + scale)


def _adverse_states(robot, rng, n):
    """States where (25) is needed most: S along the weakest eigenvector of H^T I_a H, |z| << delta so that
    rho_bar ~ 0 and u_r carries the loop, and theta_hat chosen so that Y theta_hat points along S."""
    from omniadapt.controllers.base import tracking
    from omniadapt.model import wheel_matrix

    for _ in range(n):
        xi = rng.uniform(-1, 1, 3)
        ref = (rng.uniform(-1, 1, 3), rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.2, 0.2, 3))
        H = wheel_matrix(xi[2], robot)
        weakest = np.linalg.eigh(H.T @ np.diag(robot.physics.a) @ H)[1][:, 0]
        S = rng.uniform(0.05, 1.0) * weakest
        xi_dot = S + ref[1] - 2.0 * (xi - ref[0])  # S = xi_dot - xi_d_dot + Lam e with Lam = 2 I
        x = np.concatenate([xi, xi_dot])
        Y = tracking(x, ref, np.eye(3) * 2.0, robot.geometry).Y
        th = np.linalg.pinv(Y) @ (rng.uniform(0.1, 5.0) * S)
        yield x, np.concatenate([th, rng.uniform(-1e-4, 1e-4, 3)]), ref


def test_paper_lambda0_breaks_36():
    """ERRATA 8: with lam0 = 0.1 > 0.0422 the robust term is too weak and V_dot > -k_s ||S||^2 at some states.

    The same states with a valid lam0 satisfy (36): the failure is the bound, not the test."""
    robot, rng = paper_robot(), np.random.default_rng(0)
    paper = SingularityFreeAdaptive(robot.geometry, paper_gains(eps=0.0))
    valid = SingularityFreeAdaptive(robot.geometry, paper_gains(eps=0.0, lam0=0.04))
    violations, checked = 0, 0
    for x, xc, ref in _adverse_states(robot, rng, 100):
        V_dot, bound, scale = lyapunov_rate(robot, paper, 0.0, x, xc, ref)
        if V_dot > bound + 1e-6 * (1 + scale):  # far above round-off
            violations += 1
        V_ok, bound_ok, scale_ok = lyapunov_rate(robot, valid, 0.0, x, xc, ref)
        assert V_ok <= bound_ok + 1e-10 * (1 + scale_ok)
        checked += 1
    # With rho_bar ~ 0 the robust term supplies only sqrt(3) * 0.0422 / 0.1 = 73 % of what (35) claims.
    assert violations > 0.9 * checked, f"only {violations}/{checked} violations"


@given(x=st.tuples(pose, vec3).map(np.concatenate), th=estimates, ref=ref_triples,
       a_hat=st.tuples(*[st.floats(0.02, 1.0)] * 3).map(np.array))
def test_certainty_equivalence_gives_exact_decrease(x, th, ref, a_hat):
    """The a_hat law derived in CertaintyEquivalenceAdaptive's docstring makes V_dot = -k_s ||S||^2 exactly."""
    robot = paper_robot()
    ctrl = CertaintyEquivalenceAdaptive(robot.geometry, paper_gains(a_hat0=np.full(3, 0.1)), a_min=0.01)
    V_dot, bound, scale = lyapunov_rate(robot, ctrl, 0.0, x, np.concatenate([th, a_hat]), ref)
    assert V_dot == pytest.approx(bound, abs=1e-9 * (1.0 + scale))


def test_gains_validation_names_the_field():
    base = paper_gains()
    with pytest.raises(ValueError, match="k_s = -1.0: must be > 0"):
        replace(base, k_s=-1.0)
    with pytest.raises(ValueError, match="eps = -0.1: must be >= 0"):
        replace(base, eps=-0.1)
    with pytest.raises(ValueError, match="Gamma_theta must be positive definite"):
        replace(base, Gamma_theta=np.r_[np.ones(6), -1.0])
    with pytest.raises(ValueError, match=r"theta_hat0 must have shape \(7,\)"):
        replace(base, theta_hat0=np.zeros(3))
    with pytest.raises(ValueError, match="Lam must be symmetric"):
        replace(base, Lam=np.array([[1, 1, 0], [0, 1, 0], [0, 0, 1.0]]))
    assert isinstance(base, AdaptiveGains) and base == paper_gains()
    with pytest.raises(ValueError):
        base.Lam[0, 0] = 5.0  # read-only: frozen really means frozen
