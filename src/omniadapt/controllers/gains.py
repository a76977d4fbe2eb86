"""Gains and initial estimates of the adaptive laws (26)-(30), as one frozen, validated object."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from .._checks import finite_scalar, float_array, frozen, positive_scalar, spd_matrix, vector

N_THETA = 7  # entries of theta in (23) for three wheels


def theta_size(n_wheels: int) -> int:
    """Entries of theta in (23) for N wheels: [m, J + m d^2, m d C_phi, m d S_phi, b_1, ..., b_N].

    Parameters
    ----------
    n_wheels : int
        The number of wheels N.

    Returns
    -------
    int
        4 + N.
    """
    return 4 + int(n_wheels)


@dataclass(frozen=True, eq=False)
class AdaptiveGains:
    """Design constants of the adaptive controllers.

    The number of wheels N is that of ``a_hat0`` (3 by default): Gamma_a is then N x N and theta has 4 + N
    entries, [m, J + m d^2, m d C_phi, m d S_phi, b_1, ..., b_N] (23).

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
    Gamma_a : (N,) or (N, N)
        Adaptation gain of a_hat in (30), SPD.
    Gamma_theta : (4 + N,) or (4 + N, 4 + N)
        Adaptation gain of theta_hat in (30), SPD.
    theta_hat0 : (4 + N,)
        Initial estimate of theta of (23), order [m, J + m d^2, m d C_phi, m d S_phi, b1, ..., bN].
    a_hat0 : (N,)
        Initial estimate of the motor constants a; its length sets N.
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
        a_hat0 = float_array("a_hat0", self.a_hat0)
        if a_hat0.ndim != 1 or a_hat0.size < 3:
            raise ValueError(f"a_hat0 must have shape (N,), one estimate per wheel, N >= 3; got {a_hat0.shape}")
        n = a_hat0.size
        set_("Gamma_a", spd_matrix("Gamma_a", self.Gamma_a, n))
        set_("Gamma_theta", spd_matrix("Gamma_theta", self.Gamma_theta, theta_size(n)))
        for name, size in (("theta_hat0", theta_size(n)), ("a_hat0", n)):
            arr = vector(name, getattr(self, name), size)
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} = {arr.tolist()}: must be finite")
            set_(name, frozen(arr))

    @property
    def n_wheels(self) -> int:
        """The number of wheels N the gains are for (the length of ``a_hat0``)."""
        return len(self.a_hat0)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, AdaptiveGains):
            return NotImplemented
        return all(np.array_equal(getattr(self, f.name), getattr(other, f.name)) for f in fields(self))

    def __hash__(self) -> int:
        return hash(tuple(np.asarray(getattr(self, f.name)).tobytes() for f in fields(self)))

    def as_dict(self) -> dict[str, object]:
        """Plain-Python form (lists and floats), for JSON summaries."""
        return {f.name: np.asarray(getattr(self, f.name)).tolist() for f in fields(self)}
