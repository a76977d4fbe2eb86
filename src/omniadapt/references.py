"""Reference trajectories xi_d(t) with exact first and second derivatives.

Each reference is a frozen dataclass; ``ref(t)`` returns ``(xi_d, xi_d_dot, xi_d_ddot)``, each shape (3,), and
``ref.evaluate(t_array)`` the same as arrays of shape (n, 3). ``kind`` names it in scenario files.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ._checks import describe, finite_scalar, finite_tuple, positive_scalar
from .lawspec import ReferenceSpec
from .registry import REFERENCES, register_reference

if TYPE_CHECKING:
    from scipy.interpolate import CubicSpline

#: Section IV's initial state [xi(0), xi_dot(0)] (ERRATA 12).
PAPER_INITIAL_STATE = np.array([0.2, 0.3, 0.1, 0.0, 0.1, 0.2])
PAPER_INITIAL_STATE.setflags(write=False)


class _Reference:
    kind: str = ""

    @classmethod
    def example(cls):
        """An instance for tests that run every registered kind: the defaults."""
        return cls()

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(xi_d, xi_d_dot, xi_d_ddot) at the times ``t``, each of shape (len(t), 3)."""
        raise NotImplementedError

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p, v, a = self.evaluate(np.array([float(t)]))
        return p[0], v[0], a[0]


def _check_planar(ref, size: str) -> None:
    """Validate the fields a planar periodic reference shares: a positive size, omega, [x, y] centre, heading."""
    object.__setattr__(ref, size, positive_scalar(size, getattr(ref, size)))
    object.__setattr__(ref, "omega", finite_scalar("omega", ref.omega))
    c = finite_tuple("center", ref.center)
    if len(c) != 2:
        raise ValueError(f"center = {describe(ref.center)}: must be [x, y]")
    object.__setattr__(ref, "center", c)
    object.__setattr__(ref, "heading", finite_scalar("heading", ref.heading))


def _compiled(name: str) -> ReferenceSpec:
    """The compiled form ``name`` of reference_kernels.py, encoded by its ``name_params``."""
    return ReferenceSpec(name, "omniadapt.reference_kernels", evaluate=name, encode=f"{name}_params")


CIRCLE, FIGURE_EIGHT, QUINTIC, SPLINE = (_compiled(n) for n in ("circle", "figure_eight", "quintic", "spline"))


@register_reference("circle", kernel=CIRCLE)
@dataclass(frozen=True)
class Circle(_Reference):
    """centre + radius [cos(omega t + phase), sin(omega t + phase)], heading held at ``heading`` [rad].

    Parameters
    ----------
    radius : float
        Radius [m], > 0.
    omega : float
        Angular rate along the circle [rad/s].
    center : (x, y)
        Centre [m].
    phase : float
        Angle on the circle at t = 0 [rad].
    heading : float
        Heading theta_d [rad], held.
    """

    radius: float = 0.5
    omega: float = 0.2
    center: tuple[float, float] = (0.0, 0.0)
    phase: float = 0.0
    heading: float = 0.0
    kind = "circle"

    def __post_init__(self) -> None:
        _check_planar(self, "radius")
        object.__setattr__(self, "phase", finite_scalar("phase", self.phase))

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)
        R, w = self.radius, self.omega
        c, s = np.cos(w * t + self.phase), np.sin(w * t + self.phase)
        z = np.zeros_like(t)
        p = np.column_stack([self.center[0] + R * c, self.center[1] + R * s, z + self.heading])
        v = np.column_stack([-R * w * s, R * w * c, z])
        a = np.column_stack([-R * w * w * c, -R * w * w * s, z])
        return p, v, a


@register_reference("rotating_circle", kernel=CIRCLE)
@dataclass(frozen=True)
class RotatingCircle(Circle):
    """A circle whose heading turns at ``heading_rate`` [rad/s] from ``heading``: exercises the rotation DOF.

    Parameters
    ----------
    radius : float
        Radius [m], > 0.
    omega : float
        Angular rate along the circle [rad/s].
    center : (x, y)
        Centre [m].
    phase : float
        Angle on the circle at t = 0 [rad].
    heading : float
        Heading theta_d [rad] at t = 0.
    heading_rate : float
        Rate at which the heading turns [rad/s].
    """

    heading_rate: float = 0.2
    kind = "rotating_circle"

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "heading_rate", finite_scalar("heading_rate", self.heading_rate))

    def evaluate(self, t):
        p, v, a = Circle.evaluate(self, t)
        p[:, 2] = self.heading + self.heading_rate * np.asarray(t, dtype=float)
        v[:, 2] = self.heading_rate
        return p, v, a


@register_reference("figure_eight", kernel=FIGURE_EIGHT)
@dataclass(frozen=True)
class FigureEight(_Reference):
    """Lemniscate of Gerono: x = A sin(omega t), y = (A/2) sin(2 omega t), heading held at ``heading``.

    Parameters
    ----------
    amplitude : float
        Half-width A [m], > 0.
    omega : float
        Angular rate omega [rad/s].
    center : (x, y)
        Centre [m], added to x and y.
    heading : float
        Heading theta_d, held [rad].
    """

    amplitude: float = 0.5
    omega: float = 0.2
    center: tuple[float, float] = (0.0, 0.0)
    heading: float = 0.0
    kind = "figure_eight"

    def __post_init__(self) -> None:
        _check_planar(self, "amplitude")

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)
        A, w = self.amplitude, self.omega
        s1, c1, s2, c2 = np.sin(w * t), np.cos(w * t), np.sin(2 * w * t), np.cos(2 * w * t)
        z = np.zeros_like(t)
        p = np.column_stack([self.center[0] + A * s1, self.center[1] + 0.5 * A * s2, z + self.heading])
        v = np.column_stack([A * w * c1, A * w * c2, z])
        a = np.column_stack([-A * w * w * s1, -2 * A * w * w * s2, z])
        return p, v, a


@register_reference("quintic", kernel=QUINTIC)
@dataclass(frozen=True)
class QuinticMove(_Reference):
    """Rest-to-rest move from ``start`` to ``goal`` (each [x, y, theta]) over ``duration`` from ``t0``:
    xi_d = start + (goal - start) s(tau), s = 10 tau^3 - 15 tau^4 + 6 tau^5, zero velocity and acceleration at both
    ends; held before t0 and after t0 + duration.

    Parameters
    ----------
    start : (x, y, theta)
        Pose before ``t0`` [m, m, rad].
    goal : (x, y, theta)
        Pose after ``t0 + duration`` [m, m, rad].
    duration : float
        Length of the move [s], > 0.
    t0 : float
        Start time of the move [s].
    """

    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    goal: tuple[float, float, float] = (1.0, 0.5, math.pi / 2)
    duration: float = 10.0
    t0: float = 0.0
    kind = "quintic"

    def __post_init__(self) -> None:
        for name in ("start", "goal"):
            v = finite_tuple(name, getattr(self, name))
            if len(v) != 3:
                raise ValueError(f"{name} = {describe(getattr(self, name))}: must be [x, y, theta]")
            object.__setattr__(self, name, v)
        object.__setattr__(self, "duration", positive_scalar("duration", self.duration))
        object.__setattr__(self, "t0", finite_scalar("t0", self.t0))

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)
        T = self.duration
        tau = np.clip((t - self.t0) / T, 0.0, 1.0)[:, None]
        inside = ((t > self.t0) & (t < self.t0 + T))[:, None]
        s = tau**3 * (10 - 15 * tau + 6 * tau**2)
        ds = 30 * tau**2 * (1 - tau) ** 2 / T * inside
        dds = 60 * tau * (1 - tau) * (1 - 2 * tau) / T**2 * inside
        delta = np.subtract(self.goal, self.start)[None, :]
        return np.asarray(self.start)[None, :] + delta * s, delta * ds, delta * dds


@register_reference("spline", kernel=SPLINE)
@dataclass(frozen=True)
class WaypointSpline(_Reference):
    """C2 cubic spline through ``waypoints`` (K x [x, y, theta]) at strictly increasing ``times``, at rest at
    both ends (clamped); held at the last waypoint afterwards and at the first before.

    Parameters
    ----------
    times : tuple of float
        Strictly increasing times of the waypoints [s], at least 2.
    waypoints : tuple of (x, y, theta)
        One pose per time [m, m, rad].
    """

    times: tuple[float, ...] = (0.0, 10.0, 20.0, 30.0)
    waypoints: tuple[tuple[float, float, float], ...] = ((0.0, 0.0, 0.0), (1.0, 0.0, 0.5), (1.0, 1.0, 1.0),
                                                        (0.0, 1.0, 0.0))
    _spline: CubicSpline = field(init=False, repr=False, compare=False)
    kind = "spline"

    def __post_init__(self) -> None:
        times = finite_tuple("times", self.times)
        if isinstance(self.waypoints, (str, bytes)) or not hasattr(self.waypoints, "__len__"):
            raise ValueError(f"waypoints = {describe(self.waypoints)}: must be a list of [x, y, theta]")
        pts = tuple(finite_tuple(f"waypoints[{i}]", w) for i, w in enumerate(self.waypoints))
        if len(times) < 2 or len(times) != len(pts):
            raise ValueError(f"times has {len(times)} entries and waypoints {len(pts)}: give >= 2 of each, paired")
        if any(len(p) != 3 for p in pts):
            raise ValueError("waypoints: each must be [x, y, theta]")
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise ValueError(f"times = {list(times)}: must be strictly increasing")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "waypoints", pts)
        # Imported here: scipy.interpolate is 80 % of the command line's start-up, and it loads SciPy's pybind11
        # modules, whose import a Ctrl-C can turn into a crash at exit.
        from scipy.interpolate import CubicSpline

        object.__setattr__(self, "_spline", CubicSpline(times, np.array(pts), bc_type="clamped"))

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)
        tc = np.clip(t, self.times[0], self.times[-1])
        inside = ((t >= self.times[0]) & (t <= self.times[-1]))[:, None]
        sp = self._spline
        return sp(tc), sp(tc, 1) * inside, sp(tc, 2) * inside


def paper_reference() -> Circle:
    """Section IV's circle q_d = 0.5 [cos 0.2t, sin 0.2t, 0] (ERRATA 12)."""
    return Circle(radius=0.5, omega=0.2)


#: Scenario name -> class, read from the registry (omniadapt.registry.REFERENCES).
REFERENCE_KINDS: dict[str, type[_Reference]] = {name: e.cls for name, e in REFERENCES.items()}
