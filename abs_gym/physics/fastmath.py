"""Branch-free polynomial ``atan``, ``sin``, ``cos``, ``exp`` for numba kernels that LLVM can
vectorise (packed ymm/zmm code across the four wheels or across batch rows).

Why: the PyPI llvmlite has no SVML, so a loop that calls ``math.sin``/``math.atan`` stays scalar
(one libm call per element). These functions are plain arithmetic, one division (atan),
``np.floor``, comparisons that become selects, and one integer-to-float bit cast (exp), all of
which LLVM's loop vectoriser handles. Each is inlined by LLVM (``LANE_INLINE``).

Method (our own fits, ``scripts/fit_fastmath.py``: weighted least squares on 400 Chebyshev
nodes in 50-digit arithmetic, i.e. near-minimax in the relative error):

* ``atan``: |x| reduced to r in [-tan(pi/8), tan(pi/8)] by r = |x| (|x| <= tan(pi/8)),
  (|x| - 1)/(|x| + 1) + pi/4 (up to tan(3 pi/8)) or -1/|x| + pi/2 (beyond), one division for the
  three cases (numerator and denominator selected); atan(r) = r + r z P(z), z = r^2, P of degree
  10; the sign restored with copysign.
* ``sin``, ``cos``: k = round(2x/pi), r = x - k pi/2 (Cody-Waite, three parts of pi/2), r in
  [-pi/4, pi/4]; sin r = r + r z S(z), cos r = 1 - z/2 + z^2 C(z), S, C of degree 5; quadrant
  k mod 4 by selects. Accurate for |x| up to ~1e6 (the Magic Formula's arguments are below ~5).
* ``exp``: k = round(x/ln 2), r = x - k ln 2 (two parts), exp r = 1 + r + r^2 E(r), E of degree
  10, times 2^k built from the exponent bits. x is limited to [-708, 709] (no overflow to inf, no
  subnormal results; the kernels' arguments are a few units).

NaN in gives NaN out for all four (the health checks rely on it); inf: atan(+-inf) = +-pi/2,
sin/cos(inf) = NaN. Measured errors against ``math.*`` (tests/test_fastmath.py, dense grids):
see docs/performance.md, "Vectorised transcendental functions".
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from abs_gym.physics.jit import njit

# ---- coefficients (scripts/fit_fastmath.py) ---------------------------------------------------
# atan(r) = r + r z (A0 + A1 z + ... + A10 z^10), z = r^2, |r| <= tan(pi/8)
A0 = -0.33333333333333187
A1 = 0.1999999999995094
A2 = -0.1428571427995913
A3 = 0.11111110772667618
A4 = -0.09090897471908112
A5 = 0.07692055490588258
A6 = -0.06663053814161533
A7 = 0.058475455697872096
A8 = -0.050378420221120136
A9 = 0.038029343584793096
A10 = -0.017870555997701647
# sin(r) = r + r z (S0 + ... + S5 z^5), cos(r) = 1 - z/2 + z^2 (C0 + ... + C5 z^5), |r| <= pi/4
S0 = -0.1666666666666663
S1 = 0.008333333333321907
S2 = -0.00019841269829452244
S3 = 2.755731358095979e-06
S4 = -2.505074222357712e-08
S5 = 1.5895943103357368e-10
C0 = 0.041666666666666595
C1 = -0.001388888888887362
C2 = 2.4801587289206567e-05
C3 = -2.7557314281167143e-07
C4 = 2.0875714493184434e-09
C5 = -1.135923037716418e-11
# exp(r) = 1 + r + r^2 (E0 + E1 r + ... + E10 r^10), |r| <= ln(2)/2
E0 = 0.5
E1 = 0.16666666666666685
E2 = 0.04166666666666578
E3 = 0.00833333333331673
E4 = 0.0013888888889218296
E5 = 0.00019841269897001048
E6 = 2.4801586771832493e-05
E7 = 2.7557234339773794e-06
E8 = 2.7557690475257747e-07
E9 = 2.5112194693660277e-08
E10 = 2.079779060966974e-09

# ---- constants ------------------------------------------------------------------------------
TAN_PI_8 = 0.41421356237309503  # tan(pi/8) = sqrt(2) - 1
TAN_3PI_8 = 2.414213562373095  # tan(3 pi/8) = sqrt(2) + 1
PIO2_HI = 1.5707963267948966  # pi/2 = PIO2_HI + PIO2_LO
PIO2_LO = 6.123233995736766e-17
PIO4_HI = 0.7853981633974483
PIO4_LO = 3.061616997868383e-17
TWO_OVER_PI = 0.6366197723675814
# pi/2 in three parts for the Cody-Waite reduction (the first two with 27 significant bits, so
# that k * part is exact for |k| < 2^26)
PIO2_1 = 1.570796325802803
PIO2_2 = 9.920935739593517e-10
PIO2_3 = 5.721188726109832e-18
LOG2E = 1.4426950408889634
LN2_HI = 0.6931471803691238  # ln 2 = LN2_HI + LN2_LO, LN2_HI with 32 significant bits
LN2_LO = 1.9082149292705877e-10
EXP_LO = -708.0
EXP_HI = 709.0

__all__ = ["FORMULA_INLINE", "LANE_INLINE", "atan_f", "cos_f", "exp_f", "sin_f", "sincos_f"]

LANE_INLINE = {
    "cache": True,
    "forceinline": True,
    "error_model": "numpy",
    "fastmath": {"contract"},
}
"""Options of the polynomial functions here and of the lane kernels' helpers: inlined by
LLVM (``forceinline``: the ``alwaysinline`` attribute), not by numba's IR-level
``inline="always"``, whose nested IR copies made a four-tyre kernel take ~10 min to compile; no
division checks (``error_model="numpy"``: the checks are branches that keep a loop from
vectorising); FMA contraction inside each polynomial. Not 'arcp': a reciprocal rewrite is taken
or not depending on the code around the inlined function, so the same formula rounded
differently in two kernels (the forces of ``mf_fx_fy_jac`` and ``mf_fx_fy_at``); not
'nnan'/'ninf': NaN must propagate to the health check."""


FORMULA_INLINE = {"cache": True, "forceinline": True, "error_model": "numpy", "fastmath": False}
"""Options of the tyre formulas' helpers (:mod:`abs_gym.physics.magic_formula`,
:mod:`abs_gym.physics.transient`), which the scalar kernels and the SIMD lanes share: inlined by
LLVM like ``LANE_INLINE``, but without fast-math flags, so that each formula rounds the same in
every kernel it is inlined into (with FMA contraction LLVM fuses differently per context, and
the forces of ``mf_fx_fy_jac`` would no longer equal those of ``mf_fx_fy_at`` bit for bit).
``fastmath=False`` is spelled out: numba gives a helper that sets no ``fastmath`` the flags of the
first kernel that compiles it, so a formula first compiled from a lane kernel (FMA contraction)
rounded differently from one first compiled from a plain kernel, and a process's compile order
changed the step's last bits (docs/performance.md, "The cold start (ninth session)")."""


@intrinsic
def _bits_to_float(typingctx, i):
    """Reinterpret the bits of an int64 as a float64 (an LLVM bitcast, vectorisable)."""
    if not isinstance(i, types.Integer):
        return None
    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):
        v = args[0]
        if v.type != ir.IntType(64):
            v = builder.sext(v, ir.IntType(64))
        return builder.bitcast(v, ir.DoubleType())

    return sig, codegen


@njit(**LANE_INLINE)
def atan_f(x):
    """atan(x), branch-free (module docstring)."""
    t = abs(x)
    big = t > TAN_3PI_8
    mid = t > TAN_PI_8
    num = -1.0 if big else (t - 1.0 if mid else t)
    den = t if big else (t + 1.0 if mid else 1.0)
    y0 = PIO2_HI if big else (PIO4_HI if mid else 0.0)
    y0l = PIO2_LO if big else (PIO4_LO if mid else 0.0)
    r = num / den
    z = r * r
    pz = A10
    pz = pz * z + A9
    pz = pz * z + A8
    pz = pz * z + A7
    pz = pz * z + A6
    pz = pz * z + A5
    pz = pz * z + A4
    pz = pz * z + A3
    pz = pz * z + A2
    pz = pz * z + A1
    pz = pz * z + A0
    y = y0 + (r + (r * z * pz + y0l))
    return math.copysign(y, x)


@njit(**LANE_INLINE)
def _reduce_pio2(x):
    """(r, k): x = k pi/2 + r, |r| <= pi/4 (Cody-Waite, three parts)."""
    k = np.floor(x * TWO_OVER_PI + 0.5)
    r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3
    return r, k


@njit(**LANE_INLINE)
def _sin_cos_poly(r):
    z = r * r
    s = S5
    s = s * z + S4
    s = s * z + S3
    s = s * z + S2
    s = s * z + S1
    s = s * z + S0
    c = C5
    c = c * z + C4
    c = c * z + C3
    c = c * z + C2
    c = c * z + C1
    c = c * z + C0
    return r + r * z * s, (1.0 - 0.5 * z) + z * z * c


@njit(**LANE_INLINE)
def sincos_f(x):
    """(sin x, cos x), branch-free, one reduction (module docstring)."""
    r, k = _reduce_pio2(x)
    s, c = _sin_cos_poly(r)
    n = k - 4.0 * np.floor(0.25 * k)  # k mod 4 in {0, 1, 2, 3}
    odd = n == 1.0 or n == 3.0
    sv = c if odd else s  # quadrant n: sin = s, c, -s, -c
    cv = s if odd else c  # cos = c, -s, -c, s
    sv = -sv if n >= 2.0 else sv
    cv = -cv if (n == 1.0 or n == 2.0) else cv
    return sv, cv


@njit(**LANE_INLINE)
def sin_f(x):
    """sin(x), branch-free (module docstring)."""
    r, k = _reduce_pio2(x)
    s, c = _sin_cos_poly(r)
    n = k - 4.0 * np.floor(0.25 * k)
    v = c if (n == 1.0 or n == 3.0) else s
    return -v if n >= 2.0 else v


@njit(**LANE_INLINE)
def cos_f(x):
    """cos(x), branch-free (module docstring)."""
    r, k = _reduce_pio2(x)
    s, c = _sin_cos_poly(r)
    n = k - 4.0 * np.floor(0.25 * k)
    v = s if (n == 1.0 or n == 3.0) else c
    return -v if (n == 1.0 or n == 2.0) else v


@njit(**LANE_INLINE)
def exp_f(x):
    """exp(x) for x in [-708, 709] (limited to that range; NaN stays NaN), branch-free."""
    xr = EXP_HI if x > EXP_HI else (EXP_LO if x < EXP_LO else x)
    xk = xr if xr == xr else 0.0  # NaN: any k, r stays NaN
    k = np.floor(xk * LOG2E + 0.5)
    r = (xr - k * LN2_HI) - k * LN2_LO
    e = E10
    e = e * r + E9
    e = e * r + E8
    e = e * r + E7
    e = e * r + E6
    e = e * r + E5
    e = e * r + E4
    e = e * r + E3
    e = e * r + E2
    e = e * r + E1
    e = e * r + E0
    y = 1.0 + (r + r * r * e)
    ki = int(k) + 1023
    return y * _bits_to_float(ki << 52)
