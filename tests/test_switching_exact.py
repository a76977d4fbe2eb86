"""rho of (26) and rho(z)/z take their exact values, in both backends.

P3-P5 (test_switching.py) hold for any exponent p in 1 - exp(-|x/delta|^p); only exact values pin p = 2:
rho(delta) = 1 - e^-1 holds for every p, rho(2 delta) = 1 - e^-4 and rho(delta/2) = 1 - e^-1/4 only for p = 2.
The series branch of rho(z)/z (|z/delta| < 1e-3, ERRATA 7) is checked against mpmath at 50 digits.

The compiled kernels inline rho into the proposed law, so their rho and rho/z are read back from a controller
step: at a state with (H S)_i != 0 the estimates a_hat_i = z_i / (H S)_i put z where wanted; the kernel's
diagnostics give rho_bar = rho(z) and u_a = -r rho(z)/z S w (28), so rho(z)/z = -u_a / (r S w).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from omniadapt import paper_controller, paper_reference
from omniadapt.controllers import rho, rho_over_x
from omniadapt.fast import ControllerStep

mp = pytest.importorskip("mpmath")  # ships with SymPy (the test extra)

DELTA = 0.1  # Section IV (ERRATA 11)
# z/delta: exact points of the exponential, the series region just below its 1e-3 edge and deep inside it,
# both signs, and the direct branch just above the edge.
Q_SERIES = [9.999e-4, -9.99e-4, 7e-4, 3.1e-4, -1e-4, 2.5e-5, 1e-6, -1e-8]
Q_DIRECT = [1.0001e-3, 0.01, 0.5, -0.5, 1.0, 2.0, -3.0]


def _exact(q: float) -> tuple[float, float]:
    """rho(q delta) and rho(q delta)/(q delta) at 50 digits."""
    mp.mp.dps = 50
    z = mp.mpf(q) * mp.mpf(DELTA)
    r = -mp.expm1(-(z / DELTA) ** 2)
    return float(r), float(r / z)


def test_rho_exact_values():
    e = math.e
    assert rho(DELTA, DELTA) == pytest.approx(1 - 1 / e, rel=1e-15)
    assert rho(-DELTA, DELTA) == pytest.approx(1 - 1 / e, rel=1e-15)
    assert rho(2 * DELTA, DELTA) == pytest.approx(1 - e**-4, rel=1e-15)  # p = 2: 1 - e^-4, not 1 - e^-2^p
    assert rho(DELTA / 2, DELTA) == pytest.approx(1 - e**-0.25, rel=1e-15)
    assert rho(0.0, DELTA) == 0.0
    assert rho_over_x(DELTA, DELTA) == pytest.approx((1 - 1 / e) / DELTA, rel=1e-15)
    assert rho_over_x(-2 * DELTA, DELTA) == pytest.approx(-(1 - e**-4) / (2 * DELTA), rel=1e-15)
    # delta scales the argument: rho(x; delta) = rho(x / delta; 1)
    assert rho(0.3, 0.2) == pytest.approx(1 - math.exp(-2.25), rel=1e-15)


@pytest.mark.parametrize("q", Q_SERIES + Q_DIRECT)
def test_numpy_rho_and_ratio_against_mpmath(q):
    rho_e, ratio_e = _exact(q)
    z = q * DELTA
    assert float(rho(z, DELTA)) == pytest.approx(rho_e, rel=1e-14)
    # The series is exact to (z/delta)^6/24 < 1e-19 relative; float round-off leaves a few ulps.
    assert float(rho_over_x(z, DELTA)) == pytest.approx(ratio_e, rel=4e-16 if abs(q) < 1e-3 else 1e-14)


def _kernel_rho(q_values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """rho(z) and rho(z)/z of the compiled proposed law at z = q * delta, three at a time."""
    ctrl = paper_controller()
    step = ControllerStep(ctrl)
    ref = paper_reference()(0.7)
    ref9 = np.concatenate(ref)
    x = np.array([0.6, 0.1, -0.3, 0.4, -0.1, 0.25])  # S, H S and w all >= 0.05 in magnitude
    xc = ctrl.initial_state()
    step(0.7, x, xc, ref9)
    HS = step.diag[3:6].copy()
    assert np.all(np.abs(HS) > 0.05)
    rhos, ratios = [], []
    for chunk in np.array_split(np.asarray(q_values, float), int(np.ceil(len(q_values) / 3))):
        q = np.resize(chunk, 3)
        xc[7:] = q * DELTA / HS  # z_i = (H S)_i a_hat_i = q_i delta
        step(0.7, x, xc, ref9)
        S, w, rho_bar, u_a = step.diag[0:3], step.diag[6:9], step.diag[9:12], step.diag[12:15]
        ratio = -u_a / (ctrl.geometry.r * S * w)  # (28): u_a = -r rho(z)/z S w
        rhos.extend(rho_bar[: len(chunk)])
        ratios.extend(ratio[: len(chunk)])
    return np.array(rhos), np.array(ratios)


def test_kernel_rho_and_ratio_against_mpmath():
    q = np.array(Q_SERIES + Q_DIRECT)
    rhos, ratios = _kernel_rho(q)
    for qi, r_got, ratio_got in zip(q, rhos, ratios, strict=True):
        rho_e, ratio_e = _exact(qi)
        assert r_got == pytest.approx(rho_e, rel=1e-14), qi
        # Reading rho/z back through u_a / (r S w) costs a few ulps more than the kernel's own value.
        assert ratio_got == pytest.approx(ratio_e, rel=1e-14), qi
