"""What the three adaptive laws share: construction from the known geometry and AdaptiveGains, the state
xc = [theta_hat (7), a_hat (3)] and the interface built on one ``_signals`` evaluation."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..model import Geometry
from .base import Reference, require_geometry, tracking
from .gains import AdaptiveGains


@dataclass(frozen=True)
class AdaptiveLaw:
    """Base of SingularityFreeAdaptive, PureAdaptiveLinearizing and CertaintyEquivalenceAdaptive.

    A subclass implements ``_signals(t, x, xc, ref)`` returning at least ``u``, ``theta_hat_dot``,
    ``a_hat_dot`` and the names in ``DIAGNOSTICS``.
    """

    geometry: Geometry
    gains: AdaptiveGains
    DIAGNOSTICS: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self) -> None:
        require_geometry(type(self).__name__, self.geometry)
        if not isinstance(self.gains, AdaptiveGains):
            raise TypeError(f"gains must be an AdaptiveGains, got {type(self.gains).__name__}")

    @property
    def n_states(self) -> int:
        return 10

    def initial_state(self) -> np.ndarray:
        return np.concatenate([self.gains.theta_hat0, self.gains.a_hat0])

    def _signals(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def _common(self, x: np.ndarray, xc: np.ndarray, ref: Reference):
        """(21)-(24) and the estimates: (tracking, a_hat, Y theta_hat, w = k_s S + Y theta_hat, theta_hat_dot),
        with theta_hat_dot = Gamma_theta Y^T S of (30), shared by all three laws."""
        xc = np.asarray(xc, dtype=float)
        tr = tracking(x, ref, self.gains.Lam, self.geometry)
        Y_theta = tr.Y @ xc[:7]
        return tr, xc[7:], Y_theta, self.gains.k_s * tr.S + Y_theta, self.gains.Gamma_theta @ (tr.Y.T @ tr.S)

    def output(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> np.ndarray:
        """Wheel voltages u, shape (3,) [V]."""
        return self._signals(t, x, xc, ref)["u"]

    def state_derivative(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> np.ndarray:
        """[theta_hat_dot, a_hat_dot], shape (10,)."""
        s = self._signals(t, x, xc, ref)
        return np.concatenate([s["theta_hat_dot"], s["a_hat_dot"]])

    def diagnostics(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> dict[str, np.ndarray]:
        """The internal signals named in ``DIAGNOSTICS`` (each shape (3,))."""
        s = self._signals(t, x, xc, ref)
        return {k: s[k] for k in self.DIAGNOSTICS}
