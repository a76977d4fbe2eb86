"""design_controller: the design rules' properties (docs/design.md, "Design rules") and the issue's acceptance runs.

The rules are checked as stated, against independent computations: the designed held loop keeps its discrete
margin; scaling the robot's inertias and damping by k (its time constants fixed) scales k_s, Gamma_theta and the
PID's kp by k and Gamma_a by 1/k and leaves the rest; check_design finds nothing a gain could remove. The
acceptance runs: Section IV at 1 kHz against the shipped gains, the light fast-servo robot at 500 Hz on the
analytic plant and on an MJCF model of it written in another convention."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

import omniadapt as oa
from omniadapt.controllers import design
from omniadapt.controllers.feasibility import _velocity_matrices, gain_margin, reference_demand
from omniadapt.model import lambda0, wheel_matrix

LIGHT = oa.Robot(oa.Geometry(r=0.035, l=0.08),
                 oa.Physics(m=0.67, J=0.0027, d=0.0, phi=0.0, a=(5.0,) * 3, b=(5.0,) * 3, I_w=5e-3))
LIGHT_T, LIGHT_U_MAX = 2e-3, 16.0
LIGHT_REF = oa.Circle(radius=0.3, omega=0.5)
LIGHT_X0 = np.array([0.31, 0.0, 0.0, 0.0, 0.15, 0.0])
PAPER = dict(sample_time=1e-3, u_max=24.0, reference=oa.paper_reference())
CASES = {"paper": (oa.paper_robot(), PAPER),
         "light": (LIGHT, dict(sample_time=LIGHT_T, u_max=LIGHT_U_MAX, reference=LIGHT_REF))}


def _K_F(robot, controller):
    """The law's near-track velocity feedback, written out again from (28) / the PID / the CE law."""
    H = wheel_matrix(0.0, robot)
    HaH = H.T @ (np.asarray(robot.physics.a)[:, None] * H)
    if isinstance(controller, oa.InverseKinematicsPID):
        return controller.kp / robot.geometry.r**2 * HaH
    g = controller.gains
    if isinstance(controller, oa.CertaintyEquivalenceAdaptive):
        return g.k_s * np.eye(3)  # (1/r) H^T I_a u = -(k_s S + Y theta_hat) with the nominal a
    ref = CASES["paper" if robot.physics.m == 8.0 else "light"][1]["reference"]
    y_theta = float(reference_demand(robot, ref, 2 * math.pi / ref.omega)["force"].max())
    weight = 1.0 if isinstance(controller, oa.SingularityFreeN) else math.sqrt(3)  # (N28b)'s g = 1, (28)'s sqrt(3)
    return weight / g.lam0 * (g.k_s + y_theta / g.eps) * HaH


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("kind", ["proposed", "certainty_equivalence", "pid", "proposed_n"])
def test_the_designed_held_loop_keeps_its_discrete_margin(case, kind):
    """Rule 2: g* >= DESIGN_MARGIN = 4 (it binds, or the closed-loop rate cap 1/(10 T) does, then g* is larger);
    lam0 is 0.9 of (25)'s bound; check_design finds no error and no warning but the plant's time constant."""
    robot, kw = CASES[case]
    c = oa.design_controller(robot, kind=kind, **kw)
    _, g_star = gain_margin(robot, _K_F(robot, c), kw["sample_time"])
    assert g_star >= design.DESIGN_MARGIN * (1 - 1e-6)
    if kind != "pid":
        assert c.gains.lam0 == pytest.approx(0.9 * lambda0(robot), rel=1e-12)
    found = oa.check_design(robot, c, **kw)
    assert {f.code for f in found if f.level != "info"} <= {"time_constant"}
    assert not any(f.level == "error" for f in found)


def test_on_the_light_robot_the_margin_binds_and_on_the_paper_robot_the_rate_cap():
    """Which half of rule 2 sets c: the servo robot (motors faster than 1/(10 T)) gets exactly g* = 4; the
    paper's (motors at 0.4-5 /s) gets its fastest closed-loop velocity rate at 1/(10 T) = 100 /s."""
    c = oa.design_controller(LIGHT, **CASES["light"][1])
    assert gain_margin(LIGHT, _K_F(LIGHT, c), LIGHT_T)[1] == pytest.approx(design.DESIGN_MARGIN, rel=1e-4)
    robot = oa.paper_robot()
    c = oa.design_controller(robot, **PAPER)
    M, D = _velocity_matrices(robot)
    fastest = scipy.linalg.eigh(D + _K_F(robot, c), M, eigvals_only=True)[-1]
    assert fastest == pytest.approx(1.0 / (design.SAMPLES_PER_LOOP * 1e-3), rel=1e-6)
    slowest = scipy.linalg.eigh(D + _K_F(robot, c), M, eigvals_only=True)[0]
    assert c.gains.Lam[0, 0] == pytest.approx(slowest / design.POSE_SEPARATION, rel=1e-9)  # rule 3


@pytest.mark.parametrize("k", [0.01, 3.0])  # 3: the light robot still holds its circle within 16 rad/s
@pytest.mark.parametrize("case", sorted(CASES))
def test_scaling_inertias_and_damping_by_k_scales_the_gains_as_the_rules_say(case, k):
    """m, J, I_w and b times k keep M_eff^-1 D, so the held loop's Phi, and scale G by 1/k: the largest stable
    c is k times larger (rule 2), the rates (rule 3) stay, the force the reference needs is k times larger, so
    eps = ||Y theta|| / (c - k_s) stays (rule 4) and so does delta (rule 5); Gamma_theta ~ K_F / ||Y||^2 scales
    by k (Y is kinematic), Gamma_a ~ 1 / (eps ||w||) by 1/k (rule 6); the PID's kp by k. Tolerances: the root
    finders' (1e-6 relative)."""
    robot, kw = CASES[case]
    p = robot.physics
    heavy = replace(robot, physics=replace(p, m=k * p.m, J=k * p.J, I_w=k * p.I_w, b=tuple(k * np.asarray(p.b))))
    g1 = oa.design_controller(robot, **kw).gains
    gk = oa.design_controller(heavy, **kw).gains
    assert gk.k_s == pytest.approx(k * g1.k_s, rel=1e-6)
    np.testing.assert_allclose(gk.Gamma_theta, k * g1.Gamma_theta, rtol=1e-6)
    np.testing.assert_allclose(gk.Gamma_a, g1.Gamma_a / k, rtol=1e-6)
    for name in ("eps", "delta", "lam0"):
        assert getattr(gk, name) == pytest.approx(getattr(g1, name), rel=1e-6), name
    np.testing.assert_allclose(gk.Lam, g1.Lam, rtol=1e-6)
    kp1 = oa.design_controller(robot, kind="pid", **kw).kp
    assert oa.design_controller(heavy, kind="pid", **kw).kp == pytest.approx(k * kp1, rel=1e-6)


def test_halving_the_sample_time_doubles_the_servo_robots_gain_cap_on_lam():
    """Rules 2-3 on the light robot: Lam = 1/(10 T) binds (the servo's closed loop is faster), so T/2 doubles it."""
    kw = dict(CASES["light"][1])
    lam_1 = oa.design_controller(LIGHT, **kw).gains.Lam[0, 0]
    kw["sample_time"] = LIGHT_T / 2
    assert lam_1 == pytest.approx(1.0 / (design.SAMPLES_PER_LOOP * LIGHT_T))
    assert oa.design_controller(LIGHT, **kw).gains.Lam[0, 0] == pytest.approx(2 * lam_1)


def test_section_iv_at_1khz_tracks_within_1_5x_the_shipped_error_at_no_higher_peak():
    """The acceptance run: the paper's robot, circle and initial state, 60 s sampled at 1 kHz, u_max = 24 V."""
    runs = {name: oa.simulate(oa.paper_robot(), c, oa.paper_reference(), oa.PAPER_INITIAL_STATE, 60.0,
                              mode="sampled", sample_time=1e-3, u_max=24.0).metrics()
            for name, c in (("shipped", oa.paper_controller()), ("designed", oa.design_controller(oa.paper_robot(),
                                                                                               **PAPER)))}
    assert runs["designed"].status == "ok"
    assert runs["designed"].final_error <= 1.5 * runs["shipped"].final_error
    assert runs["designed"].max_abs_voltage <= runs["shipped"].max_abs_voltage


@pytest.mark.parametrize("kind", design.KINDS)
def test_the_light_robot_tracks_a_circle_at_500hz_on_the_analytic_plant(kind):
    """Every kind's design on the light servo robot, 30 s at 500 Hz: on the path (final error under 2 cm for the
    adaptive laws and the PID, 3 cm for certainty equivalence, whose force gain is k_s I alone), saturated
    under half the time."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", oa.DesignWarning)  # the plant's 1-ms lag under 5 T: no gain removes it
        res = oa.simulate(LIGHT, oa.design_controller(LIGHT, kind=kind, **CASES["light"][1]), LIGHT_REF, LIGHT_X0,
                          30.0, mode="sampled", sample_time=LIGHT_T, u_max=LIGHT_U_MAX)
    m = res.metrics()
    assert m.status == "ok"
    assert m.final_error < (0.03 if kind == "certainty_equivalence" else 0.02)
    assert m.saturation_fraction < 0.5


def test_the_light_robot_as_an_mjcf_model_of_another_convention_tracks_with_the_designed_gains():
    """tests/models/omni3_light_rotor.xml: the light robot with its rotors as hinge armature, wheels listed
    clockwise, two axles inward, the chassis frame off centre and turned. check_design flags Section IV's gains
    on its derived robot; design_controller's track the circle (8 s at 500 Hz, the last 4 s: Lam = 50 /s has
    long settled) under 2 cm, saturated under half the time."""
    pytest.importorskip("mujoco")
    from omniadapt.plants import MjcfPlant

    plant = MjcfPlant(Path(__file__).parent / "models" / "omni3_light_rotor.xml", sample_time=LIGHT_T)
    robot = plant.robot
    assert robot.physics.I_w == pytest.approx(5e-3, rel=1e-6)
    kw = dict(sample_time=LIGHT_T, u_max=plant.u_max, reference=LIGHT_REF)
    section_iv = oa.paper_controller(robot.geometry, lam0=0.9 * lambda0(robot))
    flagged = {f.code: f.level for f in oa.check_design(robot, section_iv, **kw)}
    assert flagged["discrete_margin"] == "error"
    c = oa.design_controller(robot, **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", oa.DesignWarning)
        res = oa.simulate(plant, c, LIGHT_REF, LIGHT_X0, 8.0, mode="sampled", sample_time=LIGHT_T,
                          u_max=plant.u_max)
    m = res.metrics(final_window=4.0)
    assert m.status == "ok" and m.final_error < 0.02 and m.saturation_fraction < 0.5


def test_bad_input_is_refused_with_what_to_do():
    with pytest.raises(ValueError, match="proposed, robust, certainty_equivalence, pid, proposed_n"):
        oa.design_controller(LIGHT, sample_time=LIGHT_T, u_max=LIGHT_U_MAX, kind="sliding_mode")
    with pytest.raises(ValueError, match="slower reference"):
        oa.design_controller(oa.paper_robot(), sample_time=1e-3, u_max=24.0, reference=oa.Circle(radius=0.5,
                                                                                                   omega=2.5))
    with pytest.raises(ValueError, match="sample_time"):
        oa.design_controller(LIGHT, sample_time=0.0, u_max=LIGHT_U_MAX)
    with pytest.raises(ValueError, match="nominal"):
        oa.design_controller(LIGHT.geometry, sample_time=LIGHT_T, u_max=LIGHT_U_MAX)


def test_without_a_reference_the_design_is_sized_for_a_tenth_of_the_no_load_speed():
    """The default reference: a 1-m circle at 0.1 a u_max / b wheel speed (the slowest motor's); the design then
    equals the one given that circle explicitly."""
    robot = oa.paper_robot()
    p = robot.physics
    speed = 0.1 * min(np.asarray(p.a) / np.asarray(p.b)) * 24.0 * robot.geometry.r
    implicit = oa.design_controller(robot, sample_time=1e-3, u_max=24.0).gains
    explicit = oa.design_controller(robot, sample_time=1e-3, u_max=24.0,
                                    reference=oa.Circle(radius=1.0, omega=speed)).gains
    assert implicit == explicit
