"""The singularity-free adaptive law of Section III, (21)-(30), with the Remark 2 boundary layer."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..registry import register_controller
from .adaptive import ADAPTIVE_KEYS, AdaptiveLaw, adaptive_law_spec, build_proposed
from .base import Reference
from .switching import rho, rho_over_x

#: Its compiled form: controllers/adaptive_kernels.py, singularity_free and singularity_free_lane.
LAW = adaptive_law_spec("singularity_free")


@register_controller("proposed", keys={**ADAPTIVE_KEYS, "preset": "string"}, build=build_proposed, kernel=LAW,
                     order=0)
@dataclass(frozen=True)
class SingularityFreeAdaptive(AdaptiveLaw):
    """u = u_a + u_r of (27)-(29) with the update laws (30).

    u_a = -r rho(z)/z * S * w and u_r = -(r/lam0) ||1 - rho_bar|| (k_s H S + ||Y theta_hat|| H S / max(||S||, eps)),
    with z = (H S) * a_hat, w = k_s S + Y theta_hat, rho_bar = rho(z). Writing rho_bar * [(HS) * a_hat]^-1 as
    rho(z)/z keeps every term finite at z = 0 (ERRATA 7). Controller state xc = [theta_hat (7), a_hat (3)].
    Diagnostics: S, HS, w = k_s S + Y theta_hat, rho_bar, u_a, u_r.

    Parameters
    ----------
    geometry : Geometry
        The known geometry (r, l, wheel angles) of a three-wheeled robot; a full Robot is refused.
    gains : AdaptiveGains
        The design constants and initial estimates.
    deadzone : bool
        Robust option (ERRATA 15): adapt with the dead zone S_Delta = S - eps sat(S/eps) (eps = ``gains.eps``).
    theta_bounds : (lower, upper) or None
        Robust option: keep theta_hat in this box (numbers or 7-vectors; needs a diagonal Gamma_theta).
    a_bounds : (a_min, a_max) or None
        Robust option: keep a_hat in this box (numbers or 3-vectors, 0 < a_min [N m / V]; needs a diagonal Gamma_a).
    sigma : float
        Robust option: leakage -sigma Gamma (x_hat - x_hat0) towards the initial estimates, >= 0 (0: none).
    """

    DIAGNOSTICS = ("S", "HS", "w", "rho_bar", "u_a", "u_r")

    def _signals(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> dict[str, np.ndarray]:
        g, r = self.gains, self.geometry.r
        tr, a_hat, Y_theta, w, theta_hat_dot = self._common(x, xc, ref)
        S, HS = tr.S, tr.HS
        z = HS * a_hat
        rho_bar = rho(z, g.delta)  # (29)
        r_over = rho_over_x(z, g.delta)  # rho_bar * [(HS) * a_hat]^-1, ERRATA 7
        u_a = -r * r_over * S * w  # (28)
        norm_S = float(np.linalg.norm(S))
        layer = max(norm_S, g.eps)  # Remark 2, ERRATA 9; eps = 0 is the exact (28)
        unit = HS / layer if layer > 0.0 else np.zeros(3)  # S = 0 exactly: H S = 0, take the zero selection
        gap = float(np.linalg.norm(1.0 - rho_bar))
        u_r = -(r / g.lam0) * gap * (g.k_s * HS + float(np.linalg.norm(Y_theta)) * unit)  # (28)
        return {
            "e": tr.e,
            "S": S,
            "HS": HS,
            "w": w,
            "rho_bar": rho_bar,
            "u_a": u_a,
            "u_r": u_r,
            "u": u_a + u_r,  # (27)
            "theta_hat_dot": theta_hat_dot,  # (30)
            "a_hat_dot": -(g.Gamma_a @ (r_over * HS * S * w)),  # (30) with rho_bar*(HS)/((HS)*a_hat) = rho(z)/z*HS
        }
