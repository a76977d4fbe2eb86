"""Cross-check of M and V xi_dot of (17) against MuJoCo's rigid-body engine."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omniadapt.model import coriolis_matrix, mass_matrix, paper_robot

mujoco = pytest.importorskip("mujoco")

MJCF = """
<mujoco>
  <option gravity="0 0 0"/>
  <worldbody>
    <body name="platform">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="theta" type="hinge" axis="0 0 1"/>
      <inertial pos="{cx} {cy} 0" mass="{m}" diaginertia="{J} {J} {J}"/>
    </body>
  </worldbody>
</mujoco>
"""


def _full_mass_matrix(model, data, out):
    """mj_fullM changed signature in MuJoCo 4 (model, data, dst); 3.x took (model, dst, qM)."""
    try:
        mujoco.mj_fullM(model, data, out)
    except TypeError:
        mujoco.mj_fullM(model, out, data.qM)


def test_mass_matrix_and_bias_match_mujoco():
    robot = paper_robot()
    p = robot.physics
    model = mujoco.MjModel.from_xml_string(
        MJCF.format(cx=p.d * math.cos(p.phi), cy=p.d * math.sin(p.phi), m=p.m, J=p.J))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(7)
    for _ in range(20):
        q, qd = rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3)
        data.qpos[:], data.qvel[:] = q, qd
        mujoco.mj_forward(model, data)
        M = np.zeros((3, 3))
        _full_mass_matrix(model, data, M)
        # MuJoCo works in double precision with its own kinematic tree: agreement to ~1e-12 relative.
        np.testing.assert_allclose(M, mass_matrix(q[2], robot), rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(data.qfrc_bias, coriolis_matrix(q[2], qd[2], robot) @ qd,
                                   rtol=1e-10, atol=1e-10)
