"""Each reference gives its absolute xi_d, xi_d_dot, xi_d_ddot at known times, with non-default parameters, in
both backends (the NumPy classes and the compiled reference kernel).

Expected values are worked out by hand from each docstring's closed form at instants where they are simple
numbers (a quarter turn, the middle of a move, a waypoint), so a wrong centre, phase, heading, sign or time
offset written into both backends still fails. test_references.py checks the derivatives' consistency; this file
checks where the reference is.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from omniadapt import Circle, FigureEight, QuinticMove, RotatingCircle, WaypointSpline
from omniadapt.fast import loops
from omniadapt.fast.registry import reference_params

PI = math.pi
R2 = math.sqrt(0.5)


def _numpy(ref, t):
    p, v, a = ref(t)
    return np.concatenate([p, v, a])


def _kernel(ref, t):
    kern, R = reference_params(ref)
    out = np.empty(9)
    loops.reference_eval_for(kern.family)(kern.index, R, float(t), out)
    return out


BACKENDS = {"numpy": _numpy, "numba": _kernel}

# Circle of radius 0.3 about (1, -2), turning clockwise (omega < 0) from phase 0.4, heading held at 0.2.
CIRCLE = Circle(radius=0.3, omega=-0.5, center=(1.0, -2.0), phase=0.4, heading=0.2)
# A counter-clockwise circle about (-0.5, 0.5) from phase pi/3 whose heading turns at -0.2 rad/s from 0.3 rad.
ROTATING = RotatingCircle(radius=0.4, omega=0.25, center=(-0.5, 0.5), phase=PI / 3, heading=0.3, heading_rate=-0.2)
EIGHT = FigureEight(amplitude=0.8, omega=0.3, center=(0.5, -0.25), heading=-0.7)
QUINTIC = QuinticMove(start=(0.1, -0.2, 0.3), goal=(1.1, 0.8, -0.7), duration=4.0, t0=2.0)
SPLINE = WaypointSpline(times=(1.0, 3.0, 5.0), waypoints=((0.0, 0.0, 0.0), (1.0, 2.0, -1.0), (3.0, 0.0, 1.0)))

# Quintic s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 at tau = 1/4 (t = 3): s = 106/1024, s' = 270/256 / T,
# s'' = 5.625 / T^2 with T = 4; at tau = 1/2 (t = 4): s = 1/2, s' = 15/8 / T, s'' = 0.
Q_DELTA = np.array([1.0, 1.0, -1.0])
# Clamped cubic spline through 3 equally spaced waypoints (h = 2): zero slope at both ends, and continuity of the
# second derivative at the middle gives its slope m = 0.75 (y2 - y0) / h = 0.375 (y2 - y0) = (1.125, 0, 0.375).
# On the first segment, the Hermite form at its midpoint (t = 2) gives (y0 + y1)/2 - h m / 8.
M_MID = 0.375 * np.array([3.0, 0.0, 1.0])

CASES = [
    # (reference, t, xi_d, xi_d_dot, xi_d_ddot)
    (CIRCLE, 0.0, [1 + 0.3 * math.cos(0.4), -2 + 0.3 * math.sin(0.4), 0.2],
     [0.15 * math.sin(0.4), -0.15 * math.cos(0.4), 0.0], [-0.075 * math.cos(0.4), -0.075 * math.sin(0.4), 0.0]),
    # omega t + phase = -pi/2: the bottom of the circle, moving clockwise, i.e. towards -x; centripetal +y.
    (CIRCLE, 2 * (PI / 2 + 0.4), [1.0, -2.3, 0.2], [-0.15, 0.0, 0.0], [0.0, 0.075, 0.0]),
    # omega t + phase = -pi: the leftmost point, moving up; centripetal +x.
    (CIRCLE, 2 * (PI + 0.4), [0.7, -2.0, 0.2], [0.0, 0.15, 0.0], [0.075, 0.0, 0.0]),
    # omega t + phase = pi/2 at t = 2 pi / 3: the top, moving towards -x; heading 0.3 - 0.2 t.
    (ROTATING, 2 * PI / 3, [-0.5, 0.9, 0.3 - 0.4 * PI / 3], [-0.1, 0.0, -0.2], [0.0, -0.025, 0.0]),
    (ROTATING, 0.0, [-0.5 + 0.2, 0.5 + 0.4 * math.sin(PI / 3), 0.3],
     [-0.1 * math.sin(PI / 3), 0.05, -0.2], [-0.0125, -0.025 * math.sin(PI / 3), 0.0]),
    # omega t = pi/2: the right end of the eight, crossing y = cy downwards.
    (EIGHT, PI / 0.6, [1.3, -0.25, -0.7], [0.0, -0.24, 0.0], [-0.072, 0.0, 0.0]),
    # omega t = pi/4: y at its maximum cy + A/2.
    (EIGHT, PI / 1.2, [0.5 + 0.8 * R2, 0.15, -0.7], [0.24 * R2, 0.0, 0.0], [-0.072 * R2, -0.144, 0.0]),
    (EIGHT, 0.0, [0.5, -0.25, -0.7], [0.24, 0.24, 0.0], [0.0, 0.0, 0.0]),
    # Held at the start before t0, at the goal after t0 + duration, at rest outside the move.
    (QUINTIC, 1.0, [0.1, -0.2, 0.3], [0.0] * 3, [0.0] * 3),
    (QUINTIC, 3.0, list(np.array([0.1, -0.2, 0.3]) + Q_DELTA * 106 / 1024), list(Q_DELTA * 270 / 256 / 4),
     list(Q_DELTA * 5.625 / 16)),
    (QUINTIC, 4.0, [0.6, 0.3, -0.2], list(Q_DELTA * 15 / 32), [0.0] * 3),
    (QUINTIC, 7.0, [1.1, 0.8, -0.7], [0.0] * 3, [0.0] * 3),
    # Through the waypoints at their (non-default) times, at rest at both ends and held outside them.
    (SPLINE, 0.0, [0.0, 0.0, 0.0], [0.0] * 3, [0.0] * 3),
    (SPLINE, 1.0, [0.0, 0.0, 0.0], [0.0] * 3, None),
    (SPLINE, 2.0, list(np.array([0.5, 1.0, -0.5]) - 2 * M_MID / 8), None, None),
    (SPLINE, 3.0, [1.0, 2.0, -1.0], list(M_MID), None),
    (SPLINE, 5.0, [3.0, 0.0, 1.0], [0.0] * 3, None),
    (SPLINE, 6.5, [3.0, 0.0, 1.0], [0.0] * 3, [0.0] * 3),
]


@pytest.mark.parametrize("backend", list(BACKENDS))
@pytest.mark.parametrize(("ref", "t", "p", "v", "a"), CASES,
                         ids=[f"{type(c[0]).__name__}-t{c[1]:.3g}" for c in CASES])
def test_absolute_values_at_known_times(backend, ref, t, p, v, a):
    got = BACKENDS[backend](ref, t)
    # The expected numbers are exact up to the round-off of pi and of the spline solve: 1e-12 absolute.
    np.testing.assert_allclose(got[:3], p, rtol=0, atol=1e-12, err_msg="xi_d")
    if v is not None:
        np.testing.assert_allclose(got[3:6], v, rtol=0, atol=1e-12, err_msg="xi_d_dot")
    if a is not None:
        np.testing.assert_allclose(got[6:], a, rtol=0, atol=1e-12, err_msg="xi_d_ddot")


def test_every_reference_kind_is_covered():
    """A new reference kind needs absolute checks here too."""
    from omniadapt.references import REFERENCE_KINDS

    covered = {type(c[0]) for c in CASES}
    assert set(REFERENCE_KINDS.values()) <= covered, set(REFERENCE_KINDS.values()) - covered
