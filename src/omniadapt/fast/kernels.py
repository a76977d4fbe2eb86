"""Numba kernels of the model, the controllers and the references, in scalar arithmetic.

Every kernel mirrors a NumPy reference function (cited in its docstring) and is tested against it. Parameters
travel as flat float arrays in the named layouts below (fast/layout.py), packed by :mod:`omniadapt.fast.encode`.
The simulation loops that call these kernels are in :mod:`omniadapt.fast.loops`.
"""

from __future__ import annotations

import math

from numba import njit

from ..controllers import CertaintyEquivalenceAdaptive, paper_gains
from ..controllers.robust import PROJECTION_BAND
from ..conventions import SERIES_BELOW, Stop
from ..model import paper_robot
from .layout import Layout, Workspace, dataclass_slots

# Kinds: small integers the compiled dispatch switches on. The registry (fast/registry.py) maps each exact
# class to its kind; an unknown kind makes the dispatch raise, never fall through to another kind.
SF, PURE, CE, ORACLE, PID = 0, 1, 2, 3, 4
REF_CIRCLE, REF_EIGHT, REF_QUINTIC, REF_SPLINE = 0, 1, 2, 3

# Why a run stopped: conventions.Stop, as plain ints (module globals Numba compiles as constants).
OK, NONFINITE_U, BIG_U, BAD_STATE, SMALL_STEP, MAX_STEPS = (int(s) for s in (Stop.OK, Stop.NONFINITE_U, Stop.BIG_U,
                                                               Stop.BAD_STATE, Stop.SMALL_STEP, Stop.MAX_STEPS))

# Layouts, derived from the dataclass fields they mirror (fast/layout.py). The robot: its physics and geometry,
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
GEOMETRY = (("r", 1), ("l", 1), ("cos_alpha", 3), ("sin_alpha", 3))  # what a controller knows
GEOMETRY_NAMES = tuple(name for name, _ in GEOMETRY)
# The adaptive laws: their AdaptiveGains fields (the initial estimates are the leakage's targets), then the fields
# of the law itself (the robust options and the CE law's a_min; a law with every option on gives their sizes:
# bounds are lower then upper, -inf/+inf when absent; a_min is -inf for the laws without one), then the geometry.
_law = CertaintyEquivalenceAdaptive(_robot.geometry, paper_gains(), deadzone=True, theta_bounds=(-1.0, 1.0),
                                    a_bounds=(0.01, 1.0), sigma=1.0)
ADAPTIVE = Layout(*dataclass_slots(paper_gains()), *dataclass_slots(_law, skip=("geometry", "gains")), *GEOMETRY)
ORACLE_LAYOUT = Layout(("Lam", 9), ("k_s", 1), ("theta", 7), ("a", 3), *GEOMETRY)
PID_LAYOUT = Layout(("K_pose", 3), ("kp", 1), ("ki", 1), ("kd", 1), ("tau_d", 1), ("u_limit", 1), ("k_aw", 1),
                    *GEOMETRY)

P_M, P_J, P_D, P_PHI, P_A, P_B, P_R, P_L, P_ALPHA = (ROBOT[k] for k in ("m", "J", "d", "phi", "a", "b", "r", "l",
                                                                          "alpha"))
P_CA, P_SA, P_CPHI, P_SPHI, P_IR, P_IM, P_IJ = (ROBOT[k] for k in ("cos_alpha", "sin_alpha", "cos_phi", "sin_phi",
                                                                    "inv_r", "inv_m", "inv_J"))
C_LAM, C_KS, C_DELTA, C_LAM0, C_EPS, C_GA, C_GT, C_AMIN, C_R, C_L, C_CA = (
    ADAPTIVE[k] for k in ("Lam", "k_s", "delta", "lam0", "eps", "Gamma_a", "Gamma_theta", "a_min", "r", "l",
                          "cos_alpha"))
C_TH0, C_A0, C_DZ, C_THB, C_AB, C_SIG = (ADAPTIVE[k] for k in ("theta_hat0", "a_hat0", "deadzone", "theta_bounds",
                                                              "a_bounds", "sigma"))
O_LAM, O_KS, O_TH, O_A, O_R, O_L, O_CA = (ORACLE_LAYOUT[k] for k in ("Lam", "k_s", "theta", "a", "r", "l",
                                                                      "cos_alpha"))
Q_K, Q_KP, Q_KI, Q_KD, Q_TAU, Q_ULIM, Q_KAW, Q_R, Q_L, Q_CA = (
    PID_LAYOUT[k] for k in ("K_pose", "kp", "ki", "kd", "tau_d", "u_limit", "k_aw", "r", "l", "cos_alpha"))

# Named slots of the scratch array w (fast/layout.Workspace).
WS_S, WS_PSI, WS_PSI_DOT, WS_SIN, WS_COS, WS_HS, WS_Y, WS_E = (Workspace.S, Workspace.PSI, Workspace.PSI_DOT,
                                                               Workspace.SIN, Workspace.COS, Workspace.HS,
                                                               Workspace.Y, Workspace.E)
WS_W, WS_V, WS_YTH, WS_YTS, WS_RZ, WS_AU = (Workspace.W, Workspace.V, Workspace.Y_THETA, Workspace.YT_S,
                                            Workspace.RHO_OVER_Z, Workspace.A_UPDATE)
WS_SIZE = Workspace.SIZE

# Small helpers are inlined at the Numba IR level: calls between jitted functions that pass many arrays are
# not free (measured: the split controllers ran 1.8x slower without it). controller_eval itself is not: each
# call site that inlines it pays its ~4 s compile again.
# An inlined helper with branches costs an atomic incref/decref pair per array argument that the caller still
# uses after it (Numba's refcount pruning cannot pair them across the helper's branches), whether or not the
# helper's work runs. So the array-heavy helpers come last: each adaptive law ends with _robust_rates (not
# controller_eval after the law: that made every Section IV sample 85 ns slower), and the sampled loop calls
# its velocity filter only when there is one.
JIT = dict(cache=True, error_model="numpy", inline="always")
KERNEL = dict(cache=True, error_model="numpy")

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
    elif kind == REF_SPLINE:  # K, times K, coefficients c[4, K-1, 3] (scipy CubicSpline.c, C order)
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
    else:
        raise ValueError("unknown reference kind")


@njit(**JIT)
def _tracking(C, lam, r, l, ca, x, ref, w):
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


@njit(**JIT)
def _solve_HT(w, l, rhs0, rhs1, rhs2, v):
    """v = H^-T rhs by Cramer's rule on H^T (rows of H: [s_i, -c_i, -l])."""
    # H^T columns are the rows of H; solve H^T v = rhs.
    a00, a01, a02 = w[WS_SIN], w[WS_SIN + 1], w[WS_SIN + 2]
    a10, a11, a12 = -w[WS_COS], -w[WS_COS + 1], -w[WS_COS + 2]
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
        w[WS_E + i] = x[i] - ref[i]
    st, ct = math.sin(x[2]), math.cos(x[2])
    vx = ref[3] - C[Q_K] * w[WS_E]
    vy = ref[4] - C[Q_K + 1] * w[WS_E + 1]
    vt = ref[5] - C[Q_K + 2] * w[WS_E + 2]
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
            yt += w[WS_Y + 7 * i + j] * C[O_TH + j]
        w[WS_W + i] = ks * w[i] + yt
    _solve_HT(w, l, w[WS_W], w[WS_W + 1], w[WS_W + 2], w[WS_V:WS_V + 3])
    for i in range(3):
        u[i] = -r * w[WS_V + i] / C[O_A + i]
        diag[i] = w[i]
        diag[3 + i] = w[WS_HS + i]
        diag[6 + i] = w[WS_W + i]


@njit(**JIT)
def _adaptive_common(C, x, xc, ref, dxc, diag, w):
    """(21)-(24) and theta_hat_dot = Gamma_theta Y^T S (30), shared by the three adaptive laws, in scalars.

    The sparsity of Y (24) is written out: its friction columns are -(H_i xi_dot / r^2) H_i^T, so
    (Y^T S)_(4+i) = -(H_i xi_dot)(H S)_i / r^2. Leaves S, sin/cos(theta + alpha_i), H S, w = k_s S + Y theta_hat,
    Y theta_hat and Y^T S in their workspace slots; diag[0:9] = S, H S, w."""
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
    th_hat = xc  # theta_hat, then a_hat (the controller state)
    yt0 = p0 * th_hat[0] + y02 * th_hat[2] + y03 * th_hat[3]
    yt1 = p1 * th_hat[0] + y12 * th_hat[2] + y13 * th_hat[3]
    yt2 = p2 * th_hat[1] + y22 * th_hat[2] + y23 * th_hat[3]
    w[WS_YTS] = p0 * S0 + p1 * S1
    w[WS_YTS + 1] = p2 * S2
    w[WS_YTS + 2] = y02 * S0 + y12 * S1 + y22 * S2
    w[WS_YTS + 3] = y03 * S0 + y13 * S1 + y23 * S2
    for i in range(3):
        sa = s * C[CA + i] + c * C[CA + 3 + i]  # sin(theta + alpha_i)
        ca = c * C[CA + i] - s * C[CA + 3 + i]
        hs = sa * S0 - ca * S1 - l * S2
        f = (sa * x[3] - ca * x[4] - l * x[5]) * ir2 * th_hat[4 + i]  # b_i column: -(H_i xi_dot / r^2) H_i^T
        yt0 -= f * sa
        yt1 += f * ca
        yt2 += f * l
        w[WS_YTS + 4 + i] = -(sa * x[3] - ca * x[4] - l * x[5]) * ir2 * hs
        w[WS_SIN + i] = sa
        w[WS_COS + i] = ca
        w[WS_HS + i] = hs
    w[WS_S], w[WS_S + 1], w[WS_S + 2] = S0, S1, S2
    w[WS_YTH], w[WS_YTH + 1], w[WS_YTH + 2] = yt0, yt1, yt2
    w[WS_W], w[WS_W + 1], w[WS_W + 2] = ks * S0 + yt0, ks * S1 + yt1, ks * S2 + yt2
    for j in range(7):  # (30): theta_hat_dot = Gamma_theta Y^T S
        acc = 0.0
        for k in range(7):
            acc += C[C_GT + 7 * j + k] * w[WS_YTS + k]
        dxc[j] = acc
    for i in range(3):
        diag[i] = w[i]
        diag[3 + i] = w[WS_HS + i]
        diag[6 + i] = w[WS_W + i]


@njit(**JIT)
def _smooth_projection(x, q, lo, hi):
    """One coordinate of robust.smooth_projection: an outward rate fades to 0 over the band inside the bound."""
    band = PROJECTION_BAND * (hi - lo)
    up = min(max((hi - x) / band, 0.0), 1.0)
    down = min(max((x - lo) / band, 0.0), 1.0)
    return max(q, 0.0) * up + min(q, 0.0) * down


@njit(**JIT)
def _robust_rates(C, xc, dxc, w):
    """AdaptiveLaw._robust_rates, the options of controllers/robust.py: Proj(c(S) (tau - sigma Gamma (x_hat -
    x_hat0))) applied to the law's update (30) in dxc. A no-op when every option is off."""
    sig, dz = C[C_SIG], C[C_DZ] != 0.0
    th_box, a_box = C[C_THB] > -math.inf, C[C_AB] > -math.inf
    if not (dz or sig > 0.0 or th_box or a_box):
        return
    if sig > 0.0:  # leakage towards the initial estimates (item 3)
        for j in range(7):
            acc = 0.0
            for k in range(7):
                acc += C[C_GT + 7 * j + k] * (xc[k] - C[C_TH0 + k])
            dxc[j] = dxc[j] - sig * acc
        for i in range(3):
            acc = 0.0
            for k in range(3):
                acc += C[C_GA + 3 * i + k] * (xc[7 + k] - C[C_A0 + k])
            dxc[7 + i] = dxc[7 + i] - sig * acc
    if dz:  # S_Delta = c S (item 1)
        nS = math.sqrt(w[WS_S] * w[WS_S] + w[WS_S + 1] * w[WS_S + 1] + w[WS_S + 2] * w[WS_S + 2])
        eps = C[C_EPS]
        c = 0.0 if nS <= eps else 1.0 - eps / nS
        for j in range(10):
            dxc[j] = c * dxc[j]
    if th_box:  # smooth projection (item 2)
        for j in range(7):
            dxc[j] = _smooth_projection(xc[j], dxc[j], C[C_THB + j], C[C_THB + 7 + j])
    if a_box:
        for i in range(3):
            dxc[7 + i] = _smooth_projection(xc[7 + i], dxc[7 + i], max(C[C_AB + i], C[C_AMIN]), C[C_AB + 3 + i])


@njit(**JIT)
def _gamma_a(C, w, dxc, sign):
    """dxc[7:10] = sign * Gamma_a w[A_UPDATE]."""
    for i in range(3):
        acc = 0.0
        for k in range(3):
            acc += C[C_GA + 3 * i + k] * w[WS_AU + k]
        dxc[7 + i] = sign * acc


@njit(**JIT)
def _singularity_free(C, x, xc, ref, u, dxc, diag, w):
    """SingularityFreeAdaptive, (27)-(30)."""
    _adaptive_common(C, x, xc, ref, dxc, diag, w)
    r, ks, delta = C[C_R], C[C_KS], C[C_DELTA]
    gap2, nS2, nY2 = 0.0, 0.0, 0.0
    for i in range(3):
        z = w[WS_HS + i] * xc[7 + i]
        q = z / delta
        if abs(q) < SERIES_BELOW:  # one expm1 serves rho (29) and rho/z, as switching.rho_over_x
            ro = (q / delta) * (1.0 - q * q * (0.5 - q * q / 6.0))
            rb = ro * z
        else:
            rb = -math.expm1(-q * q)
            ro = rb / z
        w[WS_RZ + i] = ro
        u[i] = -r * ro * w[i] * w[WS_W + i]  # u_a (28)
        diag[9 + i] = rb
        diag[12 + i] = u[i]
        gap2 += (1.0 - rb) ** 2
        nS2 += w[i] * w[i]
        nY2 += w[WS_YTH + i] * w[WS_YTH + i]
    layer = max(math.sqrt(nS2), C[C_EPS])  # Remark 2, ERRATA 9
    gain = math.sqrt(nY2) / layer if layer > 0.0 else 0.0
    coef = -(r / C[C_LAM0]) * math.sqrt(gap2)
    for i in range(3):
        ur = coef * (ks + gain) * w[WS_HS + i]  # u_r (28)
        diag[15 + i] = ur
        u[i] += ur
        w[WS_AU + i] = w[WS_RZ + i] * w[WS_HS + i] * w[i] * w[WS_W + i]
    _gamma_a(C, w, dxc, -1.0)  # (30): a_hat_dot = -Gamma_a (rho(z)/z * HS * S * w)
    _robust_rates(C, xc, dxc, w)  # last: see JIT


@njit(**JIT)
def _pure_adaptive(C, x, xc, ref, u, dxc, diag, w):
    """PureAdaptiveLinearizing: the formula, singular at z = 0 (inf or nan, never clipped)."""
    _adaptive_common(C, x, xc, ref, dxc, diag, w)
    r = C[C_R]
    for i in range(3):
        z = w[WS_HS + i] * xc[7 + i]
        u[i] = -r * w[i] * w[WS_W + i] / z
        w[WS_AU + i] = w[i] * w[WS_W + i] / xc[7 + i]
        diag[9 + i] = z
    _gamma_a(C, w, dxc, -1.0)
    _robust_rates(C, xc, dxc, w)  # last: see JIT


@njit(**JIT)
def _certainty_equivalence(C, x, xc, ref, u, dxc, diag, w):
    """CertaintyEquivalenceAdaptive: u = -r I_a_hat^-1 H^-T w, a_hat_dot = Gamma_a (H S * u) / r, projected."""
    _adaptive_common(C, x, xc, ref, dxc, diag, w)
    r, l = C[C_R], C[C_L]
    _solve_HT(w, l, w[WS_W], w[WS_W + 1], w[WS_W + 2], w[WS_V:WS_V + 3])
    for i in range(3):
        a_hat = xc[7 + i]
        u[i] = -r * w[WS_V + i] / a_hat
        upd = C[C_GA + 4 * i] * w[WS_HS + i] * u[i] / r
        dxc[7 + i] = 0.0 if (a_hat <= C[C_AMIN] and upd < 0.0) else upd
    _robust_rates(C, xc, dxc, w)  # last: see JIT


@njit(**KERNEL)
def controller_eval(kind, C, t, x, xc, ref, u, dxc, diag, w):
    """u (3), dxc (n_states) and diag of one controller, as the ``evaluate`` of omniadapt.controllers."""
    if kind == SF:
        _singularity_free(C, x, xc, ref, u, dxc, diag, w)
    elif kind == PURE:
        _pure_adaptive(C, x, xc, ref, u, dxc, diag, w)
    elif kind == CE:
        _certainty_equivalence(C, x, xc, ref, u, dxc, diag, w)
    elif kind == ORACLE:
        _oracle(C, x, ref, u, diag, w)
    elif kind == PID:
        _pid(C, x, xc, ref, u, dxc, diag, w)
    else:
        raise ValueError("unknown controller kind")


@njit(**JIT)
def controller_project(kind, C, xc):
    """AdaptiveLaw.project_state after a discrete update: theta_hat and a_hat clipped into their boxes, a_hat to
    the CE law's a_min (comparisons, so that a NaN stays NaN and the loop reports it)."""
    if kind == SF or kind == PURE or kind == CE:
        if C[C_THB] > -math.inf:
            for j in range(7):
                lo, hi = C[C_THB + j], C[C_THB + 7 + j]
                if xc[j] < lo:
                    xc[j] = lo
                elif xc[j] > hi:
                    xc[j] = hi
        for i in range(3):
            lo, hi = max(C[C_AB + i], C[C_AMIN]), C[C_AB + 3 + i]
            if xc[7 + i] < lo:
                xc[7 + i] = lo
            elif xc[7 + i] > hi:
                xc[7 + i] = hi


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


@njit(**KERNEL)
def controller_step_io(kind, C, io, work):
    """controller_eval on one packed buffer io = [t, x (6), xc (nc), ref (9) | u (3), dxc (nc), diag (18)]:
    four arguments keep the Python-to-Numba call overhead near its floor (ControllerStep.run)."""
    nc = (io.shape[0] - 37) // 2
    a = 7 + nc
    controller_eval(kind, C, io[0], io[1:7], io[7:a], io[a:a + 9], io[a + 9:a + 12], io[a + 12:a + 12 + nc],
                    io[a + 12 + nc:], work)
