"""The N-wheel law (docs/n-wheel.md): the inequality (N36) at 10,000 random states of random N-wheel robots,
checked against an independent, vectorised evaluation of the law and of the true dynamics (20); and the
N-wheel baselines and refusals."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from omniadapt.controllers import (
    AdaptiveGains,
    CertaintyEquivalenceAdaptive,
    ComputedTorqueOracle,
    InverseKinematicsPID,
    PureAdaptiveLinearizing,
    SingularityFreeAdaptive,
    SingularityFreeN,
    paper_gains,
)
from omniadapt.controllers.singularity_free_n import power_shares
from omniadapt.model import Geometry, Physics, Robot, forward_dynamics, lambda0, paper_robot, regressor, wheel_matrix

DESIGNS, STATES = 20, 500  # 10,000 states in all
RHO_OVER_X_MAX = 0.6382  # max_x rho(x)/x = 0.63817.../delta, at x = 1.1209 delta (P6)


def _design(rng: np.random.Generator):
    """A random robot with N = 3..6 wheels up to 0.4 rad off equal spacing, and a law whose lam0 obeys (25)."""
    n = int(rng.integers(3, 7))
    alpha = tuple(2 * math.pi * k / n + rng.uniform(-0.4, 0.4) for k in range(n))
    geom = Geometry(r=rng.uniform(0.03, 0.2), l=rng.uniform(0.1, 0.6), alpha=alpha)
    phys = Physics(m=rng.uniform(1, 30), J=rng.uniform(0.5, 30), d=rng.uniform(0, 0.4), phi=rng.uniform(-4, 4),
                   a=tuple(rng.uniform(0.05, 1.0, n)), b=tuple(rng.uniform(0, 0.5, n)))
    robot = Robot(geom, phys)
    B = rng.normal(size=(4 + n, 4 + n))
    gains = replace(paper_gains(n_wheels=n), Lam=rng.uniform(0.5, 5, 3), k_s=rng.uniform(0.1, 10),
                    delta=rng.uniform(0.01, 1), lam0=rng.uniform(0.2, 1.0) * lambda0(robot),
                    eps=float(rng.choice([0.0, rng.uniform(0.01, 0.5)])), Gamma_a=rng.uniform(0.01, 10, n),
                    Gamma_theta=B @ B.T + 0.1 * np.eye(4 + n), a_hat0=np.full(n, 0.05))
    return robot, SingularityFreeN(geom, gains, a_min=0.05)


def _states(rng: np.random.Generator, robot: Robot, law: SingularityFreeN, k: int):
    """k states: S = xi_dot + psi with |S| log-uniform over [1e-4, 3] (inside and outside the boundary layer, rho
    near 0 and near 1), theta_hat anywhere in [-20, 20], a_hat in [a_min, 1] with a tenth of them at the floor."""
    n, Lam = robot.n_wheels, law.gains.Lam
    xi = np.column_stack([rng.uniform(-2, 2, (k, 2)), rng.uniform(-math.pi, math.pi, k)])
    xi_d, xi_d_dot, xi_d_ddot = rng.uniform(-2, 2, (k, 3)), rng.uniform(-1, 1, (k, 3)), rng.uniform(-1, 1, (k, 3))
    direction = rng.normal(size=(k, 3))
    S = direction / np.linalg.norm(direction, axis=1, keepdims=True) * 10 ** rng.uniform(-4, math.log10(3), (k, 1))
    e = xi - xi_d
    xi_dot = S + xi_d_dot - e @ Lam.T
    a_hat = rng.uniform(law.a_min, 1.0, (k, n))
    a_hat[rng.random((k, n)) < 0.1] = law.a_min
    xc = np.column_stack([rng.uniform(-20, 20, (k, 4 + n)), a_hat])
    return xi, xi_dot, (xi_d, xi_d_dot, xi_d_ddot), xc


def _law(law: SingularityFreeN, H, Y, S, xc):
    """The law of docs/n-wheel.md, vectorised over states (written from the document, not from the class)."""
    g, r, n = law.gains, law.geometry.r, law.geometry.n_wheels
    th_hat, a_hat = xc[:, :4 + n], xc[:, 4 + n:]
    q = np.einsum("kij,kj->ki", H, S)
    Y_th = np.einsum("kij,kj->ki", Y, th_hat)
    w = g.k_s * S + Y_th
    P = np.einsum("ki,ki->k", S, w)
    pi = q**2 / np.sum(q**2, axis=1, keepdims=True)
    p = pi * P[:, None]
    z = q * a_hat
    rho = -np.expm1(-(z / g.delta) ** 2)
    rz = rho / z
    gap = np.sum((1 - rho) * pi, axis=1)
    nS = np.linalg.norm(S, axis=1)
    layer = np.maximum(nS, g.eps)
    nY = np.linalg.norm(Y_th, axis=1)
    u_a = -r * rz * p
    u_r = -(r / g.lam0) * gap[:, None] * (g.k_s * q + (nY / layer)[:, None] * q)
    free = -(rz * q * p) @ g.Gamma_a.T
    a_dot = np.where((a_hat <= law.a_min) & (free < 0), 0.0, free)
    th_dot = np.einsum("kji,kj->ki", Y, S) @ g.Gamma_theta.T
    return dict(q=q, w=w, P=P, p=p, gap=gap, nS=nS, nY=nY, layer=layer, u=u_a + u_r, u_r=u_r, a_dot=a_dot,
                free=free, th_dot=th_dot)


def _mass(robot: Robot, th, th_dot):
    """M of (17) and dM/dt = th_dot dM/dth, and V of (17), at each state (I_w = 0)."""
    p = robot.physics
    md, s, c = p.m * p.d, np.sin(th + p.phi), np.cos(th + p.phi)
    k = len(th)
    M = np.zeros((k, 3, 3))
    M[:, 0, 0] = M[:, 1, 1] = p.m
    M[:, 2, 2] = p.J + p.m * p.d**2
    M[:, 0, 2] = M[:, 2, 0] = -md * s
    M[:, 1, 2] = M[:, 2, 1] = md * c
    dM = np.zeros((k, 3, 3))
    dM[:, 0, 2] = dM[:, 2, 0] = -md * c * th_dot
    dM[:, 1, 2] = dM[:, 2, 1] = -md * s * th_dot
    V = np.zeros((k, 3, 3))
    V[:, 0, 2] = -md * c * th_dot
    V[:, 1, 2] = -md * s * th_dot
    return M, dM, V


def _lyapunov(robot: Robot, law: SingularityFreeN, xi, xi_dot, ref, xc):
    """V_dot of (31) along the true dynamics (20), its terms, and the law's signals."""
    xi_d, xi_d_dot, xi_d_ddot = ref
    g, r, n = law.gains, robot.geometry.r, robot.n_wheels
    e, e_dot = xi - xi_d, xi_dot - xi_d_dot
    S = e_dot + e @ g.Lam.T
    psi, psi_dot = -xi_d_dot + e @ g.Lam.T, -xi_d_ddot + e_dot @ g.Lam.T
    H = np.array([wheel_matrix(t, robot.geometry) for t in xi[:, 2]])
    Y = np.array([regressor(*args, robot.geometry) for args in zip(xi, xi_dot, psi, psi_dot, strict=True)])
    s = _law(law, H, Y, S, xc)
    a, b = np.asarray(robot.physics.a), np.asarray(robot.physics.b)
    M, dM, V = _mass(robot, xi[:, 2], xi_dot[:, 2])
    tau = a * s["u"] - b * np.einsum("kij,kj->ki", H, xi_dot) / r  # (18), omega = H xi_dot / r (8)
    force = np.einsum("kji,kj->ki", H, tau) / r - np.einsum("kij,kj->ki", V, xi_dot)  # (16)-(17)
    xi_ddot = np.linalg.solve(M, force[..., None])[..., 0]
    S_dot = xi_ddot - xi_d_ddot + e_dot @ g.Lam.T
    th_tilde = xc[:, :4 + n] - np.array([robot.physics.m, robot.physics.J + robot.physics.m * robot.physics.d**2,
                                         robot.physics.m * robot.physics.d * math.cos(robot.physics.phi),
                                         robot.physics.m * robot.physics.d * math.sin(robot.physics.phi), *b])
    a_tilde = xc[:, 4 + n:] - a
    terms = np.column_stack([
        np.einsum("ki,kij,kj->k", S, M, S_dot),
        0.5 * np.einsum("ki,kij,kj->k", S, dM, S),
        np.einsum("ki,ki->k", a_tilde, np.linalg.solve(g.Gamma_a, s["a_dot"].T).T),
        np.einsum("ki,ki->k", th_tilde, np.linalg.solve(g.Gamma_theta, s["th_dot"].T).T),
    ])
    s.update(S=S, H=H, Y=Y, xi_ddot=xi_ddot, terms=terms, a_tilde=a_tilde)
    return terms.sum(axis=1), s


def _bound(law, s):
    """The right-hand side of (N36): -k_s ||S||^2 + g ||Y theta_hat|| ||S|| (1 - ||S||/eps)_+."""
    inside = np.maximum(0.0, 1.0 - s["nS"] / law.gains.eps) if law.gains.eps > 0 else 0.0
    return -law.gains.k_s * s["nS"] ** 2 + s["gap"] * s["nY"] * s["nS"] * inside


def test_inequality_N36_at_10000_random_states():
    rng = np.random.default_rng(2026)
    checked = inside_layer = floor_active = 0
    for _ in range(DESIGNS):
        robot, law = _design(rng)
        xi, xi_dot, ref, xc = _states(rng, robot, law, STATES)
        V_dot, s = _lyapunov(robot, law, xi, xi_dot, ref, xc)
        scale = np.abs(s["terms"]).sum(axis=1)
        # Four terms that cancel to leave the bound, each with ~1e-16 relative round-off: 1e-10 of their sum.
        assert np.all(V_dot <= _bound(law, s) + 1e-10 * (1e-12 + scale))
        # The proof's identity (docs/n-wheel.md, step 4): V_dot + k_s |S|^2 = g P + (1/r) q^T I_a u_r + the
        # floor's term sum_i a_tilde_i (a_dot_i - free_i) / gamma_i, exactly (to round-off).
        a = np.asarray(robot.physics.a)
        floor_term = np.einsum("ki,ki->k", s["a_tilde"], (s["a_dot"] - s["free"]) / np.diag(law.gains.Gamma_a))
        rhs = s["gap"] * s["P"] + np.einsum("ki,ki->k", s["q"] * a, s["u_r"]) / robot.geometry.r + floor_term
        assert np.allclose(V_dot + law.gains.k_s * s["nS"] ** 2, rhs, rtol=0, atol=1e-10 * (1e-12 + scale).max())
        assert np.all(floor_term <= 1e-12 * scale)  # the floor never raises V_dot (a_min <= a_i)
        checked += STATES
        inside_layer += int(np.sum(s["nS"] < law.gains.eps))
        floor_active += int(np.sum(s["a_dot"] != s["free"]))
        # The class is the law of the document: u and dxc at the first 20 states of each design.
        for k in range(20):
            x = np.concatenate([xi[k], xi_dot[k]])
            sig = law.evaluate(0.0, x, xc[k], tuple(r_[k] for r_ in ref))
            np.testing.assert_allclose(sig.u, s["u"][k], rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(sig.dxc, np.concatenate([s["th_dot"][k], s["a_dot"][k]]), rtol=1e-9,
                                       atol=1e-12)
            # The test's own dynamics is the model's (20).
            np.testing.assert_allclose(s["xi_ddot"][k], forward_dynamics(xi[k], xi_dot[k], s["u"][k], robot),
                                       rtol=1e-9, atol=1e-9)
    assert checked == 10_000
    assert inside_layer > 100 and floor_active > 100  # both the layer's excess and the floor are exercised


def test_N36_fails_when_lam0_breaks_25():
    """The check can fail: with lam0 three times the bound of (25), u_r is too weak at some states where rho is
    small (|S| below delta), and V_dot exceeds (N36)."""
    rng = np.random.default_rng(7)
    violations = 0
    for _ in range(5):
        robot, law = _design(rng)
        law = SingularityFreeN(law.geometry, replace(law.gains, lam0=3 * lambda0(robot), eps=0.0), a_min=0.05)
        xi, xi_dot, ref, xc = _states(rng, robot, law, STATES)
        V_dot, s = _lyapunov(robot, law, xi, xi_dot, ref, xc)
        violations += int(np.sum(V_dot > _bound(law, s) + 1e-8 * np.abs(s["terms"]).sum(axis=1)))
    assert violations > 0


def test_u_is_bounded_at_every_state():
    """No division survives: at S = 0, u = 0; with a_hat = 0 (below the floor: a state the floor never reaches),
    u is finite; |u_a,i| <= 0.6382 r |S^T w| / delta (P6) everywhere."""
    n = 4
    law = SingularityFreeN(Geometry(0.08, 0.3, tuple(k * math.pi / 2 for k in range(n))), paper_gains(n_wheels=n))
    ref = (np.array([0.5, 0.0, 0.0]), np.array([0.0, 0.1, 0.0]), np.zeros(3))
    xc = law.initial_state()
    at_rest = np.concatenate([ref[0], ref[1]])  # e = 0, e_dot = 0: S = 0
    sig = law.evaluate(0.0, at_rest, xc, ref)
    assert np.array_equal(sig.u, np.zeros(n)) and np.all(np.isfinite(sig.dxc))
    zero_a = xc.copy()
    zero_a[-n:] = 0.0
    rng = np.random.default_rng(1)
    for _ in range(200):
        x = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)])
        for state in (xc, zero_a):
            s = law.evaluate(0.0, x, state, ref)
            assert np.all(np.isfinite(s.u)) and np.all(np.isfinite(s.dxc))
            power = float(s.diag["S"] @ s.diag["w"])
            assert np.all(np.abs(s.diag["u_a"]) <= RHO_OVER_X_MAX * law.geometry.r * abs(power) / law.gains.delta)
        assert np.isclose(s.diag["share"].sum(), power)


def test_power_shares_sum_to_the_power_and_vanish_with_HS():
    q = np.array([0.3, -0.1, 0.0, 2.0])
    p = power_shares(q, -1.5)
    assert np.isclose(p.sum(), -1.5) and p[2] == 0.0 and np.all(p <= 0)
    assert np.array_equal(power_shares(np.zeros(4), 0.0), np.zeros(4))


def test_three_wheel_laws_refuse_N_wheels_and_point_to_proposed_n():
    geom = Geometry(0.08, 0.3, (0.0, math.pi / 2, math.pi, -math.pi / 2))
    for cls in (SingularityFreeAdaptive, PureAdaptiveLinearizing):
        with pytest.raises(ValueError, match="exactly 3 wheels.*proposed_n"):
            cls(geom, paper_gains(n_wheels=4))
    with pytest.raises(ValueError, match=r"gains are for 3 wheels.*paper_gains\(n_wheels=4"):
        SingularityFreeN(geom, paper_gains())
    with pytest.raises(ValueError, match=r"Gamma_a must be a scalar, a \(4,\) diagonal"):
        AdaptiveGains(Lam=2.0, k_s=2.0, delta=0.1, lam0=0.1, eps=0.0, Gamma_a=np.ones(3), Gamma_theta=np.ones(8),
                      theta_hat0=np.zeros(8), a_hat0=np.full(4, 0.1))


def test_n_wheel_baselines_close_the_loop_as_for_three():
    """CE with the least-squares allocation gives (1/r) H^T I_a_hat u = -w exactly (H^T (H^T)^+ = I), so
    V_dot = -k_s |S|^2; the oracle's closed loop is M S_dot + (V + k_s I) S = 0; the PID has one integrator and
    one filter per wheel."""
    rng = np.random.default_rng(3)
    robot, law = _design(rng)
    while robot.n_wheels == 3:
        robot, law = _design(rng)
    geom, n = robot.geometry, robot.n_wheels
    gains = replace(law.gains, a_hat0=np.full(n, 0.1))
    ce = CertaintyEquivalenceAdaptive(geom, gains)
    oracle = ComputedTorqueOracle(robot, gains.Lam, gains.k_s)
    xi, xi_dot, ref, xc = _states(rng, robot, law, 30)
    for k in range(30):
        x, rk = np.concatenate([xi[k], xi_dot[k]]), tuple(r_[k] for r_ in ref)
        H = wheel_matrix(xi[k, 2], geom)
        s = ce.evaluate(0.0, x, xc[k], rk)
        np.testing.assert_allclose(H.T @ (xc[k, 4 + n:] * s.u) / geom.r, -s.diag["w"], rtol=1e-9, atol=1e-9)
        o = oracle.evaluate(0.0, x, np.zeros(0), rk)
        S = s.diag["S"]
        e_dot = xi_dot[k] - ref[1][k]
        S_dot = forward_dynamics(xi[k], xi_dot[k], o.u, robot) - ref[2][k] + gains.Lam @ e_dot
        M, _, V = _mass(robot, xi[k, 2:3], xi_dot[k, 2:3])
        np.testing.assert_allclose(M[0] @ S_dot + (V[0] + gains.k_s * np.eye(3)) @ S, 0.0, atol=1e-9)
    pid = InverseKinematicsPID(geom)
    assert pid.STATE_NAMES == (*(f"integral_{i}" for i in range(1, n + 1)),
                               *(f"rate_filter_{i}" for i in range(1, n + 1)))
    assert pid.evaluate(0.0, np.zeros(6), pid.initial_state(), ref_at(ref, 0)).u.shape == (n,)
    assert ce.STATE_NAMES[-1] == f"a_hat_{n}" and ce.STATE_NAMES[4 + n - 1] == f"theta_hat_{4 + n}"


def ref_at(ref, k):
    return tuple(r_[k] for r_ in ref)


def test_the_compiled_paths_take_N_wheels_through_the_any_wheel_forms():
    """A kind with two compiled forms runs its three-wheel form on the paper's robot and its any-wheel form on N
    wheels; ControllerStep and the C export take N wheels (tests/test_n_wheel_compiled.py,
    tests/test_export_c_n_wheels.py hold their numbers)."""
    from omniadapt.export import generate_c
    from omniadapt.fast.registry import controller_kernel
    from omniadapt.fast.step import ControllerStep

    geom = Geometry(0.08, 0.3, (0.0, math.pi / 2, math.pi, -math.pi / 2))
    ce = CertaintyEquivalenceAdaptive(geom, paper_gains(n_wheels=4))
    kern, why = controller_kernel(ce)
    assert kern.name == "certainty_equivalence_n" and kern.any_wheels and why == ""
    assert controller_kernel(CertaintyEquivalenceAdaptive(paper_robot().geometry, paper_gains()))[0].name == \
        "certainty_equivalence"
    assert ControllerStep(ce).u.shape == (4,)
    assert "#define OA_NU 4 " in generate_c(ce)["oa_controller.h"]


def test_robust_options_keep_their_inequality_for_N_wheels():
    """The dead zone, the boxes and the leakage of omniadapt.controllers.robust keep their inequality (which is
    (N36) without options) for the N-wheel law: outside the layer, or anywhere with the dead zone."""
    from omniadapt.analysis.theorem1 import robust_inequality
    from omniadapt.model import parameter_vector

    rng = np.random.default_rng(11)
    checked = 0
    for trial in range(60):
        robot, law = _design(rng)
        n = robot.n_wheels
        theta, a = parameter_vector(robot), np.asarray(robot.physics.a)
        width = rng.uniform(0.5, 5.0, 4 + n) * (1 + np.abs(theta))
        gains = replace(law.gains, eps=max(law.gains.eps, 0.01), Gamma_theta=rng.uniform(0.05, 2, 4 + n),
                        theta_hat0=theta + rng.uniform(-0.5, 0.5, 4 + n) * width, a_hat0=a * rng.uniform(0.6, 1.5, n))
        deadzone = bool(trial % 2)
        ctrl = SingularityFreeN(robot.geometry, gains, a_min=0.25 * float(a.min()), deadzone=deadzone,
                                sigma=float(rng.choice([0.0, 0.3])), theta_bounds=(theta - width, theta + width),
                                a_bounds=(0.5 * a, 2.0 * a))
        xi, xi_dot, ref, _ = _states(rng, robot, law, 10)
        for k in range(10):
            frac = rng.uniform(0, 1, 4 + 2 * n)
            lo, hi = np.r_[theta - width, 0.5 * a], np.r_[theta + width, 2.0 * a]
            xc = lo + frac * (hi - lo)
            x, rk = np.concatenate([xi[k], xi_dot[k]]), ref_at(ref, k)
            S = x[3:] - rk[1] + gains.Lam @ (x[:3] - rk[0])
            if not deadzone and np.linalg.norm(S) < gains.eps:
                continue  # (N36) has its excess there; the dead zone is the option that covers the inside
            lhs, rhs, scale = robust_inequality(robot, ctrl, 0.0, x, xc, rk)
            # Cancelling terms leave the bound, with ~1e-15 relative round-off of each.
            assert lhs <= rhs + 1e-9 * (1.0 + scale)
            checked += 1
    assert checked > 300


def test_internal_force_fraction_is_the_null_space_share_of_the_torques():
    from omniadapt.analysis.allocation import internal_force_fraction
    from omniadapt.model import motor_torques

    robot = Robot(Geometry(0.05, 0.2, tuple(math.pi / 4 + k * math.pi / 2 for k in range(4))),
                  Physics(m=10.0, J=0.4, d=0.0, phi=0.0, a=(0.3,) * 4, b=(0.0,) * 4))
    x = np.zeros((3, 6))
    H = wheel_matrix(0.0, robot)
    null = np.linalg.svd(H.T)[2][-1]  # the one direction with H^T n = 0 (N - 3 = 1)
    u = np.array([H @ [1.0, 0.5, 0.2], null, H @ [0.0, 1.0, 0.0] + 2.0 * null])
    frac = internal_force_fraction(robot, x, u)
    tau = np.array([motor_torques(x[k, :3], x[k, 3:], u[k], robot) for k in range(3)])
    np.testing.assert_allclose(frac, np.abs(tau @ null) / np.linalg.norm(tau, axis=1), atol=1e-12)
    np.testing.assert_allclose(frac[:2], [0.0, 1.0], atol=1e-12)
