"""Theorem 1 pointwise: V_dot of (31) along the true dynamics (20), and where the paper's lambda_0 breaks it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from omniadapt.analysis.theorem1 import adverse_states, lambda0_finding, lyapunov_rate, robust_inequality
from omniadapt.controllers import (
    AdaptiveGains,
    CertaintyEquivalenceAdaptive,
    PureAdaptiveLinearizing,
    SingularityFreeAdaptive,
    paper_gains,
)
from omniadapt.model import forward_dynamics, lambda0, mass_matrix, paper_robot, parameter_vector, wheel_matrix
from strategies import pose, robots, vec3

estimates = st.tuples(*[st.floats(-20, 20)] * 7).map(np.array)
a_estimates = st.tuples(*[st.floats(-1, 1)] * 3).map(np.array)
ref_triples = st.tuples(pose, vec3, vec3)


@given(robot=robots(), x=st.tuples(pose, vec3).map(np.concatenate), th=estimates, a_hat=a_estimates,
       ref=ref_triples, t=st.floats(0, 100), eps=st.sampled_from([0.0, 0.01]),
       gamma=st.floats(0.01, 10.0), k_s=st.floats(0.1, 10.0))
def test_theorem1_inequality_36_when_lambda0_is_valid(robot, x, th, a_hat, ref, t, eps, gamma, k_s):
    _check_36(robot, x, th, a_hat, ref, t, eps, gamma, k_s)


@given(robot=robots(wheel_inertia=True), x=st.tuples(pose, vec3).map(np.concatenate), th=estimates,
       a_hat=a_estimates, ref=ref_triples, t=st.floats(0, 100), eps=st.sampled_from([0.0, 0.01]),
       gamma=st.floats(0.01, 10.0), k_s=st.floats(0.1, 10.0))
def test_theorem1_inequality_36_with_wheel_inertia(robot, x, th, a_hat, ref, t, eps, gamma, k_s):
    """On the paper's balanced wheels I_w lies in theta_1 and theta_2 (folded), so Theorem 1 holds unchanged: V
    of (31) with the wheels' share of M and the folded theta obeys (36)."""
    _check_36(robot, x, th, a_hat, ref, t, eps, gamma, k_s)


def _check_36(robot, x, th, a_hat, ref, t, eps, gamma, k_s):
    gains = replace(paper_gains(), lam0=0.999 * lambda0(robot), eps=eps, k_s=k_s,
                    Gamma_a=np.array([gamma, 2 * gamma, 0.5 * gamma]), Gamma_theta=np.full(7, gamma))
    ctrl = SingularityFreeAdaptive(robot.geometry, gains)
    xc = np.concatenate([th, a_hat])
    S = x[3:] - ref[1] + gains.Lam @ (x[:3] - ref[0])
    assume(np.linalg.norm(S) >= max(eps, 1e-6))  # outside the boundary layer the law is the exact (28)
    V_dot, bound, scale = lyapunov_rate(robot, ctrl, t, x, xc, ref)
    # The four terms cancel to leave the bound; their sum carries ~1e-15 relative round-off of each.
    assert V_dot <= bound + 1e-10 * (1.0 + scale)


def test_paper_lambda0_breaks_36():
    """ERRATA 8: with lam0 = 0.1 > 0.0422 the robust term is too weak and V_dot > -k_s ||S||^2 at some states.

    The same states with a valid lam0 satisfy (36): the failure is the bound, not the test."""
    robot, rng = paper_robot(), np.random.default_rng(0)
    paper = SingularityFreeAdaptive(robot.geometry, paper_gains(eps=0.0))
    valid = SingularityFreeAdaptive(robot.geometry, paper_gains(eps=0.0, lam0=0.04))
    violations, checked = 0, 0
    for x, xc, ref in adverse_states(robot, rng, 100, 2.0 * np.eye(3)):
        V_dot, bound, scale = lyapunov_rate(robot, paper, 0.0, x, xc, ref)
        if V_dot > bound + 1e-6 * (1 + scale):  # far above round-off
            violations += 1
        V_ok, bound_ok, scale_ok = lyapunov_rate(robot, valid, 0.0, x, xc, ref)
        assert V_ok <= bound_ok + 1e-10 * (1 + scale_ok)
        checked += 1
    # With rho_bar ~ 0 the robust term supplies only sqrt(3) * 0.0422 / 0.1 = 73 % of what (35) claims.
    assert violations > 0.9 * checked, f"only {violations}/{checked} violations"


def test_lyapunov_rate_is_the_derivative_of_V_along_the_flow():
    """lyapunov_rate against a central difference of V (31) along the closed-loop vector field."""
    robot, rng = paper_robot(), np.random.default_rng(11)
    ctrl = SingularityFreeAdaptive(robot.geometry, paper_gains())
    theta, a = parameter_vector(robot), np.asarray(robot.physics.a)
    g = ctrl.gains

    def V(t, x, xc, ref_fn):
        xi_d, xi_d_dot, _ = ref_fn(t)
        S = x[3:] - xi_d_dot + g.Lam @ (x[:3] - xi_d)
        th, ah = xc[:7] - theta, xc[7:] - a
        return 0.5 * (S @ mass_matrix(x[2], robot) @ S + ah @ np.linalg.solve(g.Gamma_a, ah)
                      + th @ np.linalg.solve(g.Gamma_theta, th))

    def ref_fn(t):
        return (np.array([np.cos(t), np.sin(t), 0.1 * t]), np.array([-np.sin(t), np.cos(t), 0.1]),
                np.array([-np.cos(t), -np.sin(t), 0.0]))

    for _ in range(20):
        t = rng.uniform(0, 5)
        x, xc = rng.normal(size=6), np.concatenate([rng.uniform(0, 10, 7), rng.uniform(0.05, 0.5, 3)])
        ref = ref_fn(t)
        u = ctrl.output(t, x, xc, ref)
        dx = np.concatenate([x[3:], forward_dynamics(x[:3], x[3:], u, robot)])
        dxc = ctrl.state_derivative(t, x, xc, ref)
        h = 1e-6
        fd = (V(t + h, x + h * dx, xc + h * dxc, ref_fn) - V(t - h, x - h * dx, xc - h * dxc, ref_fn)) / (2 * h)
        V_dot, _, scale = lyapunov_rate(robot, ctrl, t, x, xc, ref)
        assert V_dot == pytest.approx(fd, abs=1e-6 * (1 + scale))  # O(h^2) truncation, O(eps/h) round-off


def test_lambda0_finding_reports_the_violation():
    robot = paper_robot()
    finding = lambda0_finding(robot, SingularityFreeAdaptive(robot.geometry, paper_gains(eps=0.0)), n_states=50)
    assert finding["violation_factor"] == pytest.approx(0.1 / 0.0422, rel=2e-3)
    assert finding["adverse_states_violating_36"] > 45
    valid = lambda0_finding(robot, SingularityFreeAdaptive(robot.geometry, paper_gains(eps=0.0, lam0=0.04)),
                            n_states=50)
    assert valid["adverse_states_violating_36"] == 0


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


# Theorem 1 extended to the robust adaptation options (controllers/robust.py): c (V_S_dot + k_s ||S||^2) + V_p_dot
# <= c sigma/2 (||x - x_hat0||^2 - ||x_tilde||^2) wherever (36) holds for (30), if the true parameters lie a band
# inside the boxes. The boxes are built around the true parameters; the estimates are drawn anywhere in them,
# often in the band where the projection acts.
fractions = st.tuples(*[st.one_of(st.floats(0, 0.06), st.floats(0, 1), st.floats(0.94, 1))] * 10).map(np.array)
options = st.fixed_dictionaries({"deadzone": st.booleans(), "theta_box": st.booleans(), "a_box": st.booleans(),
                                 "sigma": st.sampled_from([0.0, 0.05, 3.0])})


def _robust_law(cls, robot, gains, opts, widths):
    """A law whose boxes hold the true parameters with margins widths * (1 + |x|) on each side (>= the band)."""
    from omniadapt.controllers.robust import PROJECTION_BAND

    theta, a = parameter_vector(robot), np.asarray(robot.physics.a)
    lo_w, hi_w = widths[:10] * (1 + np.abs(np.r_[theta, a])), widths[10:] * (1 + np.abs(np.r_[theta, a]))
    # the true value must sit a band inside: lower margin >= band * width, i.e. lo_w >= PROJECTION_BAND (lo_w + hi_w)
    lo_w = np.maximum(lo_w, 1.01 * PROJECTION_BAND / (1 - PROJECTION_BAND) * hi_w)
    hi_w = np.maximum(hi_w, 1.01 * PROJECTION_BAND / (1 - PROJECTION_BAND) * lo_w)
    a_lo = np.maximum(a - lo_w[7:], 0.5 * a)  # a_min > 0: keep the margin by shrinking towards a / 2
    lo_w[7:] = a - a_lo
    # both margins must stay above the band (a fraction of the width): band/(1-band) lo <= hi <= (1-band)/band lo
    k = 1.01 * PROJECTION_BAND / (1 - PROJECTION_BAND)
    hi_w[7:] = np.clip(hi_w[7:], k * lo_w[7:], lo_w[7:] / k)
    th_box = (tuple(theta - lo_w[:7]), tuple(theta + hi_w[:7]))
    a_box = (tuple(a - lo_w[7:]), tuple(a + hi_w[7:]))
    gains = replace(gains, theta_hat0=np.array(th_box[0]) + 0.3 * (np.array(th_box[1]) - np.array(th_box[0])),
                    a_hat0=np.array(a_box[0]) + 0.5 * (np.array(a_box[1]) - np.array(a_box[0])))
    return cls(robot.geometry, gains, deadzone=opts["deadzone"], sigma=opts["sigma"],
               theta_bounds=th_box if opts["theta_box"] else None, a_bounds=a_box if opts["a_box"] else None)


@given(robot=robots(), x=st.tuples(pose, vec3).map(np.concatenate), frac=fractions, ref=ref_triples,
       opts=options, widths=st.tuples(*[st.floats(0.05, 3.0)] * 20).map(np.array),
       law=st.sampled_from(["proposed", "pure", "ce"]), eps=st.sampled_from([0.01, 0.2]))
def test_robust_options_keep_the_inequality_of_36(robot, x, frac, ref, opts, widths, law, eps):
    cls = {"proposed": SingularityFreeAdaptive, "pure": PureAdaptiveLinearizing,
           "ce": CertaintyEquivalenceAdaptive}[law]
    gains = replace(paper_gains(), lam0=0.999 * lambda0(robot), eps=eps, Gamma_a=np.array([0.5, 1.0, 2.0]),
                    Gamma_theta=np.array([0.1, 0.3, 1.0, 2.0, 0.5, 0.2, 1.0]))
    ctrl = _robust_law(cls, robot, gains, opts, widths)
    if law == "ce":  # its own floor a_min must not lie above a true a_i (its docstring's condition)
        ctrl = replace(ctrl, a_min=0.5 * float(np.min(robot.physics.a)))
    lo = np.r_[ctrl.theta_bounds[0] if ctrl.theta_bounds else ctrl.gains.theta_hat0 - 5,
               ctrl.a_bounds[0] if ctrl.a_bounds else 0.5 * np.asarray(robot.physics.a)]
    hi = np.r_[ctrl.theta_bounds[1] if ctrl.theta_bounds else ctrl.gains.theta_hat0 + 5,
               ctrl.a_bounds[1] if ctrl.a_bounds else 2.0 * np.asarray(robot.physics.a)]
    xc = lo + frac * (hi - lo)
    if law == "ce":
        xc[7:] = np.maximum(xc[7:], ctrl.a_min)
    S = x[3:] - ref[1] + gains.Lam @ (x[:3] - ref[0])
    if law == "proposed" and not opts["deadzone"]:
        assume(np.linalg.norm(S) >= eps)  # (36) holds for (30) outside the layer; the dead zone covers the inside
    if law == "pure":
        z = (wheel_matrix(x[2], robot) @ S) * xc[7:]
        assume(np.min(np.abs(z)) > 1e-3)  # away from the pure law's singular set
    lhs, rhs, scale = robust_inequality(robot, ctrl, 0.0, x, xc, ref)
    # Cancelling terms leave the bound: ~1e-15 relative round-off of each (the pure law's 1/z terms get 1e-9).
    assert lhs <= rhs + 1e-9 * (1.0 + scale)


def test_the_robust_inequality_is_not_vacuous():
    """The check fails where the theory says it may: a box that excludes the true parameters lets the projection
    raise V_dot, and with the dead zone the fixed-gain (36) is not what holds."""
    robot, rng = paper_robot(), np.random.default_rng(3)
    theta = parameter_vector(robot)
    wrong = SingularityFreeAdaptive(robot.geometry, paper_gains(lam0=0.04),  # box below the true m and J
                                    theta_bounds=(np.r_[-1.0, -1.0, theta[2:] - 10], np.r_[1.0, 1.0, theta[2:] + 10]))
    dz = SingularityFreeAdaptive(robot.geometry, paper_gains(lam0=0.04, eps=0.5), deadzone=True)
    broken = plain = 0
    for _ in range(300):
        x, ref = rng.normal(size=6), (rng.normal(size=3), rng.normal(size=3), rng.normal(size=3))
        xc = np.r_[theta + rng.normal(size=7), rng.uniform(0.05, 0.5, 3)]
        xc[:2] = rng.uniform(0.95, 1.0, 2)  # m_hat, J_hat in the band below the (wrong) upper bound 1
        lhs, rhs, scale = robust_inequality(robot, wrong, 0.0, x, xc, ref)
        broken += lhs > rhs + 1e-6 * (1 + scale)
        V_dot, bound, scale = lyapunov_rate(robot, dz, 0.0, x, xc, ref)
        plain += V_dot > bound + 1e-6 * (1 + scale)
        lhs, rhs, scale = robust_inequality(robot, dz, 0.0, x, xc, ref)
        assert lhs <= rhs + 1e-9 * (1 + scale)
    assert broken > 10 and plain > 10
