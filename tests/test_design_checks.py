"""check_design: the feasibility checks of a controller against a nominal robot (docs/design.md).

The formulas are checked against simulations of the analytic plant: the time constants against step responses,
the discrete margin against sampled closed loops just inside and just outside it."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import omniadapt as oa
from omniadapt.controllers.feasibility import gain_margin, reference_demand, velocity_time_constants
from omniadapt.model import forward_dynamics, lambda0, wheel_matrix

# The light soccer-type robot of the design issue: 0.67 kg, r = 3.5 cm, velocity-servo wheels (a = b = kv = 5,
# u a set-point within +-16 rad/s), the rotor reflected through its gear as I_w, a controller at 500 Hz.
LIGHT = oa.Robot(oa.Geometry(r=0.035, l=0.08),
                 oa.Physics(m=0.67, J=0.0027, d=0.0, phi=0.0, a=(5.0,) * 3, b=(5.0,) * 3, I_w=5e-3))
LIGHT_T = 2e-3
LIGHT_U_MAX = 16.0
LIGHT_REF = oa.Circle(radius=0.3, omega=0.5)


def _levels(findings):
    return {f.code: f.level for f in findings}


def _section_iv_on_light():
    """Section IV's gains, lam0 lowered to satisfy (25) (as a user following Theorem 1 would)."""
    return oa.paper_controller(LIGHT.geometry, lam0=0.9 * lambda0(LIGHT))


# ------------------------------------------------------------------------------------ time constants
def _step_time_constant(robot, direction):
    """The time at which the velocity along ``direction`` reaches 1 - 1/e of its final value after a step of u
    that pushes along it, from an integration of (20) (forward_dynamics) from rest."""
    H = wheel_matrix(0.0, robot)
    u = np.linalg.solve(H.T * np.asarray(robot.physics.a) / robot.geometry.r, 1e-3 * np.asarray(direction))
    rhs = lambda t, x: np.concatenate([x[3:], forward_dynamics(x[:3], x[3:], u, robot)])  # noqa: E731
    tau_guess = velocity_time_constants(robot)[-1]
    t = np.linspace(0.0, 12 * tau_guess, 4001)
    sol = solve_ivp(rhs, (0.0, t[-1]), np.zeros(6), t_eval=t, rtol=1e-10, atol=1e-14)
    v = sol.y[3:].T @ np.asarray(direction)
    return float(np.interp(1.0 - math.exp(-1.0), v / v[-1], t))


def test_time_constants_match_step_responses_of_the_analytic_plant():
    """On the light robot (d = 0, equal motors: the modes are x, y and theta) the step response along x and along
    theta reaches 63.2 % at the returned time constants, I_w included: tau_xy = (m + 1.5 I_w/r^2) r^2/(1.5 b),
    tau_theta = (J + 3 l^2 I_w/r^2) r^2/(3 l^2 b). Tolerance 0.5 %: the step is small (the centripetal terms,
    which the linearisation drops, are 1e-6 of it) and the grid resolves 0.3 % of the response's length."""
    tau = velocity_time_constants(LIGHT)
    p, g = LIGHT.physics, LIGHT.geometry
    tau_xy = (p.m + 1.5 * p.I_w / g.r**2) * g.r**2 / (1.5 * p.b[0])
    tau_th = (p.J + 3 * g.l**2 * p.I_w / g.r**2) * g.r**2 / (3 * g.l**2 * p.b[0])
    assert sorted(tau) == pytest.approx(sorted([tau_xy, tau_xy, tau_th]), rel=1e-9)
    assert _step_time_constant(LIGHT, [1.0, 0.0, 0.0]) == pytest.approx(tau_xy, rel=5e-3)
    assert _step_time_constant(LIGHT, [0.0, 0.0, 1.0]) == pytest.approx(tau_th, rel=5e-3)
    assert tau_xy > 9 * (p.m * g.r**2 / (1.5 * p.b[0]))  # the rotor inertia dominates this robot's lag


def test_paper_robot_time_constants_are_the_free_decay_rates():
    """The paper's robot (d, phi != 0, unequal motors, here with I_w = 0.01): from a small initial velocity with
    u = 0 the velocity's norm decays, late, at the slowest rate 1/tau_max. Tolerance 1 %: the faster modes have
    died down to 1e-4 of it by then."""
    robot = replace(oa.paper_robot(), physics=replace(oa.paper_robot().physics, I_w=0.01))
    tau = velocity_time_constants(robot)
    assert tau[0] < tau[1] < tau[2]
    rhs = lambda t, x: np.concatenate([x[3:], forward_dynamics(x[:3], x[3:], np.zeros(3), robot)])  # noqa: E731
    t1, t2 = 10 * tau[1], 10 * tau[1] + tau[2]
    sol = solve_ivp(rhs, (0.0, t2), np.array([0, 0, 0, 1e-4, -2e-4, 3e-4]), t_eval=[t1, t2], rtol=1e-11, atol=1e-16)
    n1, n2 = np.linalg.norm(sol.y[3:, 0]), np.linalg.norm(sol.y[3:, 1])
    assert math.log(n1 / n2) == pytest.approx(1.0, rel=1e-2)  # one tau_max between t1 and t2


@pytest.mark.parametrize("k", [0.1, 3.0, 50.0])
def test_scaling_the_mass_by_k_scales_the_time_constants_by_k(k):
    """Every inertia (m, J and I_w) times k: every time constant times k, to round-off, on random robots."""
    rng = np.random.default_rng(7)
    for _ in range(5):
        robot = oa.Robot(oa.Geometry(r=rng.uniform(0.02, 0.1), l=rng.uniform(0.05, 0.4)),
                         oa.Physics(m=rng.uniform(0.3, 20), J=rng.uniform(0.01, 5), d=rng.uniform(0, 0.02),
                                    phi=rng.uniform(-3, 3), a=tuple(rng.uniform(0.05, 5, 3)),
                                    b=tuple(rng.uniform(0.05, 5, 3)), I_w=rng.uniform(0, 1e-3)))
        p = robot.physics
        heavy = replace(robot, physics=replace(p, m=k * p.m, J=k * p.J, I_w=k * p.I_w))
        np.testing.assert_allclose(velocity_time_constants(heavy), k * velocity_time_constants(robot), rtol=1e-9)


# ------------------------------------------------------------------------------------ the discrete margin
def test_one_mode_gain_margin_is_coth_of_half_a_T():
    """One mode (a mass on one axis: J and the yaw lag are made irrelevant by a feedback only along x): the
    computed margin equals the closed form kappa g* = coth(a T / 2), a = the mode's rate, kappa = K / (m_eff a)."""
    T = LIGHT_T
    tau_xy = velocity_time_constants(LIGHT)[-1]  # x and y share the slower time constant on this robot
    m_eff = LIGHT.physics.m + 1.5 * LIGHT.physics.I_w / LIGHT.geometry.r**2
    a = 1.0 / tau_xy
    K = 0.3 * m_eff * a
    _, g_star = gain_margin(LIGHT, np.diag([K, K, 0.0]), T)
    assert g_star * K / (m_eff * a) == pytest.approx(1.0 / math.tanh(a * T / 2), rel=1e-6)


def _pid(kp):
    """A proportional wheel-speed law (ki = kd = 0, no clipping, a pose gain far slower than the velocity loop): the
    law for which the margin's formula K_F = (kp / r^2) H^T I_a H is exact."""
    return oa.InverseKinematicsPID(LIGHT.geometry, K_pose=(0.01, 0.01, 0.01), kp=kp, ki=0.0, kd=0.0,
                                   u_limit=math.inf)


def _hold(t):
    z = np.zeros(3)
    return z, z, z


def _speed_after(kp, samples=150):
    x0 = np.array([0.0, 0.0, 0.0, 0.05, -0.03, 0.2])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", oa.DesignWarning)
        res = oa.simulate(LIGHT, _pid(kp), _hold, x0, samples * LIGHT_T, mode="sampled", sample_time=LIGHT_T,
                          output_dt=LIGHT_T, plant_substeps=20, backend="numpy")
    return res, np.linalg.norm(x0[3:])


def test_discrete_margin_predicts_the_sampled_loop():
    """The margin from the formula, then the sampled analytic plant (RK4 under the held u, 20 steps a sample: one
    RK4 step of 2 ms on a 1-ms lag would decay it by 0.31 instead of exp(-1.9) = 0.14, a different plant) with
    the PID at 0.9 and at 1.1 times the limiting kp: inside, the speed decays (the pole is about -0.9: 150 samples
    shrink it by more than 1e-3); outside, it grows (pole about -1.1) until the run diverges or ends far above its
    start."""
    kp0 = 1.0
    H = wheel_matrix(0.0, LIGHT)
    K_F = (kp0 / LIGHT.geometry.r**2) * H.T @ (np.asarray(LIGHT.physics.a)[:, None] * H)
    _, g_star = gain_margin(LIGHT, K_F, LIGHT_T)
    kp_limit = g_star * kp0
    inside, v0 = _speed_after(0.9 * kp_limit)
    assert inside.status == "ok" and np.linalg.norm(inside.x[-1, 3:]) < 1e-3 * v0
    outside, v0 = _speed_after(1.1 * kp_limit)
    assert outside.status == "diverged" or np.linalg.norm(outside.x[-1, 3:]) > 1e3 * v0
    # and the check names it: an error outside, a warning (under the 2x asked) inside
    assert _levels(oa.check_design(LIGHT, _pid(1.1 * kp_limit), sample_time=LIGHT_T, u_max=None))[
        "discrete_margin"] == "error"
    assert _levels(oa.check_design(LIGHT, _pid(0.9 * kp_limit), sample_time=LIGHT_T, u_max=None))[
        "discrete_margin"] == "warning"
    assert _levels(oa.check_design(LIGHT, _pid(0.45 * kp_limit), sample_time=LIGHT_T, u_max=None))[
        "discrete_margin"] == "info"


# ------------------------------------------------------------------------------------ the acceptance cases
def test_paper_robot_and_controller_at_1khz_only_the_known_lambda0_error():
    found = oa.check_design(oa.paper_robot(), oa.paper_controller(), sample_time=1e-3, u_max=24.0,
                            reference=oa.paper_reference())
    levels = _levels(found)
    assert set(levels) == {"time_constant", "lambda0_bound", "discrete_margin", "adaptive_gain", "saturation_ahead"}
    assert [f.code for f in found if f.level == "error"] == ["lambda0_bound"]  # ERRATA 8: 0.1 > 0.0422
    assert "0.04219" in next(f.message for f in found if f.code == "lambda0_bound")
    assert all(f.level == "info" for f in found if f.code != "lambda0_bound")
    ok = oa.check_design(oa.paper_robot(), oa.paper_controller(lam0=0.04), sample_time=1e-3, u_max=24.0,
                         reference=oa.paper_reference())
    assert all(f.level == "info" for f in ok)


def test_light_robot_section_iv_gains_are_flagged_with_the_reason():
    found = oa.check_design(LIGHT, _section_iv_on_light(), sample_time=LIGHT_T, u_max=LIGHT_U_MAX,
                            reference=LIGHT_REF)
    levels = _levels(found)
    assert levels["time_constant"] == "warning" and levels["discrete_margin"] == "error"
    assert levels["lambda0_bound"] == "info" and levels["saturation_ahead"] == "info"
    margin = next(f.message for f in found if f.code == "discrete_margin")
    assert "unstable" in margin and "Remedy" in margin
    tc = next(f.message for f in found if f.code == "time_constant")
    assert "0.00103" in tc and "0.517 T" in tc  # tau_min = 1.03 ms against T = 2 ms


def test_light_robot_gentle_gains_derived_from_the_margin_are_not_flagged():
    """Derive the gentle set from the stated margin: K_F is proportional to c = k_s + ||Y theta_hat||/eps, so c
    must shrink by g*/2 (the asked 2x margin) with a little room (0.8); give a tenth of it to k_s and the rest to
    ||Y theta_hat||/eps; a wide transition delta (100) keeps the adaptive part's peak gain out of the way. Left:
    the plant's time constant under the sample time, a warning no gain can remove."""
    c = _section_iv_on_light()
    g = c.gains
    demand = reference_demand(LIGHT, LIGHT_REF, 2 * math.pi / LIGHT_REF.omega)
    y_theta = float(demand["force"].max())  # theta_hat0 = 0: the nominal theta's ||Y theta|| is the larger
    H = wheel_matrix(0.0, LIGHT)
    K_F = (math.sqrt(3) / g.lam0) * (g.k_s + y_theta / g.eps) * H.T @ (np.asarray(LIGHT.physics.a)[:, None] * H)
    _, g_star = gain_margin(LIGHT, K_F, LIGHT_T)
    target = 0.8 * g_star / 2.0 * (g.k_s + y_theta / g.eps)
    k_s, eps = 0.1 * target, y_theta / (0.9 * target)
    gentle = oa.paper_controller(LIGHT.geometry, lam0=g.lam0, k_s=k_s, eps=eps, delta=100.0)
    levels = _levels(oa.check_design(LIGHT, gentle, sample_time=LIGHT_T, u_max=LIGHT_U_MAX, reference=LIGHT_REF))
    assert levels == {"time_constant": "warning", "lambda0_bound": "info", "discrete_margin": "info",
                      "adaptive_gain": "info", "saturation_ahead": "info"}


def test_voltage_ahead_is_the_computed_torque_voltage_and_flags_saturation():
    """Rule 5's u against an independent form: on the track the motors must supply M xi_dd + D xi_d of (20)
    (V = 0 for a held heading and d = 0), so H^T I_a u / r equals it; a reference 12.5x faster (1.25 m/s) needs
    12.5x the back-EMF voltage, beyond 24 V."""
    robot = replace(oa.paper_robot(), physics=replace(oa.paper_robot().physics, d=0.0))
    ref = oa.Circle(radius=0.5, omega=0.2)
    d = reference_demand(robot, ref, 10.0)
    xi, v, acc = ref.evaluate(d["t"])
    H = wheel_matrix(0.0, robot)
    p, r = robot.physics, robot.geometry.r
    M = np.diag([p.m, p.m, p.J])
    F = acc @ M.T + v @ (H.T @ np.diag(p.b) @ H / r**2).T
    np.testing.assert_allclose(d["u"] @ (H.T * np.asarray(p.a)).T / r, F, atol=1e-12)
    fast = oa.Circle(radius=0.5, omega=2.5)
    found = oa.check_design(robot, oa.paper_controller(lam0=0.04), sample_time=None, u_max=24.0, reference=fast)
    sat = next(f for f in found if f.code == "saturation_ahead")
    assert sat.level == "error" and "Remedy" in sat.message


# ------------------------------------------------------------------------------------ simulate, inspect
def test_simulate_warns_with_design_warning_and_keeps_its_result():
    x0 = np.array([0.31, 0.0, 0.0, 0.0, 0.15, 0.0])
    kw = dict(mode="sampled", sample_time=LIGHT_T, u_max=LIGHT_U_MAX, backend="numpy")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warned = oa.simulate(LIGHT, _section_iv_on_light(), LIGHT_REF, x0, 0.02, **kw)
    assert {w.category for w in caught} == {oa.DesignWarning}
    assert sorted(str(w.message).split(":")[:2][1].strip() for w in caught) == [
        "adaptive_gain", "discrete_margin", "time_constant"]
    assert all(w.filename == __file__ for w in caught)  # it points at the caller's simulate line
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", oa.DesignWarning)
        quiet = oa.simulate(LIGHT, _section_iv_on_light(), LIGHT_REF, x0, 0.02, **kw)
    np.testing.assert_array_equal(warned.x, quiet.x)


def test_simulate_of_the_paper_run_does_not_warn():
    """The paper's run (lam0 = 0.1 violates (25) knowingly, ERRATA 8: check_design reports it, simulate does not)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        oa.simulate(oa.paper_robot(), oa.paper_controller(), oa.paper_reference(), oa.PAPER_INITIAL_STATE, 0.05,
                    mode="sampled", sample_time=1e-3, u_max=24.0, backend="numpy")


def test_check_design_refuses_a_non_robot():
    with pytest.raises(ValueError, match="nominal"):
        oa.check_design(LIGHT.geometry, _section_iv_on_light(), sample_time=LIGHT_T, u_max=None)
    with pytest.raises(ValueError, match="sample_time"):
        oa.check_design(LIGHT, _section_iv_on_light(), sample_time=-1.0, u_max=None)


def test_inspect_prints_the_design_checks_at_the_asked_sample_time(capsys):
    pytest.importorskip("mujoco")
    from pathlib import Path

    from omniadapt.cli.main import main

    model = Path(__file__).parent / "models" / "omni3_velocity.xml"
    assert main(["inspect", str(model)]) == 0
    out = capsys.readouterr().out
    assert "design checks of paper_controller() at T = 0.001 s" in out
    assert "error: lambda0_bound: lam0 = 0.1 exceeds" in out and "info: discrete_margin" in out
    assert main(["inspect", str(model), "--sample-time", "0.05"]) == 0
    out = capsys.readouterr().out
    assert "at T = 0.05 s" in out and "warning: time_constant" in out  # 57 ms is under 5 T = 250 ms
    assert main(["inspect", str(model), "--sample-time", "-1"]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_the_light_robot_as_an_mjcf_model_is_flagged_the_same_way():
    """The light robot written as a model file (tests/models/omni3_light_servo.xml: velocity servos kv = 5, no
    reflected rotor, so a 0.11-ms lag): MjcfPlant derives the nominal robot, and the checks on it flag Section
    IV's gains for the same reasons."""
    pytest.importorskip("mujoco")
    from pathlib import Path

    from omniadapt.plants import MjcfPlant

    plant = MjcfPlant(Path(__file__).parent / "models" / "omni3_light_servo.xml", sample_time=LIGHT_T)
    robot = plant.robot
    assert plant.u_max == LIGHT_U_MAX and robot.physics.a == robot.physics.b == pytest.approx((5.0,) * 3)
    section_iv = oa.paper_controller(robot.geometry, lam0=0.9 * lambda0(robot))
    levels = _levels(oa.check_design(robot, section_iv, sample_time=LIGHT_T, u_max=plant.u_max,
                                     reference=LIGHT_REF))
    assert levels["time_constant"] == "warning" and levels["discrete_margin"] == "error"
    assert levels["lambda0_bound"] == "info"
