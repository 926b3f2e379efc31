"""Branch-free exp-type functions for numba loops that must vectorise (libm calls do not).

Used by the rotor surrogate's batch evaluation (sitl.aero.surrogate), whose sinh of
three heads per point would otherwise dominate once the network itself is a table
look-up and three affine forms.
"""
from __future__ import annotations

import math

from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

_INV_LN2 = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01  # ln 2 split (Cody-Waite): k * _LN2_HI is exact for k < 2^11
_LN2_LO = 1.90821492927058770002e-10
_SINH_ARG_MAX = 709.0  # exp overflows beyond


_ROUND_SHIFT = 6755399441055744.0  # 1.5 * 2^52: x + it rounds x to an integer held in the low mantissa bits


@intrinsic
def _f64_from_bits(typingctx, bits):
    """The float64 whose IEEE-754 bit pattern is the int64 ``bits``."""
    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return sig, codegen


@intrinsic
def _bits_from_f64(typingctx, x):
    """The IEEE-754 bit pattern of the float64 ``x``, as int64."""
    sig = types.int64(types.float64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return sig, codegen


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
    p = 1.0 / 6227020800.0
    p = p * r + 1.0 / 479001600.0
    p = p * r + 1.0 / 39916800.0
    p = p * r + 1.0 / 3628800.0
    p = p * r + 1.0 / 362880.0
    p = p * r + 1.0 / 40320.0
    p = p * r + 1.0 / 5040.0
    p = p * r + 1.0 / 720.0
    p = p * r + 1.0 / 120.0
    p = p * r + 1.0 / 24.0
    p = p * r + 1.0 / 6.0
    p = p * r + 0.5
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
