"""Hypothesis strategies for robots and states."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import strategies as st

from omniadapt.model import Geometry, Physics, Robot

angle = st.floats(-2 * math.pi, 2 * math.pi, allow_nan=False)
rate = st.floats(-3.0, 3.0, allow_nan=False)
vec3 = st.tuples(rate, rate, rate).map(np.array)
pose = st.tuples(st.floats(-2, 2), st.floats(-2, 2), angle).map(np.array)


@st.composite
def robots(draw, n_wheels: int = 3, wheel_inertia: bool = False, unbalanced: bool = False) -> Robot:
    """Random physically valid robots (positive a so that (25) has a positive bound).

    ``wheel_inertia``: a spin inertia I_w with I_w / r^2 from about 1e-3 to 50 kg (against m of 1 to 30 kg);
    ``unbalanced``: wheel angles up to 0.4 rad off equal spacing, so that H^T H depends on theta.
    """
    pos = lambda lo, hi: st.floats(lo, hi, allow_nan=False)
    geometry = Geometry(r=draw(pos(0.03, 0.2)), l=draw(pos(0.1, 0.6)))
    if n_wheels != 3 or unbalanced:
        shift = [draw(pos(-0.4, 0.4)) if unbalanced else 0.0 for _ in range(n_wheels)]
        geometry = Geometry(r=geometry.r, l=geometry.l,
                            alpha=tuple(2 * math.pi * k / n_wheels + shift[k] for k in range(n_wheels)))
    physics = Physics(
        m=draw(pos(1.0, 30.0)),
        J=draw(pos(0.5, 30.0)),
        d=draw(pos(0.0, 0.4)),
        phi=draw(angle),
        a=tuple(draw(pos(0.05, 1.0)) for _ in range(n_wheels)),
        b=tuple(draw(pos(0.0, 0.5)) for _ in range(n_wheels)),
        I_w=draw(pos(1e-4, 0.05)) if wheel_inertia else 0.0,
    )
    return Robot(geometry, physics)
