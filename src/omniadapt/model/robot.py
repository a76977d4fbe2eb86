"""The robot description: what a controller may know (geometry) kept apart from what it may not (physics).

Section II of Huang & Hung. The geometry -- wheel radius r, centre-to-wheel distance l and wheel axis angles
alpha_i -- is what a designer measures and a controller is built from. The physics -- mass m, yaw inertia J,
centre-of-mass offset (d, phi), DC-motor constants a_i, b_i of (18) and the wheels' spin inertia I_w -- is
uncertain: only the true plant and the explicitly named oracle baseline may read it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .._checks import finite_floats, finite_scalar, finite_tuple, positive_scalar
from .wheels import Wheel, as_wheels, body_rows, layout_rank_error

#: Wheel axis angles of the paper's robot, wheels 1, 2, 3 (ERRATA 2).
PAPER_WHEEL_ANGLES: tuple[float, float, float] = (0.0, 2.0 * math.pi / 3.0, -2.0 * math.pi / 3.0)


@dataclass(frozen=True, repr=False)
class Geometry:
    """Known geometry of an omnidirectional platform with N >= 3 wheels.

    ``Geometry(r, l, alpha)`` is the paper's symmetric case: omni wheels of one radius at one distance, each
    driving along the tangent. ``Geometry.from_wheels`` builds any layout (positions, drive directions, radii, omni or
    mecanum rollers); its ``layout`` holds the wheels, and r, l, alpha then follow from them.

    Parameters
    ----------
    r : float
        Wheel radius [m], > 0. For a layout: the reference radius that (8) divides by, wheel 1's (the rows of H
        carry r / r_i, ``omniadapt.model.wheels``).
    l : float
        Distance from the geometric centre P to each wheel [m], > 0. For a layout: the largest distance.
    alpha : tuple of float
        Angle of each wheel's position vector from the body x-axis [rad]; row i of H is
        [sin(theta + alpha_i), -cos(theta + alpha_i), -l] (9), ERRATA 2. Default: the paper's (0, 2pi/3, -2pi/3).
        For a layout: atan2(y_i, x_i), and H follows from the wheels instead.
    layout : tuple of Wheel, optional
        The wheels of a general layout (set by ``Geometry.from_wheels``); None, the default, for the form (9).
    """

    r: float
    l: float
    alpha: tuple[float, ...] = PAPER_WHEEL_ANGLES
    layout: tuple[Wheel, ...] | None = None

    def __post_init__(self) -> None:
        if self.layout is not None:
            self._check_layout()
            return
        object.__setattr__(self, "r", positive_scalar("r", self.r))
        object.__setattr__(self, "l", positive_scalar("l", self.l))
        alpha = finite_tuple("alpha", self.alpha)
        if len(alpha) < 3:
            raise ValueError(f"alpha = {self.alpha!r}: needs at least 3 wheel angles (the platform has 3 DOF)")
        object.__setattr__(self, "alpha", alpha)
        # With unit l: l > 0 scales one column of H, which cannot change its rank (and a huge l must not
        # overflow the check and be blamed on alpha).
        rank = np.linalg.matrix_rank(_wheel_rows(alpha, 1.0), tol=1e-9)
        if rank < 3:
            raise ValueError(
                f"alpha = {alpha!r}: wheel geometry has rank {rank}, must have rank 3 "
                "(spread the wheel angles so the platform can move in every direction)"
            )

    def _check_layout(self) -> None:
        wheels = as_wheels(self.layout)
        why = layout_rank_error(wheels)
        if why:
            raise ValueError(why)
        r, l, alpha = _layout_summary(wheels)
        if (self.r, self.l, tuple(self.alpha)) != (r, l, alpha):
            raise ValueError(f"Geometry(r={self.r!r}, l={self.l!r}, alpha=...) with a wheel layout: r, l and alpha "
                             "follow from the wheels; build it with Geometry.from_wheels(wheels)")
        object.__setattr__(self, "layout", wheels)
        object.__setattr__(self, "alpha", alpha)
        object.__setattr__(self, "_rows", body_rows(wheels, r))

    @classmethod
    def from_wheels(cls, wheels: Sequence[Wheel]) -> Geometry:
        """The geometry of any wheel layout; row i of H follows from wheel i's rolling constraint.

        Parameters
        ----------
        wheels : sequence of Wheel
            At least three wheels (a Wheel, or a dict of its fields, each), whose rows of H have rank 3.

        Returns
        -------
        Geometry
            With ``layout`` the wheels, r wheel 1's radius, l the largest distance, alpha the position angles.

        Raises
        ------
        ValueError
            A layout of rank < 3 (naming a wheel at the centre when that is the cause), or a bad wheel.
        """
        wheels = as_wheels(wheels)
        why = layout_rank_error(wheels)
        if why:
            raise ValueError(why)
        r, l, alpha = _layout_summary(wheels)
        return cls(r=r, l=l, alpha=alpha, layout=wheels)

    @property
    def n_wheels(self) -> int:
        """Number of wheels N."""
        return len(self.alpha)

    @property
    def wheels(self) -> tuple[Wheel, ...]:
        """The wheels, for either constructor: the symmetric case's wheel i is at l (cos alpha_i, sin alpha_i),
        driving along alpha_i - pi/2 (the tangent of (9)), an omni wheel of radius r."""
        if self.layout is not None:
            return self.layout
        return tuple(Wheel(self.l * math.cos(a), self.l * math.sin(a), a - math.pi / 2.0, self.r) for a in self.alpha)

    def body_rows(self) -> np.ndarray:
        """H(0), shape (N, 3): the rows of H in the body frame (H(theta) rotates their first two columns)."""
        if self.layout is not None:
            return self._rows.copy()
        return _wheel_rows(self.alpha, self.l)

    def __repr__(self) -> str:
        if self.layout is not None:
            return f"Geometry.from_wheels({list(self.layout)!r})"
        return f"Geometry(r={self.r!r}, l={self.l!r}, alpha={self.alpha!r})"


def _layout_summary(wheels: tuple[Wheel, ...]) -> tuple[float, float, tuple[float, ...]]:
    """(r, l, alpha) of a layout: wheel 1's radius, the largest distance, the position angles."""
    return (wheels[0].radius, max(w.distance for w in wheels), tuple(math.atan2(w.y, w.x) for w in wheels))


def _floats(values: object) -> bool:
    """A tuple of finite floats: the form Physics stores."""
    return type(values) is tuple and finite_floats(values)


def _normal_physics(m, J, d, phi, a, b, I_w) -> bool:
    """Whether Physics(m, J, d, phi, a, b, I_w) is valid as given, with nothing to convert (the common case, which
    then skips the named checks; any other input takes them, and gets their messages)."""
    return (type(m) is float and type(J) is float and type(d) is float and type(phi) is float
            and type(I_w) is float
            and 0.0 < m < math.inf and 0.0 < J < math.inf and 0.0 <= d < math.inf and -math.inf < phi < math.inf
            and 0.0 <= I_w < math.inf
            and J + m * d * d < math.inf
            and _floats(a) and _floats(b) and len(a) == len(b) and 0.0 not in a and (not b or min(b) >= 0.0))


@dataclass(frozen=True)
class Physics:
    """Uncertain physical parameters: never visible to an adaptive controller.

    Parameters
    ----------
    m : float
        Platform mass [kg], > 0.
    J : float
        Yaw moment of inertia about the centre of mass [kg m^2], > 0.
    d : float
        Distance from the geometric centre P to the centre of mass P_c [m], >= 0 (2), with J + m d^2 (17) finite.
    phi : float
        Angle of P_c from the body x-axis [rad] (2).
    a : tuple of float
        Motor torque-per-volt constants a_i of (18) [N m / V], nonzero.
    b : tuple of float
        Motor back-EMF/viscous constants b_i of (18) [N m s / rad], >= 0.
    I_w : float
        Spin inertia of each wheel about its axle, the motor's rotor inertia reflected through the gearbox
        included (n^2 I_rotor for a gear ratio n) [kg m^2], >= 0, the same for every wheel. The paper neglects it
        (assumption (13)): 0, the default, is the paper's model. It adds T_w = 1/2 I_w sum_i omega_i^2 to (12),
        so M of (17) gains (I_w / r^2) H^T H (see :func:`omniadapt.model.mass_matrix`).
    inductance : tuple of float
        Armature inductance L_i of each motor [H], >= 0, or () (the default): no inductance, the torque law (18)
        holds at every instant. With L_i > 0 the motor's current is one more state, L_i di_i/dt = u_i - R_i i_i -
        (b_i / a_i) omega_i, and tau_i = a_i R_i i_i (see :func:`omniadapt.model.motor_current_rate`); L_i = 0
        is (18) exactly. Needs ``resistance``.
    resistance : tuple of float
        Armature resistance R_i of each motor [ohm], > 0, or () (the default). With (18)'s a_i and b_i it gives
        the motor's torque constant k_t = a_i R_i and back-EMF constant k_e = b_i / a_i (docs/actuation.md).
    """

    m: float
    J: float
    d: float
    phi: float
    a: tuple[float, ...]
    b: tuple[float, ...]
    I_w: float = 0.0
    inductance: tuple[float, ...] = ()
    resistance: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.inductance or self.resistance:
            _check_motor_circuit(self)
        if _normal_physics(self.m, self.J, self.d, self.phi, self.a, self.b, self.I_w):
            return  # already floats and tuples of floats, each within its rule: nothing to convert or refuse
        object.__setattr__(self, "m", positive_scalar("m", self.m))
        object.__setattr__(self, "J", positive_scalar("J", self.J))
        d = finite_scalar("d", self.d)
        if d < 0.0:
            raise ValueError(f"d = {self.d!r}: must be >= 0 (it is a distance; put the direction in phi)")
        if not self.J + self.m * d * d < math.inf:
            raise ValueError(f"d = {self.d!r}: J + m d^2 = inf, beyond a float (the yaw inertia about P of (17) must "
                             "be finite; d is in metres, m in kilograms)")
        object.__setattr__(self, "d", d)
        object.__setattr__(self, "phi", finite_scalar("phi", self.phi))
        a = finite_tuple("a", self.a)
        for i, ai in enumerate(a):
            if ai == 0.0:
                raise ValueError(f"a[{i}] = {ai!r}: must be nonzero (a motor with a = 0 cannot be driven)")
        b = finite_tuple("b", self.b)
        for i, bi in enumerate(b):
            if bi < 0.0:
                raise ValueError(f"b[{i}] = {bi!r}: must be >= 0 (a negative b would feed energy in)")
        if len(a) != len(b):
            raise ValueError(f"a has {len(a)} entries and b has {len(b)}: give one a_i and one b_i per wheel")
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "b", b)
        I_w = finite_scalar("I_w", self.I_w)
        if I_w < 0.0:
            raise ValueError(f"I_w = {self.I_w!r}: must be >= 0 (a wheel's spin inertia, rotor included; 0 "
                             "neglects it as the paper does)")
        object.__setattr__(self, "I_w", I_w)


    @property
    def has_inductance(self) -> bool:
        """Whether some motor has an inductance L_i > 0 (then its current is a state of the plant)."""
        return any(L > 0.0 for L in self.inductance)

    @property
    def electrical_time_constants(self) -> tuple[float, ...]:
        """L_i / R_i of each motor [s]; () without ``inductance``."""
        return tuple(L / R for L, R in zip(self.inductance, self.resistance, strict=True))


def _check_motor_circuit(p: Physics) -> None:
    """Physics.inductance and resistance: both given, one entry per motor, L_i >= 0 and R_i > 0."""
    L = finite_tuple("inductance", p.inductance)
    R = finite_tuple("resistance", p.resistance)
    if not L or not R:
        given, missing = ("inductance", "resistance") if L else ("resistance", "inductance")
        raise ValueError(f"{given} is given without {missing}: the motor's current needs both (L_i [H] and R_i "
                         "[ohm] per motor)")
    n = len(p.a) if hasattr(p.a, "__len__") else 0
    for name, values in (("inductance", L), ("resistance", R)):
        if len(values) != n:
            raise ValueError(f"{name} has {len(values)} entries and a has {n}: give one per motor")
    for i, (Li, Ri) in enumerate(zip(L, R, strict=True)):
        if Li < 0.0:
            raise ValueError(f"inductance[{i}] = {Li!r}: must be >= 0 [H] (0 is (18): no electrical lag)")
        if Ri <= 0.0:
            raise ValueError(f"resistance[{i}] = {Ri!r}: must be > 0 [ohm]")
    object.__setattr__(p, "inductance", L)
    object.__setattr__(p, "resistance", R)


@dataclass(frozen=True)
class Robot:
    """A true plant: known geometry plus uncertain physics.

    Build variants with ``dataclasses.replace``, e.g.
    ``replace(robot, physics=replace(robot.physics, d=0.3))``.

    Parameters
    ----------
    geometry : Geometry
        What a controller may know: r, l and the wheel angles alpha.
    physics : Physics
        What it may not: m, J, d, phi, a, b; one a_i and b_i per wheel of ``geometry``.
    """

    geometry: Geometry
    physics: Physics = field(repr=True)

    def __post_init__(self) -> None:
        if not isinstance(self.geometry, Geometry):
            raise ValueError(f"geometry = {self.geometry!r}: must be a omniadapt.model.Geometry")
        if not isinstance(self.physics, Physics):
            raise ValueError(f"physics = {self.physics!r}: must be a omniadapt.model.Physics")
        n = self.geometry.n_wheels
        if len(self.physics.a) != n:
            raise ValueError(
                f"physics.a has {len(self.physics.a)} entries but geometry.alpha has {n} wheels: "
                "give one motor constant per wheel"
            )

    @property
    def n_wheels(self) -> int:
        """Number of wheels N."""
        return self.geometry.n_wheels


def paper_robot() -> Robot:
    """The robot of Section IV: m = 8, J = 14, r = 0.08, l = 0.3, d = 0.15, phi = pi/4,
    a = (0.1, 0.2, 0.3), b = (0.2, 0.1, 0.15), wheels at (0, 2pi/3, -2pi/3)."""
    return Robot(
        geometry=Geometry(r=0.08, l=0.3, alpha=PAPER_WHEEL_ANGLES),
        physics=Physics(m=8.0, J=14.0, d=0.15, phi=math.pi / 4.0, a=(0.1, 0.2, 0.3), b=(0.2, 0.1, 0.15)),
    )


def paper_geometry() -> Geometry:
    """The known geometry of the Section IV robot (what its controller is built from)."""
    return paper_robot().geometry


def _wheel_rows(alpha: tuple[float, ...], l: float) -> np.ndarray:
    al = np.asarray(alpha)
    return np.column_stack([np.sin(al), -np.cos(al), np.full(al.shape, -l)])
