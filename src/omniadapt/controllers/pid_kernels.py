"""The compiled form of InverseKinematicsPID (pid.py): its encoder and the law in scalar form.

Imported only by the compiled path (it imports Numba); tested against ``evaluate``.
"""

from __future__ import annotations

import math

import numpy as np

from ..fast.layout import WS_E
from .base import geometry_values
from .pid import pid_layout
from .tracking_kernels import law

LAYOUT = pid_layout()
Q_K, Q_KP, Q_KI, Q_KD, Q_TAU, Q_ULIM, Q_KAW, Q_R, Q_L, Q_CA = (
    LAYOUT[k] for k in ("K_pose", "kp", "ki", "kd", "tau_d", "u_limit", "k_aw", "r", "l", "cos_alpha"))


def encode(c) -> np.ndarray:
    return LAYOUT.pack(K_pose=c.K_pose, kp=c.kp, ki=c.ki, kd=c.kd, tau_d=c.tau_d, u_limit=c.u_limit, k_aw=c.k_aw,
                       **geometry_values(c.geometry))


@law
def pid(C, t, x, xc, ref, u, dxc, diag, w):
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
