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
def robots(draw, n_wheels: int = 3) -> Robot:
    """Random physically valid robots (positive a so that (25) has a positive bound)."""
    pos = lambda lo, hi: st.floats(lo, hi, allow_nan=False)
    geometry = Geometry(r=draw(pos(0.03, 0.2)), l=draw(pos(0.1, 0.6)))
    if n_wheels != 3:
        geometry = Geometry(r=geometry.r, l=geometry.l,
                            alpha=tuple(2 * math.pi * k / n_wheels for k in range(n_wheels)))
    physics = Physics(
        m=draw(pos(1.0, 30.0)),
        J=draw(pos(0.5, 30.0)),
        d=draw(pos(0.0, 0.4)),
        phi=draw(angle),
        a=tuple(draw(pos(0.05, 1.0)) for _ in range(n_wheels)),
        b=tuple(draw(pos(0.0, 0.5)) for _ in range(n_wheels)),
    )
    return Robot(geometry, physics)
