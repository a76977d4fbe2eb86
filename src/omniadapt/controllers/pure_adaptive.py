"""Fig. 5's baseline: the pure adaptive linearizing law, (28)-(30) with rho_bar = 1 and u_r = 0 (ERRATA 13)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..registry import register_controller
from .adaptive import ADAPTIVE_KEYS, AdaptiveLaw, adaptive_law_spec, build_adaptive
from .base import Reference

#: Its compiled form: controllers/adaptive_kernels.py, pure_adaptive and pure_adaptive_lane.
LAW = adaptive_law_spec("pure_adaptive")


@register_controller("pure_adaptive", keys=ADAPTIVE_KEYS, build=build_adaptive, kernel=LAW,
                     order=1)
@dataclass(frozen=True)
class PureAdaptiveLinearizing(AdaptiveLaw):
    """u_i = -r S_i w_i / ((H S)_i a_hat_i), a_hat_dot = -Gamma_a S * w * a_hat^-1, theta_hat_dot = Gamma_theta Y^T S.

    Singular wherever (H S)_i a_hat_i crosses zero. It returns what the formula gives there -- huge, inf or nan
    -- and never a clipped value: the simulator detects and reports the blow-up. Only Lam, k_s, Gamma_a,
    Gamma_theta and the initial estimates of ``gains`` are used.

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

    DIAGNOSTICS = ("S", "HS", "w", "z")  # z = (H S) * a_hat: its zero crossings are the singularity

    def _signals(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> dict[str, np.ndarray]:
        g, r = self.gains, self.geometry.r
        tr, a_hat, _, w, theta_hat_dot = self._common(x, xc, ref)
        z = tr.HS * a_hat
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            u = -r * tr.S * w / z
            a_hat_dot = -(g.Gamma_a @ (tr.S * w / a_hat))
        return {"S": tr.S, "HS": tr.HS, "w": w, "z": z, "u": u, "a_hat_dot": a_hat_dot, "theta_hat_dot": theta_hat_dot}
