"""The design rules for N wheels (docs/design.md, "N wheels"): the N-wheel law's held loop keeps the designed
margin, its transition width and adaptive-gain bound, mass scaling, and check_design on SingularityFreeN.

Everything here is linear algebra on the nominal robots and single evaluations of the law, but one run: the
designed law on omni4 with motors at 0.4x, the campaign's weakest, along the figure-eight."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg

import omniadapt as oa
from omniadapt.controllers import design
from omniadapt.controllers.feasibility import (
    GAIN_MARGIN,
    RHO_OVER_X_PEAK,
    _velocity_matrices,
    gain_margin,
    reference_demand,
)
from omniadapt.model import parameter_vector, wheel_matrix

REF = oa.FigureEight(amplitude=0.8, omega=0.3)
PRESETS = {"omni4": (oa.omni4_robot(), 12.0), "mecanum4": (oa.mecanum4_robot(), 24.0)}
T = 0.002


def _kw(u_max):
    return dict(sample_time=T, u_max=u_max, reference=REF)


def _HaH(robot):
    H = wheel_matrix(0.0, robot)
    return H.T @ np.diag(robot.physics.a) @ H


def _y_theta(robot):
    """||Y theta||_pk: the force the figure-eight needs at its peak (on the track Y theta = -F, (20), (24))."""
    return float(reference_demand(robot, REF, 2 * np.pi / REF.omega)["force"].max())


def _K_F(robot, c):
    """The law's near-track feedback, written out again: (N28b) with g = 1 (no sqrt(N)), CE's k_s I, the PID's."""
    if isinstance(c, oa.InverseKinematicsPID):
        return c.kp / robot.geometry.r**2 * _HaH(robot)
    g = c.gains
    if isinstance(c, oa.CertaintyEquivalenceAdaptive):
        return g.k_s * np.eye(3)
    return (g.k_s + _y_theta(robot) / g.eps) / g.lam0 * _HaH(robot)


@pytest.mark.parametrize("preset", sorted(PRESETS))
@pytest.mark.parametrize("kind", ["proposed_n", "certainty_equivalence", "pid"])
def test_the_designed_n_wheel_held_loop_keeps_its_discrete_margin(preset, kind):
    """Rule 2 for N = 4: g* >= DESIGN_MARGIN = 4; rule 1: lam0 = 0.9 lambda_min(H^T I_a H) (the N-wheel (25));
    check_design finds no error and no warning but the plant's time constant (mecanum4's 5.9 ms at 2 ms)."""
    robot, u_max = PRESETS[preset]
    c = oa.design_controller(robot, kind=kind, **_kw(u_max))
    assert c.geometry.n_wheels == 4
    assert gain_margin(robot, _K_F(robot, c), T)[1] >= design.DESIGN_MARGIN * (1 - 1e-6)
    if kind != "pid":
        assert c.gains.lam0 == pytest.approx(0.9 * np.linalg.eigvalsh(_HaH(robot))[0], rel=1e-12)
        assert c.gains.Gamma_theta.shape == (8, 8) and c.gains.Gamma_a.shape == (4, 4)
    else:
        assert c.u_limit == u_max
    found = oa.check_design(robot, c, **_kw(u_max))
    assert {f.code for f in found if f.level != "info"} <= {"time_constant"}


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_the_n_wheel_law_gets_its_own_law_its_floor_and_the_nominal_theta(preset):
    """kind = 'proposed_n' builds SingularityFreeN with a_min = 0.1 min(a) and theta_hat0 = the nominal theta
    (rule 7 for N wheels), a_hat0 = the nominal a."""
    robot, u_max = PRESETS[preset]
    c = oa.design_controller(robot, kind="proposed_n", **_kw(u_max))
    assert isinstance(c, oa.SingularityFreeN)
    assert c.a_min == pytest.approx(0.1 * min(robot.physics.a))
    np.testing.assert_array_equal(c.gains.theta_hat0, parameter_vector(robot))
    np.testing.assert_array_equal(c.gains.a_hat0, robot.physics.a)


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_the_n_wheel_transition_width_keeps_the_margin_with_the_adaptive_parts_peak_gain(preset):
    """Rule 5 for the N-wheel law: K_a = 0.638 ||w|| / (delta sigma_min(H)) H^T I_a H (written out here), added to
    K_F, leaves the held loop at g* = 2 exactly (no Section IV floor binds on these robots), and a delta 10 %
    narrower breaks it."""
    robot, u_max = PRESETS[preset]
    g = oa.design_controller(robot, kind="proposed_n", **_kw(u_max)).gains
    K_F = (g.k_s + _y_theta(robot) / g.eps) / g.lam0 * _HaH(robot)
    w = _y_theta(robot) + g.k_s * g.eps
    sigma_min = np.linalg.svd(wheel_matrix(0.0, robot), compute_uv=False)[-1]
    K_a = lambda delta: RHO_OVER_X_PEAK * w / (delta * sigma_min) * _HaH(robot)  # noqa: E731
    assert gain_margin(robot, K_F + K_a(g.delta), T)[1] == pytest.approx(GAIN_MARGIN, rel=1e-4)
    assert gain_margin(robot, K_F + K_a(0.9 * g.delta), T)[1] < GAIN_MARGIN


def test_the_n_wheel_laws_adaptive_part_is_bounded_by_the_proportional_law_rule_5_assumes():
    """The bound behind rule 5: |u_a,i| <= 0.638 r ||w|| |(H S)_i| / (delta sigma_min(H)) at random states of
    the designed law on both presets (it checks the derivation, not the design)."""
    rng = np.random.default_rng(5)
    for robot, u_max in PRESETS.values():
        law = oa.design_controller(robot, kind="proposed_n", **_kw(u_max))
        sigma_min = np.linalg.svd(wheel_matrix(0.0, robot), compute_uv=False)[-1]
        xc = law.initial_state()
        for _ in range(300):
            x = np.concatenate([rng.uniform(-1, 1, 3), rng.normal(0, 10.0 ** rng.uniform(-3, 0), 3)])
            ref = (rng.uniform(-1, 1, 3), rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.5, 0.5, 3))
            s = law.evaluate(0.0, x, xc, ref).diag
            bound = RHO_OVER_X_PEAK * robot.geometry.r * np.linalg.norm(s["w"]) * np.abs(s["HS"])
            assert np.all(np.abs(s["u_a"]) <= bound / (law.gains.delta * sigma_min) * (1 + 1e-9) + 1e-15)


@pytest.mark.parametrize("k", [0.1, 2.0])
def test_scaling_an_n_wheel_robots_inertias_and_damping_by_k_scales_the_gains_as_the_rules_say(k):
    """As for three wheels: m, J, I_w and b times k scale k_s, Gamma_theta and the PID's kp by k, Gamma_a by 1/k,
    and keep Lam, eps, delta, lam0; theta_hat0 (the nominal theta: m, J + m d^2, m d, b) scales by k. omni4 at
    12 V (the figure-eight needs 4.1 V, so 2x the damping still fits)."""
    robot, u_max = PRESETS["omni4"]
    p = robot.physics
    heavy = replace(robot, physics=replace(p, m=k * p.m, J=k * p.J, I_w=k * p.I_w, b=tuple(k * np.asarray(p.b))))
    g1 = oa.design_controller(robot, kind="proposed_n", **_kw(u_max)).gains
    gk = oa.design_controller(heavy, kind="proposed_n", **_kw(u_max)).gains
    assert gk.k_s == pytest.approx(k * g1.k_s, rel=1e-6)
    np.testing.assert_allclose(gk.Gamma_theta, k * g1.Gamma_theta, rtol=1e-6)
    np.testing.assert_allclose(gk.Gamma_a, g1.Gamma_a / k, rtol=1e-6)
    np.testing.assert_allclose(gk.theta_hat0, k * g1.theta_hat0, rtol=1e-12)
    for name in ("eps", "delta", "lam0"):
        assert getattr(gk, name) == pytest.approx(getattr(g1, name), rel=1e-6), name
    np.testing.assert_allclose(gk.Lam, g1.Lam, rtol=1e-6)
    kp1 = oa.design_controller(robot, kind="pid", **_kw(u_max)).kp
    assert oa.design_controller(heavy, kind="pid", **_kw(u_max)).kp == pytest.approx(k * kp1, rel=1e-6)


def test_check_design_reads_the_n_wheel_laws_margin_and_flags_section_iv_gains():
    """check_design on SingularityFreeN: its K_F has no sqrt(N) (the weight g is 1 at the track), and Section IV's
    gains (lam0 inside (25)) on mecanum4 at 500 Hz break the held loop: an error with a remedy."""
    robot, u_max = PRESETS["mecanum4"]
    lam0 = 0.4 * np.linalg.eigvalsh(_HaH(robot))[0]
    law = oa.SingularityFreeN(robot.geometry, oa.paper_gains(n_wheels=4, lam0=lam0, a_hat0=list(robot.physics.a)))
    found = {f.code: f for f in oa.check_design(robot, law, **_kw(u_max))}
    assert found["lambda0_bound"].level == "info"
    assert found["discrete_margin"].level == "error" and "(1/lam0)" in found["discrete_margin"].message
    assert "Remedy" in found["discrete_margin"].message
    assert "adaptive_gain" in found


def test_the_three_wheel_kinds_refuse_n_wheels_and_name_proposed_n():
    robot, u_max = PRESETS["omni4"]
    for kind in design.THREE_WHEEL_KINDS:
        with pytest.raises(ValueError, match="proposed_n"):
            oa.design_controller(robot, kind=kind, **_kw(u_max))


@pytest.mark.parametrize("kind", ["proposed_n", "pid"])
def test_rule_2s_gain_is_continuous_in_the_sample_time_where_the_motors_cross_the_rate_cap(kind):
    """omni4's fastest motor mode is 33 /s, so 1/(10 T) crosses it at T = 3.0 ms: at 2.9 and 3.1 ms the velocity
    loop's gain c must be nearly the same (the margin's c scales about as 1/T: 3.1/2.9 = 1.07; 1.2 leaves room),
    and the closed loop's fastest rate stays within max(1/(10 T), 10 x the motors' own)."""
    robot, u_max = PRESETS["omni4"]
    M, D = _velocity_matrices(robot)
    open_fastest = scipy.linalg.eigh(D, M, eigvals_only=True)[-1]
    assert 1 / (design.SAMPLES_PER_LOOP * 3.1e-3) < open_fastest < 1 / (design.SAMPLES_PER_LOOP * 2.9e-3)
    gains = {}
    for T_ in (2.9e-3, 3.1e-3):
        c = oa.design_controller(robot, kind=kind, sample_time=T_, u_max=u_max, reference=REF)
        K_F = _K_F(robot, c)
        gains[T_] = np.linalg.eigvalsh(K_F)[0]
        cap = max(1 / (design.SAMPLES_PER_LOOP * T_), design.MOTOR_SPEEDUP * open_fastest)
        assert scipy.linalg.eigh(D + K_F, M, eigvals_only=True)[-1] <= cap * (1 + 1e-9)
    assert 1.0 <= gains[2.9e-3] / gains[3.1e-3] < 1.2


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_off_the_transition_band_the_n_wheel_law_keeps_half_its_near_track_damping(preset):
    """Rule 4 for the N-wheel law: where every |(H S)_i a_hat_i| >> delta, g ~ 0 and u_r is off, and the law's
    damping along S (-S^T F / ||S||^2, F = H^T I_a u / r, with theta_hat = 0 so that w = k_s S) is about k_s;
    the design makes that at least 0.45 x the smallest eigenvalue of its near-track K_F (k_s = c / 2, and
    K_F >= c / 0.9 I since lam0 = 0.9 lambda_min(H^T I_a H)). 1 % for the residual g at the sampled states."""
    robot, u_max = PRESETS[preset]
    law = oa.design_controller(robot, kind="proposed_n", **_kw(u_max))
    H = wheel_matrix(0.0, robot)
    a = np.asarray(robot.physics.a)
    near = np.linalg.eigvalsh(_K_F(robot, law))[0]
    xc = law.initial_state()
    xc[: len(law.gains.theta_hat0)] = 0.0  # Y theta_hat = 0: w = k_s S
    rng = np.random.default_rng(7)
    at_rest = (np.zeros(3), np.zeros(3), np.zeros(3))
    for _ in range(50):
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        q = H @ direction
        size = 30 * law.gains.delta / np.min(np.abs(q[np.abs(q) > 0.2 * np.abs(q).max()]) * a.max())
        x = np.concatenate([np.zeros(3), -size * direction])  # S = e_dot + Lam e = xi_dot (e = 0, reference at rest)
        s = law.evaluate(0.0, x, xc, at_rest)
        S = s.diag["S"]
        F = H.T @ (a * s.u) / robot.geometry.r
        damping = -S @ F / (S @ S)
        assert damping >= 0.45 * near * 0.99


def test_the_designed_n_wheel_law_tracks_omni4_with_its_weakest_motors():
    """The campaign's weakest motors (a at 0.4x nominal on every wheel, b nominal: the figure-eight then needs
    10.3 V of the 12) with the nominal robot's designed gains, 12 s sampled at 500 Hz from Section IV's initial
    state: the error over 2-12 s stays under 10 mm (measured 2.1 mm; the rate-capped gains with k_s = c / 40 left
    0.67 m)."""
    robot, u_max = PRESETS["omni4"]
    law = oa.design_controller(robot, kind="proposed_n", **_kw(u_max))
    weak = replace(robot, physics=replace(robot.physics, a=tuple(0.4 * np.asarray(robot.physics.a))))
    with pytest.warns(oa.DesignWarning, match="saturation_ahead"):  # 86 % of the supply: the run still tracks
        res = oa.simulate(weak, law, REF, oa.PAPER_INITIAL_STATE, 12.0, mode="sampled", sample_time=T, u_max=u_max)
    assert res.status == "ok"
    assert np.abs(res.e[res.t >= 2.0]).max() < 0.010


def test_the_designed_n_wheel_law_does_not_chatter_once_its_estimates_are_kicked():
    """Rule 8: theta_hat in the robust preset's box. One draw of the omni4 campaign (motors 0.7-1.6x, friction
    0.4-0.7x, the centre of mass 16 cm off): the approach from 0.3 m off (S = Lam e, about 7 m/s) drives the
    friction estimates to 30x their value without the box, the layer's gain ||Y theta_hat|| / eps follows, and
    the held loop rings sample to sample at the supply (u changes sign in 32 % of the wheel-samples of 6-12 s,
    16 % of them at 12 V). With the box: under 2 % sign changes (the figure-eight's own reversals are 0.2 %)
    and no sample at the supply."""
    robot, u_max = PRESETS["omni4"]
    law = oa.design_controller(robot, kind="proposed_n", **_kw(u_max))
    draw = replace(robot, physics=replace(robot.physics, m=12.9, d=0.157, phi=-0.668, a=(0.293, 0.448, 0.209, 0.235),
                                          b=(0.081, 0.093, 0.122, 0.077)))
    res = oa.simulate(draw, law, REF, oa.PAPER_INITIAL_STATE, 12.0, mode="sampled", sample_time=T, u_max=u_max)
    late = res.u[res.t >= 6.0]
    assert (np.diff(np.sign(late), axis=0) != 0).mean() < 0.02
    assert np.abs(late).max() < u_max
    assert np.abs(res.e[res.t >= 2.0]).max() < 0.010
