"""The five controllers: knowledge separation, closed-loop behaviour, the baseline's singularity."""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import replace

import numpy as np
import pytest

from closed_loop import circle, integrate
from omniadapt.controllers import (
    CertaintyEquivalenceAdaptive,
    ComputedTorqueOracle,
    InverseKinematicsPID,
    LambdaBoundWarning,
    PureAdaptiveLinearizing,
    SingularityFreeAdaptive,
    check_lambda0,
    paper_controller,
    paper_gains,
)
from omniadapt.model import (
    Geometry,
    Physics,
    Robot,
    mass_matrix,
    paper_robot,
    parameter_vector,
    regressor,
    wheel_matrix_inverse,
)

X0 = np.array([0.2, 0.3, 0.1, 0.0, 0.1, 0.2])


def adaptive_controllers(geometry):
    gains = paper_gains()
    return [SingularityFreeAdaptive(geometry, gains), PureAdaptiveLinearizing(geometry, gains),
            CertaintyEquivalenceAdaptive(geometry, gains), InverseKinematicsPID(geometry)]


def _holds_physics(obj) -> bool:
    if isinstance(obj, (Robot, Physics)):
        return True
    if dataclasses.is_dataclass(obj):
        return any(_holds_physics(getattr(obj, f.name)) for f in dataclasses.fields(obj))
    return False


def test_controllers_cannot_see_the_true_robot():
    """Structural: no adaptive controller holds a Robot or Physics, and a Robot is refused by name."""
    robot = paper_robot()
    for ctrl in adaptive_controllers(robot.geometry):
        assert not _holds_physics(ctrl)
    for cls in (SingularityFreeAdaptive, PureAdaptiveLinearizing, CertaintyEquivalenceAdaptive):
        with pytest.raises(TypeError, match="pass robot.geometry"):
            cls(robot, paper_gains())
    with pytest.raises(TypeError, match="pass robot.geometry"):
        InverseKinematicsPID(robot)


def test_outputs_do_not_change_with_the_true_physics():
    """Two robots with the same geometry and very different physics: every controller that a scenario or the
    reproduction builds for them is the same and computes the same, except the oracle, which is meant to read
    the physics (and so shows that these states would expose a controller that does)."""
    from omniadapt.cli.reproduce import section4_controllers
    from omniadapt.scenario import parse_controller

    a, rng = paper_robot(), np.random.default_rng(3)
    b = replace(a, physics=Physics(m=2.0, J=1.0, d=0.4, phi=-1.0, a=(1.0, 1.0, 2.0), b=(0.0, 0.5, 0.0)))
    built = {robot: {kind: parse_controller({"kind": kind}, robot)
                     for kind in ("proposed", "pure_adaptive", "certainty_equivalence", "pid", "oracle")}
             for robot in (a, b)}
    for robot in (a, b):
        built[robot].update({f"reproduce_{k}": v for k, v in section4_controllers(robot).items()})
    states = [(rng.normal(size=6), 0.1 * rng.normal(size=10), circle(rng.uniform(0, 50))) for _ in range(5)]
    for name, ca in built[a].items():
        cb = built[b][name]
        if "oracle" not in name:  # built from the same inputs: the same gains, geometry and initial state
            assert ca == cb, name
            np.testing.assert_array_equal(ca.initial_state(), cb.initial_state(), err_msg=name)
        differ = False
        for x, noise, ref in states:
            xc = ca.initial_state() + noise[: ca.n_states]
            ua, ub = ca.output(1.0, x, xc, ref), cb.output(1.0, x, xc, ref)
            da, db = ca.state_derivative(1.0, x, xc, ref), cb.state_derivative(1.0, x, xc, ref)
            differ |= not np.array_equal(ua, ub)
            if "oracle" not in name:
                np.testing.assert_array_equal(ua, ub, err_msg=name)
                np.testing.assert_array_equal(da, db, err_msg=name)
        assert differ == ("oracle" in name), name


def test_three_wheels_required():
    g4 = Geometry(r=0.05, l=0.25, alpha=(0.0, 1.5, 3.1, 4.6))
    with pytest.raises(ValueError, match="exactly 3 wheels"):
        SingularityFreeAdaptive(g4, paper_gains())


def test_controllers_are_pure():
    """Calling a controller twice with the same arguments gives the same answer and mutates nothing."""
    robot = paper_robot()
    x, ref = X0.copy(), circle(0.3)
    for ctrl in adaptive_controllers(robot.geometry):
        xc = ctrl.initial_state()
        xc_copy, x_copy = xc.copy(), x.copy()
        first = ctrl.output(0.3, x, xc, ref), ctrl.state_derivative(0.3, x, xc, ref)
        second = ctrl.output(0.3, x, xc, ref), ctrl.state_derivative(0.3, x, xc, ref)
        for p, q in zip(first, second, strict=True):
            np.testing.assert_array_equal(p, q)
        np.testing.assert_array_equal(xc, xc_copy)
        np.testing.assert_array_equal(x, x_copy)


def _law_28(ctrl, x, xc, ref):
    """(27)-(30) written out from the paper with the Remark 2 layer (ERRATA 7, 9): H of (9) (ERRATA 2), the
    regressor Y of (24) (checked against the dynamics in test_dynamics_properties.py), rho of (26)."""
    g, geo = ctrl.gains, ctrl.geometry
    xi_d, xi_d_dot, xi_d_ddot = ref
    e, e_dot = x[:3] - xi_d, x[3:] - xi_d_dot
    S = e_dot + g.Lam @ e  # (22)
    psi, psi_dot = -xi_d_dot + g.Lam @ e, -xi_d_ddot + g.Lam @ e_dot  # (23)
    th = x[2]
    H = np.array([[np.sin(th + al), -np.cos(th + al), -geo.l] for al in geo.alpha])
    Y = regressor(x[:3], x[3:], psi, psi_dot, geo)
    Y_theta = Y @ xc[:7]
    w = g.k_s * S + Y_theta
    HS = H @ S
    z = HS * xc[7:]
    rho_bar = np.array([-math.expm1(-((zi / g.delta) ** 2)) for zi in z])  # (26), (29), 1 - e^(-q^2) exactly
    u_a = -geo.r * rho_bar / z * S * w  # (28), z != 0 at the states used
    unit = HS / max(np.linalg.norm(S), g.eps)  # Remark 2: HS/||S|| -> HS/max(||S||, eps)
    u_r = -(geo.r / g.lam0) * np.linalg.norm(1.0 - rho_bar) * (g.k_s * HS + np.linalg.norm(Y_theta) * unit)
    a_hat_dot = -g.Gamma_a @ (rho_bar * HS / z * S * w)  # (30)
    theta_hat_dot = g.Gamma_theta @ (Y.T @ S)
    return {"S": S, "HS": HS, "w": w, "rho_bar": rho_bar, "u_a": u_a, "u_r": u_r, "u": u_a + u_r,
            "dxc": np.concatenate([theta_hat_dot, a_hat_dot])}


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("eps", [0.05, 0.0])
def test_diagnostics_of_the_proposed_law_match_the_paper(backend, eps):
    """u_a, u_r, rho_bar, S, H S, w, u and the update laws, each against (22)-(30) written out above, at
    states outside and inside the boundary layer ||S|| < eps (where the layer changes u_r) and with
    z = (H S) * a_hat in both the switching (|z| ~ delta) and the saturated (rho ~ 1) ranges."""
    from omniadapt.fast import ControllerStep

    ctrl = paper_controller(eps=eps)
    step = ControllerStep(ctrl)
    rng = np.random.default_rng(8)
    checked_inside = 0
    for scale in (1.0, 0.01, 0.002):  # ||S|| ~ 1, ~0.02 (inside the 0.05 layer), ~0.004
        for _ in range(6):
            t = rng.uniform(0, 30)
            ref = circle(t)
            x = np.concatenate([ref[0], ref[1]]) + scale * rng.normal(size=6)
            xc = ctrl.initial_state() + np.concatenate([0.5 * rng.normal(size=7), 0.1 * rng.uniform(0, 1, 3)])
            want = _law_28(ctrl, x, xc, ref)
            checked_inside += np.linalg.norm(want["S"]) < 0.05
            if backend == "numpy":
                d = ctrl.diagnostics(t, x, xc, ref)
                u, dxc = ctrl.output(t, x, xc, ref), ctrl.state_derivative(t, x, xc, ref)
            else:
                u, dxc = step(t, x, xc, np.concatenate(ref))
                d = {k: step.diag[3 * i:3 * i + 3] for i, k in enumerate(("S", "HS", "w", "rho_bar", "u_a", "u_r"))}
            assert set(d) == {"S", "HS", "w", "rho_bar", "u_a", "u_r"}
            for key in d:
                np.testing.assert_allclose(d[key], want[key], rtol=1e-10, atol=1e-13, err_msg=key)
            np.testing.assert_allclose(u, want["u"], rtol=1e-10, atol=1e-13)
            np.testing.assert_allclose(dxc, want["dxc"], rtol=1e-10, atol=1e-13)
    assert checked_inside >= 6  # the layer (eps = 0.05) or its absence (eps = 0) was exercised


def _oracle(robot, k_s=2.0):
    return ComputedTorqueOracle(robot, Lam=np.full(3, 2.0), k_s=k_s)


def test_oracle_energy_decays_exponentially():
    """M S_dot + (V + k_s I) S = 0 gives d/dt(S^T M S / 2) = -k_s ||S||^2 <= -(2 k_s / lam_max(M)) W."""
    robot, k_s = paper_robot(), 2.0
    t = np.linspace(0, 10, 201)
    _, X, _ = integrate(robot, _oracle(robot, k_s), X0, 10.0, t)
    Lam = 2.0
    W = []
    for ti, x in zip(t, X, strict=True):
        xi_d, xi_d_dot, _ = circle(ti)
        S = x[3:] - xi_d_dot + Lam * (x[:3] - xi_d)
        W.append(0.5 * S @ mass_matrix(x[2], robot) @ S)
    W = np.array(W)
    eig = np.linalg.eigvalsh(mass_matrix(0.0, robot))  # theta-independent: the offset only rotates
    upper = W[0] * np.exp(-2 * k_s * t / eig[-1])
    lower = W[0] * np.exp(-2 * k_s * t / eig[0])  # and dW/dt = -k_s ||S||^2 >= -(2 k_s / lam_min) W
    # Integration at rtol 1e-9: W is exact to ~1e-8 relative; 1e-6 leaves room without hiding a wrong rate.
    assert np.all(W <= upper * (1 + 1e-6))
    assert np.all(W >= lower * (1 - 1e-6))
    assert W[-1] < 0.1 * W[0]


def test_certainty_equivalence_at_true_parameters_matches_oracle():
    """Started at the true theta and a, CE equals the oracle at t = 0 and departs from it only through the
    adaptation, in proportion to Gamma: it tends to the oracle as Gamma -> 0."""
    robot = paper_robot()
    t = np.linspace(0, 20, 401)
    _, X_or, _ = integrate(robot, _oracle(robot), X0, 20.0, t)
    deviation = {}
    for gamma in (1e-4, 1e-5):
        gains = paper_gains(theta_hat0=parameter_vector(robot), a_hat0=np.asarray(robot.physics.a),
                            Gamma_a=np.full(3, gamma), Gamma_theta=np.full(7, gamma))
        ce = CertaintyEquivalenceAdaptive(robot.geometry, gains)
        np.testing.assert_allclose(ce.output(0.0, X0, ce.initial_state(), circle(0.0)),
                                   _oracle(robot).output(0.0, X0, np.zeros(0), circle(0.0)), rtol=1e-13)
        _, X_ce, _ = integrate(robot, ce, X0, 20.0, t)
        deviation[gamma] = np.max(np.abs(X_or[:, :3] - X_ce[:, :3]))
    # Measured 7.0e-3 and 8.0e-4: first order in Gamma. The bounds leave ~40 % margin on each.
    assert deviation[1e-4] < 0.01
    assert deviation[1e-5] < 0.15 * deviation[1e-4]


def test_pure_adaptive_is_singular_where_HS_a_hat_crosses_zero():
    """Build states with (H S)_1 = eta: the baseline's u_1 grows like 1/eta; the proposed law stays bounded."""
    robot = paper_robot()
    pure, proposed = PureAdaptiveLinearizing(robot.geometry, paper_gains()), paper_controller()
    xc = pure.initial_state()
    xi, t = np.array([0.3, 0.1, 0.4]), 1.0
    ref = circle(t)
    Hinv = wheel_matrix_inverse(xi[2], robot)
    S0 = Hinv @ np.array([0.0, 0.3, -0.2])  # (H S0)_1 = 0
    lam = 2.0

    def state(eta):
        S = S0 + eta * Hinv[:, 0]
        xi_dot = S + ref[1] - lam * (xi - ref[0])
        return np.concatenate([xi, xi_dot])

    etas = np.array([1e-2, 1e-4, 1e-6, 1e-8])
    u_pure = np.array([pure.output(t, state(eta), xc, ref)[0] for eta in etas])
    # |u_1| * eta tends to the nonzero constant r S_1 w_1 / a_hat_1 (S_1 w_1 itself moves by O(eta)): 1/eta
    # growth, checked from eta = 1e-4 down where the O(eta) change is below 1e-3 relative.
    np.testing.assert_allclose(np.abs(u_pure[1:]) * etas[1:], np.abs(u_pure[-1]) * etas[-1], rtol=1e-3)
    assert np.abs(u_pure[-1]) > 1e6
    # At eta = 0, (H S)_1 is round-off (~1e-17): the formula gives ~1e15 V or inf, and nothing clips it.
    assert not np.max(np.abs(pure.output(t, state(0.0), xc, ref))) < 1e12
    u_prop = np.array([proposed.output(t, state(eta), xc, ref) for eta in np.r_[etas, 0.0]])
    assert np.all(np.isfinite(u_prop)) and np.max(np.abs(u_prop)) < 50.0


def test_check_lambda0_warns_for_the_paper_value():
    robot = paper_robot()
    with pytest.warns(LambdaBoundWarning, match="factor 2.37"):
        bound = check_lambda0(0.1, robot)
    assert bound == pytest.approx(0.0422, abs=5e-5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_lambda0(0.04, robot)


def test_pid_tracks_the_circle():
    robot = paper_robot()
    t = np.linspace(0, 30, 301)
    _, X, _ = integrate(robot, InverseKinematicsPID(robot.geometry), X0, 30.0, t, rtol=1e-7)
    final = max(np.max(np.abs(X[-50:, :3][k] - circle(t[-50 + k])[0])) for k in range(50))
    # A model-free baseline: tracks, with a residual lag error of 8.3e-4 over the last 5 s (measured; the
    # integration at rtol 1e-7 moves it by 1e-8). 1.2e-3 leaves 45 % of margin and still fails a PID that
    # lags twice as much.
    assert final < 1.2e-3
