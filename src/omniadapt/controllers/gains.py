"""Gains and initial estimates of the adaptive laws (26)-(30), as one frozen, validated object."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from .._checks import finite_scalar, frozen, positive_scalar, spd_matrix, vector

N_THETA = 7  # entries of theta in (23) for three wheels


@dataclass(frozen=True, eq=False)
class AdaptiveGains:
    """Design constants of the adaptive controllers.

    Parameters
    ----------
    Lam : (3,) or (3, 3)
        Sliding-surface gain Lambda > 0 of (22) [1/s].
    k_s : float
        Feedback gain k_s > 0 of (28) [N s/m, per unit S].
    delta : float
        Transition width delta > 0 of rho (26) (ERRATA 11: 0.1 in Section IV).
    lam0 : float
        The lower bound lambda_0 > 0 of (25) the law assumes (check it with :func:`check_lambda0`).
    eps : float
        Remark 2 boundary layer: H S/||S|| becomes H S/max(||S||, eps); 0 is the exact law (ERRATA 9).
    Gamma_a : (3,) or (3, 3)
        Adaptation gain of a_hat in (30), SPD.
    Gamma_theta : (7,) or (7, 7)
        Adaptation gain of theta_hat in (30), SPD.
    theta_hat0 : (7,)
        Initial estimate of theta of (23), order [m, J + m d^2, m d C_phi, m d S_phi, b1, b2, b3].
    a_hat0 : (3,)
        Initial estimate of the motor constants a.
    """

    Lam: np.ndarray
    k_s: float
    delta: float
    lam0: float
    eps: float
    Gamma_a: np.ndarray
    Gamma_theta: np.ndarray
    theta_hat0: np.ndarray = field(default_factory=lambda: np.zeros(N_THETA))
    a_hat0: np.ndarray = field(default_factory=lambda: np.full(3, 0.1))

    def __post_init__(self) -> None:
        set_ = lambda name, value: object.__setattr__(self, name, value)
        set_("Lam", spd_matrix("Lam", self.Lam, 3))
        for name in ("k_s", "delta", "lam0"):
            set_(name, positive_scalar(name, getattr(self, name)))
        eps = finite_scalar("eps", self.eps)
        if eps < 0.0:
            raise ValueError(f"eps = {eps!r}: must be >= 0 (0 is the exact law of (28))")
        set_("eps", eps)
        set_("Gamma_a", spd_matrix("Gamma_a", self.Gamma_a, 3))
        set_("Gamma_theta", spd_matrix("Gamma_theta", self.Gamma_theta, N_THETA))
        for name, n in (("theta_hat0", N_THETA), ("a_hat0", 3)):
            arr = vector(name, getattr(self, name), n)
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} = {arr.tolist()}: must be finite")
            set_(name, frozen(arr))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, AdaptiveGains):
            return NotImplemented
        return all(np.array_equal(getattr(self, f.name), getattr(other, f.name)) for f in fields(self))

    def __hash__(self) -> int:
        return hash(tuple(np.asarray(getattr(self, f.name)).tobytes() for f in fields(self)))

    def as_dict(self) -> dict[str, object]:
        """Plain-Python form (lists and floats), for JSON summaries."""
        return {f.name: np.asarray(getattr(self, f.name)).tolist() for f in fields(self)}
