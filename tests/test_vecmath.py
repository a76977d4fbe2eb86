"""The branch-free sin, cos, exp and expm1 of omniadapt.fast.vecmath against NumPy (glibc), in ulps.

The bounds are the accuracy vecmath states: sin/cos <= 1 ulp on |x| <= SINCOS_RANGE, exp <= 1 ulp, expm1 <= 1 ulp
for x <= 0 (the range the singularity-free law feeds it: -(z/delta)^2) and <= 2 ulp above. glibc's results are
themselves within ~0.5 ulp, so "1 ulp from glibc" allows our 0.5-0.9 ulp plus its rounding.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from omniadapt.fast import vecmath as vm


def ulps(ours, ref):
    """|ours - ref| in units of the spacing at ref (0 where both are zero)."""
    ours, ref = np.asarray(ours), np.asarray(ref)
    return np.where(ours == ref, 0.0, np.abs(ours - ref) / np.spacing(np.abs(ref)))


def sincos(x):
    s, c = np.empty_like(x), np.empty_like(x)
    vm.sincos_array(x, s, c)
    return s, c


def exps(x):
    e, m = np.empty_like(x), np.empty_like(x)
    vm.exp_array(x, e, m)
    return e, m


@pytest.mark.parametrize("half_width", [math.pi / 4, 20.0, 1e3, vm.SINCOS_RANGE])
def test_sin_cos_within_one_ulp(rng, half_width):
    x = rng.uniform(-half_width, half_width, 200_000)
    s, c = sincos(x)
    assert ulps(s, np.sin(x)).max() <= 1.0
    assert ulps(c, np.cos(x)).max() <= 1.0


def test_sin_cos_near_multiples_of_half_pi(rng):
    """Where x - n pi/2 cancels, the second and third rounds of the reduction must be taken (a two-part
    reduction loses up to ~30 bits there). x within a few ulps of n pi/2, n up to 2^20."""
    n = rng.integers(-(2**20) + 2, 2**20 - 2, 100_000)
    x = n * (math.pi / 2)
    x = x + rng.integers(-4, 5, x.size) * np.spacing(x)
    s, c = sincos(x)
    assert ulps(s, np.sin(x)).max() <= 1.0
    assert ulps(c, np.cos(x)).max() <= 1.0
    # ... and the cancellation is real: there |sin| or |cos| is ~1e-16 of |x|
    assert np.min(np.minimum(np.abs(np.sin(x)), np.abs(np.cos(x))) / np.abs(x)) < 1e-15


@pytest.mark.parametrize("d_max", [1e-3, vm.ADD_RANGE])
def test_sincos_add_bound(rng, d_max):
    """sincos_add(sin a, cos a, d) against sin/cos of the exact sum a + d (mpmath, 120 bits), at headings up to
    1e3 rad, near multiples of pi/2, and where a + d cancels to near 0. The bound vecmath states: within
    1.25 * 2^-52 absolute, and within 2.5 ulp of max(|result|, |a| + |d|). Measured 1.01 and 2.06: where the
    result is near 0 its own ulp is meaningless, and there the error is that of the inputs' ulps (rounding a + d
    itself costs half an ulp of |a + d|)."""
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.prec = 120
    n = 900
    a = np.concatenate([rng.uniform(-1, 1, n) * 10.0 ** rng.uniform(-8, 0, n), rng.uniform(-1e3, 1e3, n),
                        math.pi / 2 * rng.integers(-100, 100, n) + rng.normal(0, 1e-3, n)])
    d = rng.uniform(-d_max, d_max, a.size)
    d[::5] = np.clip(-a[::5] * (1 + 1e-3 * rng.normal(size=a[::5].size)), -d_max, d_max)  # a + d near 0
    s, c = np.empty_like(a), np.empty_like(a)
    vm.sincos_add_array(a, d, s, c)
    err_abs = err_ulp = 0.0
    for i in range(a.size):
        x = mpmath.mpf(a[i]) + mpmath.mpf(d[i])
        for got, exact in ((s[i], mpmath.sin(x)), (c[i], mpmath.cos(x))):
            e = abs(float(mpmath.mpf(got) - exact))
            err_abs = max(err_abs, e / 2.0**-52)
            err_ulp = max(err_ulp, e / np.spacing(max(abs(float(exact)), abs(a[i]) + abs(d[i]))))
    assert err_abs <= 1.25 and err_ulp <= 2.5


def test_sincos_round1_is_sincos_where_it_says_so(rng):
    """sincos_round1 (one reduction round) gives sincos's bits wherever it reports ``exact``; it reports False
    where the second round is needed (within |x| 2^-16 of k pi/2, k != 0: always for |x| > 2^16 pi/4), beyond
    SINCOS_RANGE and for NaN, and there its own
    values are not to be trusted (round 1 alone loses bits), which is why the kernel must take sincos there."""
    n = rng.integers(-(2**20) + 2, 2**20 - 2, 50_000)
    near = n * (math.pi / 2) + rng.integers(-4, 5, n.size) * np.spacing(n * (math.pi / 2))
    x = np.concatenate([rng.uniform(-50.0, 50.0, 200_000), rng.normal(0, 1e-3, 10_000), near,
                        [0.0, -0.0, 5e-324, np.nan, np.inf, 2e6, vm.SINCOS_RANGE]])
    s, c = sincos(x)
    s1, c1, ex = np.empty_like(x), np.empty_like(x), np.zeros(x.size, np.bool_)
    vm.sincos_round1_array(x, s1, c1, ex)
    np.testing.assert_array_equal(s1[ex], s[ex])
    np.testing.assert_array_equal(c1[ex], c[ex])
    assert ex[:210_000].mean() > 0.999  # ordinary headings take the cheap path
    assert not ex[210_000:260_000][n != 0].any() and ex[-7:-4].all() and not ex[-4:].any()
    assert np.mean((s1 != s) | (c1 != c)) > 0.05  # round 1 alone is wrong somewhere: the flag is needed


def test_sin_cos_special_values():
    x = np.array([0.0, -0.0, 5e-324, -1e-300, np.nan, np.inf, -np.inf, 2e6, -1e300])
    s, c = sincos(x)
    assert s[0] == 0.0 and c[0] == 1.0 and s[2] == 5e-324 and s[3] == -1e-300 and c[3] == 1.0
    assert np.all(np.isnan(s[4:])) and np.all(np.isnan(c[4:]))  # NaN, inf and beyond SINCOS_RANGE


@pytest.mark.parametrize("lo, hi", [(-0.05, 0.05), (-40.0, 0.0), (-708.3, 709.7)])
def test_exp_expm1(rng, lo, hi):
    x = rng.uniform(lo, hi, 200_000)
    e, m = exps(x)
    assert ulps(e, np.exp(x)).max() <= 1.0
    neg = x <= 0
    assert ulps(m[neg], np.expm1(x[neg])).max() <= 1.0
    assert ulps(m[~neg], np.expm1(x[~neg])).max(initial=0.0) <= 2.0


def test_expm1_keeps_relative_accuracy_near_zero():
    """-(z/delta)^2 spans many decades near 0, where exp(x) - 1 would lose every digit."""
    x = -np.logspace(-300, 1.5, 20_000)
    _, m = exps(x)
    assert ulps(m, np.expm1(x)).max() <= 1.0


def test_exp_special_values():
    x = np.array([0.0, np.nan, np.inf, -np.inf, 710.0, -746.0, -1e300, -40.0, -41.0, -730.0])
    e, m = exps(x)
    assert e[0] == 1.0 and m[0] == 0.0
    assert np.isnan(e[1]) and np.isnan(m[1])
    assert e[2] == np.inf and m[2] == np.inf and e[4] == np.inf and m[4] == np.inf
    assert e[3] == 0.0 and m[3] == -1.0 and e[5] == 0.0 and e[6] == 0.0
    assert m[7] == np.expm1(-40.0) == -1.0 and m[8] == -1.0
    assert 0.0 < e[9] < 1e-300 and abs(e[9] - np.exp(-730.0)) <= np.spacing(np.exp(-730.0))  # subnormal


def test_exp_table_from_an_independent_derivation():
    """Each table pair represents 2^(i/128) = scale (1 + tail) to far below an ulp: 2^(i/128) from mpmath at
    200 bits (vecmath generates the table with Python's decimal module), read back from the stored bits."""
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.prec = 200
    tail = vm.EXP_TABLE.view(np.float64)
    for i in range(vm.EXP_N):
        scale = float(np.int64(vm.EXP_TABLE[2 * i + 1] + (i << 45)).view(np.float64))
        exact = mpmath.power(2, mpmath.mpf(i) / vm.EXP_N)
        assert abs(mpmath.mpf(scale) * (1 + mpmath.mpf(float(tail[2 * i]))) / exact - 1) < mpmath.mpf(2) ** -100
        assert abs(tail[2 * i]) < 2.0**-53  # below half an ulp of 1: scale is 2^(i/128) correctly rounded


def test_fma_rounds_once(rng):
    """vm.fma(a, b, c) is a * b + c rounded once: the exact value (fractions) correctly rounded, which differs
    from the twice-rounded a * b + c on many random inputs (so the test can tell them apart)."""
    from fractions import Fraction

    a, b = rng.uniform(-2.0, 2.0, 2000), rng.uniform(-2.0, 2.0, 2000)
    c = -(a * b) * rng.uniform(0.5, 1.5, 2000)  # cancellation, where the single rounding shows
    out = np.empty_like(a)
    vm.fma_array(a, b, c, out)
    exact = [float(Fraction(x) * Fraction(y) + Fraction(z)) for x, y, z in zip(a, b, c, strict=True)]
    assert np.array_equal(out, exact)
    assert np.count_nonzero(out != a * b + c) > 100

