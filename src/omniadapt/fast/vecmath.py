"""Branch-free sin, cos, exp and expm1 in float64 that LLVM can vectorise inside a Numba lane loop.

Numba lowers ``math.sin``/``math.exp`` to libm calls, and no vector libm is reachable from this Numba/LLVM
build (SVML is not operational, libmvec is not linked), so one call per lane stops a loop from vectorising.
These functions are plain arithmetic, integer bit operations and one table gather, with selects where libm
has branches. :func:`fma` (a * b + c rounded once) is LLVM's llvm.fma: the kernel writes its sums
of products with it. Use them inside ``inline="always"`` callers: the caller's fastmath flags then apply.

Algorithms
----------
sin, cos : argument reduction x = n pi/2 + (y0 + y1) by three-part Cody-Waite subtraction (the "medium" case
    of fdlibm's ``__ieee754_rem_pio2``: pi/2 split in 33-bit pieces, so fn * piece is exact for |fn| < 2^20),
    with fdlibm's second and third rounds selected by the same cancellation tests instead of branches; then
    fdlibm's ``__kernel_sin`` / ``__kernel_cos`` minimax polynomials (degree 13 / 14 on [-pi/4, pi/4],
    |error| < 2^-58) on the double-double y0 + y1; the quadrant n mod 4 picks and signs the two kernels.
exp, expm1 : the table method of ARM optimized-routines (musl's and glibc's exp since 2018):
    x = k ln2/128 + r, |r| <= ln2/256, exp(x) = 2^(k/128) (1 + tail_i + p(r)) with a 128-entry table of
    2^(i/128) and a degree-5 polynomial. The table is generated here, not copied: each 2^(i/128) is rounded
    to double and its rounding error kept as ``tail`` (see :func:`_exp_table`). expm1 regroups the same pieces
    as (scale - 1 + r_hi) + (r_lo + tail + p + (scale - 1) tmp), whose leading sum is exact where it cancels
    (Sterbenz), so it keeps full relative accuracy near 0; below scale = 1/2 it rounds e^x - 1 once.

The kernel polynomials of sincos, sincos_add and expm1 are evaluated with fused multiply-adds (one rounding
per Horner step: fewer instructions, and the same or better accuracy; measured on 400k points each, the maxima
below did not change).

Accuracy (measured against NumPy/glibc by tests/test_vecmath.py and stated there)
-------------------------------------------------------------------------------
sin, cos : <= 1 ulp for |x| <= SINCOS_RANGE = 2^20 pi/2 (about 1.65e6: beyond every angle a run can reach
    before the default divergence limit 1e6 stops it). Outside that range, and for inf/NaN, they return NaN,
    which the batch kernel's NaN-safe divergence test turns into a diverged run.
exp : <= 1 ulp for -708.3 <= x <= 709.78 (normal results); subnormal results (down to -745.1) within one
    subnormal ulp; 0 below, inf above, NaN for NaN.
sincos_add(sin a, cos a, d), |d| <= ADD_RANGE : against sin/cos of the exact a + d, within 1.25 * 2^-52 absolute
    and within 2.5 ulp of max(|result|, |a| + |d|) (measured 1.01 and 2.06 before the polynomials used fma,
    0.83 and 1.64 after). Not 1 ulp of the result where it is
    near 0 (a + d near k pi), but there rounding a + d to a double already moves sin by half an ulp of |a + d|:
    the plant rotates order-1 velocities and forces with these, so the error is one rounding of those.
expm1 : <= 1 ulp for x <= 0 (the range the singularity-free law uses: -(z/delta)^2), <= 2 ulp for
    0 < x <= 709.78; exactly -1 below -40 (where expm1 rounds to -1 anyway), inf above 709.78.
Differences from libm are 1 ulp at most per call, which is why the SoA kernel agrees with the scalar kernel
(libm) to round-off, not bit for bit.
"""

from __future__ import annotations

import struct
from decimal import Decimal, localcontext

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic


def _bits(u: int) -> float:
    """The float64 whose IEEE bit pattern is ``u``."""
    return struct.unpack("<d", struct.pack("<Q", u))[0]


@intrinsic
def f64_bits(typingctx, x):
    """The IEEE-754 bit pattern of a float64, as int64 (a bit cast, no conversion)."""
    if not isinstance(x, types.Float):
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def bits_f64(typingctx, i):
    """The float64 whose bit pattern is the int64 ``i`` (inverse of :func:`f64_bits`)."""
    if not isinstance(i, types.Integer):
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.int64), codegen


@intrinsic
def fma(typingctx, a, b, c):
    """a * b + c rounded once (IEEE 754 fusedMultiplyAdd, LLVM's llvm.fma): one instruction where the CPU has FMA,
    and vectorisable. Unlike fastmath's 'contract', which lets LLVM decide where to fuse (so that results can
    depend on the code around an expression), an explicit fma gives the same bits wherever it is compiled: the
    SoA lanes and the scalar twin stay bit-identical, and any CPU gives the same result."""
    if not all(isinstance(t, types.Float) for t in (a, b, c)):
        return None

    def codegen(context, builder, signature, args):
        return builder.fma(*args)

    return types.float64(types.float64, types.float64, types.float64), codegen


# ---- sin / cos: fdlibm's constants (bit patterns as published in fdlibm's e_rem_pio2.c, k_sin.c, k_cos.c).
INVPIO2 = _bits(0x3FE45F306DC9C883)  # 53 bits of 2/pi
PIO2_1 = _bits(0x3FF921FB54400000)  # first 33 bits of pi/2
PIO2_1T = _bits(0x3DD0B4611A626331)  # pi/2 - PIO2_1
PIO2_2 = _bits(0x3DD0B4611A600000)  # second 33 bits
PIO2_2T = _bits(0x3BA3198A2E037073)  # pi/2 - (PIO2_1 + PIO2_2)
PIO2_3 = _bits(0x3BA3198A2E000000)  # third 33 bits
PIO2_3T = _bits(0x397B839A252049C1)  # pi/2 - (PIO2_1 + PIO2_2 + PIO2_3)
TOINT = 6755399441055744.0  # 1.5 * 2^52: x + TOINT - TOINT rounds x to an integer (round to nearest)
SINCOS_RANGE = 1647099.0  # just below 2^20 * pi/2: fn * PIO2_k stays exact
S1, S2, S3, S4, S5, S6 = (_bits(b) for b in (0xBFC5555555555549, 0x3F8111111110F8A6, 0xBF2A01A019C161D5,
                                              0x3EC71DE357B1FE7D, 0xBE5AE5E68A2B9CEB, 0x3DE5D93A5ACFD57C))
C1, C2, C3, C4, C5, C6 = (_bits(b) for b in (0x3FA555555555554C, 0xBF56C16C16C15177, 0x3EFA01A019CB1590,
                                              0xBE927E4F809C52AD, 0x3E21EE9EBDB4B1C4, 0xBDA8FAE9BE8838D4))
NAN = float("nan")
INF = float("inf")


@njit(inline="always")
def _round1(x):
    """fdlibm's first round of the reduction x = fn pi/2 + (y - ...): (fn's bits n, r, w, y = r - w, and whether
    the second round is needed: x - fn pi/2 cancels by more than 16 bits)."""
    big = x * INVPIO2 + TOINT
    fn = big - TOINT  # rint(x / (pi/2))
    n = f64_bits(big)  # its low bits are fn mod 4 (two's complement for fn < 0)
    r = x - fn * PIO2_1  # exact: PIO2_1 has 33 bits and |fn| < 2^20
    w = fn * PIO2_1T
    y = r - w  # good to 85 bits
    second = ((f64_bits(x) >> 52) & 0x7FF) - ((f64_bits(y) >> 52) & 0x7FF) > 16
    return fn, n, r, w, y, second


@njit(inline="always")
def _sincos_kernels(x, y0, y1, n):
    """fdlibm __kernel_sin (iy = 1) and __kernel_cos on y0 + y1, picked and signed by the quadrant n mod 4; NaN
    for |x| beyond SINCOS_RANGE (and NaN)."""
    z = y0 * y0
    zz = z * z
    rs = fma(z * zz, fma(z, S6, S5), fma(z, fma(z, S4, S3), S2))
    v = z * y0
    ks = y0 - fma(-v, S1, fma(z, fma(-v, rs, 0.5 * y1), -y1))
    rc = fma(z, fma(z, fma(z, C3, C2), C1), (zz * zz) * fma(z, fma(z, C6, C5), C4))
    hz = 0.5 * z
    wc = 1.0 - hz
    kc = wc + (((1.0 - wc) - hz) + fma(z, rc, -(y0 * y1)))
    odd = (n & 1) != 0
    s = kc if odd else ks
    c = ks if odd else kc
    s = -s if (n & 2) != 0 else s
    c = -c if ((n + 1) & 2) != 0 else c
    inside = abs(x) <= SINCOS_RANGE  # False for NaN too
    return (s if inside else NAN), (c if inside else NAN)


@njit(inline="always")
def sincos(x):
    """(sin x, cos x), each within 1 ulp for |x| <= SINCOS_RANGE; NaN outside it. fdlibm's second and third
    rounds of the reduction are always computed and taken by selects."""
    fn, n, r, w, y, second = _round1(x)
    ex = (f64_bits(x) >> 52) & 0x7FF
    t = r
    w2 = fn * PIO2_2
    r2 = t - w2
    w2 = fn * PIO2_2T - ((t - r2) - w2)
    y2 = r2 - w2
    third = second & (ex - ((f64_bits(y2) >> 52) & 0x7FF) > 49)  # more: round 3 (151 bits, every case)
    t = r2
    w3 = fn * PIO2_3
    r3 = t - w3
    w3 = fn * PIO2_3T - ((t - r3) - w3)
    y3 = r3 - w3
    r = r3 if third else (r2 if second else r)
    w = w3 if third else (w2 if second else w)
    y0 = y3 if third else (y2 if second else y)
    return _sincos_kernels(x, y0, (r - y0) - w, n)


@njit(inline="always")
def sincos_round1(x):
    """(sin x, cos x, exact): the first round of :func:`sincos`'s reduction only, about a third cheaper. Where
    ``exact`` is True (no cancellation needs rounds 2 and 3, and |x| <= SINCOS_RANGE) the two values are those
    of sincos(x), bit for bit; elsewhere the caller must take sincos(x): where x is within |x| 2^-16 of a
    multiple of pi/2 other than 0 (so always for |x| >~ 2^16), beyond SINCOS_RANGE, and for inf/NaN."""
    fn, n, r, w, y, second = _round1(x)
    s, c = _sincos_kernels(x, y, (r - y) - w, n)
    return s, c, (not second) & (abs(x) <= SINCOS_RANGE)


ADD_RANGE = 0.78  # |d| for sincos_add: inside fdlibm's kernel interval [-pi/4, pi/4], no reduction needed


@njit(inline="always")
def sincos_add(s, c, d):
    """(sin(a + d), cos(a + d)) from s = sin a, c = cos a and a small increment d, |d| <= ADD_RANGE (the caller
    selects :func:`sincos` beyond it): fdlibm's kernels give sin d and 1 - cos d on d itself (no reduction:
    |d| < pi/4), and the angle-addition formulas add a correction to s and c,
    sin(a + d) = s + (c sin d - s (1 - cos d)), cos(a + d) = c - (s sin d + c (1 - cos d)).
    The correction is small for small d, so the result keeps s's and c's accuracy plus one rounding
    (tests/test_vecmath.py states and checks the bound). This is the exact sum a + d, not its rounding."""
    z = d * d
    zz = z * z
    rs = fma(z * zz, fma(z, S6, S5), fma(z, fma(z, S4, S3), S2))
    sd = fma(z * d, fma(z, rs, S1), d)  # __kernel_sin(d, 0, 0)
    rc = fma(z, fma(z, fma(z, C3, C2), C1), (zz * zz) * fma(z, fma(z, C6, C5), C4))
    q = fma(-z, rc, 0.5 * z)  # 1 - __kernel_cos(d, 0)
    return s + fma(c, sd, -(s * q)), c - fma(s, sd, c * q)


@njit(inline="always")
def sin(x):
    return sincos(x)[0]


@njit(inline="always")
def cos(x):
    return sincos(x)[1]


# ---- exp / expm1: ARM optimized-routines' constants (EXP_TABLE_BITS = 7, EXP_POLY_ORDER = 5).
EXP_N = 128
INVLN2N = float.fromhex("0x1.71547652b82fep0") * EXP_N
NEGLN2HIN = float.fromhex("-0x1.62e42fefa0000p-8")  # -ln2/N, 36 significant bits: kd * NEGLN2HIN is exact
NEGLN2LON = float.fromhex("-0x1.cf79abc9e3b3ap-47")
EXP_C2 = float.fromhex("0x1.ffffffffffdbdp-2")
EXP_C3 = float.fromhex("0x1.555555555543cp-3")
EXP_C4 = float.fromhex("0x1.55555cf172b91p-5")
EXP_C5 = float.fromhex("0x1.1111167a4d017p-7")
TWO_1009 = 2.0**1009
TWO_M1022 = 2.0**-1022


def _exp_table(n: int = EXP_N) -> np.ndarray:
    """[tail_0, sbits_0, tail_1, sbits_1, ...] as int64: scale_i = RN(2^(i/n)), tail_i = RN(2^(i/n)/scale_i - 1),
    sbits_i = bits(scale_i) - (i << 45) so that adding k << 45 (k = q n + i) puts q in the exponent."""
    out = np.empty(2 * n, dtype=np.int64)
    with localcontext() as ctx:  # 50 digits, without touching the caller's decimal context
        ctx.prec = 50
        ln2 = Decimal(2).ln()
        for i in range(n):
            exact = (ln2 * i / n).exp()
            scale = float(exact)  # Decimal -> float rounds correctly
            tail = float(exact / Decimal(scale) - 1)
            out[2 * i] = struct.unpack("<q", struct.pack("<d", tail))[0]
            out[2 * i + 1] = struct.unpack("<q", struct.pack("<d", scale))[0] - (i << 45)
    return out


EXP_TABLE = _exp_table()


@njit(inline="always")
def _exp_core(x, sbias):
    """The pieces of exp(x) = scale (1 + tail + r + p), x = k ln2/N + r: (scale, tail, r_hi, r_lo, p) with
    r = r_hi + r_lo (r_hi = x + k NEGLN2HIN exactly), p = r^2 (C2 + r C3) + r^4 (C4 + r C5), and scale =
    2^(k/N) 2^(sbias >> 52)."""
    z = INVLN2N * x
    kd = z + TOINT
    ki = f64_bits(kd)
    kd = kd - TOINT
    r_hi = x + kd * NEGLN2HIN
    r_lo = kd * NEGLN2LON
    r = r_hi + r_lo  # |r| <= ln2/256
    idx = 2 * (ki & (EXP_N - 1))
    tail = bits_f64(EXP_TABLE[idx])
    sbits = EXP_TABLE[idx + 1] + (ki << 45) + sbias
    r2 = r * r
    p = r2 * (EXP_C2 + r * EXP_C3) + r2 * r2 * (EXP_C4 + r * EXP_C5)
    return bits_f64(sbits), tail, r_hi, r_lo, p


@njit(inline="always")
def exp(x):
    """e^x: <= 1 ulp for normal results, one subnormal ulp below, 0 / inf beyond, NaN for NaN."""
    xc = 1000.0 if x > 1000.0 else x  # keeps the exponent arithmetic in range; NaN passes both selects
    xc = -1000.0 if xc < -1000.0 else xc
    pos = xc > 0.0
    # The scale is built 2^-1009 (x > 0) or 2^1022 (x <= 0) off and the result scaled back by an exact
    # power of two: identical to scale + scale * tmp for normal results, and overflow/underflow come out as
    # inf/0 (musl's specialcase without its branches).
    scale, tail, r_hi, r_lo, p = _exp_core(xc, (-1009 << 52) if pos else (1022 << 52))
    tmp = tail + (r_hi + r_lo) + p
    return (scale + scale * tmp) * (TWO_1009 if pos else TWO_M1022)


@njit(inline="always")
def expm1(x):
    """e^x - 1 to <= 2 ulp (<= 1 ulp for x <= 0) for x <= 709.78 (inf above), exactly -1 below -40, NaN for
    NaN. The body of _exp_core is repeated here, flat: one nested inline call less per use (compile time)."""
    xc = -40.0 if x < -40.0 else x
    big = xc > 709.78
    xc = 0.0 if big else xc
    kd = fma(INVLN2N, xc, TOINT)
    ki = f64_bits(kd)
    kd = kd - TOINT
    r_hi = fma(kd, NEGLN2HIN, xc)  # kd * NEGLN2HIN is exact: the same as xc + kd * NEGLN2HIN
    r_lo = kd * NEGLN2LON
    r = r_hi + r_lo
    idx = 2 * (ki & (EXP_N - 1))
    tail = bits_f64(EXP_TABLE[idx])
    scale = bits_f64(EXP_TABLE[idx + 1] + (ki << 45))
    r2 = r * r
    p = fma(r2, fma(r, EXP_C3, EXP_C2), (r2 * r2) * fma(r, EXP_C5, EXP_C4))
    tmp = tail + (r_hi + r_lo) + p
    sm1 = scale - 1.0  # exact for scale >= 0.5 (Sterbenz)
    # e^x - 1 = (scale - 1 + r_hi) + (r_lo + tail + p + (scale - 1) tmp). Where k = +-1 the leading sum
    # cancels and is then exact (Sterbenz), so only small terms are rounded: the error stays near 1 ulp of
    # the result instead of 1 ulp of r.
    hi = sm1 + r_hi
    lo = fma(sm1, tmp, (r_lo + tail) + p)
    # Below scale = 1/2 the result is in (-1, -1/2): e^x - 1 rounded once from e^x (< 1/2, so its own error
    # is under half an ulp of the result) beats the two roundings of scale - 1 + r_hi.
    near_m1 = fma(scale, tmp, scale) - 1.0
    return INF if big else (near_m1 if scale < 0.5 else hi + lo)


# ---- array versions, for the tests and for reading the accuracy off NumPy.
@njit(cache=True, error_model="numpy")
def sincos_array(x, s, c):
    for i in range(x.shape[0]):
        s[i], c[i] = sincos(x[i])


@njit(cache=True, error_model="numpy")
def sincos_round1_array(x, s, c, exact):
    for i in range(x.shape[0]):
        s[i], c[i], exact[i] = sincos_round1(x[i])


@njit(cache=True, error_model="numpy")
def sincos_add_array(a, d, s, c):
    """sincos_add from sincos(a): what the SoA plant computes at an RK4 stage angle a + d."""
    for i in range(a.shape[0]):
        sa, ca = sincos(a[i])
        s[i], c[i] = sincos_add(sa, ca, d[i])


@njit(cache=True, error_model="numpy")
def fma_array(a, b, c, out):
    for i in range(a.shape[0]):
        out[i] = fma(a[i], b[i], c[i])


@njit(cache=True, error_model="numpy")
def exp_array(x, e, em1):
    for i in range(x.shape[0]):
        e[i] = exp(x[i])
        em1[i] = expm1(x[i])
