"""The model for N wheels on any layout: an independent SymPy derivation for N = 4 and 5, the structural
properties, the regressor with one friction column per wheel, and the analytic plant."""

from __future__ import annotations

import functools

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from scipy.integrate import simpson

from omniadapt.model import (
    balanced_wheels,
    coriolis_matrix,
    forward_dynamics,
    kinetic_energy,
    mass_matrix,
    motor_power,
    parameter_vector,
    regressor,
    wheel_matrix,
)
from omniadapt.plants import AnalyticPlant
from strategies import pose, vec3
from wheel_layouts import N_WHEEL_ROBOTS, layout_robots


@functools.cache
def symbolic_model(wheels):
    """M(q), C(q, q_dot) and the generalised motor force Q from the Lagrangian, for one wheel layout.

    Nothing of omniadapt's H is used: each wheel's speed comes from its own rolling constraint, written on the
    world-frame velocity of the floor point under it, obtained by differentiating that point's position:
    omega_i = v_i . e_i / (r_i sin gamma_i), e_i the roller axis in the world frame. Q_j = sum_i tau_i
    d omega_i / d q_dot_j (the virtual power of the torques)."""
    x, y, th, xd, yd, thd = sp.symbols("x y theta xd yd thd", real=True)
    m, J, d, phi, I_w = sp.symbols("m J d phi I_w", positive=True)
    n = len(wheels)
    a, b, u = (sp.symbols(f"{s}1:{n + 1}", real=True) for s in ("a", "b", "u"))
    t = sp.symbols("t")
    q, qd = sp.Matrix([x, y, th]), sp.Matrix([xd, yd, thd])
    path = {x: sp.Function("X")(t), y: sp.Function("Y")(t), th: sp.Function("TH")(t)}
    back = {sp.diff(path[x], t): xd, sp.diff(path[y], t): yd, sp.diff(path[th], t): thd,
            path[x]: x, path[y]: y, path[th]: th}
    R = sp.Matrix([[sp.cos(th), -sp.sin(th)], [sp.sin(th), sp.cos(th)]])
    omega = []
    for w in wheels:
        contact = sp.Matrix([x, y]) + R * sp.Matrix([sp.nsimplify(w.x), sp.nsimplify(w.y)])
        v = sp.diff(contact.subs(path), t).subs(back)
        beta, gamma = sp.Float(w.drive_angle, 30), sp.Float(w.roller_angle, 30)
        drive = R * sp.Matrix([sp.cos(beta), sp.sin(beta)])
        axle = R * sp.Matrix([-sp.sin(beta), sp.cos(beta)])
        e = sp.cos(gamma) * axle + sp.sin(gamma) * drive
        omega.append(sp.expand((v.T * e)[0] / (sp.Float(w.radius, 30) * sp.sin(gamma))))
    xc_dot = xd - d * sp.sin(th + phi) * thd  # (3)
    yc_dot = yd + d * sp.cos(th + phi) * thd
    T = sp.Rational(1, 2) * (m * xc_dot**2 + m * yc_dot**2 + J * thd**2 + I_w * sum(o**2 for o in omega))  # (12)
    M = sp.hessian(T, qd)
    C = sp.Matrix([sum(sp.diff(M[i, j], q[k]) * qd[k] * qd[j] for j in range(3) for k in range(3))
                   for i in range(3)]) - sp.Matrix([sp.diff(T, qi) for qi in q])
    tau = [a[i] * u[i] - b[i] * omega[i] for i in range(n)]  # (18)
    Q = sp.Matrix([sum(tau[i] * sp.diff(omega[i], qj) for i in range(n)) for qj in qd])
    args = (x, y, th, xd, yd, thd, m, J, d, phi, I_w, *a, *b, *u)
    return tuple(sp.lambdify(args, expr, "numpy") for expr in (M, C, Q))


# The symbolic and hand-written paths do the same arithmetic in different orders; M's condition number here is
# below ~1e3, so 1e-10 relative leaves a wide margin over round-off (as in test_dynamics_symbolic).
REL = 1e-10


@pytest.mark.parametrize("name", sorted(N_WHEEL_ROBOTS))
def test_n_wheel_model_matches_lagrange(name, rng):
    """N = 4 (omni in an X, mecanum) and N = 5 (irregular): M, V xi_dot, the generalised force H^T tau / r of
    (17)-(18) and xi_ddot, from the Lagrangian with the wheels' spin, at random states and inputs."""
    robot = N_WHEEL_ROBOTS[name]()
    n = robot.n_wheels
    M_f, C_f, Q_f = symbolic_model(robot.geometry.wheels)
    p = robot.physics
    for _ in range(20):
        xi, xi_dot, u = rng.normal(size=3), rng.normal(size=3), rng.normal(size=n) * 5
        args = (*xi, *xi_dot, p.m, p.J, p.d, p.phi, p.I_w, *p.a, *p.b, *u)
        M_sym, C_sym, Q_sym = M_f(*args), np.ravel(C_f(*args)), np.ravel(Q_f(*args))
        M = mass_matrix(xi[2], robot)
        np.testing.assert_allclose(M, M_sym, rtol=REL, atol=1e-12 * np.max(np.abs(M)))
        V = coriolis_matrix(xi[2], xi_dot[2], robot, xy_dot=xi_dot[:2])
        np.testing.assert_allclose(V @ xi_dot, C_sym, rtol=REL, atol=1e-11 * (1.0 + np.max(np.abs(C_sym))))
        tau = np.asarray(p.a) * u - np.asarray(p.b) * (wheel_matrix(xi[2], robot) @ xi_dot / robot.geometry.r)
        Q = wheel_matrix(xi[2], robot).T @ tau / robot.geometry.r  # (17): H^T distributes the N torques
        np.testing.assert_allclose(Q, Q_sym, rtol=REL, atol=1e-11 * (1.0 + np.max(np.abs(Q_sym))))
        expected = np.linalg.solve(M_sym, Q_sym - C_sym)
        np.testing.assert_allclose(forward_dynamics(xi, xi_dot, u, robot), expected, rtol=10 * REL,
                                   atol=1e-9 * (1.0 + np.max(np.abs(expected))))


@settings(max_examples=40)
@given(xi=pose, xi_dot=vec3, robot=layout_robots(5))
def test_P1_P2_on_random_layouts(xi, xi_dot, robot):
    """M symmetric positive definite; M_dot - 2V skew with the wheels' V_w, on random five-wheel layouts."""
    theta, theta_dot = xi[2], xi_dot[2]
    M = mass_matrix(theta, robot)
    np.testing.assert_array_equal(M, M.T)
    assert np.linalg.eigvalsh(M)[0] > 0.0
    h = 1e-6
    Mdot = (mass_matrix(theta + h, robot) - mass_matrix(theta - h, robot)) / (2 * h) * theta_dot
    K = Mdot - 2 * coriolis_matrix(theta, theta_dot, robot, xy_dot=xi_dot[:2])
    # The central difference's round-off eps |M| / h per unit theta_dot, and its truncation h^2 |M'''|.
    tol = 8 * np.finfo(float).eps * np.max(np.abs(M)) / h * (1 + abs(theta_dot)) + 1e-8 * np.max(np.abs(M))
    np.testing.assert_allclose(K + K.T, 0.0, atol=tol)


@settings(max_examples=40)
@given(xi=pose, xi_dot=vec3, psi=vec3, psi_dot=vec3, robot=layout_robots(4))
def test_regressor_has_one_friction_column_per_wheel(xi, xi_dot, psi, psi_dot, robot):
    """(24) on N wheels: Y is 3 x (4 + N) (+1 for I_w), and Y theta = M psi_dot + V psi - H^T I_b H xi_dot / r^2."""
    n = robot.n_wheels
    Y = regressor(xi, xi_dot, psi, psi_dot, robot, wheel_inertia=True)
    theta = parameter_vector(robot, wheel_inertia=True)
    assert Y.shape == (3, 5 + n) and theta.shape == (5 + n,)
    np.testing.assert_array_equal(theta[4:4 + n], robot.physics.b)
    H = wheel_matrix(xi[2], robot)
    expected = (mass_matrix(xi[2], robot) @ psi_dot
                + coriolis_matrix(xi[2], xi_dot[2], robot, xy_dot=xi_dot[:2]) @ psi
                - H.T @ (np.asarray(robot.physics.b) * (H @ xi_dot)) / robot.geometry.r**2)
    scale = 1.0 + np.max(np.abs(Y)) * np.max(np.abs(theta))
    np.testing.assert_allclose(Y @ theta, expected, atol=1e-12 * scale)


@pytest.mark.parametrize("name", ["mecanum4", "omni4"])
def test_balanced_presets_fold_I_w_into_the_paper_parameters(name, rng):
    """On a balanced layout (H^T H = diag(w, w, w_theta)) the 4 + N columns carry I_w, as for the paper's."""
    robot = N_WHEEL_ROBOTS[name]()
    assert balanced_wheels(robot)
    for _ in range(10):
        xi, xi_dot, psi, psi_dot = (rng.normal(size=3) for _ in range(4))
        folded = regressor(xi, xi_dot, psi, psi_dot, robot) @ parameter_vector(robot)
        apart = (regressor(xi, xi_dot, psi, psi_dot, robot, wheel_inertia=True)
                 @ parameter_vector(robot, wheel_inertia=True))
        np.testing.assert_allclose(folded, apart, rtol=1e-12, atol=1e-12 * np.max(np.abs(apart)))


@settings(max_examples=40)
@given(xi=pose, xi_dot=vec3, robot=layout_robots(5))
def test_dissipation_equals_motor_power_on_random_layouts(xi, xi_dot, robot):
    """dT/dt along the flow = sum tau_i omega_i, T with the wheels' spin (central difference, h = 1e-6: its
    truncation h^2 |d3T/dt3| and round-off eps T / h are both below 1e-6 of the terms)."""
    u = np.linspace(-5.0, 5.0, robot.n_wheels)
    h = 1e-6
    xdd = forward_dynamics(xi, xi_dot, u, robot)
    dT = (kinetic_energy(xi + h * xi_dot, xi_dot + h * xdd, robot)
          - kinetic_energy(xi - h * xi_dot, xi_dot - h * xdd, robot)) / (2 * h)
    P = motor_power(xi, xi_dot, u, robot)
    assert dT == pytest.approx(P, abs=1e-6 * (1.0 + abs(P) + kinetic_energy(xi, xi_dot, robot)))


@pytest.mark.parametrize("name", sorted(N_WHEEL_ROBOTS))
def test_analytic_plant_runs_n_wheels_and_balances_energy(name):
    """The analytic plant drives any N: over 0.25 s of constant voltages from rest the kinetic energy gained
    equals the integral of the motors' power sum tau_i omega_i. Simpson's rule over 0.25 ms samples: its error,
    ~h^4 |d4P/dt4| / 180, is 2e-7 of the energy on the mecanum preset, whose fastest mode (the yaw, against the
    wheels' b) decays within a few ms; RK4's error is far below."""
    robot = N_WHEEL_ROBOTS[name]()
    n = robot.n_wheels
    u = np.linspace(-6.0, 8.0, n)
    run = AnalyticPlant(robot).start(np.array([0.1, -0.2, 0.3, 0.0, 0.0, 0.0]))
    x, power, dt = run.output(), [], 2.5e-4
    power.append(motor_power(x[:3], x[3:], u, robot))
    for _ in range(1000):
        run.step(u, dt)
        x = run.output()
        power.append(motor_power(x[:3], x[3:], u, robot))
    work = float(simpson(power, dx=dt))
    T = kinetic_energy(x[:3], x[3:], robot)
    assert T > 1e-3  # the robot moved
    assert T == pytest.approx(work, rel=1e-6)
