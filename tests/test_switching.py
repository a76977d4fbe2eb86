"""rho of (26): properties P3-P6 and the stable ratio rho(x)/x."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from omniadapt.controllers import rho, rho_over_x

deltas = st.floats(1e-3, 10.0)
xs = st.floats(-1e6, 1e6, allow_nan=False)


@given(x=xs, delta=deltas)
def test_P3_bounded_between_0_and_1(x, delta):
    assert 0.0 <= rho(x, delta) <= 1.0


def test_P4_ratio_vanishes_at_zero_and_P5_tends_to_one():
    delta = 0.1
    assert rho_over_x(0.0, delta) == 0.0
    assert rho_over_x(-0.0, delta) == 0.0
    np.testing.assert_allclose(rho_over_x(np.array([1e-8, -1e-8]), delta), [1e-6, -1e-6], rtol=1e-12)
    assert rho(10.0, delta) == 1.0 and rho(1.0, delta) == pytest.approx(1.0, abs=1e-40)


def test_P6_ratio_bounded_with_known_maximum():
    """max rho(x)/x = g*/delta with g* = max_s (1 - exp(-s^2))/s ~ 0.63817 at s ~ 1.1209."""
    delta = 0.1
    x = np.linspace(-2, 2, 400001)
    values = rho_over_x(x, delta)
    assert np.all(np.isfinite(values))
    assert np.max(values) == pytest.approx(0.638172 / delta, rel=1e-5)  # grid spacing 1e-5 near a smooth max
    assert x[np.argmax(values)] == pytest.approx(0.112091, abs=2e-5)


@pytest.mark.parametrize("x", [1e-300, -1e-300, 5e-324, 1e-160, 1e-4, 0.05, 0.3, 1e3, 1e150, 1e300, -1e300])
def test_ratio_correct_at_tiny_and_huge_x(x):
    """Against the exact value in high precision: (1 - exp(-(x/delta)^2))/x."""
    mp = pytest.importorskip("mpmath")
    delta = 0.1
    mp.mp.dps = 50
    exact = float(-mp.expm1(-(mp.mpf(x) / delta) ** 2) / mp.mpf(x))
    got = float(rho_over_x(x, delta))
    assert np.isfinite(got)
    assert got == pytest.approx(exact, rel=1e-14, abs=1e-320)  # a few ulps; subnormals need the abs floor


def test_ratio_at_infinity_is_zero():
    assert rho_over_x(np.inf, 0.1) == 0.0 and rho_over_x(-np.inf, 0.1) == 0.0


def test_ratio_continuous_across_series_switch():
    delta = 0.1
    edge = 1e-3 * delta
    below, above = rho_over_x(edge * (1 - 1e-12), delta), rho_over_x(edge * (1 + 1e-12), delta)
    # Both branches are accurate to ~1e-13 relative (expm1 loses nothing); the jump is round-off.
    assert above == pytest.approx(below, rel=1e-11)
