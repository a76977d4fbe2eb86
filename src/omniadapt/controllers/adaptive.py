"""What the three adaptive laws share: construction from the known geometry and AdaptiveGains, the state
xc = [theta_hat (7), a_hat (3)] and the interface built on one ``_signals`` evaluation."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import ClassVar

import numpy as np

from .._checks import float_array
from ..model import Geometry
from .base import ControllerViews, Reference, Signals, require_geometry, tracking
from .gains import AdaptiveGains


@dataclass(frozen=True)
class AdaptiveLaw(ControllerViews):
    """Base of SingularityFreeAdaptive, PureAdaptiveLinearizing and CertaintyEquivalenceAdaptive.

    A subclass implements ``_signals(t, x, xc, ref)`` returning at least ``u``, ``theta_hat_dot``,
    ``a_hat_dot`` and the names in ``DIAGNOSTICS``; :meth:`evaluate` packs them into one :class:`Signals`.
    """

    geometry: Geometry
    gains: AdaptiveGains
    DIAGNOSTICS: ClassVar[tuple[str, ...]] = ()
    STATE_NAMES: ClassVar[tuple[str, ...]] = (*(f"theta_hat_{i}" for i in range(1, 8)),
                                              *(f"a_hat_{i}" for i in range(1, 4)))

    def __post_init__(self) -> None:
        require_geometry(type(self).__name__, self.geometry)
        if not isinstance(self.gains, AdaptiveGains):
            raise TypeError(f"gains must be an AdaptiveGains, got {type(self.gains).__name__}")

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

    def evaluate(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> Signals:
        """u (3,) [V], dxc = [theta_hat_dot, a_hat_dot] (10,) and the diagnostics, from one evaluation."""
        s = self._signals(t, x, xc, ref)
        return Signals(u=s["u"], dxc=np.concatenate([s["theta_hat_dot"], s["a_hat_dot"]]),
                       diag={k: s[k] for k in self.DIAGNOSTICS})


#: Scenario keys of the adaptive laws: every AdaptiveGains field (matrices may be given as numbers or lists).
GAIN_KEYS: dict[str, str] = {f.name: "matrix" if f.name in ("Lam", "Gamma_a", "Gamma_theta", "theta_hat0", "a_hat0")
                             else "number" for f in fields(AdaptiveGains)}


def build_adaptive(cls, params: dict, robot):
    """The scenario builder of the adaptive laws: Section IV's gains with the file's overrides (see paper_gains);
    keys that are not gains (``a_min``) go to the class itself."""
    from .paper import paper_gains  # paper.py imports the laws

    gain_params = {k: float_array(k, v) for k, v in params.items() if k in GAIN_KEYS}  # named, even if ragged
    own = {k: v for k, v in params.items() if k not in GAIN_KEYS}
    return cls(robot.geometry, paper_gains(**gain_params), **own)
