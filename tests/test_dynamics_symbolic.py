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
