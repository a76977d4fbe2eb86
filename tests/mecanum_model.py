"""A four-wheel mecanum robot written as a user would write it, in conventions unlike MujocoPlant's: wheels in the
file in the order front-right, rear-left, front-left, rear-right; every hinge axis pointing outward (so the right
wheels' positive speed drives backward); angles in degrees; torque motors with a gear and the wheels' viscous
friction as joint damping; the chassis frame 3 cm ahead of the wheels' centre.

``python tests/mecanum_model.py`` writes tests/models/mecanum4_motor.xml; a test checks the file is what this
writes. The rollers' axes are set from where they must point at the contact (the layout of ROS's
mecanum_drive_controller: front-left and rear-right along (1, -1), the other two along (1, 1), seen from above).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

MODEL = Path(__file__).parent / "models" / "mecanum4_motor.xml"

R = 0.05  # wheel radius [m]
HALF_LENGTH, HALF_WIDTH = 0.2, 0.16
CHASSIS_OFFSET = 0.03  # the chassis frame lies this far ahead of the wheels' centre [m]
M_CHASSIS, M_WHEEL = 8.0, 0.25  # [kg]
ROLLERS = 12
GEAR, DAMPING = 2.0, 0.05  # tau = GEAR u - DAMPING omega: a = 2 N m, b = 0.05 N m s
#: name, (x, y) from the wheels' centre, the bottom roller's axis (seen from above), in file order.
WHEELS = (("fr", (HALF_LENGTH, -HALF_WIDTH), (1.0, 1.0)), ("rl", (-HALF_LENGTH, HALF_WIDTH), (1.0, 1.0)),
          ("fl", (HALF_LENGTH, HALF_WIDTH), (1.0, -1.0)), ("rr", (-HALF_LENGTH, -HALF_WIDTH), (1.0, -1.0)))


def _f(*v: float) -> str:
    return " ".join(f"{x:.10g}" for x in v)


def _euler_x(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def mjcf() -> str:
    """The model's MJCF text."""
    rho = 0.5 * R
    R_c = R - rho
    a_roll = math.sqrt(rho * rho + rho * R_c / 0.5)  # barrels for 45-degree rollers: the rim rolls at radius R
    m_r = 0.4 * M_WHEEL / ROLLERS
    m_hub = M_WHEEL - ROLLERS * m_r
    I_r = (0.2 * m_r * 2 * rho**2, 0.2 * m_r * (a_roll**2 + rho**2))  # about the roller's axis, across
    lines = ['<mujoco model="mecanum4_motor">', '  <compiler angle="degree"/>',
             '  <option timestep="0.001" integrator="implicitfast" cone="elliptic" noslip_iterations="4"/>',
             "  <default>", '    <default class="roller">', '      <joint type="hinge" axis="0 0 1"/>',
             '      <geom type="ellipsoid" contype="2" conaffinity="1" condim="3" friction="1 0 0" '
             'solref="0.002 1" solimp="0.1 0.99 0.0001 0.5 2" rgba="0.1 0.1 0.1 1"/>', "    </default>",
             "  </default>", "  <worldbody>",
             '    <geom name="ground" type="plane" size="0 0 0.05" contype="1" conaffinity="2" friction="1 0 0" '
             'solref="0.002 1" solimp="0.1 0.99 0.0001 0.5 2"/>',
             f'    <body name="chassis" pos="0 0 {R:.10g}">', "      <freejoint/>",
             f'      <inertial pos="{_f(-CHASSIS_OFFSET, 0.0, 0.0)}" mass="{M_CHASSIS:g}" '
             f'diaginertia="{_f(0.12, 0.25, 0.35)}"/>',
             f'      <geom type="box" size="{_f(HALF_LENGTH, 0.7 * HALF_WIDTH, 0.01)}" '
             f'pos="{_f(-CHASSIS_OFFSET, 0, 0.03)}" contype="0" conaffinity="0" mass="0" rgba="0.2 0.45 0.8 1"/>']
    for name, (x, y), contact_axis in WHEELS:
        left = y > 0.0
        tilt = -90.0 if left else 90.0  # the wheel frame's z (the hinge axis) along +y on the left, -y on the right
        Rw = _euler_x(tilt)
        bottom = Rw.T @ np.array([0.0, 0.0, -1.0])
        u_bottom = Rw.T @ (np.array([*contact_axis, 0.0]) / math.sqrt(2.0))
        lines += [f'      <body name="wheel_{name}" pos="{_f(x - CHASSIS_OFFSET, y, 0.0)}" euler="{_f(tilt, 0, 0)}">',
                  f'        <joint name="axle_{name}" type="hinge" axis="0 0 1" damping="{DAMPING:g}"/>',
                  f'        <inertial pos="0 0 0" mass="{m_hub:.10g}" '
                  f'diaginertia="{_f(0.25 * m_hub * R_c**2, 0.25 * m_hub * R_c**2, 0.5 * m_hub * R_c**2)}"/>',
                  f'        <geom type="cylinder" size="{_f(R_c, 0.25 * rho)}" contype="0" conaffinity="0" mass="0"/>']
        for k in range(ROLLERS):
            turn = 2 * math.pi * k / ROLLERS
            c, s = math.cos(turn), math.sin(turn)
            Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
            lines += [f'        <body pos="{_f(*(R_c * Rz @ bottom))}" zaxis="{_f(*(Rz @ u_bottom))}">',
                      '          <joint class="roller"/>',
                      f'          <inertial pos="0 0 0" mass="{m_r:.10g}" diaginertia="{_f(I_r[1], I_r[1], I_r[0])}"/>',
                      f'          <geom class="roller" size="{_f(rho, rho, a_roll)}" mass="0"/>', "        </body>"]
        lines.append("      </body>")
    lines += ["    </body>", "  </worldbody>", "  <actuator>"]
    for name, _, _ in WHEELS:
        lines.append(f'    <motor name="drive_{name}" joint="axle_{name}" gear="{GEAR:g}" ctrllimited="true" '
                     'ctrlrange="-0.5 0.5"/>')
    lines += ["  </actuator>", "</mujoco>", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    MODEL.write_text(mjcf())
