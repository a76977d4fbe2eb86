"""The compiled scalar forms of the N-wheel laws: SingularityFreeN, CertaintyEquivalenceAdaptive,
InverseKinematicsPID and ComputedTorqueOracle on N >= 3 wheels of any layout (declared as ``LAW_N`` beside each
class), with their encoders, the adaptive laws' projection and robust options, and the oracle's refusal.

Every law reads N from ``u.shape[0]``. Its parameters C follow the layout ``params(N)`` of its declaration: a
head of fixed size, whose offsets are module constants, then the N-sized slots, whose offsets the small inlined
``*_offsets(n)`` helpers compute from N in the layout's order. The geometry is r (in the head) and H(0) =
``Geometry.body_rows()`` (N x 3, last): row i of H(theta) is [c kx_i - s ky_i, s kx_i + c ky_i, q_i]
(``model.kinematics.wheel_matrix``), which serves the form (9) and ``Geometry.from_wheels`` alike.

The scratch w (``lawspec.workspace_size(N)``, contents undefined on entry) holds a head of 3-vectors, Y^T S
(4 + N) from W_YTS, then per-wheel N-vectors (``_wheel_slot``). Imported only by the compiled path (it imports
Numba); every function mirrors the ``evaluate`` (and ``project_state``) of its class and is tested against it
(tests/test_n_wheel_kernels.py).
"""

from __future__ import annotations

import math

import numpy as np

from ..conventions import SERIES_BELOW
from ..model import balanced_wheels, parameter_vector
from .adaptive import adaptive_layout_n
from .adaptive_kernels import _law_field, _smooth_projection
from .oracle import oracle_layout_n
from .pid import pid_layout_n
from .tracking_kernels import law

# ---------------------------------------------------------------------------------------------------------
# The scratch w: 3-vectors, then Y^T S (4 + N), then the per-wheel slots.
W_E, W_E_DOT, W_S, W_PSI, W_PSI_DOT, W_W, W_Y_THETA, W_V = 0, 3, 6, 9, 12, 15, 18, 21  # e, e_dot, (22), (23), ...
W_YTS = 64  # Y^T S, 4 + N: the input of (30)
# Per-wheel slots, N entries each: H(theta)'s turned columns, H S, H xi_dot / r^2, rho(z)/z, the vector that
# Gamma_a multiplies in (30).
WH_HX, WH_HY, WH_HS, WH_G, WH_RO, WH_UPD = range(6)


@law
def _wheel_slot(n, k):
    """The offset in w of per-wheel slot k (WH_*) for N = n wheels: after Y^T S."""
    return W_YTS + 4 + n * (k + 1)


@law
def _diag_S_HS_w(diag, w, n):
    """The diagnostics S (3), H S (N) and w (3) that the adaptive laws and the oracle begin with, from w."""
    hs = _wheel_slot(n, WH_HS)
    for i in range(3):
        diag[i] = w[W_S + i]
        diag[3 + n + i] = w[W_W + i]
    for i in range(n):
        diag[3 + i] = w[hs + i]


def body_rows_values(geometry) -> dict:
    """The geometry slots r and H0 of ``geometry``, for Layout.pack."""
    return {"r": geometry.r, "H0": geometry.body_rows()}


# ---------------------------------------------------------------------------------------------------------
# (21)-(24) for N wheels, shared by the four laws.
@law
def _tracking_n(C, lam, r, h0, x, ref, w, n):
    """(21)-(23) and the rows of H(theta) into w: e, e_dot, S, psi, psi_dot; per wheel the turned columns of H,
    H S and g = H xi_dot / r^2 (the friction columns of Y are -g_i H_i^T). Returns sin, cos of theta."""
    for i in range(3):
        w[W_E + i] = x[i] - ref[i]  # (21)
        w[W_E_DOT + i] = x[3 + i] - ref[3 + i]
    for i in range(3):
        le, led = 0.0, 0.0
        for j in range(3):
            le += C[lam + 3 * i + j] * w[W_E + j]
            led += C[lam + 3 * i + j] * w[W_E_DOT + j]
        w[W_S + i] = w[W_E_DOT + i] + le  # (22)
        w[W_PSI + i] = -ref[3 + i] + le  # (23): S = xi_dot + psi
        w[W_PSI_DOT + i] = -ref[6 + i] + led
    s, c = math.sin(x[2]), math.cos(x[2])
    hx, hy, hs, g = _wheel_slot(n, WH_HX), _wheel_slot(n, WH_HY), _wheel_slot(n, WH_HS), _wheel_slot(n, WH_G)
    S0, S1, S2 = w[W_S], w[W_S + 1], w[W_S + 2]
    ir2 = 1.0 / (r * r)
    for i in range(n):
        kx, ky, q = C[h0 + 3 * i], C[h0 + 3 * i + 1], C[h0 + 3 * i + 2]
        ax = c * kx - s * ky  # R(theta) k_i
        ay = s * kx + c * ky
        w[hx + i] = ax
        w[hy + i] = ay
        w[hs + i] = ax * S0 + ay * S1 + q * S2
        w[g + i] = (ax * x[3] + ay * x[4] + q * x[5]) * ir2
    return s, c


@law
def _regressor_n(th, t0, C, h0, x, w, n, s, c, with_yts):
    """Y theta of (24) (ERRATA 5, as model.regressor) for theta = th[t0:t0 + 4 + N], into w[W_Y_THETA..]; with
    ``with_yts`` also Y^T S into w[W_YTS..]. The sparsity of Y is written out: columns 0-3 the inertia columns,
    column 4 + i the friction column -g_i H_i^T."""
    p0, p1, p2 = w[W_PSI_DOT], w[W_PSI_DOT + 1], w[W_PSI_DOT + 2]
    q2, thd = w[W_PSI + 2], x[5]  # psi_3: only its rotation entry enters V psi
    y02, y03 = -s * p2 - c * thd * q2, -c * p2 + s * thd * q2
    y12, y13 = c * p2 - s * thd * q2, -s * p2 - c * thd * q2
    y22, y23 = -s * p0 + c * p1, -c * p0 - s * p1
    yt0 = p0 * th[t0] + y02 * th[t0 + 2] + y03 * th[t0 + 3]
    yt1 = p1 * th[t0] + y12 * th[t0 + 2] + y13 * th[t0 + 3]
    yt2 = p2 * th[t0 + 1] + y22 * th[t0 + 2] + y23 * th[t0 + 3]
    hx, hy, hs, g = _wheel_slot(n, WH_HX), _wheel_slot(n, WH_HY), _wheel_slot(n, WH_HS), _wheel_slot(n, WH_G)
    for i in range(n):
        f = w[g + i] * th[t0 + 4 + i]
        yt0 -= f * w[hx + i]
        yt1 -= f * w[hy + i]
        yt2 -= f * C[h0 + 3 * i + 2]
    w[W_Y_THETA], w[W_Y_THETA + 1], w[W_Y_THETA + 2] = yt0, yt1, yt2
    if with_yts:
        S0, S1, S2 = w[W_S], w[W_S + 1], w[W_S + 2]
        w[W_YTS] = p0 * S0 + p1 * S1
        w[W_YTS + 1] = p2 * S2
        w[W_YTS + 2] = y02 * S0 + y12 * S1 + y22 * S2
        w[W_YTS + 3] = y03 * S0 + y13 * S1 + y23 * S2
        for i in range(n):
            w[W_YTS + 4 + i] = -w[g + i] * w[hs + i]


@law
def _pinv_T(C, h0, w, n, u, scale, a, a0):
    """u_i = scale * ((H^T)^+ w)_i / a[a0 + i] with (H^T)^+ = H (H^T H)^-1 (``wheel_matrix_inverse``; H^-T for
    N = 3): (H^T H) v = w by Cramer's rule on the symmetric 3 x 3 Gram matrix, v into w[W_V..]."""
    hx, hy = _wheel_slot(n, WH_HX), _wheel_slot(n, WH_HY)
    g00, g01, g02, g11, g12, g22 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    for i in range(n):
        ax, ay, q = w[hx + i], w[hy + i], C[h0 + 3 * i + 2]
        g00 += ax * ax
        g01 += ax * ay
        g02 += ax * q
        g11 += ay * ay
        g12 += ay * q
        g22 += q * q
    c00, c01, c02 = g11 * g22 - g12 * g12, g02 * g12 - g01 * g22, g01 * g12 - g02 * g11  # cofactors
    c11, c12, c22 = g00 * g22 - g02 * g02, g01 * g02 - g00 * g12, g00 * g11 - g01 * g01
    det = g00 * c00 + g01 * c01 + g02 * c02
    w0, w1, w2 = w[W_W], w[W_W + 1], w[W_W + 2]
    v0 = (c00 * w0 + c01 * w1 + c02 * w2) / det
    v1 = (c01 * w0 + c11 * w1 + c12 * w2) / det
    v2 = (c02 * w0 + c12 * w1 + c22 * w2) / det
    w[W_V], w[W_V + 1], w[W_V + 2] = v0, v1, v2
    for i in range(n):
        u[i] = scale * (w[hx + i] * v0 + w[hy + i] * v1 + C[h0 + 3 * i + 2] * v2) / a[a0 + i]


# ---------------------------------------------------------------------------------------------------------
# The two adaptive laws: layout adaptive_layout_n(N), state xc = [theta_hat (K = 4 + N), a_hat (N)].
_HEAD = adaptive_layout_n(3)
A_LAM, A_KS, A_DELTA, A_LAM0, A_EPS, A_DZ, A_SIG, A_AMIN, A_R, A_GA = (
    _HEAD[k] for k in ("Lam", "k_s", "delta", "lam0", "eps", "deadzone", "sigma", "a_min", "r", "Gamma_a"))


@law
def adaptive_offsets(n):
    """The offsets of the N-sized slots of adaptive_layout_n(n), in its order: Gamma_a, Gamma_theta, theta_hat0,
    a_hat0, theta_bounds, a_bounds, H0."""
    k = 4 + n
    gt = A_GA + n * n
    th0 = gt + k * k
    a0 = th0 + k
    thb = a0 + n
    ab = thb + 2 * k
    return A_GA, gt, th0, a0, thb, ab, ab + 2 * n


def encode_adaptive_n(controller) -> np.ndarray:
    """adaptive_layout_n(N) of SingularityFreeN or CertaintyEquivalenceAdaptive: its gains, its own fields (absent
    bounds as -inf then +inf), r and H(0)."""
    g, geom = controller.gains, controller.geometry
    lay = adaptive_layout_n(geom.n_wheels)
    rows = body_rows_values(geom)
    gains = {name: getattr(g, name) for name in lay.offsets if hasattr(g, name)}
    own = {name: _law_field(getattr(controller, name), lay.sizes[name])
           for name in lay.offsets if name not in gains and name not in rows}
    return lay.pack(**gains, **own, **rows)


@law
def _adaptive_common_n(C, x, xc, ref, dxc, diag, w, n):
    """(21)-(24), w = k_s S + Y theta_hat (28) and theta_hat_dot = Gamma_theta Y^T S (30) into dxc[0:K];
    diag's S, HS, w (the two laws' first diagnostics). Returns the N-sized offsets."""
    ga, gt, th0, a0, thb, ab, h0 = adaptive_offsets(n)
    k = 4 + n
    s, c = _tracking_n(C, A_LAM, C[A_R], h0, x, ref, w, n)
    _regressor_n(xc, 0, C, h0, x, w, n, s, c, True)
    ks = C[A_KS]
    for i in range(3):
        w[W_W + i] = ks * w[W_S + i] + w[W_Y_THETA + i]
    for j in range(k):  # (30)
        acc = 0.0
        for m in range(k):
            acc += C[gt + k * j + m] * w[W_YTS + m]
        dxc[j] = acc
    _diag_S_HS_w(diag, w, n)
    return ga, gt, th0, a0, thb, ab, h0


@law
def _floor(C, xc, dxc, n):
    """floor_projection: a rate that would lower an a_hat_i at or below a_min is stopped."""
    a_min = C[A_AMIN]
    for i in range(n):
        if xc[4 + n + i] <= a_min and dxc[4 + n + i] < 0.0:
            dxc[4 + n + i] = 0.0


@law
def _robust_rates_n(C, xc, dxc, w, n):
    """AdaptiveLaw._robust_rates (controllers/robust.py): Proj(c(S) (tau - sigma Gamma (x_hat - x_hat0))) on the
    rates in dxc. A no-op when every option is off."""
    ga, gt, th0, a0, thb, ab, h0 = adaptive_offsets(n)
    k = 4 + n
    sig, dz = C[A_SIG], C[A_DZ] != 0.0
    th_box, a_box = C[thb] > -math.inf, C[ab] > -math.inf
    if not (dz or sig > 0.0 or th_box or a_box):
        return
    if sig > 0.0:  # leakage towards the initial estimates (item 3)
        for j in range(k):
            acc = 0.0
            for m in range(k):
                acc += C[gt + k * j + m] * (xc[m] - C[th0 + m])
            dxc[j] = dxc[j] - sig * acc
        for i in range(n):
            acc = 0.0
            for m in range(n):
                acc += C[ga + n * i + m] * (xc[k + m] - C[a0 + m])
            dxc[k + i] = dxc[k + i] - sig * acc
    if dz:  # S_Delta = c S (item 1)
        nS = math.sqrt(w[W_S] * w[W_S] + w[W_S + 1] * w[W_S + 1] + w[W_S + 2] * w[W_S + 2])
        eps = C[A_EPS]
        cf = 0.0 if nS <= eps else 1.0 - eps / nS
        for j in range(k + n):
            dxc[j] = cf * dxc[j]
    if th_box:  # smooth projection (item 2)
        for j in range(k):
            dxc[j] = _smooth_projection(xc[j], dxc[j], C[thb + j], C[thb + k + j])
    if a_box:
        for i in range(n):
            dxc[k + i] = _smooth_projection(xc[k + i], dxc[k + i], max(C[ab + i], C[A_AMIN]), C[ab + n + i])


@law
def singularity_free_n(C, t, x, xc, ref, u, dxc, diag, w):
    """SingularityFreeN: u = u_a + u_r with the power S^T w split over the wheels by (H S)_i^2 / ||H S||^2, its
    updates (30) with the floor a_min, and the robust options. diag: S, HS, w, share, rho_bar, u_a, u_r."""
    n = u.shape[0]
    k = 4 + n
    ga, gt, th0, a0, thb, ab, h0 = _adaptive_common_n(C, x, xc, ref, dxc, diag, w, n)
    r, ks, delta, eps = C[A_R], C[A_KS], C[A_DELTA], C[A_EPS]
    hs, ro_s, upd = _wheel_slot(n, WH_HS), _wheel_slot(n, WH_RO), _wheel_slot(n, WH_UPD)
    power, q2, nS2, nY2 = 0.0, 0.0, 0.0, 0.0
    for i in range(3):
        power += w[W_S + i] * w[W_W + i]  # P = S^T w
        nS2 += w[W_S + i] * w[W_S + i]
        nY2 += w[W_Y_THETA + i] * w[W_Y_THETA + i]
    for i in range(n):
        q2 += w[hs + i] * w[hs + i]
    d_share, d_rho, d_ua, d_ur = 6 + n, 6 + 2 * n, 6 + 3 * n, 6 + 4 * n
    ratio = power / q2 if q2 > 0.0 else 0.0
    rho_q2 = 0.0
    for i in range(n):
        q = w[hs + i]
        share = q * q * ratio if q2 > 0.0 else 0.0  # power_shares: 0 where H S = 0 (then S = 0 and P = 0)
        z = q * xc[k + i]
        v = z / delta
        rb = -math.expm1(-v * v)  # rho (29)
        if abs(v) < SERIES_BELOW:  # rho(z)/z without 0/0, ERRATA 7 (switching.rho_over_x)
            ro = (v / delta) * (1.0 - v * v * (0.5 - v * v / 6.0))
        else:
            ro = rb / z
        w[ro_s + i] = ro
        w[upd + i] = ro * q * share
        u[i] = -r * ro * share  # u_a
        diag[d_share + i] = share
        diag[d_rho + i] = rb
        diag[d_ua + i] = u[i]
        rho_q2 += rb * (q * q)
    gap = 1.0 - rho_q2 / q2 if q2 > 0.0 else 1.0  # rho_bar = 0 at S = 0: g = 1
    layer = max(math.sqrt(nS2), eps)  # Remark 2, ERRATA 9
    n_yt = math.sqrt(nY2)
    coef = -(r / C[A_LAM0]) * gap
    for i in range(n):
        q = w[hs + i]
        unit = q / layer if layer > 0.0 else 0.0  # S = 0 exactly: the zero selection
        ur = coef * (ks * q + n_yt * unit)  # u_r
        diag[d_ur + i] = ur
        u[i] = u[i] + ur
    for i in range(n):  # (30): a_hat_dot = -Gamma_a (rho(z)/z * q * p)
        acc = 0.0
        for m in range(n):
            acc += C[ga + n * i + m] * w[upd + m]
        dxc[k + i] = -acc
    _floor(C, xc, dxc, n)
    _robust_rates_n(C, xc, dxc, w, n)


@law
def certainty_equivalence_n(C, t, x, xc, ref, u, dxc, diag, w):
    """CertaintyEquivalenceAdaptive on N wheels: u = -r ((H^T)^+ w) / a_hat, a_hat_dot = Gamma_a (H S * u) / r
    with the floor a_min, and the robust options. diag: S, HS, w."""
    n = u.shape[0]
    k = 4 + n
    ga, gt, th0, a0, thb, ab, h0 = _adaptive_common_n(C, x, xc, ref, dxc, diag, w, n)
    r = C[A_R]
    _pinv_T(C, h0, w, n, u, -r, xc, k)
    hs = _wheel_slot(n, WH_HS)
    for i in range(n):
        dxc[k + i] = C[ga + (n + 1) * i] * (w[hs + i] * u[i]) / r  # Gamma_a diagonal (check_floor)
    _floor(C, xc, dxc, n)
    _robust_rates_n(C, xc, dxc, w, n)


@law
def project_adaptive_n(C, xc):
    """AdaptiveLaw.project_state: theta_hat clipped into its box, a_hat into [max(a_lo, a_min), a_hi] (just the
    floor a_min without a box); comparisons, so that a NaN stays NaN and the loop reports it."""
    n = (xc.shape[0] - 4) // 2
    k = 4 + n
    ga, gt, th0, a0, thb, ab, h0 = adaptive_offsets(n)
    if C[thb] > -math.inf:
        for j in range(k):
            lo, hi = C[thb + j], C[thb + k + j]
            if xc[j] < lo:
                xc[j] = lo
            elif xc[j] > hi:
                xc[j] = hi
    for i in range(n):
        lo, hi = max(C[ab + i], C[A_AMIN]), C[ab + n + i]
        if xc[k + i] < lo:
            xc[k + i] = lo
        elif xc[k + i] > hi:
            xc[k + i] = hi


# ---------------------------------------------------------------------------------------------------------
# The PID on N wheels: layout pid_layout_n(N), state xc = [I (N), f (N)].
_PID = pid_layout_n(3)
P_K, P_KP, P_KI, P_KD, P_TAU, P_ULIM, P_KAW, P_R, P_H0 = (
    _PID[k] for k in ("K_pose", "kp", "ki", "kd", "tau_d", "u_limit", "k_aw", "r", "H0"))


def encode_pid_n(c) -> np.ndarray:
    """pid_layout_n(N) of an InverseKinematicsPID."""
    return pid_layout_n(c.geometry.n_wheels).pack(K_pose=c.K_pose, kp=c.kp, ki=c.ki, kd=c.kd, tau_d=c.tau_d,
                                                  u_limit=c.u_limit, k_aw=c.k_aw, **body_rows_values(c.geometry))


@law
def pid_n(C, t, x, xc, ref, u, dxc, diag, w):
    """InverseKinematicsPID on N wheels. diag: omega_c, e_w, u_pid (N each)."""
    n = u.shape[0]
    r = C[P_R]
    vx = ref[3] - C[P_K] * (x[0] - ref[0])  # xi_dot_c = xi_d_dot - K_pose e
    vy = ref[4] - C[P_K + 1] * (x[1] - ref[1])
    vt = ref[5] - C[P_K + 2] * (x[2] - ref[2])
    st, ct = math.sin(x[2]), math.cos(x[2])
    lim, tau = C[P_ULIM], C[P_TAU]
    for i in range(n):
        kx, ky, q = C[P_H0 + 3 * i], C[P_H0 + 3 * i + 1], C[P_H0 + 3 * i + 2]
        ax, ay = ct * kx - st * ky, st * kx + ct * ky  # row i of H(theta)
        oc = (ax * vx + ay * vy + q * vt) / r  # (8)
        ew = oc - (ax * x[3] + ay * x[4] + q * x[5]) / r
        upid = C[P_KP] * ew + C[P_KI] * xc[i] + C[P_KD] * (ew - xc[n + i]) / tau
        ui = min(max(upid, -lim), lim)
        u[i] = ui
        dxc[i] = ew + C[P_KAW] * (ui - upid)  # back-calculation anti-windup
        dxc[n + i] = (ew - xc[n + i]) / tau
        diag[i] = oc
        diag[n + i] = ew
        diag[2 * n + i] = upid


# ---------------------------------------------------------------------------------------------------------
# The oracle on N wheels: layout oracle_layout_n(N), no state.
_ORACLE = oracle_layout_n(3)
O_LAM, O_KS, O_R, O_TH = (_ORACLE[k] for k in ("Lam", "k_s", "r", "theta"))


@law
def oracle_offsets(n):
    """The offsets of the N-sized slots of oracle_layout_n(n): theta, a, H0."""
    return O_TH, O_TH + 4 + n, O_TH + 4 + 2 * n


def refusal_oracle_n(controller) -> str:
    """Why the N-wheel compiled oracle cannot run ``controller`` ("" if it can): its theta slot holds the 4 + N
    parameters of (23), which carry the true I_w only on balanced wheels (on others the class adds I_w times
    the column of ``wheel_inertia_column``, which this form does not have)."""
    rob = controller.true_robot
    if rob.physics.I_w and not balanced_wheels(rob.geometry):
        return (f"the oracle's true robot has I_w = {rob.physics.I_w:g} kg m^2 on unbalanced wheels: H^T H depends "
                "on theta there, so (24) needs a column for I_w, which the compiled oracle does not have")
    return ""


def encode_oracle_n(controller) -> np.ndarray:
    """oracle_layout_n(N) of a ComputedTorqueOracle: Lam, k_s, the true theta (I_w folded in) and a, r, H(0)."""
    rob = controller.true_robot
    return oracle_layout_n(rob.geometry.n_wheels).pack(
        Lam=controller.Lam, k_s=controller.k_s, theta=parameter_vector(rob), a=rob.physics.a,
        **body_rows_values(rob.geometry))


@law
def oracle_n(C, t, x, xc, ref, u, dxc, diag, w):
    """ComputedTorqueOracle on N wheels: u = -r ((H^T)^+ (k_s S + Y theta)) / a with the true theta and a.
    diag: S, HS, w."""
    n = u.shape[0]
    th, a, h0 = oracle_offsets(n)
    s, c = _tracking_n(C, O_LAM, C[O_R], h0, x, ref, w, n)
    _regressor_n(C, th, C, h0, x, w, n, s, c, False)
    ks = C[O_KS]
    for i in range(3):
        w[W_W + i] = ks * w[W_S + i] + w[W_Y_THETA + i]
    _pinv_T(C, h0, w, n, u, -C[O_R], C, a)
    _diag_S_HS_w(diag, w, n)
