"""The compiled forms of the references (references.py): each ``evaluate(R, t, ref)`` writes ref[0:3] = xi_d,
ref[3:6] = xi_d_dot, ref[6:9] = xi_d_ddot at t (ref arrives zeroed) from the flat parameters R of its encoder.

Imported only by the compiled path (it imports Numba); tested against the classes' ``evaluate``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

law = njit(inline="always", error_model="numpy")


def circle_params(ref) -> np.ndarray:
    """Circle and RotatingCircle (a circle with a heading rate)."""
    return np.array([ref.radius, ref.omega, *ref.center, ref.phase, ref.heading,
                     getattr(ref, "heading_rate", 0.0)], dtype=float)


@law
def circle(R, t, ref):
    """radius, omega, cx, cy, phase, heading, heading_rate."""
    rad, w = R[0], R[1]
    c, s = math.cos(w * t + R[4]), math.sin(w * t + R[4])
    ref[0] = R[2] + rad * c
    ref[1] = R[3] + rad * s
    ref[2] = R[5] + R[6] * t
    ref[3] = -rad * w * s
    ref[4] = rad * w * c
    ref[5] = R[6]
    ref[6] = -rad * w * w * c
    ref[7] = -rad * w * w * s


def figure_eight_params(ref) -> np.ndarray:
    return np.array([ref.amplitude, ref.omega, *ref.center, ref.heading], dtype=float)


@law
def figure_eight(R, t, ref):
    """amplitude, omega, cx, cy, heading."""
    A, w = R[0], R[1]
    ref[0] = R[2] + A * math.sin(w * t)
    ref[1] = R[3] + 0.5 * A * math.sin(2 * w * t)
    ref[2] = R[4]
    ref[3] = A * w * math.cos(w * t)
    ref[4] = A * w * math.cos(2 * w * t)
    ref[6] = -A * w * w * math.sin(w * t)
    ref[7] = -2 * A * w * w * math.sin(2 * w * t)


def quintic_params(ref) -> np.ndarray:
    return np.array([*ref.start, *ref.goal, ref.duration, ref.t0], dtype=float)


@law
def quintic(R, t, ref):
    """start 3, goal 3, duration, t0."""
    T = R[6]
    tau = min(max((t - R[7]) / T, 0.0), 1.0)
    inside = 1.0 if (t > R[7] and t < R[7] + T) else 0.0
    s = tau**3 * (10 - 15 * tau + 6 * tau * tau)
    ds = 30 * tau * tau * (1 - tau) ** 2 / T * inside
    dds = 60 * tau * (1 - tau) * (1 - 2 * tau) / (T * T) * inside
    for i in range(3):
        dl = R[3 + i] - R[i]
        ref[i] = R[i] + dl * s
        ref[3 + i] = dl * ds
        ref[6 + i] = dl * dds


def spline_params(ref) -> np.ndarray:
    c = np.ascontiguousarray(ref._spline.c)  # (4, K-1, 3), scipy CubicSpline.c
    return np.concatenate([[len(ref.times)], ref.times, c.ravel()])


@law
def spline(R, t, ref):
    """K, times K, coefficients c[4, K-1, 3] (scipy CubicSpline.c, C order)."""
    K = int(R[0])
    t0, t1 = R[1], R[K]
    inside = 1.0 if (t >= t0 and t <= t1) else 0.0
    tc = min(max(t, t0), t1)
    seg = 0
    while seg < K - 2 and tc >= R[2 + seg]:
        seg += 1
    h = tc - R[1 + seg]
    base = 1 + K
    n_seg = K - 1
    for i in range(3):
        c0 = R[base + (0 * n_seg + seg) * 3 + i]
        c1 = R[base + (1 * n_seg + seg) * 3 + i]
        c2 = R[base + (2 * n_seg + seg) * 3 + i]
        c3 = R[base + (3 * n_seg + seg) * 3 + i]
        ref[i] = ((c0 * h + c1) * h + c2) * h + c3
        ref[3 + i] = ((3 * c0 * h + 2 * c1) * h + c2) * inside
        ref[6 + i] = (6 * c0 * h + 2 * c1) * inside
