"""The textbook certainty-equivalence adaptive law: invert the estimated input matrix H^T I_a_hat / r (least
squares for N > 3 wheels)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.kinematics import wheel_matrix_inverse
from ..registry import register_controller
from .adaptive import (
    ADAPTIVE_KEYS,
    AdaptiveLaw,
    adaptive_law_spec,
    adaptive_law_spec_n,
    build_adaptive,
    floor_projection,
)
from .base import Reference

#: Its compiled form: controllers/adaptive_kernels.py, certainty_equivalence and certainty_equivalence_lane.
LAW = adaptive_law_spec("certainty_equivalence")
#: ... and for N wheels and any layout: controllers/n_wheel_kernels.py, certainty_equivalence_n (scalar form only).
LAW_N = adaptive_law_spec_n("certainty_equivalence_n", ("HS",))


@register_controller("certainty_equivalence", keys={**ADAPTIVE_KEYS, "a_min": "number"},
                     build=build_adaptive, kernel=(LAW, LAW_N), order=2)
@dataclass(frozen=True)
class CertaintyEquivalenceAdaptive(AdaptiveLaw):
    """(1/r) H^T I_a_hat u = -(k_s S + Y theta_hat), i.e. u = -r I_a_hat^-1 (H^T)^+ w.

    For N > 3 wheels (H^T)^+ = H (H^T H)^-1 is the least-squares allocation: of the torques tau = I_a_hat u that
    give the wrench -r w, the one of least ||tau||, with no component in the null space of H^T (no internal
    force between the wheels under the nominal motors). H^T (H^T)^+ = I (rank 3), so the derivation below holds
    for every N.

    Derivation of the a_hat law from V of (31). With I_a = I_a_hat - A_tilde and the control above,
    (1/r) S^T H^T I_a u = -S^T w - (1/r) a_tilde^T (H S * u), so, using (23), P2 and theta_hat_dot =
    Gamma_theta Y^T S,

        V_dot = -k_s ||S||^2 - (1/r) a_tilde^T (H S * u) + a_tilde^T Gamma_a^-1 a_hat_dot.

    Choosing a_hat_dot = (1/r) Gamma_a (H S * u) cancels the cross term: V_dot = -k_s ||S||^2. The projection
    stops a_hat_i from decreasing once a_hat_i <= a_min; when it acts, a_tilde_i <= 0 (if a_min <= a_i) and the
    removed update was negative, so it only adds a_tilde_i (-update_i)/gamma_i <= 0 to V_dot. This argument needs a
    diagonal Gamma_a. The law is singular only as a_hat_i -> 0, which the projection prevents. In sampled
    mode a forward-Euler step may jump below a_min, so the updated a_hat is clipped back to a_min
    (``project_state``, shared with the box projection of the robust options, whose a_hat box then has the floor
    max(a_min, lower)).

    Uses Lam, k_s, Gamma_a (diagonal), Gamma_theta and the initial estimates of ``gains``.

    Parameters
    ----------
    geometry : Geometry
        The known geometry (r, l, wheel angles) of a robot with N >= 3 wheels; a full Robot is refused.
    gains : AdaptiveGains
        The design constants and initial estimates.
    deadzone : bool
        Robust option (ERRATA 15): adapt with the dead zone S_Delta = S - eps sat(S/eps) (eps = ``gains.eps``).
    theta_bounds : (lower, upper) or None
        Robust option: keep theta_hat in this box (numbers or (4 + N)-vectors; needs a diagonal Gamma_theta).
    a_bounds : (a_min, a_max) or None
        Robust option: keep a_hat in this box (numbers or N-vectors, 0 < a_min [N m / V]; needs a diagonal Gamma_a).
    sigma : float
        Robust option: leakage -sigma Gamma (x_hat - x_hat0) towards the initial estimates, >= 0 (0: none).
    a_min : float
        Floor of the a_hat projection [N m / V], > 0 (it keeps I_a_hat invertible); every entry of
        ``gains.a_hat0`` must be >= a_min.
    """

    a_min: float = 0.01
    DIAGNOSTICS = ("S", "HS", "w")
    ANY_WHEELS = True

    def _signals(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> dict[str, np.ndarray]:
        g, r = self.gains, self.geometry.r
        tr, a_hat, _, w, theta_hat_dot = self._common(x, xc, ref)
        Hinv = wheel_matrix_inverse(float(np.asarray(x)[2]), self.geometry)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            u = -r * (Hinv.T @ w) / a_hat
        update = np.diag(g.Gamma_a) * (tr.HS * u) / r
        a_hat_dot = floor_projection(a_hat, update, self.a_min)
        return {"S": tr.S, "HS": tr.HS, "w": w, "u": u, "a_hat_dot": a_hat_dot,
                "theta_hat_dot": theta_hat_dot}
