"""Wheel layouts beyond the paper's: a five-wheel irregular one, and random layouts for Hypothesis."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st

from omniadapt.model import Geometry, Physics, Robot, Wheel, mecanum4_robot, omni4_robot
from omniadapt.model.wheels import layout_rank_error

#: Five wheels at their own distances, drive directions, radii and roller angles (omni, both mecanum hands and
#: a 70-degree roller): no symmetry at all, so H^T H depends on theta.
FIVE_WHEELS = (
    Wheel(0.30, 0.05, 1.4, 0.05),
    Wheel(-0.10, 0.28, 2.9, 0.06, math.pi / 4),
    Wheel(-0.25, -0.12, -2.0, 0.05, 3 * math.pi / 4),
    Wheel(0.05, -0.30, -0.2, 0.045),
    Wheel(0.18, -0.15, 0.9, 0.055, math.radians(70.0)),
)


def five_wheel_robot(I_w: float = 1e-3) -> Robot:
    """A 9-kg robot on :data:`FIVE_WHEELS` with five different motors."""
    return Robot(Geometry.from_wheels(FIVE_WHEELS),
                 Physics(m=9.0, J=0.45, d=0.04, phi=-0.7, a=(0.3, 0.25, 0.35, 0.28, 0.32),
                         b=(0.2, 0.15, 0.25, 0.18, 0.22), I_w=I_w))


#: The robots the N-wheel checks run on: the two presets and the five-wheel layout.
N_WHEEL_ROBOTS = {"omni4": omni4_robot, "mecanum4": mecanum4_robot, "five": five_wheel_robot}

_rollers = st.sampled_from([math.pi / 2, math.pi / 4, 3 * math.pi / 4, -math.pi / 4, 1.2])


@st.composite
def layout_robots(draw, n_wheels: int) -> Robot:
    """Random robots on random wheel layouts of rank 3 (positions within 0.5 m, radii 3 to 10 cm), I_w > 0."""
    f = lambda lo, hi: st.floats(lo, hi, allow_nan=False)
    wheels = tuple(Wheel(draw(f(-0.5, 0.5)), draw(f(-0.5, 0.5)), draw(f(-math.pi, math.pi)), draw(f(0.03, 0.1)),
                         draw(_rollers)) for _ in range(n_wheels))
    assume(not layout_rank_error(wheels))
    rows = Geometry.from_wheels(wheels).body_rows()
    assume(np.linalg.svd(rows, compute_uv=False)[-1] > 0.05)  # well conditioned: M of moderate condition number
    physics = Physics(m=draw(f(1.0, 30.0)), J=draw(f(0.5, 30.0)), d=draw(f(0.0, 0.4)), phi=draw(f(-3.0, 3.0)),
                      a=tuple(draw(f(0.05, 1.0)) for _ in range(n_wheels)),
                      b=tuple(draw(f(0.0, 0.5)) for _ in range(n_wheels)), I_w=draw(f(1e-4, 0.01)))
    return Robot(Geometry.from_wheels(wheels), physics)
