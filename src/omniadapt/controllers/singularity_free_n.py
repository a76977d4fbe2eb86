"""A singularity-free adaptive law for N >= 3 wheels: Section III's surface, regressor and switching, with the
power S^T w split over the wheels in proportion to (H S)_i^2 (docs/n-wheel.md states it and proves (N36)).

The paper's law pairs the i-th component of S with the i-th wheel (ERRATA 14), which exists only for N = 3. Here
the power the adaptive part must remove, P = S^T w, is shared among the wheels by the weights
pi_i = (H S)_i^2 / ||H S||^2 (non-negative, summing to 1): wheel i removes p_i = pi_i P. Since H has rank 3,
||H S|| = 0 only at S = 0, where P = 0 too and every share is 0, so the split leaves no singular point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..registry import register_controller
from .adaptive import ADAPTIVE_KEYS, AdaptiveLaw, adaptive_law_spec_n, build_adaptive, floor_projection
from .base import Reference
from .switching import rho, rho_over_x


def power_shares(HS: np.ndarray, power: float) -> np.ndarray:
    """p_i = (H S)_i^2 P / ||H S||^2: the power P split over the wheels by the weights (H S)_i^2 / ||H S||^2.

    Parameters
    ----------
    HS : (N,) ndarray
        H S.
    power : float
        P = S^T w.

    Returns
    -------
    (N,) ndarray
        The shares, summing to P; all 0 where H S = 0 (then S = 0 and P = 0).
    """
    q2 = HS * HS
    total = float(q2.sum())
    return q2 * (power / total) if total > 0.0 else np.zeros_like(HS)


#: Its compiled form for N wheels: controllers/n_wheel_kernels.py, singularity_free_n (scalar form only).
LAW_N = adaptive_law_spec_n("singularity_free_n", ("HS", "share", "rho_bar", "u_a", "u_r"))


@register_controller("proposed_n", keys={**ADAPTIVE_KEYS, "a_min": "number"}, build=build_adaptive,
                     kernel=LAW_N, order=5)
@dataclass(frozen=True)
class SingularityFreeN(AdaptiveLaw):
    """u = u_a + u_r for N >= 3 wheels, the update laws of docs/n-wheel.md, and a floor a_min on a_hat.

    With q = H S, w = k_s S + Y theta_hat (28), P = S^T w, the shares p = power_shares(q, P), z = q * a_hat and
    rho_bar = rho(z) (29):

        u_a = -r rho(z)/z * p                                           (the paper's S * w replaced by p)
        g   = 1 - sum_i rho_bar_i q_i^2 / ||q||^2                       (in (0, 1]; 1 at S = 0)
        u_r = -(r/lam0) g (k_s q + ||Y theta_hat|| q / max(||S||, eps))  (Remark 2, ERRATA 9)
        a_hat_dot = -Gamma_a (rho(z)/z * q * p),   theta_hat_dot = Gamma_theta Y^T S                (30)

    Every term is bounded for every state and every a_hat: ``|u_a,i| <= 0.639 r |P| / delta`` (P6), and u_r has no
    division at all once eps > 0. The floor stops a_hat_i from falling below a_min (the hard projection of the CE
    law): a_hat_i -> 0 would switch wheel i out of u_a (rho -> 0), and a_hat_i < 0 would turn it the wrong way.
    For N = 3 the law differs from the paper's in the split (p_i instead of S_i w_i) and in the weight of u_r (g
    instead of ||1 - rho_bar||): docs/n-wheel.md compares them on Section IV. Controller state
    xc = [theta_hat (4 + N), a_hat (N)]. Diagnostics: S, HS, w, share (p), rho_bar, u_a, u_r.

    Parameters
    ----------
    geometry : Geometry
        The known geometry of the robot, N >= 3 wheels; a full Robot is refused.
    gains : AdaptiveGains
        The design constants and initial estimates for N wheels (``paper_gains(n_wheels=N)``); lam0 must
        lower-bound the smallest eigenvalue of H^T I_a H (25).
    deadzone : bool
        Robust option (ERRATA 15): adapt with the dead zone S_Delta = S - eps sat(S/eps) (eps = ``gains.eps``).
    theta_bounds : (lower, upper) or None
        Robust option: keep theta_hat in this box (numbers or (4 + N)-vectors; needs a diagonal Gamma_theta).
    a_bounds : (a_min, a_max) or None
        Robust option: keep a_hat in this box (numbers or N-vectors, 0 < a_min [N m / V]; needs a diagonal Gamma_a).
    sigma : float
        Robust option: leakage -sigma Gamma (x_hat - x_hat0) towards the initial estimates, >= 0 (0: none).
    a_min : float
        Floor of a_hat [N m / V], > 0 and at most the true motor constants (the proof needs a_min <= a_i); every
        entry of ``gains.a_hat0`` must be >= a_min. Needs a diagonal Gamma_a.
    """

    a_min: float = 0.01
    DIAGNOSTICS = ("S", "HS", "w", "share", "rho_bar", "u_a", "u_r")
    ANY_WHEELS = True

    def _signals(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> dict[str, np.ndarray]:
        g, r = self.gains, self.geometry.r
        tr, a_hat, Y_theta, w, theta_hat_dot = self._common(x, xc, ref)
        S, q = tr.S, tr.HS
        share = power_shares(q, float(S @ w))
        z = q * a_hat
        rho_bar = rho(z, g.delta)  # (29)
        r_over = rho_over_x(z, g.delta)  # rho_bar * [(HS) * a_hat]^-1 without 0/0, ERRATA 7
        u_a = -r * r_over * share
        q2 = float(q @ q)
        gap = 1.0 - float(rho_bar @ (q * q)) / q2 if q2 > 0.0 else 1.0  # rho_bar = 0 at S = 0: g = 1
        norm_S = float(np.linalg.norm(S))
        layer = max(norm_S, g.eps)  # Remark 2, ERRATA 9; eps = 0 is the exact law
        unit = q / layer if layer > 0.0 else np.zeros_like(q)  # S = 0 exactly: H S = 0, take the zero selection
        u_r = -(r / g.lam0) * gap * (g.k_s * q + float(np.linalg.norm(Y_theta)) * unit)
        update = -(g.Gamma_a @ (r_over * q * share))
        return {
            "S": S,
            "HS": q,
            "w": w,
            "share": share,
            "rho_bar": rho_bar,
            "u_a": u_a,
            "u_r": u_r,
            "u": u_a + u_r,
            "theta_hat_dot": theta_hat_dot,  # (30)
            "a_hat_dot": floor_projection(a_hat, update, self.a_min),
        }
