"""Compiled (21)-(24), shared by the compiled laws: the tracking signals and H^-T, in scalar form (into the
workspace w of fast.layout.Workspace) and in lane form (lane j of an SoA block, fast/soa_layout rows).

Imported only by the compiled path (it imports Numba). Each function mirrors controllers.base.tracking and
model.regressor (ERRATA 5) and is tested against them through the laws that use it.
"""

from __future__ import annotations

import math

from numba import njit

from ..fast.layout import WS_COS, WS_E, WS_HS, WS_PSI, WS_PSI_DOT, WS_S, WS_SIN, WS_Y
from ..fast.soa_layout import RMEAS, RTH, L
from ..fast.vecmath import fma

law = njit(inline="always", error_model="numpy")  # inlined into each driver, whose build flags then apply


@law
def tracking(C, lam, r, l, ca, x, ref, w):
    """(21)-(24) into the workspace: S, psi, psi_dot, sin/cos of theta + alpha_i, H S, Y (3 x 7, row-major), e."""
    for i in range(3):
        w[WS_E + i] = x[i] - ref[i]
    for i in range(3):
        le, led = 0.0, 0.0
        for j in range(3):
            le += C[lam + 3 * i + j] * w[WS_E + j]
            led += C[lam + 3 * i + j] * (x[3 + j] - ref[3 + j])
        w[i] = x[3 + i] - ref[3 + i] + le  # (22)
        w[WS_PSI + i] = -ref[3 + i] + le  # (23)
        w[WS_PSI_DOT + i] = -ref[6 + i] + led
    th, thd = x[2], x[5]
    s, c = math.sin(th), math.cos(th)
    for i in range(3):
        w[WS_SIN + i] = s * C[ca + i] + c * C[ca + 3 + i]  # sin(theta + alpha_i)
        w[WS_COS + i] = c * C[ca + i] - s * C[ca + 3 + i]
        w[WS_HS + i] = w[WS_SIN + i] * w[WS_S] - w[WS_COS + i] * w[WS_S + 1] - l * w[WS_S + 2]
    p0, p1, p2 = w[WS_PSI_DOT], w[WS_PSI_DOT + 1], w[WS_PSI_DOT + 2]
    q2 = w[WS_PSI + 2]
    Y = WS_Y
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
        hx = w[WS_SIN + i] * x[3] - w[WS_COS + i] * x[4] - l * x[5]
        w[Y + 4 + i] = -w[WS_SIN + i] * hx * inv_r2
        w[Y + 7 + 4 + i] = w[WS_COS + i] * hx * inv_r2
        w[Y + 14 + 4 + i] = l * hx * inv_r2


@law
def solve_HT(w, l, rhs0, rhs1, rhs2, v):
    """v = H^-T rhs by Cramer's rule on H^T (rows of H: [s_i, -c_i, -l])."""
    a00, a01, a02 = w[WS_SIN], w[WS_SIN + 1], w[WS_SIN + 2]
    a10, a11, a12 = -w[WS_COS], -w[WS_COS + 1], -w[WS_COS + 2]
    a20, a21, a22 = -l, -l, -l
    det = a00 * (a11 * a22 - a12 * a21) - a01 * (a10 * a22 - a12 * a20) + a02 * (a10 * a21 - a11 * a20)
    v[0] = (rhs0 * (a11 * a22 - a12 * a21) - a01 * (rhs1 * a22 - a12 * rhs2) + a02 * (rhs1 * a21 - a11 * rhs2)) / det
    v[1] = (a00 * (rhs1 * a22 - a12 * rhs2) - rhs0 * (a10 * a22 - a12 * a20) + a02 * (a10 * rhs2 - rhs1 * a20)) / det
    v[2] = (a00 * (a11 * rhs2 - rhs1 * a21) - a01 * (a10 * rhs2 - rhs1 * a20) + rhs0 * (a10 * a21 - a11 * a20)) / det


@law
def tracking_lane(B, j, LAM, TH, L_, CA_, IR2, YS, r0, r1, r2, r3, r4, r5, r6, r7, r8):
    """(21)-(24) at the measured state of lane j, and Y theta for the theta in rows TH.. (the sparsity of Y
    written out, as the adaptive laws' scalar kernel). Rows: LAM the gain Lambda, L_ l, CA_ cos/sin alpha_i, IR2
    1/r^2. Returns S, sin/cos(theta + alpha_i), H S, Y theta; with YS >= 0 also Y^T S into rows YS.. (the
    input of (30))."""
    m2, m3, m4, m5 = B[(RMEAS + 2) * L + j], B[(RMEAS + 3) * L + j], B[(RMEAS + 4) * L + j], B[(RMEAS + 5) * L + j]
    e0, e1, e2 = B[RMEAS * L + j] - r0, B[(RMEAS + 1) * L + j] - r1, m2 - r2  # (21)
    d0, d1, d2 = m3 - r3, m4 - r4, m5 - r5
    l00, l01, l02 = B[LAM * L + j], B[(LAM + 1) * L + j], B[(LAM + 2) * L + j]
    l10, l11, l12 = B[(LAM + 3) * L + j], B[(LAM + 4) * L + j], B[(LAM + 5) * L + j]
    l20, l21, l22 = B[(LAM + 6) * L + j], B[(LAM + 7) * L + j], B[(LAM + 8) * L + j]
    le0 = fma(l00, e0, fma(l01, e1, l02 * e2))
    le1 = fma(l10, e0, fma(l11, e1, l12 * e2))
    le2 = fma(l20, e0, fma(l21, e1, l22 * e2))
    S0, S1, S2 = d0 + le0, d1 + le1, d2 + le2  # (22)
    q2 = -r5 + le2  # psi_3 (23): only its rotation entry enters V psi
    p0 = fma(l00, d0, fma(l01, d1, fma(l02, d2, -r6)))  # psi_dot
    p1 = fma(l10, d0, fma(l11, d1, fma(l12, d2, -r7)))
    p2 = fma(l20, d0, fma(l21, d1, fma(l22, d2, -r8)))
    s, c = B[RTH * L + j], B[(RTH + 1) * L + j]  # sin, cos of m2 (the SoA measure stage; the plant's first
    # stage reuses them when m2 is x's heading)
    l = B[L_ * L + j]
    ir2 = B[IR2 * L + j]  # 1 / r^2
    # The inertia columns of Y (24), ERRATA 5, as model.regressor
    cq, sq = c * m5 * q2, s * m5 * q2
    y02, y03 = fma(-s, p2, -cq), fma(-c, p2, sq)
    y12, y13 = fma(c, p2, -sq), y02
    y22, y23 = fma(-s, p0, c * p1), fma(-c, p0, -(s * p1))
    t0, t2, t3 = B[TH * L + j], B[(TH + 2) * L + j], B[(TH + 3) * L + j]
    yt0 = fma(p0, t0, fma(y02, t2, y03 * t3))
    yt1 = fma(p1, t0, fma(y12, t2, y13 * t3))
    yt2 = fma(p2, B[(TH + 1) * L + j], fma(y22, t2, y23 * t3))
    ca0, ca1, ca2 = B[CA_ * L + j], B[(CA_ + 1) * L + j], B[(CA_ + 2) * L + j]
    sa0, sa1, sa2 = B[(CA_ + 3) * L + j], B[(CA_ + 4) * L + j], B[(CA_ + 5) * L + j]
    sn0, cs0 = fma(s, ca0, c * sa0), fma(c, ca0, -(s * sa0))  # sin, cos(theta + alpha_i)
    sn1, cs1 = fma(s, ca1, c * sa1), fma(c, ca1, -(s * sa1))
    sn2, cs2 = fma(s, ca2, c * sa2), fma(c, ca2, -(s * sa2))
    lS2, lm5 = l * S2, l * m5
    hs0 = fma(sn0, S0, -fma(cs0, S1, lS2))  # H S
    hs1 = fma(sn1, S0, -fma(cs1, S1, lS2))
    hs2 = fma(sn2, S0, -fma(cs2, S1, lS2))
    g0 = fma(sn0, m3, -fma(cs0, m4, lm5)) * ir2  # H_i xi_dot / r^2: the friction columns are -g_i H_i^T
    g1 = fma(sn1, m3, -fma(cs1, m4, lm5)) * ir2
    g2 = fma(sn2, m3, -fma(cs2, m4, lm5)) * ir2
    f0, f1, f2 = g0 * B[(TH + 4) * L + j], g1 * B[(TH + 5) * L + j], g2 * B[(TH + 6) * L + j]
    yt0 = yt0 - fma(f0, sn0, fma(f1, sn1, f2 * sn2))
    yt1 = yt1 + fma(f0, cs0, fma(f1, cs1, f2 * cs2))
    yt2 = fma((f0 + f1) + f2, l, yt2)
    if YS >= 0:  # Y^T S
        B[YS * L + j] = fma(p0, S0, p1 * S1)
        B[(YS + 1) * L + j] = p2 * S2
        B[(YS + 2) * L + j] = fma(y02, S0, fma(y12, S1, y22 * S2))
        B[(YS + 3) * L + j] = fma(y03, S0, fma(y13, S1, y23 * S2))
        B[(YS + 4) * L + j] = -g0 * hs0
        B[(YS + 5) * L + j] = -g1 * hs1
        B[(YS + 6) * L + j] = -g2 * hs2
    return S0, S1, S2, sn0, sn1, sn2, cs0, cs1, cs2, hs0, hs1, hs2, yt0, yt1, yt2


@law
def solve_HT_lane(sn0, sn1, sn2, cs0, cs1, cs2, l, rhs0, rhs1, rhs2):
    """v = H^-T rhs by Cramer's rule on H^T (rows of H: [s_i, -c_i, -l]), as solve_HT."""
    a00, a01, a02 = sn0, sn1, sn2
    a10, a11, a12 = -cs0, -cs1, -cs2
    a20, a21, a22 = -l, -l, -l
    det = a00 * (a11 * a22 - a12 * a21) - a01 * (a10 * a22 - a12 * a20) + a02 * (a10 * a21 - a11 * a20)
    idet = 1.0 / det  # one division instead of three
    v0 = (rhs0 * (a11 * a22 - a12 * a21) - a01 * (rhs1 * a22 - a12 * rhs2) + a02 * (rhs1 * a21 - a11 * rhs2)) * idet
    v1 = (a00 * (rhs1 * a22 - a12 * rhs2) - rhs0 * (a10 * a22 - a12 * a20) + a02 * (a10 * rhs2 - rhs1 * a20)) * idet
    v2 = (a00 * (a11 * rhs2 - rhs1 * a21) - a01 * (a10 * rhs2 - rhs1 * a20) + rhs0 * (a10 * a21 - a11 * a20)) * idet
    return v0, v1, v2
