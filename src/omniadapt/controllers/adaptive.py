"""What the adaptive laws share: construction from the known geometry and AdaptiveGains, the state
xc = [theta_hat (4 + N), a_hat (N)] (7 and 3 for the paper's robot), the robust adaptation options
(controllers/robust.py) and the interface built on one ``_signals`` evaluation."""

from __future__ import annotations

import functools
from dataclasses import dataclass, fields
from typing import ClassVar

import numpy as np

from .._checks import finite_scalar, float_array
from ..lawspec import LawSpec, Layout, dataclass_slots
from ..model import Geometry
from . import robust
from .base import GEOMETRY_SLOTS, ControllerViews, Reference, Signals, body_rows_slot, require_geometry, tracking
from .gains import AdaptiveGains, theta_size


def adaptive_state_names(n_wheels: int) -> tuple[str, ...]:
    """The state names of an adaptive law for N wheels: theta_hat_1..(4 + N), then a_hat_1..N.

    Parameters
    ----------
    n_wheels : int
        The number of wheels N.

    Returns
    -------
    tuple of str
    """
    return (*(f"theta_hat_{i}" for i in range(1, theta_size(n_wheels) + 1)),
            *(f"a_hat_{i}" for i in range(1, n_wheels + 1)))


def check_floor(owner: str, gains: AdaptiveGains, a_min: object) -> float:
    """A law's floor a_min on a_hat, validated: > 0, a diagonal Gamma_a (the floor is a Lyapunov projection only
    then), and a_hat0 >= a_min.

    Parameters
    ----------
    owner : str
        The law's class name, for the messages.
    gains : AdaptiveGains
        Its gains.
    a_min : float
        The floor [N m / V].

    Returns
    -------
    float
    """
    a_min = finite_scalar("a_min", a_min)
    if a_min <= 0.0:
        raise ValueError(f"a_min = {a_min!r}: must be > 0 (a_hat = 0 is the laws' singularity)")
    Ga = gains.Gamma_a
    if np.any(Ga != np.diag(np.diag(Ga))):
        raise ValueError(f"Gamma_a must be diagonal for the projection of {owner}")
    if np.any(gains.a_hat0 < a_min):
        raise ValueError(f"a_hat0 = {gains.a_hat0.tolist()}: every entry must be >= a_min = {a_min}")
    return a_min


def floor_projection(a_hat: np.ndarray, update: np.ndarray, a_min: float) -> np.ndarray:
    """The hard floor of a_hat: an update that would lower an a_hat_i at or below a_min is stopped.

    When it acts, a_tilde_i = a_hat_i - a_i <= 0 (if a_min <= a_i) and the removed update was negative, so it only
    adds a_tilde_i (-update_i) / gamma_i <= 0 to V_dot of (31) (a diagonal Gamma_a).

    Parameters
    ----------
    a_hat : (N,) ndarray
        The motor estimates.
    update : (N,) ndarray
        Their rates before the floor.
    a_min : float
        The floor, > 0.

    Returns
    -------
    (N,) ndarray
    """
    return np.where((a_hat <= a_min) & (update < 0.0), 0.0, update)


@dataclass(frozen=True)
class AdaptiveLaw(ControllerViews):
    """Base of SingularityFreeAdaptive, PureAdaptiveLinearizing, CertaintyEquivalenceAdaptive and SingularityFreeN.

    A subclass implements ``_signals(t, x, xc, ref)`` returning at least ``u``, ``S``, ``theta_hat_dot``,
    ``a_hat_dot`` (its update laws (30)) and the names in ``DIAGNOSTICS``; :meth:`evaluate` applies the robust
    adaptation options and packs them into one :class:`Signals`.

    The robust adaptation options (ERRATA 15) are all off by default and may be combined; their meaning and
    derivations from V of (31) are in ``omniadapt.controllers.robust``.

    A law whose class sets ``ANY_WHEELS = True`` is defined for N >= 3 wheels (the gains' N must be the
    geometry's); ``STATE_NAMES`` is then set on the instance, theta_hat_1..(4 + N), a_hat_1..N.

    Parameters
    ----------
    geometry : Geometry
        The known geometry (r, l, wheel angles) of the robot (three wheels unless ``ANY_WHEELS``); a full Robot is
        refused.
    gains : AdaptiveGains
        The design constants and initial estimates, for the geometry's number of wheels.
    deadzone : bool
        Adapt with S_Delta = S - eps sat(S/eps) (eps = ``gains.eps``): the estimates freeze inside the layer.
    theta_bounds : (lower, upper) or None
        Keep theta_hat in this box, each bound a number or 4 + N numbers (needs a diagonal Gamma_theta; theta_hat0
        must lie inside). None: no box.
    a_bounds : (a_min, a_max) or None
        Keep a_hat in this box, each bound a number or N numbers, 0 < a_min [N m / V] (needs a diagonal Gamma_a;
        a_hat0 must lie inside). None: no box.
    sigma : float
        Leakage -sigma Gamma (x_hat - x_hat0) towards the initial estimates, >= 0 (0: none).
    """

    geometry: Geometry
    gains: AdaptiveGains
    deadzone: bool = False
    theta_bounds: tuple | None = None
    a_bounds: tuple | None = None
    sigma: float = 0.0
    DIAGNOSTICS: ClassVar[tuple[str, ...]] = ()
    STATE_NAMES: ClassVar[tuple[str, ...]] = adaptive_state_names(3)
    ANY_WHEELS: ClassVar[bool] = False

    def __post_init__(self) -> None:
        require_geometry(type(self).__name__, self.geometry, any_wheels=self.ANY_WHEELS)
        if not isinstance(self.gains, AdaptiveGains):
            raise TypeError(f"gains must be an AdaptiveGains, got {type(self.gains).__name__}")
        n = self.geometry.n_wheels
        if self.gains.n_wheels != n:
            raise ValueError(f"{type(self).__name__}: the gains are for {self.gains.n_wheels} wheels (a_hat0 has "
                             f"{self.gains.n_wheels} entries), the geometry has {n}: build them with "
                             f"paper_gains(n_wheels={n}, ...)")
        if n != 3:  # the class's names are the paper's three wheels
            object.__setattr__(self, "STATE_NAMES", adaptive_state_names(n))
        object.__setattr__(self, "_n_theta", theta_size(n))
        self._check_own()
        opts = robust.check_options(type(self).__name__, self.gains, self.deadzone, self.theta_bounds, self.a_bounds,
                                    self.sigma, self._a_floor())
        for name, value in zip(robust.OPTION_NAMES, opts, strict=True):
            object.__setattr__(self, name, value)
        floor = self._a_floor()
        theta_box = None if self.theta_bounds is None else tuple(np.array(b) for b in self.theta_bounds)
        a_box = None
        if self.a_bounds is not None:
            lo = np.array(self.a_bounds[0]) if floor is None else np.maximum(self.a_bounds[0], floor)
            a_box = (lo, np.array(self.a_bounds[1]))
        # Derived once (not fields): the boxes the rates and the sampled projection use.
        object.__setattr__(self, "_theta_box", theta_box)
        object.__setattr__(self, "_a_box", a_box)
        object.__setattr__(self, "_modified", self.deadzone or self.sigma > 0.0 or theta_box is not None
                           or a_box is not None)

    def _check_own(self) -> None:
        """A subclass's own field checks, run before the options are checked: a law with a floor ``a_min`` on
        a_hat (certainty equivalence, the N-wheel law) has it validated by :func:`check_floor`."""
        if hasattr(self, "a_min"):
            object.__setattr__(self, "a_min", check_floor(type(self).__name__, self.gains, self.a_min))

    def _a_floor(self) -> float | None:
        """A law's own lower bound on a_hat (its field ``a_min``), or None."""
        return getattr(self, "a_min", None)

    @property
    def modified(self) -> bool:
        """True if any robust adaptation option is on (False: the paper's update laws (30))."""
        return self._modified

    @classmethod
    def example(cls):
        """An instance for tests that run every registered kind: Section IV's geometry and gains."""
        from ..model import paper_robot
        from .paper import paper_gains

        return cls(paper_robot().geometry, paper_gains())

    def initial_state(self) -> np.ndarray:
        return np.concatenate([self.gains.theta_hat0, self.gains.a_hat0])

    def _signals(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def _common(self, x: np.ndarray, xc: np.ndarray, ref: Reference):
        """(21)-(24) and the estimates: (tracking, a_hat, Y theta_hat, w = k_s S + Y theta_hat, theta_hat_dot),
        with theta_hat_dot = Gamma_theta Y^T S of (30), shared by all the laws."""
        xc = np.asarray(xc, dtype=float)
        tr = tracking(x, ref, self.gains.Lam, self.geometry)
        k = self._n_theta
        Y_theta = tr.Y @ xc[:k]
        return tr, xc[k:], Y_theta, self.gains.k_s * tr.S + Y_theta, self.gains.Gamma_theta @ (tr.Y.T @ tr.S)

    def _robust_rates(self, xc: np.ndarray, S: np.ndarray, theta_dot: np.ndarray, a_dot: np.ndarray):
        """The update laws (30) with the options applied, in the order of omniadapt.controllers.robust:
        Proj(c(S) (tau - sigma Gamma (x_hat - x_hat0)))."""
        g = self.gains
        xc = np.asarray(xc, dtype=float)
        if self.sigma > 0.0:  # leakage towards the initial estimates (robust, item 3)
            theta_dot = theta_dot - self.sigma * (g.Gamma_theta @ (xc[:self._n_theta] - g.theta_hat0))
            a_dot = a_dot - self.sigma * (g.Gamma_a @ (xc[self._n_theta:] - g.a_hat0))
        if self.deadzone:  # adapt with S_Delta = c S (item 1)
            c = robust.deadzone_factor(S, g.eps)
            theta_dot, a_dot = c * theta_dot, c * a_dot
        if self._theta_box is not None:  # smooth projection (item 2)
            theta_dot = robust.smooth_projection(xc[:self._n_theta], theta_dot, *self._theta_box)
        if self._a_box is not None:
            a_dot = robust.smooth_projection(xc[self._n_theta:], a_dot, *self._a_box)
        return theta_dot, a_dot

    def evaluate(self, t: float, x: np.ndarray, xc: np.ndarray, ref: Reference) -> Signals:
        """u (N,) [V], dxc = [theta_hat_dot, a_hat_dot] (4 + 2N,) and the diagnostics, from one evaluation."""
        s = self._signals(t, x, xc, ref)
        theta_dot, a_dot = s["theta_hat_dot"], s["a_hat_dot"]
        if self._modified:
            with np.errstate(invalid="ignore", over="ignore"):  # the pure law's inf/nan pass through unclipped
                theta_dot, a_dot = self._robust_rates(xc, s["S"], theta_dot, a_dot)
        return Signals(u=s["u"], dxc=np.concatenate([theta_dot, a_dot]), diag={k: s[k] for k in self.DIAGNOSTICS})

    def project_state(self, xc: np.ndarray) -> np.ndarray:
        """The sampled mode's projection after each forward-Euler step: theta_hat and a_hat clipped into their
        boxes (robust, item 2), and a_hat to the law's own floor (the CE law's a_min). A no-op without them."""
        floor = self._a_floor()
        if self._theta_box is None and self._a_box is None and floor is None:
            return xc
        xc = np.array(xc, dtype=float)
        k = self._n_theta
        if self._theta_box is not None:
            xc[:k] = robust.clip_box(xc[:k], *self._theta_box)
        if self._a_box is not None:
            xc[k:] = robust.clip_box(xc[k:], *self._a_box)
        elif floor is not None:
            xc[k:] = robust.clip_box(xc[k:], floor, np.inf)
        return xc


#: Scenario keys of the adaptive laws: every AdaptiveGains field (matrices may be given as numbers or lists).
GAIN_KEYS: dict[str, str] = {f.name: "matrix" if f.name in ("Lam", "Gamma_a", "Gamma_theta", "theta_hat0", "a_hat0")
                             else "number" for f in fields(AdaptiveGains)}
#: ... and the robust adaptation options, which go to the class (bounds as [lower, upper], each a number or a list).
ROBUST_KEYS: dict[str, str] = {"deadzone": "bool", "theta_bounds": "matrix", "a_bounds": "matrix",
                               "sigma": "number"}
ADAPTIVE_KEYS: dict[str, str] = {**GAIN_KEYS, **ROBUST_KEYS}


def build_adaptive(cls, params: dict, robot):
    """The scenario builder of the adaptive laws: Section IV's gains with the file's overrides (see paper_gains);
    keys that are not gains (the robust options, ``a_min``) go to the class itself."""
    from .paper import paper_gains  # paper.py imports the laws

    gain_params = {k: float_array(k, v) for k, v in params.items() if k in GAIN_KEYS}  # named, even if ragged
    own = {k: v for k, v in params.items() if k not in GAIN_KEYS}
    return cls(robot.geometry, paper_gains(n_wheels=robot.geometry.n_wheels, **gain_params), **own)


def build_proposed(cls, params: dict, robot):
    """The scenario builder of the singularity-free law: ``preset = "paper"`` (the default, paper_controller())
    or ``"robust"`` (robust_controller(), whose options and gains the file's other keys override)."""
    params = dict(params)
    preset = params.pop("preset", "paper")
    if preset == "paper":
        return build_adaptive(cls, params, robot)
    if preset != "robust":
        raise ValueError(f"preset = {preset!r}: accepted: paper, robust")
    from .paper import robust_controller

    gain_params = {k: np.asarray(v, dtype=float) for k, v in params.items() if k in GAIN_KEYS}
    own = {k: v for k, v in params.items() if k not in GAIN_KEYS}
    return robust_controller(robot.geometry, **gain_params, **own)


@functools.cache
def adaptive_layout() -> Layout:
    """The flat parameters of the three adaptive laws' compiled forms: their AdaptiveGains fields (the initial
    estimates are the leakage's targets), then the fields of the law itself (the robust options and the CE law's
    a_min; a law with every option on gives their sizes: bounds are lower then upper, -inf/+inf when absent; a_min
    is -inf for the laws without one), then the geometry."""
    from ..model import paper_robot
    from .certainty_equivalence import CertaintyEquivalenceAdaptive
    from .paper import paper_gains

    law = CertaintyEquivalenceAdaptive(paper_robot().geometry, paper_gains(), deadzone=True,
                                       theta_bounds=(-1.0, 1.0), a_bounds=(0.01, 1.0), sigma=1.0)
    return Layout(*dataclass_slots(paper_gains()), *dataclass_slots(law, skip=("geometry", "gains")), *GEOMETRY_SLOTS)


def adaptive_law_spec(name: str) -> LawSpec:
    """The declaration of one of the three adaptive laws, whose compiled forms (``name`` and ``name_lane`` in
    controllers/adaptive_kernels.py) share the layout, the encoder, the projection and the robust options."""
    return LawSpec(name, "omniadapt.controllers.adaptive_kernels", law=name, encode="encode", params=adaptive_layout,
                   project="project", lane=f"{name}_lane", lane_rates="rates_lane", lane_project="project_lane",
                   derived="derived", robust="robust", n_derived=4, lane_rows=8)


@functools.cache
def adaptive_layout_n(n_wheels: int) -> Layout:
    """The flat parameters of the N-wheel compiled forms of SingularityFreeN and CertaintyEquivalenceAdaptive
    (controllers/n_wheel_kernels.py): a head of fixed size (the scalar gains, the options' scalars, a_min, r), then
    the N-sized slots in this order, K = 4 + N: Gamma_a (N x N), Gamma_theta (K x K), theta_hat0 (K), a_hat0 (N),
    theta_bounds (2 K: lower then upper, -inf/+inf when absent), a_bounds (2 N, likewise) and H(0) (N x 3).

    Parameters
    ----------
    n_wheels : int
        The number of wheels N.

    Returns
    -------
    Layout
    """
    n, k = int(n_wheels), theta_size(n_wheels)
    return Layout(("Lam", 9), ("k_s", 1), ("delta", 1), ("lam0", 1), ("eps", 1), ("deadzone", 1), ("sigma", 1),
                  ("a_min", 1), ("r", 1), ("Gamma_a", n * n), ("Gamma_theta", k * k), ("theta_hat0", k),
                  ("a_hat0", n), ("theta_bounds", 2 * k), ("a_bounds", 2 * n), body_rows_slot(n))


def adaptive_law_spec_n(name: str, wheel_diagnostics: tuple[str, ...]) -> LawSpec:
    """The declaration of the N-wheel compiled form ``name`` (controllers/n_wheel_kernels.py) of SingularityFreeN or
    CertaintyEquivalenceAdaptive: the two share the layout, the encoder, the projection and the robust options."""
    return LawSpec(name, "omniadapt.controllers.n_wheel_kernels", law=name, encode="encode_adaptive_n",
                   params=adaptive_layout_n, project="project_adaptive_n", any_wheels=True,
                   wheel_diagnostics=wheel_diagnostics)
