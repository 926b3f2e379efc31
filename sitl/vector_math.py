"""Branch-free exp / log for numba loops that must vectorise (libm calls do not).

Used by the rotor surrogate's batch evaluation (sitl.aero.surrogate), whose sinh of
three heads per point would otherwise dominate once the network itself is a table
look-up and three affine forms, and by the acoustics for energy -> dB of whole
flights (sitl.acoustics.emission).
"""
from __future__ import annotations

import math

from sitl.jit import intrinsic, njit

_INV_LN2 = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01  # ln 2 split (Cody-Waite): k * _LN2_HI is exact for k < 2^11
_LN2_LO = 1.90821492927058770002e-10
_SINH_ARG_MAX = 709.0  # exp overflows beyond


_ROUND_SHIFT = 6755399441055744.0  # 1.5 * 2^52: x + it rounds x to an integer held in the low mantissa bits


@intrinsic
def _f64_from_bits(typingctx, bits):
    """The float64 whose IEEE-754 bit pattern is the int64 ``bits``."""
    from llvmlite import ir
    from numba import types

    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return sig, codegen


@intrinsic
def _bits_from_f64(typingctx, x):
    """The IEEE-754 bit pattern of the float64 ``x``, as int64."""
    from llvmlite import ir
    from numba import types

    sig = types.int64(types.float64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return sig, codegen


# Polynomial coefficients, highest power first.
_EXPM1_COEFS = tuple(1.0 / math.factorial(k) for k in range(13, 1, -1))  # expm1(r) = r + r^2 (1/2 + r/6 + ...)
_ATANH_COEFS = tuple(1.0 / k for k in range(21, 0, -2))  # atanh(s) = s (1 + s^2/3 + s^4/5 + ...)


@njit(cache=True, inline="always")
def _horner(x, coefs):
    """sum c_k x^(n-k) for coefs (c_0, ..., c_n), by Horner's rule (unrolled: coefs is a constant tuple)."""
    p = 0.0
    for c in coefs:
        p = p * x + c
    return p


@njit(cache=True, inline="always")
def expm1_fast(a):
    """exp(a) - 1 for |a| <= 709, to a few ulp, branch-free (vectorises, unlike libm).

    a = k ln2 + r with |r| <= ln2/2; expm1(r) by its Taylor series to r^13 (the next
    term is < 1e-17 relative); exp(a) - 1 = 2^k expm1(r) + (2^k - 1). k is rounded and
    2^k built with float and integer adds and a shift only (no float-to-int conversion,
    which needs AVX-512 to vectorise); callers must not allow reassociation ("contract"
    at most), or (t + C) - C folds away.
    """
    t = a * _INV_LN2 + _ROUND_SHIFT
    kf = t - _ROUND_SHIFT  # round(a / ln2)
    r = (a - kf * _LN2_HI) - kf * _LN2_LO
    p = _horner(r, _EXPM1_COEFS)
    em1_r = r + r * r * p
    # The low bits of t hold k (two's complement); (k + 1023) << 52 is 2^k, k >= -1023 here
    # (k = -1023 gives 0: expm1 = -1).
    two_k = _f64_from_bits((_bits_from_f64(t) + 1023) << 52)
    return two_k * em1_r + (two_k - 1.0)


@njit(cache=True, inline="always")
def fast_sinh(y):
    """sinh(y) for finite y (|y| clipped at 709), a few ulp: sinh = (E + E / (E + 1)) / 2, E = expm1(|y|).

    No cancellation near 0 (both terms >= 0), unlike (exp(y) - exp(-y)) / 2.
    """
    a = abs(y)
    a = a if a < _SINH_ARG_MAX else _SINH_ARG_MAX
    e = expm1_fast(a)
    return math.copysign(0.5 * (e + e / (e + 1.0)), y)


_LN2 = 0.6931471805599453
_SQRT2 = 1.4142135623730951
_EXP_MASK = 0x7FF0000000000000
_MANT_MASK = 0x000FFFFFFFFFFFFF
_ONE_BITS = 0x3FF0000000000000  # exponent field of 1.0
_TWO52_BITS = 0x4330000000000000  # 2^52: OR-ing a small integer into its mantissa gives 2^52 + n
_TWO52 = 4503599627370496.0


@njit(cache=True, inline="always", error_model="numpy")
def log_fast(x):
    """Natural log of a positive, finite, normal float64 to ~1e-16 relative, branch-free (vectorises).

    x = 2^e m with m in [sqrt(1/2), sqrt(2)); ln m = 2 atanh(s), s = (m - 1)/(m + 1),
    |s| <= 0.172, by its series to s^21 (next term < 1e-17). The exponent is turned into
    a float through the bits of 2^52 + e (no int-to-float instruction, which needs
    AVX-512 to vectorise). Zero, negative, subnormal, inf and NaN inputs are not handled:
    callers clamp first. Callers compile with error_model="numpy" (no division check) so
    that their loops vectorise.
    """
    bits = _bits_from_f64(x)
    biased = (bits & _EXP_MASK) >> 52
    m = _f64_from_bits((bits & _MANT_MASK) | _ONE_BITS)  # [1, 2)
    big = m >= _SQRT2
    m = m * 0.5 if big else m
    e = (_f64_from_bits(_TWO52_BITS | biased) - _TWO52) - 1023.0 + (1.0 if big else 0.0)
    s = (m - 1.0) / (m + 1.0)
    s2 = s * s
    p = _horner(s * s, _ATANH_COEFS)
    return e * _LN2 + 2.0 * s * p


_DB_PER_LN = 10.0 / math.log(10.0)


@njit(cache=True, fastmath={"contract"}, error_model="numpy")
def energy_to_dB_inplace(a, floor_energy):
    """a[i] = 10 log10(max(a[i], floor_energy)) over a flat array; floor_energy > 0 normal; NaN -> floor.

    In place on one array (two arrays that may alias would keep LLVM from vectorising).
    """
    for i in range(a.shape[0]):
        e = a[i]
        e = e if e > floor_energy else floor_energy
        a[i] = _DB_PER_LN * log_fast(e)
