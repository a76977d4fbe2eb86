"""Four-wheel robots: four omni wheels in an X, and four mecanum wheels on a rectangle.

Where the numbers come from. Geometry: the mecanum base is of the class of the KUKA youBot base (wheel radius
0.0475 m, wheelbase 0.47 m and track 0.30 m, the values its ROS drivers use; a 0.57 m x 0.36 m body); the omni base
of the class of small four-omni research platforms with 100 mm omni wheels. Masses are those classes' order of
magnitude, J is a uniform plate's m (L^2 + W^2) / 12. Motors: a_i and b_i of (18) from the DC-motor law,
tau = n k_t (u - n k_e omega) / R, i.e. a = n k_t / R and b = n^2 k_t k_e / R, with k_t = k_e the motor's
constant, R its winding resistance and n the gear ratio of a gearmotor of the class named in each preset; the four
motors differ by a few percent, as samples of one part do. I_w is an assumed rotor-through-gearbox value
(n^2 I_rotor) plus the wheel's own spin inertia. None of this is one product's datasheet.
"""

from __future__ import annotations

import math

from .robot import Geometry, Physics, Robot
from .wheels import Wheel

#: Wheel angles of :func:`omni4_robot`: front-left, rear-left, rear-right, front-right (counter-clockwise).
OMNI4_WHEEL_ANGLES: tuple[float, float, float, float] = (math.pi / 4, 3 * math.pi / 4, -3 * math.pi / 4,
                                                         -math.pi / 4)


def _motors(n: float, k_t: float, R: float, spread: tuple[float, ...]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(a, b) of (18) for gearmotors n, k_t = k_e, R, motor i's constants scaled by spread[i]."""
    a, b = n * k_t / R, n * n * k_t * k_t / R
    return tuple(a * s for s in spread), tuple(b * s for s in spread)


def omni4_robot() -> Robot:
    """Four omni wheels in an X: r = 0.05 m, l = 0.2 m, wheels at 45, 135, -135, -45 deg, tangent drive (the
    symmetric case of (9), so every path that takes ``Geometry(r, l, alpha)`` takes it).

    m = 12 kg, J = 0.32 kg m^2 (a 0.4 m square plate), d = 0.03 m at phi = pi/6; 12 V brushed gearmotors with
    k_t = 0.02 N m/A, R = 2 ohm, n = 30 (a = 0.30 N m/V, b = 0.18 N m s/rad, +-5 % between motors);
    I_w = 5e-4 kg m^2. See the module docstring for where the numbers come from.

    Returns
    -------
    Robot
    """
    a, b = _motors(30.0, 0.02, 2.0, (1.0, 0.95, 1.05, 0.97))
    return Robot(geometry=Geometry(r=0.05, l=0.2, alpha=OMNI4_WHEEL_ANGLES),
                 physics=Physics(m=12.0, J=0.32, d=0.03, phi=math.pi / 6, a=a, b=b, I_w=5e-4))


def mecanum4_wheels(r: float = 0.0475, half_length: float = 0.235, half_width: float = 0.15) -> tuple[Wheel, ...]:
    """Four mecanum wheels on a rectangle, in ROS's order front-left, front-right, rear-left, rear-right, all
    driving forward (+x); rollers at 135 deg on front-left and rear-right and 45 deg on the other two, so that
    r omega = (vx -+ vy -+ (half_length + half_width) wz) as in ros2_controllers' mecanum_drive_controller.

    Parameters
    ----------
    r : float
        Wheel radius [m].
    half_length : float
        Half the wheelbase (front to rear axle) [m].
    half_width : float
        Half the track (left to right wheel) [m].

    Returns
    -------
    tuple of Wheel
    """
    lx, ly = half_length, half_width
    odd, even = 3 * math.pi / 4, math.pi / 4
    return (Wheel(lx, ly, 0.0, r, odd), Wheel(lx, -ly, 0.0, r, even),
            Wheel(-lx, ly, 0.0, r, even), Wheel(-lx, -ly, 0.0, r, odd))


def mecanum4_robot() -> Robot:
    """Four mecanum wheels (:func:`~omniadapt.model.mecanum4_wheels`: r = 0.0475 m, half-length 0.235 m,
    half-width 0.15 m).

    m = 20 kg, J = 0.76 kg m^2 (a 0.57 m x 0.36 m plate), d = 0.02 m at phi = 0.3; 24 V motors with
    k_t = 0.035 N m/A, R = 1 ohm, n = 26 (a = 0.91 N m/V, b = 0.83 N m s/rad, +-5 % between motors);
    I_w = 2e-3 kg m^2. See the module docstring for where the numbers come from.

    Returns
    -------
    Robot
    """
    a, b = _motors(26.0, 0.035, 1.0, (1.0, 1.04, 0.96, 1.02))
    return Robot(geometry=Geometry.from_wheels(mecanum4_wheels()),
                 physics=Physics(m=20.0, J=0.76, d=0.02, phi=0.3, a=a, b=b, I_w=2e-3))
