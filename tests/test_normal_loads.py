"""normal_loads for N >= 3 wheels: the three balance equations to round-off on random layouts, N = 3 against the
determinate solution, the equal-stiffness closure against the closed form of a rectangle and against the
minimum of the springs' energy, and a clear error for contacts on one line. (Against MuJoCo's contact forces:
tests/test_mujoco_n_wheels.py.)"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from omniadapt import paper_robot
from omniadapt.cli.main import main
from omniadapt.model import Geometry, Physics, Robot, Wheel, mecanum4_robot, omni4_robot
from omniadapt.plants.mujoco import GRAVITY, normal_loads, static_loads
from wheel_layouts import five_wheel_robot, layout_robots

_f = lambda lo, hi: st.floats(lo, hi, allow_nan=False)  # noqa: E731


def _contacts(robot):
    return np.array([[w.x, w.y] for w in robot.geometry.wheels])


def _spread(robot):
    """The contacts well off one line (a random rank-3 layout may put wheels on one point or line)."""
    P = _contacts(robot)
    assume(np.linalg.svd(P - P.mean(axis=0), compute_uv=False)[-1] > 0.05)


def _com(robot):
    p = robot.physics
    return np.array([p.d * math.cos(p.phi), p.d * math.sin(p.phi)])


@settings(max_examples=60)
@given(robot=st.integers(3, 6).flatmap(layout_robots), a_c=st.tuples(_f(-5.0, 5.0), _f(-5.0, 5.0)), h=_f(0.0, 0.5))
def test_balance_equations_hold_to_round_off(robot, a_c, h):
    """sum N_i = m g and sum N_i p_i = m (g c - h a_c) on random layouts of 3 to 6 wheels, centres of mass anywhere
    within 0.4 m, accelerations up to 5 m/s^2 at heights up to 0.5 m: to round-off (1e-12 of m g and m g |p|)."""
    _spread(robot)
    N = normal_loads(robot, com_acceleration=a_c, com_height=h)
    P, c, m = _contacts(robot), _com(robot), robot.physics.m
    assert N.shape == (robot.n_wheels,)
    scale = m * GRAVITY
    assert abs(N.sum() - scale) <= 1e-12 * scale
    moment = m * (GRAVITY * c - h * np.asarray(a_c))
    np.testing.assert_allclose(P.T @ N, moment, rtol=0, atol=1e-12 * scale * (1 + np.max(np.abs(P))))


@settings(max_examples=60)
@given(robot=st.integers(4, 6).flatmap(layout_robots))
def test_more_than_three_wheels_get_the_equal_springs_loads(robot):
    """N > 3: of every load set that balances, the closure is the one a rigid base on equal vertical springs k
    takes, N_i = k (w + beta . p_i) (affine in the contact), found independently as the minimum of the springs'
    energy sum N_i^2 / 2k under the balance (Lagrange multipliers, the pseudo-inverse through an SVD); and an
    affine fit of the loads over the contacts leaves only round-off."""
    _spread(robot)
    P, c, m = _contacts(robot), _com(robot), robot.physics.m
    N = normal_loads(robot)
    A = np.vstack([np.ones(len(P)), P.T])
    np.testing.assert_allclose(N, np.linalg.pinv(A) @ (m * GRAVITY * np.r_[1.0, c]), rtol=0, atol=1e-11 * m * GRAVITY)
    fit, *_ = np.linalg.lstsq(A.T, N, rcond=None)
    np.testing.assert_allclose(A.T @ fit, N, rtol=0, atol=1e-11 * m * GRAVITY)


@settings(max_examples=60)
@given(robot=layout_robots(3))
def test_three_wheels_are_the_determinate_solution(robot):
    """N = 3: the closure is the statically determinate solution A^-1 m g [1, c] to 1e-12 (relative to m g)."""
    _spread(robot)
    P, c, m = _contacts(robot), _com(robot), robot.physics.m
    A = np.vstack([np.ones(3), P.T])
    np.testing.assert_allclose(normal_loads(robot), np.linalg.solve(A, m * GRAVITY * np.r_[1.0, c]),
                               rtol=0, atol=1e-12 * m * GRAVITY)


def test_the_paper_robot_keeps_its_loads():
    """Section IV's robot: wheel 3 carries 0.89 N of the 78.5 N weight (its centre of mass 5 mm inside the
    triangle), as the determinate solution of the three balance equations says."""
    N = normal_loads(paper_robot())
    assert N.sum() == pytest.approx(8.0 * GRAVITY, rel=1e-14)
    assert N[2] == pytest.approx(0.89, abs=0.005)


@pytest.mark.parametrize("preset", [omni4_robot, mecanum4_robot])
@pytest.mark.parametrize(("d", "phi"), [(None, None), (0.06, 2.0), (0.1, -0.4)])
def test_a_rectangle_has_the_closed_form(preset, d, phi):
    """Four wheels at (+-a, +-b) (mecanum4: a = 0.235, b = 0.15; omni4's X: a = b = 0.1414): by symmetry
    sum x_i = sum y_i = sum x_i y_i = 0, so the balance of N_i = c0 + c . p_i gives
    N_i = m g / 4 (1 + x_c x_i / a^2 + y_c y_i / b^2), checked at the preset's centre of mass and two others."""
    robot = preset()
    if d is not None:
        robot = dataclasses.replace(robot, physics=dataclasses.replace(robot.physics, d=d, phi=phi))
    P, (xc, yc), m = _contacts(robot), _com(robot), robot.physics.m
    a, b = np.max(np.abs(P), axis=0)
    expected = m * GRAVITY / 4 * (1 + xc * P[:, 0] / a**2 + yc * P[:, 1] / b**2)
    np.testing.assert_allclose(normal_loads(robot), expected, rtol=1e-13)


def test_the_five_wheel_layout_uses_each_wheels_own_contact():
    """The irregular five-wheel layout (own distances and angles): moving one wheel's contact changes the loads,
    and the balance still holds, so the contacts are each wheel's (x_i, y_i), not a common radius l."""
    robot = five_wheel_robot()
    wheels = list(robot.geometry.wheels)
    wheels[3] = dataclasses.replace(wheels[3], x=wheels[3].x + 0.1)
    moved = Robot(Geometry.from_wheels(wheels), robot.physics)
    N0, N1 = normal_loads(robot), normal_loads(moved)
    assert np.max(np.abs(N1 - N0)) > 0.5  # [N]
    np.testing.assert_allclose(_contacts(moved).T @ N1, robot.physics.m * GRAVITY * _com(robot), atol=1e-12 * 100)


def test_contacts_on_one_line_are_refused():
    """Four wheels on the x-axis (a layout of rank 3: their drive directions differ): no load set balances a
    moment about that line, so the loads are refused by name, for the robot and for bare contacts."""
    wheels = [Wheel(-0.3, 0.0, 0.3, 0.05), Wheel(0.1, 0.0, 1.5, 0.05), Wheel(0.3, 0.0, 2.5, 0.05),
              Wheel(0.5, 0.0, -1.0, 0.05)]
    robot = Robot(Geometry.from_wheels(wheels), Physics(m=10.0, J=0.5, d=0.0, phi=0.0, a=(0.3,) * 4, b=(0.2,) * 4))
    with pytest.raises(ValueError, match="the 4 wheel contacts lie on one line"):
        normal_loads(robot)
    with pytest.raises(ValueError, match="the 3 wheel contacts lie on one line"):
        static_loads(np.array([[0.0, 0.0], [0.1, 0.1], [0.3, 0.3]]), np.zeros(2), 5.0)


def test_inspect_reports_the_static_loads_and_the_support_margin(capsys):
    """omniadapt inspect on a preset prints each wheel's static load (the closure named) and how far the centre of
    mass lies inside the support polygon; --json carries normal_loads' numbers."""
    assert main(["inspect", "mecanum4"]) == 0
    out = capsys.readouterr().out
    assert "static wheel loads (a rigid base on equal wheel springs): 54.97, 51.11, 46.99, 43.13 N of 196.2 N" in out
    assert "the centre of mass lies 144.1 mm inside the support polygon" in out  # 0.15 m - d sin(phi), edge y = b
    assert main(["inspect", "omni4", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    np.testing.assert_array_equal(data["static_loads"], normal_loads(omni4_robot()))
    p = omni4_robot().physics
    assert data["support_margin"] == pytest.approx(0.2 / math.sqrt(2) - p.d * math.cos(p.phi), rel=1e-12)  # x = a
    assert main(["inspect", "paper"]) == 0
    assert "(statically determinate): 44.66, 32.93, 0.8914 N of 78.48 N" in capsys.readouterr().out


def test_normal_loads_of_a_three_wheel_layout_stand_on_its_own_wheels():
    """A three-wheel general layout whose wheels sit at different distances: the loads balance the weight about
    the true contacts (x_i, y_i); they were computed at l (cos alpha_i, sin alpha_i), l the largest distance
    (30.3 N on the far wheel instead of m g / 4 = 24.5 N)."""
    robot = Robot(Geometry.from_wheels([Wheel(0.3, 0.0, math.pi / 2, 0.05),
                                        Wheel(-0.1, 0.2, math.pi / 2 + 2.0, 0.05),
                                        Wheel(-0.1, -0.2, -math.pi / 2 - 2.0, 0.05)]),
                  Physics(m=10.0, J=0.5, d=0.0, phi=0.0, a=(0.5,) * 3, b=(0.01,) * 3))
    loads = normal_loads(robot)
    contacts = np.array([(0.3, 0.0), (-0.1, 0.2), (-0.1, -0.2)])
    weight = 10.0 * GRAVITY
    # the two balances of the statics, independently: sum N = m g and sum N p = m g c with c = 0 here
    np.testing.assert_allclose(loads.sum(), weight, rtol=1e-12)
    np.testing.assert_allclose(loads @ contacts, 0.0, atol=1e-12 * weight)
    np.testing.assert_allclose(loads, [weight / 4, 3 * weight / 8, 3 * weight / 8], rtol=1e-12)
