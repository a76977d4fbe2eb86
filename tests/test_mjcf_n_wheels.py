"""MjcfPlant on a four-wheel mecanum model written in other conventions than MujocoPlant's (tests/mecanum_model.py):
the layout, rollers, motors and mass it derives, its mass matrix, and open loop against the analytic plant."""

from __future__ import annotations

import math

import numpy as np
import pytest

import mecanum_model as mm
from omniadapt.model import mass_matrix, wheel_matrix
from omniadapt.plants import AnalyticPlant

mujoco = pytest.importorskip("mujoco")

from omniadapt.plants.mjcf import MjcfPlant  # noqa: E402


@pytest.fixture(scope="module")
def plant():
    return MjcfPlant(str(mm.MODEL))


def test_model_file_is_what_the_generator_writes():
    assert mm.MODEL.read_text() == mm.mjcf()


def test_derives_the_layout_rollers_and_motors(plant):
    """Wheels counter-clockwise from the base x-axis (front-left, rear-left, rear-right, front-right, whatever the
    file's order), about the wheels' centre P (3 cm behind the chassis frame), each hinge's positive speed as the
    file has it: H is ROS's mecanum_drive_controller rows, those of the right wheels negated (their axes point
    outward, so forward is negative). Rollers at 135 / 45 degrees; a = gear, b = the joint damping."""
    robot = plant.robot
    assert [w["joint"] for w in plant.wheel_map] == ["axle_fl", "axle_rl", "axle_rr", "axle_fr"]
    np.testing.assert_allclose(plant.P, [-mm.CHASSIS_OFFSET, 0.0, 0.0], atol=1e-12)
    k = mm.HALF_LENGTH + mm.HALF_WIDTH
    ros = np.array([[1, -1, -k], [1, 1, -k], [1, -1, k], [1, 1, k]])  # FL, RL, RR, FR (ros2_controllers)
    expected = ros * np.array([1, 1, -1, -1])[:, None]
    r = robot.geometry.r
    assert r == pytest.approx(mm.R, rel=2e-4)  # the barrels' rim is round to 6 um
    np.testing.assert_allclose(wheel_matrix(0.0, robot), expected, atol=1e-9)  # one radius: no r / r_i factor
    gammas = [w.roller_angle for w in robot.geometry.wheels]
    np.testing.assert_allclose(gammas, [3 * math.pi / 4, math.pi / 4, 3 * math.pi / 4, math.pi / 4], atol=1e-9)
    assert robot.physics.a == pytest.approx((mm.GEAR,) * 4) and robot.physics.b == pytest.approx((mm.DAMPING,) * 4)
    assert robot.physics.m == pytest.approx(mm.M_CHASSIS + 4 * mm.M_WHEEL, rel=1e-9)
    assert plant.u_max == 0.5
    assert not [f for f in plant.findings if f.level != "info"], plant.findings


def test_reduced_mass_matrix_is_the_derived_robots(plant):
    """MuJoCo's inertia under the rolling constraint (wheel i at sign_i (H xi_dot)_i / r, rollers held) is
    M(theta) of the derived robot with its I_w, to 1e-12 relative (measured ~1e-15)."""
    robot, rig = plant.robot, plant.rig
    m, d = plant.model, mujoco.MjData(plant.model)
    for theta in (0.0, 0.7, -2.0):
        d.qpos[:] = m.qpos0
        d.qpos[3:7] = [math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2)]
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        try:
            mujoco.mj_fullM(m, d, M)  # MuJoCo 4: (model, data, dst)
        except TypeError:
            mujoco.mj_fullM(m, M, d.qM)  # MuJoCo 3
        G = np.zeros((m.nv, 3))
        Rb = d.xmat[rig.base].reshape(3, 3)
        p_P = Rb @ np.array(rig.P)
        G[0, 0] = G[1, 1] = 1.0
        G[0, 2], G[1, 2] = p_P[1], -p_P[0]  # the free joint moves the chassis origin: v = v_P - omega x p_P
        G[3:6, 2] = Rb.T @ [0.0, 0.0, 1.0]
        H = wheel_matrix(theta, robot)
        for i, dof in enumerate(rig.wheel_dof):
            G[dof] = rig.wheel_sign[i] * H[i] / robot.geometry.r
        Ma = mass_matrix(theta, robot)
        np.testing.assert_allclose(G.T @ M @ G, Ma, rtol=1e-12, atol=1e-12 * np.max(np.abs(Ma)))


def test_open_loop_agrees_with_the_analytic_plant(plant):
    """1 s of sinusoidal commands within ctrlrange: P's position stays within 2 % of the distance travelled of
    the analytic plant of the derived robot (measured 0.7 %: 12 tilted barrels per wheel roll less evenly)."""
    x0 = np.array([0.1, -0.2, 0.4, 0.0, 0.0, 0.0])
    a, run = AnalyticPlant(plant.robot, 4).start(x0), plant.start(x0)
    travelled, worst, prev = 0.0, 0.0, x0[:2]
    for k in range(1000):
        u = np.array([0.3 * math.sin(2e-3 * k + i) + 0.1 * i for i in range(4)])
        a.step(u, 1e-3)
        run.step(u, 1e-3)
        xa = a.output()
        travelled += float(np.linalg.norm(xa[:2] - prev))
        prev = xa[:2]
        worst = max(worst, float(np.linalg.norm(xa[:2] - run.output()[:2])))
    assert travelled > 0.1
    assert worst < 0.02 * travelled
    assert not run.summary()["contact_lost"]
