"""Numba kernels: plant, controllers, references and both simulation loops, in scalar arithmetic.

Every kernel mirrors a NumPy reference function (cited in its docstring) and is tested against it. Parameters
travel as flat float arrays laid out by :mod:`omniadapt.fast.encode`; nothing is allocated inside the hot loops.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

# Controller kinds (encode.CONTROLLER_KINDS) and reference kinds (encode.REFERENCE_KINDS).
SF, PURE, CE, ORACLE, PID = 0, 1, 2, 3, 4
REF_CIRCLE, REF_EIGHT, REF_QUINTIC, REF_SPLINE = 0, 1, 2, 3

# Status codes of a run.
OK, NONFINITE_U, BIG_U, BAD_STATE, SMALL_STEP, MAX_STEPS = 0, 1, 2, 3, 4, 5

# Robot parameter layout: m, J, d, phi, a1..a3, b1..b3, r, l, alpha1..alpha3, then cos/sin of alpha_i and of
# phi, so that one sin and one cos of theta per call give every angle by the addition formulas.
# Last, the reciprocals 1/r, 1/m, 1/J: the right-hand side multiplies instead of dividing (nine divisions a call).
P_M, P_J, P_D, P_PHI, P_A, P_B, P_R, P_L, P_ALPHA, P_CA, P_SA, P_CPHI, P_SPHI, P_IR, P_IM, P_IJ = (
    0, 1, 2, 3, 4, 7, 10, 11, 12, 15, 18, 21, 22, 23, 24, 25)

# Every controller layout ends with the geometry r, l, then cos(alpha_i) 3 and sin(alpha_i) 3.
# Adaptive-controller layout (SF, PURE, CE): Lam 9, k_s, delta, lam0, eps, Gamma_a 9, Gamma_theta 49, a_min, geometry.
C_LAM, C_KS, C_DELTA, C_LAM0, C_EPS, C_GA, C_GT, C_AMIN, C_R, C_L, C_CA = 0, 9, 10, 11, 12, 13, 22, 71, 72, 73, 74
# Oracle layout: Lam 9, k_s, theta 7, a 3, geometry.
O_LAM, O_KS, O_TH, O_A, O_R, O_L, O_CA = 0, 9, 10, 17, 20, 21, 22
# PID layout: K_pose 3, kp, ki, kd, tau_d, u_limit, k_aw, geometry.
Q_K, Q_KP, Q_KI, Q_KD, Q_TAU, Q_ULIM, Q_KAW, Q_R, Q_L, Q_CA = 0, 3, 4, 5, 6, 7, 8, 9, 10, 11

# Small helpers are inlined at the Numba IR level: calls between jitted functions that pass many arrays are
# not free (measured: the split controllers ran 1.8x slower without it). controller_eval itself is not: each
# call site that inlines it pays its ~4 s compile again.
JIT = dict(cache=True, error_model="numpy", inline="always")
KERNEL = dict(cache=True, error_model="numpy")

SERIES_BELOW = 1e-3  # as controllers.switching._SERIES_BELOW
MAX_DIAG = 18  # the most diagnostics any controller writes (SF: six 3-vectors)


@njit(**JIT)
def plant_rhs(P, x, u, out):
    """d/dt [xi, xi_dot] of (20), as model.forward_dynamics: M solved in closed form,
    J theta_ddot = f3 + d S f1 - d C f2 with f = H^T tau / r - V xi_dot, then the two translational rows."""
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
    m, d = P[P_M], P[P_D]
    S = st * P[P_CPHI] + ct * P[P_SPHI]  # sin(theta + phi)
    C = ct * P[P_CPHI] - st * P[P_SPHI]
    md = m * d
    f1 = f1 * ir + md * C * thd * thd  # -V xi_dot, (17)
    f2 = f2 * ir + md * S * thd * thd
    f3 = f3 * ir
    thdd = (f3 + d * S * f1 - d * C * f2) * P[P_IJ]
    out[0] = xd
    out[1] = yd
    out[2] = thd
    out[3] = f1 * P[P_IM] + d * S * thdd
    out[4] = f2 * P[P_IM] - d * C * thdd
    out[5] = thdd


@njit(**JIT)
def reference_eval(kind, R, t, ref):
    """ref[0:3] = xi_d, ref[3:6] = xi_d_dot, ref[6:9] = xi_d_ddot, as the classes of omniadapt.references."""
    for k in range(9):
        ref[k] = 0.0
    if kind == REF_CIRCLE:  # radius, omega, cx, cy, phase, heading, heading_rate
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
    elif kind == REF_EIGHT:  # amplitude, omega, cx, cy, heading
        A, w = R[0], R[1]
        ref[0] = R[2] + A * math.sin(w * t)
        ref[1] = R[3] + 0.5 * A * math.sin(2 * w * t)
        ref[2] = R[4]
        ref[3] = A * w * math.cos(w * t)
        ref[4] = A * w * math.cos(2 * w * t)
        ref[6] = -A * w * w * math.sin(w * t)
        ref[7] = -2 * A * w * w * math.sin(2 * w * t)
    elif kind == REF_QUINTIC:  # start 3, goal 3, duration, t0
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
    else:  # REF_SPLINE: K, times K, coefficients c[4, K-1, 3] (scipy CubicSpline.c, C order)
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


@njit(**JIT)
def _tracking(C, lam, r, l, ca, x, ref, w):
    """(21)-(24) into the work array: S w[0:3], psi w[3:6], psi_dot w[6:9], sin/cos of theta+alpha_i
    w[9:12]/w[12:15], H S w[15:18], Y (3 x 7, row-major) w[18:39], e w[39:42]."""
    for i in range(3):
        w[39 + i] = x[i] - ref[i]
    for i in range(3):
        le, led = 0.0, 0.0
        for j in range(3):
            le += C[lam + 3 * i + j] * w[39 + j]
            led += C[lam + 3 * i + j] * (x[3 + j] - ref[3 + j])
        w[i] = x[3 + i] - ref[3 + i] + le  # (22)
        w[3 + i] = -ref[3 + i] + le  # (23)
        w[6 + i] = -ref[6 + i] + led
    th, thd = x[2], x[5]
    s, c = math.sin(th), math.cos(th)
    for i in range(3):
        w[9 + i] = s * C[ca + i] + c * C[ca + 3 + i]  # sin(theta + alpha_i)
        w[12 + i] = c * C[ca + i] - s * C[ca + 3 + i]
        w[15 + i] = w[9 + i] * w[0] - w[12 + i] * w[1] - l * w[2]
    p0, p1, p2 = w[6], w[7], w[8]
    q2 = w[5]
    Y = 18
    for k in range(21):
        w[Y + k] = 0.0
    # Row-major Y[i, j] at w[Y + 7 i + j]; as model.regressor (ERRATA 5).
    w[Y + 0] = p0
    w[Y + 7] = p1
    w[Y + 15] = p2
    w[Y + 2] = -s * p2 - c * thd * q2
    w[Y + 3] = -c * p2 + s * thd * q2
    w[Y + 9] = c * p2 - s * thd * q2
    w[Y + 10] = -s * p2 - c * thd * q2
    w[Y + 16] = -s * p0 + c * p1
    w[Y + 17] = -c * p0 - s * p1
    inv_r2 = 1.0 / (r * r)
    for i in range(3):
        hx = w[9 + i] * x[3] - w[12 + i] * x[4] - l * x[5]
        w[Y + 4 + i] = -w[9 + i] * hx * inv_r2
        w[Y + 7 + 4 + i] = w[12 + i] * hx * inv_r2
        w[Y + 14 + 4 + i] = l * hx * inv_r2


@njit(**JIT)
def _solve_HT(w, l, rhs0, rhs1, rhs2, v):
    """v = H^-T rhs by Cramer's rule on H^T (rows of H: [s_i, -c_i, -l])."""
    # H^T columns are the rows of H; solve H^T v = rhs.
    a00, a01, a02 = w[9], w[10], w[11]
    a10, a11, a12 = -w[12], -w[13], -w[14]
    a20, a21, a22 = -l, -l, -l
    det = a00 * (a11 * a22 - a12 * a21) - a01 * (a10 * a22 - a12 * a20) + a02 * (a10 * a21 - a11 * a20)
    v[0] = (rhs0 * (a11 * a22 - a12 * a21) - a01 * (rhs1 * a22 - a12 * rhs2) + a02 * (rhs1 * a21 - a11 * rhs2)) / det
    v[1] = (a00 * (rhs1 * a22 - a12 * rhs2) - rhs0 * (a10 * a22 - a12 * a20) + a02 * (a10 * rhs2 - rhs1 * a20)) / det
    v[2] = (a00 * (a11 * rhs2 - rhs1 * a21) - a01 * (a10 * rhs2 - rhs1 * a20) + rhs0 * (a10 * a21 - a11 * a20)) / det



@njit(**JIT)
def _pid(C, x, xc, ref, u, dxc, diag, w):
    """InverseKinematicsPID."""
    r, l = C[Q_R], C[Q_L]
    for i in range(3):
        w[39 + i] = x[i] - ref[i]
    st, ct = math.sin(x[2]), math.cos(x[2])
    vx = ref[3] - C[Q_K] * w[39]
    vy = ref[4] - C[Q_K + 1] * w[40]
    vt = ref[5] - C[Q_K + 2] * w[41]
    for i in range(3):
        s = st * C[Q_CA + i] + ct * C[Q_CA + 3 + i]
        c = ct * C[Q_CA + i] - st * C[Q_CA + 3 + i]
        oc = (s * vx - c * vy - l * vt) / r  # (8)
        ew = oc - (s * x[3] - c * x[4] - l * x[5]) / r
        upid = C[Q_KP] * ew + C[Q_KI] * xc[i] + C[Q_KD] * (ew - xc[3 + i]) / C[Q_TAU]
        lim = C[Q_ULIM]
        ui = min(max(upid, -lim), lim)
        u[i] = ui
        dxc[i] = ew + C[Q_KAW] * (ui - upid)
        dxc[3 + i] = (ew - xc[3 + i]) / C[Q_TAU]
        diag[i] = oc
        diag[3 + i] = ew
        diag[6 + i] = upid


@njit(**JIT)
def _oracle(C, x, ref, u, diag, w):
    """ComputedTorqueOracle: u = -r I_a^-1 H^-T (k_s S + Y theta)."""
    r, l = C[O_R], C[O_L]
    _tracking(C, O_LAM, r, l, O_CA, x, ref, w)
    ks = C[O_KS]
    for i in range(3):
        yt = 0.0
        for j in range(7):
            yt += w[18 + 7 * i + j] * C[O_TH + j]
        w[42 + i] = ks * w[i] + yt
    _solve_HT(w, l, w[42], w[43], w[44], w[45:48])
    for i in range(3):
        u[i] = -r * w[45 + i] / C[O_A + i]
        diag[i] = w[i]
        diag[3 + i] = w[15 + i]
        diag[6 + i] = w[42 + i]


@njit(**JIT)
def _adaptive_common(C, x, xc, ref, dxc, diag, w):
    """(21)-(24) and theta_hat_dot = Gamma_theta Y^T S (30), shared by the three adaptive laws, in scalars.

    The sparsity of Y (24) is written out: its friction columns are -(H_i xi_dot / r^2) H_i^T, so
    (Y^T S)_(4+i) = -(H_i xi_dot)(H S)_i / r^2. Leaves S in w[0:3], sin/cos(theta + alpha_i) in w[9:15],
    H S in w[15:18], w = k_s S + Y theta_hat in w[42:45], Y theta_hat in w[48:51]; diag[0:9] = S, H S, w."""
    r, l, ks, L, CA = C[C_R], C[C_L], C[C_KS], C_LAM, C_CA
    e0, e1, e2 = x[0] - ref[0], x[1] - ref[1], x[2] - ref[2]
    d0, d1, d2 = x[3] - ref[3], x[4] - ref[4], x[5] - ref[5]
    le0 = C[L] * e0 + C[L + 1] * e1 + C[L + 2] * e2
    le1 = C[L + 3] * e0 + C[L + 4] * e1 + C[L + 5] * e2
    le2 = C[L + 6] * e0 + C[L + 7] * e1 + C[L + 8] * e2
    S0, S1, S2 = d0 + le0, d1 + le1, d2 + le2  # (22)
    q2 = -ref[5] + le2  # psi_3 (23); only its rotation entry enters V psi
    p0 = -ref[6] + C[L] * d0 + C[L + 1] * d1 + C[L + 2] * d2  # psi_dot
    p1 = -ref[7] + C[L + 3] * d0 + C[L + 4] * d1 + C[L + 5] * d2
    p2 = -ref[8] + C[L + 6] * d0 + C[L + 7] * d1 + C[L + 8] * d2
    th, thd = x[2], x[5]
    s, c = math.sin(th), math.cos(th)
    ir2 = 1.0 / (r * r)
    # Y theta_hat and Y^T S over the inertia columns (ERRATA 5), as model.regressor
    y02, y03 = -s * p2 - c * thd * q2, -c * p2 + s * thd * q2
    y12, y13 = c * p2 - s * thd * q2, -s * p2 - c * thd * q2
    y22, y23 = -s * p0 + c * p1, -c * p0 - s * p1
    t = xc
    yt0 = p0 * t[0] + y02 * t[2] + y03 * t[3]
    yt1 = p1 * t[0] + y12 * t[2] + y13 * t[3]
    yt2 = p2 * t[1] + y22 * t[2] + y23 * t[3]
    w[51] = p0 * S0 + p1 * S1
    w[52] = p2 * S2
    w[53] = y02 * S0 + y12 * S1 + y22 * S2
    w[54] = y03 * S0 + y13 * S1 + y23 * S2
    for i in range(3):
        sa = s * C[CA + i] + c * C[CA + 3 + i]  # sin(theta + alpha_i)
        ca = c * C[CA + i] - s * C[CA + 3 + i]
        hs = sa * S0 - ca * S1 - l * S2
        f = (sa * x[3] - ca * x[4] - l * x[5]) * ir2 * t[4 + i]  # b_i column: -(H_i xi_dot / r^2) H_i^T
        yt0 -= f * sa
        yt1 += f * ca
        yt2 += f * l
        w[55 + i] = -(sa * x[3] - ca * x[4] - l * x[5]) * ir2 * hs
        w[9 + i] = sa
        w[12 + i] = ca
        w[15 + i] = hs
    w[0], w[1], w[2] = S0, S1, S2
    w[48], w[49], w[50] = yt0, yt1, yt2
    w[42], w[43], w[44] = ks * S0 + yt0, ks * S1 + yt1, ks * S2 + yt2
    for j in range(7):  # (30): theta_hat_dot = Gamma_theta Y^T S
        acc = 0.0
        for k in range(7):
            acc += C[C_GT + 7 * j + k] * w[51 + k]
        dxc[j] = acc
    for i in range(3):
        diag[i] = w[i]
        diag[3 + i] = w[15 + i]
        diag[6 + i] = w[42 + i]


@njit(**JIT)
def _gamma_a(C, w, dxc, sign):
    """dxc[7:10] = sign * Gamma_a w[61:64]."""
    for i in range(3):
        acc = 0.0
        for k in range(3):
            acc += C[C_GA + 3 * i + k] * w[61 + k]
        dxc[7 + i] = sign * acc


@njit(**JIT)
def _singularity_free(C, x, xc, ref, u, dxc, diag, w):
    """SingularityFreeAdaptive, (27)-(30)."""
    _adaptive_common(C, x, xc, ref, dxc, diag, w)
    r, ks, delta = C[C_R], C[C_KS], C[C_DELTA]
    gap2, nS2, nY2 = 0.0, 0.0, 0.0
    for i in range(3):
        z = w[15 + i] * xc[7 + i]
        q = z / delta
        if abs(q) < SERIES_BELOW:  # one expm1 serves rho (29) and rho/z, as switching.rho_over_x
            ro = (q / delta) * (1.0 - q * q * (0.5 - q * q / 6.0))
            rb = ro * z
        else:
            rb = -math.expm1(-q * q)
            ro = rb / z
        w[58 + i] = ro
        u[i] = -r * ro * w[i] * w[42 + i]  # u_a (28)
        diag[9 + i] = rb
        diag[12 + i] = u[i]
        gap2 += (1.0 - rb) ** 2
        nS2 += w[i] * w[i]
        nY2 += w[48 + i] * w[48 + i]
    layer = max(math.sqrt(nS2), C[C_EPS])  # Remark 2, ERRATA 9
    gain = math.sqrt(nY2) / layer if layer > 0.0 else 0.0
    coef = -(r / C[C_LAM0]) * math.sqrt(gap2)
    for i in range(3):
        ur = coef * (ks + gain) * w[15 + i]  # u_r (28)
        diag[15 + i] = ur
        u[i] += ur
        w[61 + i] = w[58 + i] * w[15 + i] * w[i] * w[42 + i]
    _gamma_a(C, w, dxc, -1.0)  # (30): a_hat_dot = -Gamma_a (rho(z)/z * HS * S * w)


@njit(**JIT)
def _pure_adaptive(C, x, xc, ref, u, dxc, diag, w):
    """PureAdaptiveLinearizing: the formula, singular at z = 0 (inf or nan, never clipped)."""
    _adaptive_common(C, x, xc, ref, dxc, diag, w)
    r = C[C_R]
    for i in range(3):
        z = w[15 + i] * xc[7 + i]
        u[i] = -r * w[i] * w[42 + i] / z
        w[61 + i] = w[i] * w[42 + i] / xc[7 + i]
        diag[9 + i] = z
    _gamma_a(C, w, dxc, -1.0)


@njit(**JIT)
def _certainty_equivalence(C, x, xc, ref, u, dxc, diag, w):
    """CertaintyEquivalenceAdaptive: u = -r I_a_hat^-1 H^-T w, a_hat_dot = Gamma_a (H S * u) / r, projected."""
    _adaptive_common(C, x, xc, ref, dxc, diag, w)
    r, l = C[C_R], C[C_L]
    _solve_HT(w, l, w[42], w[43], w[44], w[45:48])
    for i in range(3):
        a_hat = xc[7 + i]
        u[i] = -r * w[45 + i] / a_hat
        upd = C[C_GA + 4 * i] * w[15 + i] * u[i] / r
        dxc[7 + i] = 0.0 if (a_hat <= C[C_AMIN] and upd < 0.0) else upd


@njit(**KERNEL)
def controller_eval(kind, C, t, x, xc, ref, u, dxc, diag, w):
    """u (3), dxc (n_states) and diag of one controller, as the classes of omniadapt.controllers."""
    if kind == SF:
        _singularity_free(C, x, xc, ref, u, dxc, diag, w)
    elif kind == PURE:
        _pure_adaptive(C, x, xc, ref, u, dxc, diag, w)
    elif kind == CE:
        _certainty_equivalence(C, x, xc, ref, u, dxc, diag, w)
    elif kind == ORACLE:
        _oracle(C, x, ref, u, diag, w)
    else:
        _pid(C, x, xc, ref, u, dxc, diag, w)


@njit(**JIT)
def _check(u, x, lim_state, lim_volt):
    for i in range(3):
        if not math.isfinite(u[i]):
            return NONFINITE_U
    for i in range(3):
        if abs(u[i]) > lim_volt:
            return BIG_U
    for i in range(6):
        if not (abs(x[i]) <= lim_state):
            return BAD_STATE
    return OK


@njit(**JIT)
def _saturate(u, u_max, out):
    for i in range(3):
        out[i] = u[i] if u_max <= 0.0 else min(max(u[i], -u_max), u_max)


@njit(cache=True, error_model="numpy")
def _rk4(P, x, u, h, n, k1, k2, k3, k4, tmp):
    for _ in range(n):
        plant_rhs(P, x, u, k1)
        for i in range(6):
            tmp[i] = x[i] + 0.5 * h * k1[i]
        plant_rhs(P, tmp, u, k2)
        for i in range(6):
            tmp[i] = x[i] + 0.5 * h * k2[i]
        plant_rhs(P, tmp, u, k3)
        for i in range(6):
            tmp[i] = x[i] + h * k3[i]
        plant_rhs(P, tmp, u, k4)
        for i in range(6):
            x[i] += (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True, error_model="numpy")
def run_sampled(P, ckind, C, rkind, R, x0, xc0, Ts, n, stride, sub, u_max, noise, lim_state, lim_volt,
                out_t, out_x, out_xc, out_u, out_diag):
    """The sampled-data loop of simulation.simulate._run_sampled. Returns (rows, status, t_div).

    ``noise`` is (n + 1, 6) of pre-scaled measurement noise, or (0, 6) for none. u_max <= 0 means no
    saturation."""
    nc = xc0.shape[0]
    x = x0.copy()
    xc = xc0.copy()
    meas = np.empty(6)
    ref = np.empty(9)
    u = np.empty(3)
    us = np.empty(3)
    dxc = np.empty(max(nc, 1))
    diag = np.zeros(MAX_DIAG)
    w = np.zeros(64)
    k1, k2, k3, k4, tmp = np.empty(6), np.empty(6), np.empty(6), np.empty(6), np.empty(6)
    has_noise = noise.shape[0] > 0
    rows = 0
    for k in range(n + 1):
        t = k * Ts
        for i in range(6):
            meas[i] = x[i] + noise[k, i] if has_noise else x[i]
        reference_eval(rkind, R, t, ref)
        controller_eval(ckind, C, t, meas, xc, ref, u, dxc, diag, w)
        code = _check(u, x, lim_state, lim_volt)
        if (k % stride == 0 or k == n or code != OK) and code != NONFINITE_U:
            out_t[rows] = t
            for i in range(6):
                out_x[rows, i] = x[i]
            for i in range(nc):
                out_xc[rows, i] = xc[i]
            for i in range(3):
                out_u[rows, i] = u[i]
            for i in range(out_diag.shape[1]):
                out_diag[rows, i] = diag[i]
            rows += 1
        if code != OK:
            return rows, code, t
        if k == n:
            break
        _saturate(u, u_max, us)
        _rk4(P, x, us, Ts / sub, sub, k1, k2, k3, k4, tmp)
        for i in range(nc):
            xc[i] += Ts * dxc[i]
        if ckind == CE:  # CertaintyEquivalenceAdaptive.project_state
            for i in range(3):
                xc[7 + i] = max(xc[7 + i], C[C_AMIN])
        for i in range(6):
            if not (abs(x[i]) <= lim_state):
                return rows, BAD_STATE, t + Ts
        for i in range(nc):
            if not math.isfinite(xc[i]):
                return rows, BAD_STATE, t + Ts
    return rows, OK, n * Ts


@njit(cache=True, error_model="numpy")
def _closed_rhs(P, ckind, C, rkind, R, t, z, nc, u_max, lim_state, lim_volt, out, ref, u, us, dxc, diag, w):
    """d/dt [x, xc] of the continuous closed loop; returns a status code (nonzero: diverged)."""
    reference_eval(rkind, R, t, ref)
    xc = z[6:]
    controller_eval(ckind, C, t, z, xc, ref, u, dxc, diag, w)
    code = _check(u, z, lim_state, lim_volt)
    if code != OK:
        return code
    _saturate(u, u_max, us)
    plant_rhs(P, z, us, out)
    for i in range(nc):
        out[6 + i] = dxc[i]
    return OK


# Dormand-Prince 5(4) tableau, error weights and quartic dense output: identical to scipy.integrate.RK45.
DP_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
DP_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [1 / 5, 0.0, 0.0, 0.0, 0.0],
    [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
    [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
])
DP_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
DP_E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
DP_P = np.array([
    [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
])


@njit(**JIT)
def _rms(v, scale):
    acc = 0.0
    for i in range(v.shape[0]):
        q = v[i] / scale[i]
        acc += q * q
    return math.sqrt(acc / v.shape[0])


@njit(cache=True, error_model="numpy")
def run_continuous(P, ckind, C, rkind, R, z0, t_final, rtol, atol, grid, u_max, lim_state, lim_volt, min_step,
                   max_steps, out_t, out_z):
    """Adaptive Dormand-Prince 5(4) with scipy's RK45 step control and initial step; dense output on ``grid``.

    On divergence the last accepted state is appended as a final row. Returns (rows, status, t_div, n_rhs)."""
    nz = z0.shape[0]
    nc = nz - 6
    ref = np.empty(9)
    u = np.empty(3)
    us = np.empty(3)
    dxc = np.empty(max(nc, 1))
    diag = np.zeros(MAX_DIAG)
    w = np.zeros(64)
    K = np.zeros((7, nz))
    y = z0.copy()
    y_new = np.empty(nz)
    ytmp = np.empty(nz)
    f = np.empty(nz)
    f1 = np.empty(nz)
    scale = np.empty(nz)
    err = np.empty(nz)
    n_rhs = 0
    t = 0.0
    code = _closed_rhs(P, ckind, C, rkind, R, t, y, nc, u_max, lim_state, lim_volt, f, ref, u, us, dxc, diag, w)
    n_rhs += 1
    if code != OK:
        return 0, code, t, n_rhs
    # The first grid row is the initial state.
    out_t[0] = 0.0
    for i in range(nz):
        out_z[0, i] = y[i]
    rows = 1
    # select_initial_step (scipy.integrate._ivp.common), error-estimator order 4
    for i in range(nz):
        scale[i] = atol + abs(y[i]) * rtol
    d0 = _rms(y, scale)
    d1 = _rms(f, scale)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, t_final)
    for i in range(nz):
        ytmp[i] = y[i] + h0 * f[i]
    code = _closed_rhs(P, ckind, C, rkind, R, h0, ytmp, nc, u_max, lim_state, lim_volt, f1, ref, u, us, dxc,
                       diag, w)
    n_rhs += 1
    if code != OK:
        return rows, code, h0, n_rhs
    for i in range(nz):
        err[i] = f1[i] - f[i]
    d2 = _rms(err, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 5.0)
    h_abs = min(100 * h0, h1, t_final)
    steps = 0
    g = 1
    while t < t_final:
        min_h = 10 * abs(np.nextafter(t, np.inf) - t)
        if h_abs < min_h:
            h_abs = min_h
        rejected = False
        while True:
            if h_abs < min_h:
                return _last_row(t, y, rows, out_t, out_z), SMALL_STEP, t, n_rhs
            t_new = t + h_abs
            if t_new > t_final:
                t_new = t_final
            h = t_new - t
            h_abs = abs(h)
            for i in range(nz):
                K[0, i] = f[i]
            for s in range(1, 6):
                for i in range(nz):
                    acc = 0.0
                    for j in range(s):
                        acc += K[j, i] * DP_A[s, j]
                    ytmp[i] = y[i] + h * acc
                code = _closed_rhs(P, ckind, C, rkind, R, t + DP_C[s] * h, ytmp, nc, u_max, lim_state, lim_volt,
                                   K[s], ref, u, us, dxc, diag, w)
                n_rhs += 1
                if code != OK:
                    return _last_row(t, y, rows, out_t, out_z), code, t + DP_C[s] * h, n_rhs
            for i in range(nz):
                acc = 0.0
                for j in range(6):
                    acc += K[j, i] * DP_B[j]
                y_new[i] = y[i] + h * acc
            code = _closed_rhs(P, ckind, C, rkind, R, t_new, y_new, nc, u_max, lim_state, lim_volt, K[6], ref, u,
                               us, dxc, diag, w)
            n_rhs += 1
            if code != OK:
                return _last_row(t, y, rows, out_t, out_z), code, t_new, n_rhs
            for i in range(nz):
                scale[i] = atol + max(abs(y[i]), abs(y_new[i])) * rtol
                acc = 0.0
                for j in range(7):
                    acc += K[j, i] * DP_E[j]
                err[i] = acc * h
            en = _rms(err, scale)
            if en < 1.0:
                factor = 10.0 if en == 0.0 else min(10.0, 0.9 * en ** -0.2)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                break
            h_abs *= max(0.2, 0.9 * en ** -0.2)
            rejected = True
        # dense output on the grid points in (t, t_new]
        while g < grid.shape[0] and grid[g] <= t_new + 1e-12:
            th = (grid[g] - t) / h
            for i in range(nz):
                q = 0.0
                pw = th
                for j in range(4):
                    acc = 0.0
                    for k in range(7):
                        acc += K[k, i] * DP_P[k, j]
                    q += acc * pw
                    pw *= th
                out_z[rows, i] = y[i] + h * q
            out_t[rows] = grid[g]
            rows += 1
            g += 1
        for i in range(nz):
            y[i] = y_new[i]
            f[i] = K[6, i]
        t = t_new
        steps += 1
        for i in range(6):
            if not (abs(y[i]) <= lim_state):
                return rows, BAD_STATE, t, n_rhs
        if t < t_final and h < min_step:
            return _last_row(t, y, rows, out_t, out_z), SMALL_STEP, t, n_rhs
        if steps >= max_steps:
            return _last_row(t, y, rows, out_t, out_z), MAX_STEPS, t, n_rhs
    return rows, OK, t, n_rhs


@njit(cache=True, error_model="numpy")
def _last_row(t, y, rows, out_t, out_z):
    """Append the last accepted state after a divergence, if it is later than the last recorded row."""
    if rows > 0 and t > out_t[rows - 1]:
        out_t[rows] = t
        for i in range(y.shape[0]):
            out_z[rows, i] = y[i]
        return rows + 1
    return rows


@njit(cache=True, error_model="numpy")
def outputs_on_rows(ckind, C, rkind, R, t, z, rows, out_u, out_diag):
    """Controller voltages and diagnostics at recorded rows of the continuous mode (from the true state)."""
    nc = z.shape[1] - 6
    ref = np.empty(9)
    u = np.empty(3)
    dxc = np.empty(max(nc, 1))
    diag = np.zeros(MAX_DIAG)
    w = np.zeros(64)
    for k in range(rows):
        reference_eval(rkind, R, t[k], ref)
        controller_eval(ckind, C, t[k], z[k, :6], z[k, 6:], ref, u, dxc, diag, w)
        for i in range(3):
            out_u[k, i] = u[i]
        for i in range(out_diag.shape[1]):
            out_diag[k, i] = diag[i]


@njit(cache=True, parallel=True, error_model="numpy")
def run_sampled_batch(P_all, ckind, C_all, rkind, R, X0, XC0, Ts, n, stride, sub, u_max, noise_all, lim_state,
                      lim_volt, out_t, out_x, out_xc, out_u, out_diag, rows_out, status_out, tdiv_out):
    """run_sampled over runs in parallel (prange): run j uses P_all[j], C_all[j], X0[j], XC0[j], noise_all[j]."""
    for j in prange(P_all.shape[0]):
        rows, code, tdiv = run_sampled(P_all[j], ckind, C_all[j], rkind, R, X0[j], XC0[j], Ts, n, stride, sub,
                                       u_max, noise_all[j], lim_state, lim_volt, out_t[j], out_x[j], out_xc[j],
                                       out_u[j], out_diag[j])
        rows_out[j] = rows
        status_out[j] = code
        tdiv_out[j] = tdiv


@njit(cache=True, parallel=True, error_model="numpy")
def run_continuous_batch(P_all, ckind, C_all, rkind, R, Z0, t_final, rtol, atol, grid, u_max, lim_state, lim_volt,
                         min_step, max_steps, out_t, out_z, out_u, out_diag, rows_out, status_out, tdiv_out):
    """run_continuous over runs in parallel, with the voltages and diagnostics on the recorded rows."""
    for j in prange(P_all.shape[0]):
        rows, code, tdiv, _ = run_continuous(P_all[j], ckind, C_all[j], rkind, R, Z0[j], t_final, rtol, atol, grid,
                                             u_max, lim_state, lim_volt, min_step, max_steps, out_t[j], out_z[j])
        outputs_on_rows(ckind, C_all[j], rkind, R, out_t[j], out_z[j], rows, out_u[j], out_diag[j])
        rows_out[j] = rows
        status_out[j] = code
        tdiv_out[j] = tdiv


@njit(cache=True, error_model="numpy")
def controller_step_io(kind, C, io, work):
    """controller_eval on one packed buffer io = [t, x (6), xc (nc), ref (9) | u (3), dxc (nc), diag (18)]:
    four arguments keep the Python-to-Numba call overhead near its floor (ControllerStep.run)."""
    nc = (io.shape[0] - 37) // 2
    a = 7 + nc
    controller_eval(kind, C, io[0], io[1:7], io[7:a], io[a:a + 9], io[a + 9:a + 12], io[a + 12:a + 12 + nc],
                    io[a + 12 + nc:], work)


N_METRICS = 15  # rms 3, max 3, final per axis 3, settling, energy, max |u|, total variation, final, spare


@njit(cache=True, error_model="numpy")
def metrics_on_rows(t, x, u, rows, rkind, R, final_window, settle_tol, u_max, out):
    """simulation.metrics.compute_metrics on recorded rows (u saturated at u_max > 0 first), into ``out``:
    [rms_error 3, max_error 3, final_error_axes 3, settling_time (nan: never), control_energy, max |u|,
    total_variation, final_error, 0]."""
    ref = np.empty(9)
    for i in range(N_METRICS):
        out[i] = 0.0
    if rows == 0:  # as compute_metrics: errors undefined, effort zero
        for i in range(10):
            out[i] = math.nan
        out[13] = math.nan
        return
    t_last = t[rows - 1]
    last_above = -1
    prev = np.empty(3)
    prev_sq = 0.0
    for k in range(rows):
        reference_eval(rkind, R, t[k], ref)
        worst = 0.0
        for i in range(3):
            e = abs(x[k, i] - ref[i])
            out[i] += e * e
            out[3 + i] = max(out[3 + i], e)
            if t[k] >= t_last - final_window:
                out[6 + i] = max(out[6 + i], e)
            worst = max(worst, e)
        if worst >= settle_tol:
            last_above = k
        sq = 0.0
        for i in range(3):
            ui = u[k, i] if u_max <= 0.0 else min(max(u[k, i], -u_max), u_max)
            sq += ui * ui
            out[11] = max(out[11], abs(ui))
            if k > 0:
                out[12] += abs(ui - prev[i])
            prev[i] = ui
        if k > 0:
            out[10] += 0.5 * (sq + prev_sq) * (t[k] - t[k - 1])
        prev_sq = sq
    for i in range(3):
        out[i] = math.sqrt(out[i] / rows)
    out[9] = t[0] if last_above < 0 else (math.nan if last_above == rows - 1 else t[last_above + 1])
    out[13] = max(out[6], max(out[7], out[8]))


@njit(cache=True, parallel=True, error_model="numpy")
def run_sampled_batch_metrics(P_all, ckind, C_all, rkind, R, X0, XC0, Ts, n, stride, sub, u_max, noise_all,
                              lim_state, lim_volt, final_window, settle_tol, metrics_out, status_out, tdiv_out,
                              rows_max, nd):
    """run_sampled over runs in parallel keeping only each run's metrics: the rows of one run live in per-thread
    scratch arrays, so memory does not grow with the number of runs."""
    nc = XC0.shape[1]
    for j in prange(P_all.shape[0]):
        T = np.empty(rows_max)
        X = np.empty((rows_max, 6))
        XC = np.empty((rows_max, nc))
        U = np.empty((rows_max, 3))
        D = np.empty((rows_max, nd))
        rows, code, tdiv = run_sampled(P_all[j], ckind, C_all[j], rkind, R, X0[j], XC0[j], Ts, n, stride, sub,
                                       u_max, noise_all[j], lim_state, lim_volt, T, X, XC, U, D)
        metrics_on_rows(T, X, U, rows, rkind, R, final_window, settle_tol, u_max, metrics_out[j])
        status_out[j] = code
        tdiv_out[j] = tdiv
