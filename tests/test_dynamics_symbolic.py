"""An independent Lagrange derivation (SymPy) of (11)-(20), compared with the hand-written model."""

from __future__ import annotations

import functools

import numpy as np
import sympy as sp
from hypothesis import given

from omniadapt.model import coriolis_matrix, forward_dynamics, mass_matrix
from strategies import pose, robots, vec3


@functools.cache
def symbolic_model():
    """M(q), the velocity-product vector C(q, q_dot) and the generalised motor force, from T of (12) alone.

    The no-slip constraint (4) gives r phi_dot_i = H_i(q) q_dot; the virtual power of the wheel torques is
    sum tau_i phi_dot_i = q_dot^T (H^T tau / r), so the generalised force is H^T tau / r, H derived here from (4)
    with the wheel angles alpha_i.
    """
    x, y, th, xd, yd, thd = sp.symbols("x y theta xd yd thd", real=True)
    m, J, d, phi, r, l = sp.symbols("m J d phi r l", positive=True)
    a = sp.symbols("a1:4", real=True)
    b = sp.symbols("b1:4", real=True)
    u = sp.symbols("u1:4", real=True)
    q, qd = sp.Matrix([x, y, th]), sp.Matrix([xd, yd, thd])
    xc_dot = xd - d * sp.sin(th + phi) * thd  # (3)
    yc_dot = yd + d * sp.cos(th + phi) * thd
    T = sp.Rational(1, 2) * (m * xc_dot**2 + m * yc_dot**2 + J * thd**2)  # (12)
    M = sp.hessian(T, qd)
    # d/dt dT/dqd - dT/dq = M qdd + (dM/dt) qd - dT/dq: the velocity terms are the second and third.
    C = sp.Matrix([sum(sp.diff(M[i, j], q[k]) * qd[k] * qd[j] for j in range(3) for k in range(3))
                   for i in range(3)]) - sp.Matrix([sp.diff(T, qi) for qi in q])
    alphas = [0, 2 * sp.pi / 3, -2 * sp.pi / 3]
    # From (4): -[-S_a, C_a, l] R(theta) q_dot = r phi_dot.
    Rm = sp.Matrix([[sp.cos(th), sp.sin(th), 0], [-sp.sin(th), sp.cos(th), 0], [0, 0, 1]])
    H = sp.Matrix.vstack(*[-sp.Matrix([[-sp.sin(al), sp.cos(al), l]]) * Rm for al in alphas])
    omega = H * qd / r
    tau = sp.Matrix([a[i] * u[i] - b[i] * omega[i] for i in range(3)])  # (18)
    Q = H.T * tau / r
    qdd = M.LUsolve(Q - C)
    args = (x, y, th, xd, yd, thd, m, J, d, phi, r, l, *a, *b, *u)
    return (sp.lambdify(args, M, "numpy"), sp.lambdify(args, C, "numpy"), sp.lambdify(args, qdd, "numpy"))


def _args(xi, xi_dot, robot, u):
    p, g = robot.physics, robot.geometry
    return (*xi, *xi_dot, p.m, p.J, p.d, p.phi, g.r, g.l, *p.a, *p.b, *u)


# The symbolic and hand-written paths do the same O(10)-sized arithmetic in different orders: 1e-10 relative
# leaves room for the condition number of M (<= ~1e3 here) times round-off.
REL = 1e-10


@given(xi=pose, xi_dot=vec3, robot=robots(), u=vec3)
def test_mass_matrix_matches_lagrange(xi, xi_dot, robot, u):
    M_sym, _, _ = symbolic_model()
    np.testing.assert_allclose(mass_matrix(xi[2], robot), M_sym(*_args(xi, xi_dot, robot, u)),
                               rtol=REL, atol=1e-12)


@given(xi=pose, xi_dot=vec3, robot=robots(), u=vec3)
def test_coriolis_matches_lagrange(xi, xi_dot, robot, u):
    _, C_sym, _ = symbolic_model()
    V = coriolis_matrix(xi[2], xi_dot[2], robot)
    np.testing.assert_allclose(V @ xi_dot, np.ravel(C_sym(*_args(xi, xi_dot, robot, u))), rtol=REL, atol=1e-11)


@given(xi=pose, xi_dot=vec3, robot=robots(), u=vec3)
def test_forward_dynamics_matches_lagrange(xi, xi_dot, robot, u):
    _, _, qdd_sym = symbolic_model()
    expected = np.ravel(qdd_sym(*_args(xi, xi_dot, robot, u)))
    np.testing.assert_allclose(forward_dynamics(xi, xi_dot, u, robot), expected, rtol=REL, atol=1e-9)


@functools.cache
def symbolic_model_with_wheels():
    """M(q), C(q, q_dot) and the generalised motor force as in :func:`symbolic_model`, with the wheels' spin
    energy 1/2 I_w sum_i phi_dot_i^2 added to T of (12) and symbolic wheel angles alpha_i (any layout, not only the
    paper's). The accelerations are solved numerically: a symbolic solve of the now dense M is slow to build."""
    x, y, th, xd, yd, thd = sp.symbols("x y theta xd yd thd", real=True)
    m, J, d, phi, r, l, I_w = sp.symbols("m J d phi r l I_w", positive=True)
    a, b, u, alphas = (sp.symbols(f"{s}1:4", real=True) for s in ("a", "b", "u", "alpha"))
    q, qd = sp.Matrix([x, y, th]), sp.Matrix([xd, yd, thd])
    Rm = sp.Matrix([[sp.cos(th), sp.sin(th), 0], [-sp.sin(th), sp.cos(th), 0], [0, 0, 1]])
    H = sp.Matrix.vstack(*[-sp.Matrix([[-sp.sin(al), sp.cos(al), l]]) * Rm for al in alphas])  # from (4)
    omega = H * qd / r  # the no-slip wheel speeds phi_dot_i
    xc_dot = xd - d * sp.sin(th + phi) * thd  # (3)
    yc_dot = yd + d * sp.cos(th + phi) * thd
    T = sp.Rational(1, 2) * (m * xc_dot**2 + m * yc_dot**2 + J * thd**2 + I_w * sum(w**2 for w in omega))
    M = sp.hessian(T, qd)
    C = sp.Matrix([sum(sp.diff(M[i, j], q[k]) * qd[k] * qd[j] for j in range(3) for k in range(3))
                   for i in range(3)]) - sp.Matrix([sp.diff(T, qi) for qi in q])
    tau = sp.Matrix([a[i] * u[i] - b[i] * omega[i] for i in range(3)])  # (18)
    Q = H.T * tau / r
    args = (x, y, th, xd, yd, thd, m, J, d, phi, r, l, I_w, *alphas, *a, *b, *u)
    return tuple(sp.lambdify(args, expr, "numpy") for expr in (M, C, Q))


def _wheel_args(xi, xi_dot, robot, u):
    p, g = robot.physics, robot.geometry
    return (*xi, *xi_dot, p.m, p.J, p.d, p.phi, g.r, g.l, p.I_w, *g.alpha, *p.a, *p.b, *u)


@given(xi=pose, xi_dot=vec3, robot=robots(wheel_inertia=True, unbalanced=True), u=vec3)
def test_wheel_inertia_matches_lagrange(xi, xi_dot, robot, u):
    """With I_w > 0 on any wheel layout: M, V xi_dot and xi_ddot from the Lagrangian with the wheels' spin.
    I_w / r^2 up to 50 kg raises the condition number of M to ~1e4: the same round-off argument as REL, times
    10 for the accelerations."""
    M_sym, C_sym, Q_sym = (f(*_wheel_args(xi, xi_dot, robot, u)) for f in symbolic_model_with_wheels())
    M = mass_matrix(xi[2], robot)
    np.testing.assert_allclose(M, M_sym, rtol=REL, atol=1e-12 * np.max(np.abs(M)))
    V = coriolis_matrix(xi[2], xi_dot[2], robot, xy_dot=xi_dot[:2])
    C = np.ravel(C_sym)
    np.testing.assert_allclose(V @ xi_dot, C, rtol=REL, atol=1e-11 * (1.0 + np.max(np.abs(C))))
    expected = np.linalg.solve(M_sym, np.ravel(Q_sym) - C)
    np.testing.assert_allclose(forward_dynamics(xi, xi_dot, u, robot), expected, rtol=10 * REL,
                               atol=1e-9 * (1.0 + np.max(np.abs(expected))))


def test_wheel_inertia_of_the_paper_layout_is_a_mass_and_a_yaw_inertia():
    """Equally spaced wheels: H^T H = diag(3/2, 3/2, 3 l^2) for every theta, so I_w adds the mass 1.5 I_w / r^2,
    the yaw inertia 3 l^2 I_w / r^2 and no centripetal term (the symbolic M, at 1e-12 relative)."""
    from dataclasses import replace

    from omniadapt.model import paper_robot

    robot = paper_robot()
    robot = replace(robot, physics=replace(robot.physics, I_w=0.004))
    k = 0.004 / robot.geometry.r**2
    M_sym, C_sym, _ = symbolic_model_with_wheels()
    M0_sym, C0_sym, _ = symbolic_model()
    rng = np.random.default_rng(3)
    for _ in range(5):
        xi, xi_dot, u = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        added = M_sym(*_wheel_args(xi, xi_dot, robot, u)) - M0_sym(*_args(xi, xi_dot, robot, u))
        np.testing.assert_allclose(added, np.diag([1.5 * k, 1.5 * k, 3 * robot.geometry.l**2 * k]),
                                   rtol=1e-12, atol=1e-12 * k)
        np.testing.assert_allclose(np.ravel(C_sym(*_wheel_args(xi, xi_dot, robot, u))),
                                   np.ravel(C0_sym(*_args(xi, xi_dot, robot, u))), rtol=1e-12, atol=1e-12)
