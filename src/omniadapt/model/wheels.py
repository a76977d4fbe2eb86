"""One wheel of an omnidirectional platform, and the row of H its rolling constraint gives (docs/wheels.md).

A wheel i touches the floor at c_i = (x_i, y_i) in the body frame (origin the geometric centre P). Spun at
omega_i about its axle a_i, it drives its contact along d_i = (cos beta_i, sin beta_i) (beta_i the drive angle;
a_i = d_i turned by +90 deg, so that a positive omega_i drives along +d_i by the right-hand rule). Its rollers'
axes lie at the roller angle gamma_i to the axle, e_i = cos(gamma_i) a_i + sin(gamma_i) d_i: a roller turns freely
about e_i, so it lets the contact slide along the floor direction normal to e_i and transmits only the velocity
along e_i. With v_i the body-frame velocity of the floor point under the wheel, the rolling constraint is

    v_i . e_i = r_i omega_i sin(gamma_i),   so   r_i omega_i = v_i . d_i + cot(gamma_i) v_i . a_i,

and with v_i = R(theta)^T [x_dot, y_dot] + theta_dot (-y_i, x_i), row i of r_i omega = H xi_dot is

    [R(theta) k_i, c_i x k_i],   k_i = d_i + cot(gamma_i) a_i,   c_i x k_i = x_i k_iy - y_i k_ix.

An omni wheel (gamma = 90 deg) has k_i = d_i; a mecanum wheel (45 deg, or 135 deg for the other hand)
k_i = d_i +- a_i. Per-wheel radii are folded into the rows: with a reference radius r, row i is scaled by r / r_i,
so that omega = H xi_dot / r of (8) and every formula built on it, (16)-(20) and (24), hold as printed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._checks import finite_scalar, positive_scalar

#: Relative size below which a singular value of the layout's (scaled) rows counts as zero.
RANK_TOL = 1e-9


@dataclass(frozen=True)
class Wheel:
    """One wheel: where it touches the floor, which way it drives, its radius and its rollers.

    Parameters
    ----------
    x, y : float
        Contact position in the body frame, from the geometric centre P [m].
    drive_angle : float
        Angle beta of the direction the contact is driven in by a positive wheel speed, from the body x-axis
        [rad]; the axle points along beta + pi/2.
    radius : float
        Wheel radius r_i [m], > 0.
    roller_angle : float
        Angle gamma between the rollers' axes and the axle [rad], ``0 < |gamma| < pi``: pi/2 for an omni wheel,
        pi/4 or 3 pi/4 (equivalently -pi/4) for the two hands of a mecanum wheel.
    """

    x: float
    y: float
    drive_angle: float
    radius: float
    roller_angle: float = math.pi / 2.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", finite_scalar("x", self.x))
        object.__setattr__(self, "y", finite_scalar("y", self.y))
        object.__setattr__(self, "drive_angle", finite_scalar("drive_angle", self.drive_angle))
        object.__setattr__(self, "radius", positive_scalar("radius", self.radius))
        gamma = finite_scalar("roller_angle", self.roller_angle)
        if not 0.0 < abs(gamma) < math.pi:
            raise ValueError(f"roller_angle = {self.roller_angle!r}: must be strictly between 0 and pi in size "
                             "(pi/2 omni, pi/4 or 3 pi/4 mecanum); rollers parallel to the axle (0) let the wheel "
                             "slide along its drive direction, so it cannot push the platform")
        object.__setattr__(self, "roller_angle", gamma)

    @property
    def distance(self) -> float:
        """Distance of the contact from P [m]."""
        return math.hypot(self.x, self.y)

    def transmitted(self) -> tuple[float, float]:
        """k_i = d_i + cot(gamma_i) a_i in the body frame: r_i omega_i = v_i . k_i (module docstring)."""
        beta = self.drive_angle
        cot = 0.0 if self.roller_angle == math.pi / 2.0 else 1.0 / math.tan(self.roller_angle)
        return math.cos(beta) - cot * math.sin(beta), math.sin(beta) + cot * math.cos(beta)


def as_wheels(wheels: Sequence[object]) -> tuple[Wheel, ...]:
    """``wheels`` as a tuple of :class:`Wheel`, each given as a Wheel or a mapping of its fields; ValueError
    naming the wheel otherwise."""
    if isinstance(wheels, (str, bytes, dict)) or not hasattr(wheels, "__len__"):
        raise ValueError(f"wheels = {wheels!r}: must be a sequence of omniadapt.model.Wheel")
    out = []
    for i, w in enumerate(wheels):
        if isinstance(w, Wheel):
            out.append(w)
        elif isinstance(w, dict):
            try:
                out.append(Wheel(**w))
            except TypeError:
                raise ValueError(f"wheel {i + 1} = {w!r}: give x, y, drive_angle, radius and optionally "
                                 "roller_angle") from None
            except ValueError as exc:
                raise ValueError(f"wheel {i + 1}: {exc}") from None
        else:
            raise ValueError(f"wheel {i + 1} = {w!r}: must be an omniadapt.model.Wheel")
    return tuple(out)


def body_rows(wheels: Sequence[Wheel], r: float) -> np.ndarray:
    """H at theta = 0, shape (N, 3): row i is (r / r_i) [k_ix, k_iy, x_i k_iy - y_i k_ix] (module docstring).

    Parameters
    ----------
    wheels : sequence of Wheel
        The wheels.
    r : float
        Reference radius [m] that (8) divides by.

    Returns
    -------
    (N, 3) ndarray
    """
    rows = np.empty((len(wheels), 3))
    for i, w in enumerate(wheels):
        kx, ky = w.transmitted()
        rows[i] = (r / w.radius) * np.array([kx, ky, w.x * ky - w.y * kx])
    return rows


def layout_rank_error(wheels: Sequence[Wheel]) -> str:
    """Why the layout cannot move the platform in every direction ("" if it can): rank(H) < 3.

    The rank is taken with the positions divided by the largest distance and each row normalised, so that it
    does not depend on the units or on the wheels' radii.

    Parameters
    ----------
    wheels : sequence of Wheel
        The wheels.

    Returns
    -------
    str
    """
    if len(wheels) < 3:
        return f"{len(wheels)} wheels: needs at least 3 (the platform has 3 degrees of freedom)"
    scale = max(w.distance for w in wheels) or 1.0
    rows = body_rows(wheels, 1.0) * np.array([w.radius for w in wheels])[:, None]
    rows[:, 2] /= scale
    rows /= np.linalg.norm(rows, axis=1, keepdims=True)
    rank = int(np.linalg.matrix_rank(rows, tol=RANK_TOL))
    if rank == 3:
        return ""
    central = [i + 1 for i, w in enumerate(wheels) if w.distance <= RANK_TOL * scale]
    why = (f"wheel {', '.join(map(str, central))} at the centre (x = y = 0) cannot turn the platform; move it "
           "off the centre" if central else "give the wheels drive directions (and roller angles) that span "
                                           "x, y and turning")
    return f"the wheel layout has rank {rank}, must have rank 3: {why}"
