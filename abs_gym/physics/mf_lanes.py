"""The combined-slip Magic Formula over arrays of tyres, vectorised by LLVM (four wheels of a
vehicle, or the 4 N wheels of a batch): :func:`mf_forces_lanes`.

The formulas are those of :mod:`abs_gym.physics.magic_formula` (one source: its helpers are
straight-line code with the polynomial transcendentals of :mod:`abs_gym.physics.fastmath`, which
LLVM vectorises across the loop); this module holds the loop over the tyres and the LLVM options
the lane kernels need. Friction scaling: :func:`mf_forces_lanes` selects the factors on the slip
stiffnesses itself and covers the exponents 0 ("peak") and 1 ("curve", the default) only
(:func:`lanes_supported`), since mu^kexp needs a ``pow`` (the vehicle step computes them per
wheel outside its lane loop, ``tyre_lanes.set_friction``, so every exponent is covered there).
"""

from __future__ import annotations

import llvmlite.binding as _llvm
from numba.np.unsafe.ndarray import to_fixed_tuple

from abs_gym.physics import tyre_layout as L
from abs_gym.physics.fastmath import LANE_INLINE
from abs_gym.physics.jit import entry, njit
from abs_gym.physics.magic_formula import forces_at, load_terms

__all__ = ["lanes_supported", "mf_forces_lanes", "packed_tuple"]

# LLVM vectorises a loop over arrays only after run-time checks that the arrays do not overlap;
# its default limit (8 comparisons) is below what a tyre step with ~13 arrays needs, and then the
# loop stays scalar ("too many memory checks needed"). Raised for this process (it only lets
# more loops vectorise; the checks keep them correct). Must precede the compilation.
_llvm.set_option("", "--runtime-memory-check-threshold=128")
_llvm.set_option("", "--vectorize-memory-check-threshold=512")

_N_PACKED = L.N_PACKED
# The lane functions take the packed tyre as a tuple ``p`` and read ``p[I_*]`` (packed_tuple;
# in the vehicle step the tyre part of the work array loaded as one, tyre_lanes._as_tuple).
# Until 2026-12-24 the tuple was the whole work array (lane blocks, then the tyre at offset
# 128): 317 values instead of 189, and the lane kernels took ~1.5x as long to compile.

FASTMATH = {"contract", "arcp", "nsz"}
"""LLVM fast-math flags of the lane kernels: FMA contraction, reciprocal, no signed zeros.
Not 'nnan'/'ninf': NaN must propagate to the health check."""


def lanes_supported(p) -> bool:
    """Whether the lane kernels cover the packed tyre ``p`` (friction scaling exponent 0 or 1)."""
    return float(p[L.I_SURF_KEXP]) in (0.0, 1.0)


@njit(**LANE_INLINE)
def mf_lane(p, fz_in, kappa, alpha, gamma, mu_x, mu_y):
    """(fx, fy, mz) of ``mf_forces(p, fz_in, kappa, alpha, gamma, mu_x, mu_y)`` for one lane
    (straight-line code; see the module docstring). Friction scaling exponent 0 or 1 only
    (``lanes_supported``): the factor on the slip stiffnesses is a select here."""
    kexp = p[L.I_SURF_KEXP]
    ksx = mu_x if kexp == 1.0 else 1.0
    ksy = mu_y if kexp == 1.0 else 1.0
    return forces_at(p, load_terms(p, fz_in, gamma, mu_x, mu_y, ksx, ksy), kappa, alpha)


@entry(cache=True)
def packed_tuple(p):
    """The packed tyre ``p`` (``TyreParams.pack()``) as a tuple for :func:`mf_forces_lanes`: its
    constant-index reads are then values, not loads that might alias the output arrays (with
    the array itself LLVM does not vectorise the loop)."""
    return to_fixed_tuple(p, _N_PACKED)


@entry(cache=True, fastmath=FASTMATH, error_model="numpy", boundscheck=False)
def mf_forces_lanes(pt, fz, kappa, alpha, gamma, mu_x, mu_y, fx, fy, mz):
    """``mf_forces`` for n tyres at once: ``pt = packed_tuple(p)``, 1-d float64 inputs of length
    n (the four wheels of a vehicle, or a chunk of a batch's tyres), outputs ``fx, fy, mz``
    (length n) written. LLVM vectorises the loop four lanes wide (ymm) for n >= 4."""
    for i in range(fz.shape[0]):
        a, b, c = mf_lane(pt, fz[i], kappa[i], alpha[i], gamma[i], mu_x[i], mu_y[i])
        fx[i] = a
        fy[i] = b
        mz[i] = c
