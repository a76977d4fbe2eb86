"""Fig. 5's baseline: the pure adaptive linearizing law, (28)-(30) with rho_bar = 1 and u_r = 0 (ERRATA 13)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Geometry
from .base import Reference, require_geometry, tracking
from .gains import AdaptiveGains


@dataclass(frozen=True)
class PureAdaptiveLinearizing:
    """u_i = -r S_i w_i / ((H S)_i a_hat_i), a_hat_dot = -Gamma_a S * w * a_hat^-1, theta_hat_dot = Gamma_theta Y^T S.

    Singular wherever (H S)_i a_hat_i crosses zero. It returns what the formula gives there -- huge, inf or nan
    -- and never a clipped value: the simulator detects and reports the blow-up. Only Lam, k_s, Gamma_a,
    Gamma_theta and the initial estimates of ``gains`` are used.
    """

    geometry: Geometry
    gains: AdaptiveGains

    def __post_init__(self) -> None:
        require_geometry(type(self).__name__, self.geometry)
        if not isinstance(self.gains, AdaptiveGains):
            raise TypeError(f"gains must be an AdaptiveGains, got {type(self.gains).__name__}")

    @property
    def n_states(self) -> int:
        return 10

    def initial_state(self) -> np.ndarray:
        return np.concatenate([self.gains.theta_hat0, self.gains.a_hat0])

    def _signals(self, x: np.ndarray, xc: np.ndarray, ref: Reference) -> dict[str, np.ndarray]:
        g, r = self.gains, self.geometry.r
        xc = np.asarray(xc, dtype=float)
        theta_hat, a_hat = xc[:7], xc[7:]
        tr = tracking(x, ref, g.Lam, self.geometry)
        w = g.k_s * tr.S + tr.Y @ theta_hat
        z = tr.HS * a_hat
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            u = -r * tr.S * w / z
            a_hat_dot = -(g.Gamma_a @ (tr.S * w / a_hat))
        return {"S": tr.S, "HS": tr.HS, "w": w, "z": z, "u": u, "a_hat_dot": a_hat_dot,
                "theta_hat_dot": g.Gamma_theta @ (tr.Y.T @ tr.S)}

    def output(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> np.ndarray:
        return self._signals(x, xc, ref)["u"]

    def state_derivative(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> np.ndarray:
        s = self._signals(x, xc, ref)
        return np.concatenate([s["theta_hat_dot"], s["a_hat_dot"]])

    def diagnostics(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> dict[str, np.ndarray]:
        """S, HS, w and the denominators z = (H S) * a_hat whose zero crossings are the singularity."""
        s = self._signals(x, xc, ref)
        return {k: s[k] for k in ("S", "HS", "w", "z")}
