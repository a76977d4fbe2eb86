"""Numba kernels of the plant and the loops' checks, in scalar arithmetic.

The plant's right-hand side mirrors model.forward_dynamics and is tested against it. Parameters travel as flat
float arrays in named layouts (fast/layout.py), packed by :mod:`omniadapt.fast.encode`. The laws and references
are declared next to their classes (omniadapt.lawspec) and reached through :mod:`omniadapt.fast.dispatch`; the
simulation loops that call them are in :mod:`omniadapt.fast.loops`.
"""

from __future__ import annotations

import math

from numba import njit

from ..conventions import Stop
from ..model import paper_robot
from .layout import Layout, dataclass_slots

# Why a run stopped: conventions.Stop, as plain ints (module globals Numba compiles as constants).
OK, NONFINITE_U, BIG_U, BAD_STATE, SMALL_STEP, MAX_STEPS = (int(s) for s in (Stop.OK, Stop.NONFINITE_U, Stop.BIG_U,
                                                               Stop.BAD_STATE, Stop.SMALL_STEP, Stop.MAX_STEPS))

# The robot's layout, derived from the dataclass fields it mirrors (fast/layout.py): its physics and geometry,
# then cos/sin of alpha_i and of phi, so that one sin and one cos of theta per call give every angle by the
# addition formulas, and the reciprocals 1/r, 1/m, 1/J (the right-hand side multiplies instead of dividing).
# The wheels' spin inertia I_w has no slot: the encoder folds it into m, d and J (exact on balanced wheels, where
# it adds a constant mass and yaw inertia; other layouts run on the NumPy reference, encode.compiled_plant_refusal).
_robot = paper_robot()
# Nor have the motors' inductance and resistance: a robot with inductance runs on the NumPy plant (its currents
# are states the compiled plant does not have).
ROBOT = Layout(*dataclass_slots(_robot.physics, skip=("I_w", "inductance", "resistance")),
               *dataclass_slots(_robot.geometry, skip=("layout",)), ("cos_alpha", 3), ("sin_alpha", 3),
               ("cos_phi", 1), ("sin_phi", 1), ("inv_r", 1), ("inv_m", 1), ("inv_J", 1))

P_M, P_J, P_D, P_PHI, P_A, P_B, P_R, P_L, P_ALPHA = (ROBOT[k] for k in ("m", "J", "d", "phi", "a", "b", "r", "l",
                                                                          "alpha"))
P_CA, P_SA, P_CPHI, P_SPHI, P_IR, P_IM, P_IJ = (ROBOT[k] for k in ("cos_alpha", "sin_alpha", "cos_phi", "sin_phi",
                                                                    "inv_r", "inv_m", "inv_J"))

# A robot in rows form (any N >= 3 wheels, any layout; the plant of the N-wheel laws' family): a head of fixed
# slots, then a (N), b (N) and H(0) (N x 3, row-major) from ROWS.size on, at offsets that follow from N.
ROWS = Layout(*dataclass_slots(_robot.physics, skip=("I_w", "inductance", "resistance", "a", "b")), ("r", 1),
              ("cos_phi", 1), ("sin_phi", 1), ("inv_r", 1), ("inv_m", 1), ("inv_J", 1), ("n_wheels", 1))
Q_M, Q_J, Q_D, Q_CPHI, Q_SPHI, Q_IR, Q_IM, Q_IJ, Q_N = (ROWS[k] for k in ("m", "J", "d", "cos_phi", "sin_phi",
                                                                         "inv_r", "inv_m", "inv_J", "n_wheels"))
Q_WHEELS = ROWS.size  # a_1..a_N, b_1..b_N, then the rows of H(0)

# Small helpers are inlined at the Numba IR level: calls between jitted functions that pass many arrays are
# not free (measured: the split controllers ran 1.8x slower without it). The dispatch on a law
# (fast/dispatch.law_eval) is not: each call site that inlined it would pay its ~4 s compile again.
JIT = dict(cache=True, error_model="numpy", inline="always")
KERNEL = dict(cache=True, error_model="numpy")



@njit(**JIT)
def _rigid_body(m, d, cphi, sphi, inv_m, inv_J, st, ct, ir, xd, yd, thd, f1, f2, f3, out):
    """out = d/dt [xi, xi_dot] of (20) from H^T tau = (f1, f2, f3) (before the 1/r): M solved in closed form,
    J theta_ddot = f3 + d S f1 - d C f2 with f = H^T tau / r - V xi_dot, then the two translational rows."""
    S = st * cphi + ct * sphi  # sin(theta + phi)
    C = ct * cphi - st * sphi
    md = m * d
    f1 = f1 * ir + md * C * thd * thd  # -V xi_dot, (17)
    f2 = f2 * ir + md * S * thd * thd
    f3 = f3 * ir
    thdd = (f3 + d * S * f1 - d * C * f2) * inv_J
    out[0] = xd
    out[1] = yd
    out[2] = thd
    out[3] = f1 * inv_m + d * S * thdd
    out[4] = f2 * inv_m - d * C * thdd
    out[5] = thdd


@njit(**JIT)
def plant_rhs(P, x, u, out):
    """d/dt [xi, xi_dot] of (20), as model.forward_dynamics, for three wheels in the form (9): H^T tau from the
    rows [sin(theta + alpha_i), -cos(theta + alpha_i), -l], then _rigid_body."""
    th, xd, yd, thd = x[2], x[3], x[4], x[5]
    ir, l = P[P_IR], P[P_L]
    st, ct = math.sin(th), math.cos(th)
    f1 = 0.0
    f2 = 0.0
    f3 = 0.0
    for i in range(3):
        s = st * P[P_CA + i] + ct * P[P_SA + i]  # sin(theta + alpha_i)
        c = ct * P[P_CA + i] - st * P[P_SA + i]
        omega = (s * xd - c * yd - l * thd) * ir  # (8)
        tau = P[P_A + i] * u[i] - P[P_B + i] * omega  # (18)
        f1 += s * tau
        f2 -= c * tau
        f3 -= l * tau
    _rigid_body(P[P_M], P[P_D], P[P_CPHI], P[P_SPHI], P[P_IM], P[P_IJ], st, ct, ir, xd, yd, thd, f1, f2, f3, out)


@njit(**JIT)
def plant_rhs_rows(P, x, u, out):
    """plant_rhs for a robot in rows form (ROWS): N wheels whose rows of H are H(0)'s with their first two
    columns turned by theta (model.kinematics.wheel_matrix), omega = H xi_dot / r (8), tau of (18) per wheel."""
    th, xd, yd, thd = x[2], x[3], x[4], x[5]
    n = int(P[Q_N])
    ir = P[Q_IR]
    st, ct = math.sin(th), math.cos(th)
    f1 = 0.0
    f2 = 0.0
    f3 = 0.0
    rows = Q_WHEELS + 2 * n
    for i in range(n):
        kx, ky, q = P[rows + 3 * i], P[rows + 3 * i + 1], P[rows + 3 * i + 2]
        hx = ct * kx - st * ky  # R(theta) k_i
        hy = st * kx + ct * ky
        omega = (hx * xd + hy * yd + q * thd) * ir  # (8)
        tau = P[Q_WHEELS + i] * u[i] - P[Q_WHEELS + n + i] * omega  # (18)
        f1 += hx * tau
        f2 += hy * tau
        f3 += q * tau
    _rigid_body(P[Q_M], P[Q_D], P[Q_CPHI], P[Q_SPHI], P[Q_IM], P[Q_IJ], st, ct, ir, xd, yd, thd, f1, f2, f3, out)


@njit(**JIT)
def _check(u, nu, x, lim_state, lim_volt):
    for i in range(nu):
        if not math.isfinite(u[i]):
            return NONFINITE_U
    for i in range(nu):
        if abs(u[i]) > lim_volt:
            return BIG_U
    for i in range(6):
        if not (abs(x[i]) <= lim_state):
            return BAD_STATE
    return OK


@njit(**JIT)
def _saturate(u, nu, u_max, out):
    for i in range(nu):
        out[i] = u[i] if u_max <= 0.0 else min(max(u[i], -u_max), u_max)


@njit(**JIT)
def _peak(u, nu):
    """max_i |u_i|."""
    peak = abs(u[0])
    for i in range(1, nu):
        peak = max(peak, abs(u[i]))
    return peak
