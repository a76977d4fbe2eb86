"""References: exact derivatives against finite differences, validation, the paper's circle."""

from __future__ import annotations

import numpy as np
import pytest

from omniadapt import (
    PAPER_INITIAL_STATE,
    Circle,
    FigureEight,
    QuinticMove,
    RotatingCircle,
    WaypointSpline,
    paper_reference,
)

ALL = [paper_reference(), Circle(radius=0.3, omega=-0.5, center=(1.0, -2.0), phase=0.4, heading=0.2),
       RotatingCircle(heading_rate=0.3), FigureEight(amplitude=0.8, omega=0.3), QuinticMove(t0=1.0, duration=4.0),
       WaypointSpline()]


@pytest.mark.parametrize("ref", ALL, ids=lambda r: type(r).__name__)
def test_derivatives_match_finite_differences(ref):
    t = np.linspace(0.05, 39.95, 800)
    t = t[np.min(np.abs(t[:, None] - np.array([1.0, 5.0, 0.0, 10.0, 20.0, 30.0])[None, :]), axis=1) > 1e-3]
    h = 1e-5
    p, v, a = ref.evaluate(t)
    pp, vp, _ = ref.evaluate(t + h)
    pm, vm, _ = ref.evaluate(t - h)
    # Central differences: O(h^2 |xi'''|) ~ 1e-10 truncation, O(1e-16 / h) ~ 1e-11 round-off.
    np.testing.assert_allclose((pp - pm) / (2 * h), v, atol=1e-8)
    np.testing.assert_allclose((vp - vm) / (2 * h), a, atol=1e-7)
    single = ref(float(t[3]))
    for k in range(3):
        np.testing.assert_array_equal(single[k], (p, v, a)[k][3])


def test_paper_reference_and_initial_state():
    p, v, a = paper_reference()(0.0)
    np.testing.assert_allclose(p, [0.5, 0.0, 0.0])
    np.testing.assert_allclose(v, [0.0, 0.1, 0.0])
    np.testing.assert_allclose(a, [-0.02, 0.0, 0.0])
    np.testing.assert_array_equal(PAPER_INITIAL_STATE, [0.2, 0.3, 0.1, 0.0, 0.1, 0.2])  # ERRATA 12


def test_quintic_is_rest_to_rest():
    q = QuinticMove(start=(0, 0, 0), goal=(1, 2, 3), duration=5.0)
    p, v, a = q.evaluate(np.array([0.0, 5.0, 7.0]))
    np.testing.assert_allclose(p[1], [1, 2, 3])
    np.testing.assert_allclose(v, 0.0, atol=1e-15)
    np.testing.assert_allclose(a, 0.0, atol=1e-12)


def test_spline_passes_through_waypoints_and_rests():
    s = WaypointSpline(times=(0, 2, 5), waypoints=((0, 0, 0), (1, 1, 1), (2, 0, -1)))
    p, v, _ = s.evaluate(np.array([0.0, 2.0, 5.0, 9.0]))
    np.testing.assert_allclose(p[:3], [(0, 0, 0), (1, 1, 1), (2, 0, -1)], atol=1e-14)
    np.testing.assert_allclose(v[[0, 2, 3]], 0.0, atol=1e-14)


@pytest.mark.parametrize(("cls", "kwargs", "message"), [
    (Circle, dict(radius=-1.0), "radius = -1.0: must be > 0"),
    (Circle, dict(center=(0.0,)), "center"),
    (FigureEight, dict(omega="fast"), "omega = 'fast'"),
    (QuinticMove, dict(goal=(1, 2)), "goal"),
    (QuinticMove, dict(duration=0.0), "duration"),
    (WaypointSpline, dict(times=(0, 2, 1), waypoints=((0, 0, 0),) * 3), "strictly increasing"),
    (WaypointSpline, dict(times=(0, 1), waypoints=((0, 0, 0),)), "paired"),
])
def test_validation(cls, kwargs, message):
    with pytest.raises(ValueError, match=message):
        cls(**kwargs)
