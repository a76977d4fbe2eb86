"""The robot model of Section II: kinematics (8)-(10), dynamics (12), (16)-(17), motors (18)-(20), and the
linear parametrisation (23)-(25) that the adaptive controllers rely on."""

from .dynamics import (
    coriolis_matrix,
    forward_dynamics,
    friction_power,
    inductive_dynamics,
    kinetic_energy,
    mass_matrix,
    motor_current_rate,
    motor_power,
    motor_torques,
    wheel_coriolis_matrix,
    wheel_gram_rate,
)
from .kinematics import (
    balanced_wheels,
    body_velocity,
    geometry_of,
    wheel_gram,
    wheel_matrix,
    wheel_matrix_inverse,
    wheel_matrix_rate,
    wheel_speeds,
)
from .presets import OMNI4_WHEEL_ANGLES, mecanum4_robot, mecanum4_wheels, omni4_robot
from .regressor import lambda0, parameter_vector, regressor, wheel_inertia_column
from .robot import PAPER_WHEEL_ANGLES, Geometry, Physics, Robot, paper_geometry, paper_robot
from .wheels import Wheel

__all__ = [
    "OMNI4_WHEEL_ANGLES",
    "PAPER_WHEEL_ANGLES",
    "Geometry",
    "Physics",
    "Robot",
    "Wheel",
    "balanced_wheels",
    "body_velocity",
    "coriolis_matrix",
    "forward_dynamics",
    "friction_power",
    "geometry_of",
    "inductive_dynamics",
    "kinetic_energy",
    "lambda0",
    "mass_matrix",
    "mecanum4_robot",
    "mecanum4_wheels",
    "motor_current_rate",
    "motor_power",
    "motor_torques",
    "omni4_robot",
    "paper_geometry",
    "paper_robot",
    "parameter_vector",
    "regressor",
    "wheel_coriolis_matrix",
    "wheel_gram",
    "wheel_gram_rate",
    "wheel_inertia_column",
    "wheel_matrix",
    "wheel_matrix_inverse",
    "wheel_matrix_rate",
    "wheel_speeds",
]
