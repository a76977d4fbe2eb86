"""The general wheel description: row i of H from wheel i's rolling constraint, against (9), against the
standard mecanum kinematics, and the errors of singular layouts."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import omniadapt
from omniadapt.model import (
    Geometry,
    Wheel,
    balanced_wheels,
    mass_matrix,
    mecanum4_robot,
    mecanum4_wheels,
    omni4_robot,
    paper_geometry,
    paper_robot,
    wheel_gram,
    wheel_matrix,
    wheel_matrix_inverse,
    wheel_matrix_rate,
    wheel_speeds,
)
from strategies import angle, vec3
from wheel_layouts import FIVE_WHEELS, layout_robots


def _rot(theta):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


@given(theta=angle)
def test_general_rows_equal_9_for_the_paper_layout(theta):
    """The paper's wheels as Wheel objects (at l (cos alpha_i, sin alpha_i), driving along the tangent
    alpha_i - pi/2, omni) give (9) to 1e-15, and its theta-derivative too."""
    paper = paper_geometry()
    general = Geometry.from_wheels(paper.wheels)
    assert general.layout is not None  # the general path, not (9) again
    np.testing.assert_allclose(wheel_matrix(theta, general), wheel_matrix(theta, paper), rtol=0, atol=1e-15)
    np.testing.assert_allclose(wheel_matrix_rate(theta, general), wheel_matrix_rate(theta, paper), rtol=0,
                               atol=1e-15)
    assert (general.r, general.n_wheels) == (paper.r, 3)
    assert general.l == pytest.approx(paper.l, rel=1e-15)
    np.testing.assert_allclose(general.alpha, paper.alpha, atol=1e-15)


def test_the_paper_geometry_is_unchanged():
    """Geometry(r, l, alpha) keeps its fields, repr and (9) exactly."""
    g = paper_geometry()
    assert g.layout is None
    assert repr(g) == f"Geometry(r=0.08, l=0.3, alpha={g.alpha!r})"
    ang = 0.4 + np.asarray(g.alpha)
    np.testing.assert_array_equal(wheel_matrix(0.4, g),
                                  np.column_stack([np.sin(ang), -np.cos(ang), np.full(3, -0.3)]))


@given(vx=st.floats(-2, 2), vy=st.floats(-2, 2), wz=st.floats(-3, 3), theta=angle,
       lx=st.floats(0.1, 0.5), ly=st.floats(0.1, 0.5), r=st.floats(0.03, 0.1))
def test_mecanum_rows_equal_ros_mecanum_drive_controller(vx, vy, wz, theta, lx, ly, r):
    """ros2_controllers' mecanum_drive_controller (mecanum_drive_controller.cpp, update_and_write_commands):
    with k = sum_of_robot_center_projection_on_X_Y_axis = lx + ly and the body-frame velocity (vx, vy, wz),
    front_left = (vx - vy - k wz) / r, front_right = (vx + vy + k wz) / r, rear_left = (vx + vy - k wz) / r,
    rear_right = (vx - vy + k wz) / r."""
    g = Geometry.from_wheels(mecanum4_wheels(r, lx, ly))
    k = lx + ly
    ros = np.array([vx - vy - k * wz, vx + vy + k * wz, vx + vy - k * wz, vx - vy + k * wz]) / r
    xi_dot = np.array([*(_rot(theta) @ [vx, vy]), wz])  # the same motion in the world frame
    np.testing.assert_allclose(wheel_speeds(theta, xi_dot, g), ros, rtol=1e-12, atol=1e-12 * (1 + np.abs(ros).max()))


@given(robot=layout_robots(5), xi_dot=vec3, theta=angle)
def test_each_row_is_its_wheels_rolling_constraint(robot, xi_dot, theta):
    """Derived independently, point by point: the floor point under wheel i moves at v = p_dot + theta_dot
    k x R c_i; the wheel's rolling moves it at r_i omega_i d_i, and the rollers, free about e_i, add only a
    velocity normal to e_i. So (v - r_i omega_i d_i) . e_i = 0, with e_i at gamma_i to the axle."""
    omega = wheel_speeds(theta, xi_dot, robot)
    R = _rot(theta)
    for w, om in zip(robot.geometry.wheels, omega, strict=True):
        c = R @ [w.x, w.y]
        v = xi_dot[:2] + xi_dot[2] * np.array([-c[1], c[0]])
        d = R @ [math.cos(w.drive_angle), math.sin(w.drive_angle)]
        axle = np.array([-d[1], d[0]])
        e = math.cos(w.roller_angle) * axle + math.sin(w.roller_angle) * d
        assert (v - w.radius * om * d) @ e == pytest.approx(0.0, abs=1e-12 * (1 + np.abs(v).max()))


def test_per_wheel_radii_fold_into_the_rows():
    """omega = H xi_dot / r with r wheel 1's radius: a wheel twice as large turns half as fast."""
    small = [Wheel(0.2, 0.0, math.pi / 2, 0.05), Wheel(-0.1, 0.17, -2.6, 0.05), Wheel(-0.1, -0.17, -0.5, 0.05)]
    large = [*small[:2], replace(small[2], radius=0.1)]
    xi_dot = np.array([0.3, -0.2, 0.7])
    w_small = wheel_speeds(0.3, xi_dot, Geometry.from_wheels(small))
    w_large = wheel_speeds(0.3, xi_dot, Geometry.from_wheels(large))
    np.testing.assert_allclose(w_large, w_small * [1, 1, 0.5], rtol=1e-15)
    assert Geometry.from_wheels(large).r == 0.05


def test_omni4_is_the_symmetric_case_and_balanced():
    g = omni4_robot().geometry
    assert g.layout is None and g.n_wheels == 4 and balanced_wheels(g)
    general = Geometry.from_wheels(g.wheels)
    for theta in (0.0, 0.9, -2.2):
        np.testing.assert_allclose(wheel_matrix(theta, general), wheel_matrix(theta, g), atol=1e-15)
    np.testing.assert_allclose(wheel_gram(general), np.diag([2.0, 2.0, 4 * g.l**2]), atol=1e-15)


def test_mecanum4_has_unequal_sides_and_constant_H_T_H():
    """The mecanum preset: half-length != half-width; its H^T H = diag(4, 4, 4 (lx + ly)^2) at every theta
    (each 45-degree wheel has |k| = sqrt 2), so I_w folds into the paper's parameters."""
    robot = mecanum4_robot()
    g = robot.geometry
    xs, ys = {abs(w.x) for w in g.wheels}, {abs(w.y) for w in g.wheels}
    assert len(xs) == len(ys) == 1 and xs != ys
    assert balanced_wheels(g)
    k = xs.pop() + ys.pop()
    for theta in (0.0, 0.7, 2.5):
        H = wheel_matrix(theta, g)
        np.testing.assert_allclose(H.T @ H, np.diag([4.0, 4.0, 4 * k**2]), atol=1e-14)
    np.testing.assert_allclose(wheel_gram(g), np.diag([4.0, 4.0, 4 * k**2]), atol=1e-14)
    assert not balanced_wheels(Geometry.from_wheels(FIVE_WHEELS))


def test_presets_are_plausible_robots():
    for robot in (omniadapt.omni4_robot(), omniadapt.mecanum4_robot()):
        p = robot.physics
        assert robot.n_wheels == 4 and len(p.a) == len(p.b) == 4
        assert 5.0 <= p.m <= 50.0 and 0.05 <= p.J <= 5.0 and p.I_w > 0.0
        assert np.linalg.eigvalsh(mass_matrix(0.3, robot))[0] > 0.0
        # A full-scale 12 V to 24 V step reaches the order of 1 m/s: a = u * a / b omega balance at the wheel.
        top_speed = 24.0 * max(p.a) / min(p.b) * robot.geometry.r
        assert 0.3 < top_speed < 5.0


def test_inverse_of_a_general_layout():
    g = Geometry.from_wheels(FIVE_WHEELS)
    np.testing.assert_allclose(wheel_matrix_inverse(0.4, g) @ wheel_matrix(0.4, g), np.eye(3), atol=1e-13)
    g3 = Geometry.from_wheels(FIVE_WHEELS[:3])
    np.testing.assert_allclose(wheel_matrix_inverse(0.4, g3) @ wheel_matrix(0.4, g3), np.eye(3), atol=1e-13)


def test_singular_layouts_are_refused():
    forward = [Wheel(0.2, 0.1 * i, 0.0, 0.05) for i in range(-1, 3)]  # every omni wheel drives along x
    with pytest.raises(ValueError, match="rank 2, must have rank 3: give the wheels drive directions"):
        Geometry.from_wheels(forward)
    centre = [Wheel(0.0, 0.0, 0.0, 0.05), Wheel(0.0, 0.2, math.pi / 2, 0.05), Wheel(0.0, -0.2, math.pi / 2, 0.05)]
    with pytest.raises(ValueError, match="wheel 1 at the centre .x = y = 0. cannot turn the platform"):
        Geometry.from_wheels(centre)
    # A wheel at the centre is fine where the others span turning.
    Geometry.from_wheels([*mecanum4_wheels(), Wheel(0.0, 0.0, 0.3, 0.05)])
    with pytest.raises(ValueError, match="roller_angle = 0.0: must be strictly between 0 and pi"):
        Wheel(0.2, 0.0, 0.0, 0.05, roller_angle=0.0)
    with pytest.raises(ValueError, match="roller_angle"):
        Wheel(0.2, 0.0, 0.0, 0.05, roller_angle=math.pi)
    with pytest.raises(ValueError, match="radius = 0.0: must be > 0"):
        Wheel(0.2, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="2 wheels: needs at least 3"):
        Geometry.from_wheels(mecanum4_wheels()[:2])
    with pytest.raises(ValueError, match="wheel 2: x = 'a': must be a finite number"):
        Geometry.from_wheels([{"x": 0.2, "y": 0, "drive_angle": 0, "radius": 0.05},
                              {"x": "a", "y": 0, "drive_angle": 0, "radius": 0.05}])


def test_a_layouts_r_l_alpha_follow_from_its_wheels():
    g = Geometry.from_wheels(FIVE_WHEELS)
    assert g.r == FIVE_WHEELS[0].radius and g.l == max(w.distance for w in FIVE_WHEELS)
    np.testing.assert_allclose(g.alpha, [math.atan2(w.y, w.x) for w in FIVE_WHEELS], rtol=0)
    with pytest.raises(ValueError, match="follow from the wheels; build it with Geometry.from_wheels"):
        replace(g, r=0.1)
    assert Geometry.from_wheels(FIVE_WHEELS) == g and hash(Geometry.from_wheels(FIVE_WHEELS)) == hash(g)
    assert g != Geometry.from_wheels([*FIVE_WHEELS[:4], replace(FIVE_WHEELS[4], roller_angle=1.0)])
    assert eval(repr(g), {"Geometry": Geometry, "Wheel": Wheel}) == g  # noqa: S307 (our own repr)
    assert paper_robot().geometry == Geometry(0.08, 0.3)
