"""Kinematics (4)-(10): H, its inverse, the no-slip constraint and the speed maps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given

from omniadapt.model import (
    Geometry,
    body_velocity,
    paper_robot,
    wheel_matrix,
    wheel_matrix_inverse,
    wheel_speeds,
)
from strategies import angle, robots, vec3

# Entries are O(1) trig values times l <= 0.6: products of a few of them are exact to a few ulps.
ROUND_OFF = 1e-13


def paper_J1(l: float) -> np.ndarray:
    """J1 as printed in (7)."""
    s3 = math.sqrt(3.0) / 2.0
    return np.array([[0.0, 1.0, l], [-s3, -0.5, l], [s3, -0.5, l]])


def R(theta: float) -> np.ndarray:
    """R(theta) of (5)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


@given(theta=angle)
def test_H_equals_minus_J1_R(theta):
    """ERRATA 2: H = -J1 R(theta) with J1 of (7) and alpha = (0, 2pi/3, -2pi/3)."""
    robot = paper_robot()
    np.testing.assert_allclose(wheel_matrix(theta, robot), -paper_J1(0.3) @ R(theta), atol=ROUND_OFF)


@given(theta=angle)
def test_inverse_is_inverse_and_matches_corrected_10(theta):
    robot = paper_robot()
    H, Hinv = wheel_matrix(theta, robot), wheel_matrix_inverse(theta, robot)
    np.testing.assert_allclose(H @ Hinv, np.eye(3), atol=ROUND_OFF)
    np.testing.assert_allclose(Hinv @ H, np.eye(3), atol=ROUND_OFF)
    # (10) with the ERRATA 3 correction: row 2, entry 3 is -sqrt(3) l C_(theta - 2pi/3).
    l, s3 = 0.3, math.sqrt(3.0)
    S, C = math.sin, math.cos
    printed = (2 * s3 / (9 * l)) * np.array(
        [
            [s3 * l * S(theta), s3 * l * S(theta + 2 * math.pi / 3), s3 * l * S(theta - 2 * math.pi / 3)],
            [-s3 * l * C(theta), -s3 * l * C(theta + 2 * math.pi / 3), -s3 * l * C(theta - 2 * math.pi / 3)],
            [-s3 / 2, -s3 / 2, -s3 / 2],
        ]
    )
    np.testing.assert_allclose(Hinv, printed, atol=ROUND_OFF)


def test_printed_10_is_wrong():
    """The uncorrected (10) is not an inverse: the erratum is real, and the test above can fail."""
    theta, l, s3 = 0.7, 0.3, math.sqrt(3.0)
    H = wheel_matrix(theta, paper_robot())
    bad = wheel_matrix_inverse(theta, paper_robot()).copy()
    bad[1, 2] = -(2 * s3 / (9 * l)) * s3 * l * math.cos(theta + 2 * math.pi / 3)
    assert np.max(np.abs(H @ bad - np.eye(3))) > 0.1


@given(theta=angle, robot=robots())
def test_determinant(theta, robot):
    """ERRATA 2: det H = -(3 sqrt 3 / 2) l for every theta: never singular."""
    det = np.linalg.det(wheel_matrix(theta, robot))
    assert det == pytest.approx(-1.5 * math.sqrt(3.0) * robot.geometry.l, rel=1e-12)


@given(theta=angle, xi_dot=vec3)
def test_wheel_speeds_satisfy_no_slip(theta, xi_dot):
    """(6): J1 R(theta) xi_dot + r phi_dot = 0 with phi_dot = omega of (8)."""
    robot = paper_robot()
    omega = wheel_speeds(theta, xi_dot, robot)
    residual = paper_J1(0.3) @ R(theta) @ xi_dot + robot.geometry.r * omega
    np.testing.assert_allclose(residual, 0.0, atol=1e-12)  # |xi_dot| <= 3 * sqrt(3): a few ulps of O(10)
    np.testing.assert_allclose(body_velocity(theta, omega, robot), xi_dot, atol=1e-12)


@given(theta=angle, xi_dot=vec3)
def test_four_wheels_pseudo_inverse(theta, xi_dot):
    """N = 4 wheels: H is 4x3 and the pseudo-inverse recovers the body velocity from consistent speeds."""
    g = Geometry(r=0.05, l=0.25, alpha=(0.0, math.pi / 2, math.pi, 3 * math.pi / 2))
    H = wheel_matrix(theta, g)
    assert H.shape == (4, 3)
    np.testing.assert_allclose(wheel_matrix_inverse(theta, g) @ H, np.eye(3), atol=ROUND_OFF)
    np.testing.assert_allclose(body_velocity(theta, wheel_speeds(theta, xi_dot, g), g), xi_dot, atol=1e-12)


def test_three_wheels_at_other_angles_use_exact_inverse():
    g = Geometry(r=0.05, l=0.25, alpha=(0.1, 1.9, 4.0))
    np.testing.assert_allclose(wheel_matrix(0.4, g) @ wheel_matrix_inverse(0.4, g), np.eye(3), atol=ROUND_OFF)


def test_wrong_shapes_name_the_argument():
    robot = paper_robot()
    with pytest.raises(ValueError, match="xi_dot"):
        wheel_speeds(0.0, np.zeros(2), robot)
    with pytest.raises(ValueError, match="omega"):
        body_velocity(0.0, np.zeros(4), robot)
    with pytest.raises(ValueError, match="theta"):
        wheel_matrix(float("nan"), robot)
