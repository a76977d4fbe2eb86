"""The compiled form of ComputedTorqueOracle (oracle.py): its encoder, the law in scalar and in lane form.

Imported only by the compiled path (it imports Numba); tested against ``evaluate``.
"""

from __future__ import annotations

import numpy as np

from ..fast.encode import compiled_plant_refusal
from ..fast.layout import WS_HS, WS_V, WS_W, WS_Y
from ..fast.soa_layout import RC, RDER, RDIAG, RU, L
from ..model import parameter_vector
from .base import geometry_values
from .oracle import oracle_layout
from .tracking_kernels import law, solve_HT, solve_HT_lane, tracking, tracking_lane

LAYOUT = oracle_layout()
O_LAM, O_KS, O_TH, O_A, O_R, O_L, O_CA = (LAYOUT[k] for k in ("Lam", "k_s", "theta", "a", "r", "l", "cos_alpha"))


def refusal(controller) -> str:
    """Why the compiled oracle cannot run ``controller`` ("" if it can): its theta slot holds the seven
    parameters of (23), which carry the true I_w only on balanced wheels."""
    why = compiled_plant_refusal(controller.true_robot)
    return f"the oracle's true robot has {why}" if why else ""


def encode(controller) -> np.ndarray:
    rob = controller.true_robot
    return LAYOUT.pack(Lam=controller.Lam, k_s=controller.k_s, theta=parameter_vector(rob), a=rob.physics.a,
                       **geometry_values(rob.geometry))


@law
def oracle(C, t, x, xc, ref, u, dxc, diag, w):
    """ComputedTorqueOracle: u = -r I_a^-1 H^-T (k_s S + Y theta)."""
    r, l = C[O_R], C[O_L]
    tracking(C, O_LAM, r, l, O_CA, x, ref, w)
    ks = C[O_KS]
    for i in range(3):
        yt = 0.0
        for j in range(7):
            yt += w[WS_Y + 7 * i + j] * C[O_TH + j]
        w[WS_W + i] = ks * w[i] + yt
    solve_HT(w, l, w[WS_W], w[WS_W + 1], w[WS_W + 2], w[WS_V:WS_V + 3])
    for i in range(3):
        u[i] = -r * w[WS_V + i] / C[O_A + i]
        diag[i] = w[i]
        diag[3 + i] = w[WS_HS + i]
        diag[6 + i] = w[WS_W + i]


# Lane form: parameters in rows RC + the layout's offsets; per-run constants 1/r^2 and 1/a_i in rows RDER...
OLAM, OKS, OTH, OR, OL, OCA = RC + O_LAM, RC + O_KS, RC + O_TH, RC + O_R, RC + O_L, RC + O_CA
RIR2, RIA = RDER, RDER + 1


def derived(C_all: np.ndarray) -> np.ndarray:
    """The rows RDER.. per run: 1/r^2, then 1/a_i (the true motor constants)."""
    r = C_all[:, O_R]
    D = np.zeros((C_all.shape[0], 4))
    D[:, 0] = 1.0 / (r * r)
    D[:, 1:4] = 1.0 / C_all[:, O_A:O_A + 3]
    return D


@law
def oracle_lane(B, j, diag, r0, r1, r2, r3, r4, r5, r6, r7, r8):
    """ComputedTorqueOracle: u = -r I_a^-1 H^-T (k_s S + Y theta), with the true theta and a."""
    S0, S1, S2, sn0, sn1, sn2, cs0, cs1, cs2, hs0, hs1, hs2, yt0, yt1, yt2 = tracking_lane(
        B, j, OLAM, OTH, OL, OCA, RIR2, -1, r0, r1, r2, r3, r4, r5, r6, r7, r8)
    r, l, ks = B[OR * L + j], B[OL * L + j], B[OKS * L + j]
    w0, w1, w2 = ks * S0 + yt0, ks * S1 + yt1, ks * S2 + yt2
    v0, v1, v2 = solve_HT_lane(sn0, sn1, sn2, cs0, cs1, cs2, l, w0, w1, w2)
    B[RU * L + j] = -r * v0 * B[RIA * L + j]  # 1 / a_i, the true motor constants
    B[(RU + 1) * L + j] = -r * v1 * B[(RIA + 1) * L + j]
    B[(RU + 2) * L + j] = -r * v2 * B[(RIA + 2) * L + j]
    if diag:  # the diagnostics, only when series are recorded
        B[RDIAG * L + j], B[(RDIAG + 1) * L + j], B[(RDIAG + 2) * L + j] = S0, S1, S2
        B[(RDIAG + 3) * L + j], B[(RDIAG + 4) * L + j], B[(RDIAG + 5) * L + j] = hs0, hs1, hs2
        B[(RDIAG + 6) * L + j], B[(RDIAG + 7) * L + j], B[(RDIAG + 8) * L + j] = w0, w1, w2
