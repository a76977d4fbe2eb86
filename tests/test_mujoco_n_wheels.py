"""MujocoPlant on four- and five-wheel layouts, omni and mecanum rollers: the mass matrix against the model's to
1e-12, the no-slip limit, 2 s of open loop against the analytic plant, and the wheel loads at rest against
normal_loads' equal springs."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from omniadapt.model import mass_matrix, wheel_matrix
from omniadapt.plants import AnalyticPlant
from wheel_layouts import N_WHEEL_ROBOTS

mujoco = pytest.importorskip("mujoco")

from omniadapt.plants.mujoco import GRAVITY, MujocoPlant, normal_loads  # noqa: E402


def _full_mass_matrix(model, data):
    M = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, data, M)  # MuJoCo 4: (model, data, dst)
    except TypeError:
        mujoco.mj_fullM(model, M, data.qM)  # MuJoCo 3
    return M


@pytest.mark.parametrize("name", sorted(N_WHEEL_ROBOTS))
def test_mass_matrix_is_the_models_to_1e_12(name):
    """G^T M_full G, MuJoCo's inertia of base, hubs, rollers (tilted for mecanum) and armature in xi under the
    rolling constraint (wheel i at (H xi_dot)_i / r, rollers held), is M(theta) with I_w; with the wheels locked,
    the base's planar block is M of (17) without I_w. Round-off only: 1e-12 relative (measured < 1e-15)."""
    robot = N_WHEEL_ROBOTS[name]()
    plant = MujocoPlant(robot)
    assert plant.wheel_inertias == pytest.approx([robot.physics.I_w] * robot.n_wheels, rel=1e-15)
    bare = dataclasses.replace(robot, physics=dataclasses.replace(robot.physics, I_w=0.0))
    m, d = plant.model, mujoco.MjData(plant.model)
    rng = np.random.default_rng(7)
    for theta in (0.0, 0.7, -2.4):
        d.qpos[:] = m.qpos0
        d.qpos[7:] = rng.uniform(-np.pi, np.pi, m.nq - 7)  # wheel and roller angles
        d.qpos[3:7] = [math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2)]
        mujoco.mj_forward(m, d)
        M_full = _full_mass_matrix(m, d)
        G = np.zeros((m.nv, 3))
        G[0, 0] = G[1, 1] = 1.0
        G[3:6, 2] = d.xmat[m.body("base").id].reshape(3, 3).T @ [0.0, 0.0, 1.0]  # free joint: body-frame spin
        H = wheel_matrix(theta, robot)
        for i in range(robot.n_wheels):
            G[m.jnt_dofadr[m.joint(f"wheel{i + 1}").id]] = H[i] / robot.geometry.r  # (8)
        M = mass_matrix(theta, robot)
        np.testing.assert_allclose(G.T @ M_full @ G, M, rtol=1e-12, atol=1e-12 * np.max(np.abs(M)))
        M0 = mass_matrix(theta, bare)
        planar = M_full[np.ix_([0, 1, 5], [0, 1, 5])]
        np.testing.assert_allclose(planar, M0, rtol=1e-12, atol=1e-12 * np.max(np.abs(M0)))


@pytest.mark.parametrize("name", ["mecanum4", "five"])
def test_each_wheel_alone_moves_the_robot_as_H_predicts(name):
    """The no-slip limit (friction 10): u_i = 1 V on one wheel from rest; after 0.2 s the displacement of P
    agrees with the analytic plant's in direction to cos > 0.999 and in size to 3 % (measured: cos > 0.9999,
    size within 1 %), so each mecanum roller's hand and each wheel's drive direction are the model's."""
    robot = N_WHEEL_ROBOTS[name]()
    plant = MujocoPlant(robot, friction=10.0)
    x0 = np.array([0.1, -0.2, 0.4, 0.0, 0.0, 0.0])
    for wheel in range(robot.n_wheels):
        u = np.zeros(robot.n_wheels)
        u[wheel] = 1.0
        a, mj = AnalyticPlant(robot, 4).start(x0), plant.start(x0)
        for _ in range(200):
            a.step(u, 1e-3)
            mj.step(u, 1e-3)
        da, dm = a.output()[:3] - x0[:3], mj.output()[:3] - x0[:3]
        assert da @ dm / (np.linalg.norm(da) * np.linalg.norm(dm)) > 0.999, wheel
        assert np.linalg.norm(dm - da) < 0.03 * np.linalg.norm(da), wheel


@pytest.mark.parametrize(("name", "share"), [("omni4", 0.002), ("mecanum4", 0.015), ("five", 0.015)])
def test_two_seconds_of_open_loop_agree_with_the_analytic_plant(name, share):
    """2 s of sinusoidal voltages, one phase per wheel, at the default friction (1.0): the largest distance
    between the MuJoCo and analytic positions of P stays below ``share`` of the distance travelled. Measured:
    0.04 % for four omni wheels, 0.6 % for mecanum (the contact runs along each tilted roller as it passes, and
    the rollers slip more) and for the five mixed wheels; the tolerances leave 2.5x to 5x of that."""
    robot = N_WHEEL_ROBOTS[name]()
    n = robot.n_wheels
    x0 = np.array([0.1, -0.2, 0.4, 0.0, 0.0, 0.0])
    a, mj = AnalyticPlant(robot, 4).start(x0), MujocoPlant(robot).start(x0)
    travelled, worst, prev = 0.0, 0.0, x0[:2]
    for k in range(2000):
        u = np.array([3.0 * math.sin(1.3 * k * 1e-3 + i) + i - n / 2 for i in range(n)])
        a.step(u, 1e-3)
        mj.step(u, 1e-3)
        xa, xm = a.output(), mj.output()
        travelled += float(np.linalg.norm(xa[:2] - prev))
        prev = xa[:2]
        worst = max(worst, float(np.linalg.norm(xa[:2] - xm[:2])))
    assert travelled > 0.1  # the robot went somewhere
    assert worst < share * travelled
    assert not mj.summary()["contact_lost"] and mj.summary()["failure"] is None


def test_a_centre_of_mass_outside_the_support_polygon_is_refused():
    """Four wheels are statically indeterminate, so the check is geometric: the centre of mass must lie inside the
    convex hull of the contacts (the mecanum preset's reaches 0.235 m forward)."""
    robot = N_WHEEL_ROBOTS["mecanum4"]()
    moved = lambda d: dataclasses.replace(robot, physics=dataclasses.replace(robot.physics, d=d, phi=0.0))  # noqa: E731
    with pytest.raises(ValueError, match="d = 0.3, phi = 0.0: the centre of mass lies outside the polygon of wheel"):
        MujocoPlant(moved(0.3))
    MujocoPlant(moved(0.2))


@pytest.mark.parametrize(("name", "share"), [("omni4", 0.01), ("mecanum4", 0.01)])
def test_rests_on_the_equal_stiffness_loads(name, share):
    """At rest, MuJoCo's contact normal forces balance the weight and its moment (to 1e-6 of m g and 1e-4 of
    m g |p|; measured 1e-9 and 2e-6: the rolling contact sits a few um off the wheel's centre line), and they are
    normal_loads' equal springs to ``share`` of m g. Measured: 0.55 N of 118 N (0.46 %) on omni4, 0.17 N of
    196 N (0.09 %) on mecanum4, so 1 % leaves 2x to 10x. The difference lies wholly in the one load pattern the
    balance leaves free (+-1/2 alternating around the rectangle): MuJoCo's soft contacts are not quite equal
    linear springs. Their impedance rises over the first 0.1 mm of penetration (the loaded rollers sink
    ~0.08 mm), so a more loaded wheel is stiffer; with a constant impedance the difference shrinks to 40-70 %,
    the rest being MuJoCo's constraint softness, which scales with each contact's effective mass."""
    robot = N_WHEEL_ROBOTS[name]()
    run = MujocoPlant(robot).start(np.array([0.2, -0.1, 1.0, 0.0, 0.0, 0.0]))
    for _ in range(50):
        run.step(np.zeros(robot.n_wheels), 1e-3)
    assert run.wheel_contacts().all()
    measured, model = run.wheel_loads(), normal_loads(robot)
    p = robot.physics
    weight = p.m * GRAVITY
    P = np.array([[w.x, w.y] for w in robot.geometry.wheels])
    A = np.vstack([np.ones(robot.n_wheels), P.T])
    com = p.d * np.array([math.cos(p.phi), math.sin(p.phi)])
    assert abs(measured.sum() - weight) < 1e-6 * weight
    reach = np.max(np.linalg.norm(P, axis=1))
    np.testing.assert_allclose(P.T @ measured, weight * com, rtol=0, atol=1e-4 * weight * reach)
    np.testing.assert_allclose(measured, model, rtol=0, atol=share * weight)
    twist = np.linalg.svd(A)[2][-1]  # the balance's null space (one pattern for four wheels), unit norm
    np.testing.assert_allclose(np.abs(twist), 0.5, rtol=1e-12)  # a rectangle: +-1/2 on every wheel
    residual = measured - model
    assert np.linalg.norm(residual - (twist @ residual) * twist) < 0.02 * np.linalg.norm(residual) + 1e-6 * weight


def test_contacts_on_one_line_are_refused_by_name():
    """Four wheels on the x-axis (rank 3: their drive directions differ): the plant names the fault before it
    builds anything (not the convex hull's own error)."""
    from omniadapt.model import Geometry, Physics, Robot, Wheel

    wheels = [Wheel(-0.3, 0.0, 0.3, 0.05), Wheel(0.1, 0.0, 1.5, 0.05), Wheel(0.3, 0.0, 2.5, 0.05),
              Wheel(0.5, 0.0, -1.0, 0.05)]
    robot = Robot(Geometry.from_wheels(wheels), Physics(m=10.0, J=0.5, d=0.0, phi=0.0, a=(0.3,) * 4, b=(0.2,) * 4))
    with pytest.raises(ValueError, match="the 4 wheel contacts lie on one line"):
        MujocoPlant(robot)
