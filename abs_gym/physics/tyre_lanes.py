"""The transient tyre steps for several tyres at once, branch-free so that LLVM vectorises
them across the tyres (docs/performance.md).

* :func:`tyre_step4` (the vehicle step's, ``integrate.step_ws``): the four wheels of a vehicle
  as lanes of one work array (:func:`work_array`, blocks ``W_*``), for the three models:
  stretched string (eqs (7)-(12), exact exponential step), modified string with sigma* at the
  kinematic slip (eqs (13)-(20), ``sigma_star="kinematic"``), contact mass (eqs (24)-(35), ROS2
  with the exact Jacobian, block elimination to 2 x 2). This module holds the loops and the
  work array only: each lane runs the helpers of :mod:`abs_gym.physics.transient` and
  :mod:`abs_gym.physics.magic_formula` that the scalar ``tyre_step_slips`` runs too (one source
  for every formula), with the load-dependent Magic Formula terms once per tyre and step
  (``magic_formula.load_terms``). Rolling, loaded wheels only (fz > 0, |U_w| >= v_low: the
  low-speed weight is 0, no low-speed damper or offset fade), camber 0, every friction scaling
  ("peak", "curve", "curve_file_sigma", "curve^K": the factors mu^K per wheel come in with the
  friction multipliers, :func:`set_friction`), for the modified string sigma* at the kinematic
  slip (:func:`lanes_cover`); the caller runs the scalar ``tyre_step_slips`` otherwise.
"""

from __future__ import annotations

import numpy as np

from abs_gym.physics import tyre_layout as L
from abs_gym.physics.fastmath import LANE_INLINE
from abs_gym.physics.jit import njit
from abs_gym.physics.magic_formula import load_terms, surface_factor
from abs_gym.physics.mf_lanes import FASTMATH
from abs_gym.physics.packed_block import block_loader
from abs_gym.physics.transient import (
    Q_C_CX,
    Q_C_CY,
    Q_C_LOAD,
    Q_EPS_F,
    Q_K_CX,
    Q_K_CY,
    Q_K_LOAD,
    Q_M_C,
    Q_Q_RA1,
    Q_Q_RA2,
    Q_SIGMA_C,
    Q_SIGMA_STAR,
    carcass_at,
    contact_mass_step,
    sigma_c_at,
    string_forces,
    string_lengths,
    string_step,
)

_N_PACKED = L.N_PACKED


# ---- the vehicle step's four tyres as lanes (integrate.step_one) ---------------------------
# One work array ``ws`` (``W_N`` float64) per vehicle: every per-wheel quantity of the tyre step
# is a block of four consecutive slots (struct of arrays with constant offsets, so that LLVM
# proves the blocks independent and vectorises the four wheels without run-time checks).
NL = 4  # lanes: the four wheels
W_UW = 0  # U_w [m/s]
W_VW = 4  # V_w, mirrored to the tyre file's side [m/s]
W_VSX = 8  # V_sx, eq (30) [m/s]
W_FZ = 12  # tyre load [N]
W_MUX = 16  # friction multipliers
W_MUY = 20
W_S = 24  # 6 blocks: the tyre state slots 0..5 (transient.N_TYRE_STATE), in and out
W_FX = 48  # rim forces and moment out (ISO-W, the file's side)
W_FY = 52
W_MZ = 56
W_KT = 60  # transient slips out (kappa', alpha' [rad])
W_AT = 64
W_KSX = 68  # the friction scaling's factors mu^kexp on the slip stiffnesses (set_friction)
W_KSY = 72
W_LANES = 76  # end of the lane blocks; step_ws keeps its per-wheel values after them
W_P = 128  # a copy of the packed tyre p (work_array), after the lane blocks; the lane kernels
# read it as a tuple (_as_tuple: values, which LLVM knows the lane stores cannot change, so it
# hoists them out of the lane loop; with p as an array of its own it cannot, and the loop's
# run-time alias checks explode the compile time)
W_N = W_P + L.N_PACKED


# ``modified`` a plain bool: one compile for both string models (ss_step4 and ms_step4 pass a
# constant, which LLVM folds once they inline it); the same bits as the literal specialisation
# per model it was (scripts/bit_hashes.py)
@njit(**LANE_INLINE)
def _strings4(ws, p, dt, modified, eps):
    """Stretched string (``modified`` False) or modified string with sigma* at the kinematic
    slip: ``transient.string_step`` and ``string_forces`` for the four lanes (w = 0)."""
    for i in range(NL):
        fz = ws[W_FZ + i]
        ksx = ws[W_KSX + i]
        ksy = ws[W_KSY + i]
        ld = load_terms(p, fz, 0.0, ws[W_MUX + i], ws[W_MUY + i], ksx, ksy)
        sk, sa = string_lengths(p, fz, 0.0, ksx, ksy)
        u1, v1, sk, sa = string_step(
            p, ld, ws[W_S + i], ws[W_S + NL + i], abs(ws[W_UW + i]), ws[W_VSX + i], ws[W_VW + i],
            sk, sa, dt, modified, eps,
        )  # fmt: skip
        ws[W_S + i] = u1
        ws[W_S + NL + i] = v1
        for m in range(2, 6):
            ws[W_S + m * NL + i] = 0.0
        fx, fy, mz, kt, at = string_forces(
            u1 / sk, v1 / sa, 0.0, 0.0, sk, sa, 0.0, 0.0, 0.0, 0.0, 0.0, p, ld
        )
        ws[W_FX + i] = fx
        ws[W_FY + i] = fy
        ws[W_MZ + i] = mz
        ws[W_KT + i] = kt
        ws[W_AT + i] = at


@njit(**LANE_INLINE)
def _contact_mass4(ws, p, dt, m, kx0, ky0, cx0, cy0, sc0, qra1, qra2, k_load, c_load):
    """``transient.contact_mass_step`` for the four lanes (w = 0): ROS2 with the exact Jacobian
    (lane partials), block elimination to 2 x 2."""
    for i in range(NL):
        fz = ws[W_FZ + i]
        ksx = ws[W_KSX + i]
        ksy = ws[W_KSY + i]
        ld = load_terms(p, fz, 0.0, ws[W_MUX + i], ws[W_MUY + i], ksx, ksy)
        sc = sigma_c_at(p, sc0, qra1, qra2, fz)
        kc = carcass_at(p, fz, kx0, ky0, cx0, cy0, k_load, c_load, ksx, ksy)
        y = (
            ws[W_S + i], ws[W_S + NL + i], ws[W_S + 2 * NL + i], ws[W_S + 3 * NL + i],
            ws[W_S + 4 * NL + i], ws[W_S + 5 * NL + i],
        )  # fmt: skip
        u, v, X, Y, K, A, fxa, fya, mz, at = contact_mass_step(
            p, ld, abs(ws[W_UW + i]), ws[W_VSX + i], ws[W_VW + i], sc, m, kc, y, dt,
            0.0, 0.0, 0.0, 0.0,
        )  # fmt: skip
        ws[W_S + i] = u
        ws[W_S + NL + i] = v
        ws[W_S + 2 * NL + i] = X
        ws[W_S + 3 * NL + i] = Y
        ws[W_S + 4 * NL + i] = K
        ws[W_S + 5 * NL + i] = A
        ws[W_FX + i] = fxa
        ws[W_FY + i] = fya
        ws[W_MZ + i] = mz
        ws[W_KT + i] = K
        ws[W_AT + i] = at


@njit(cache=True)
def lane_wheel(fz, uw, v_low):
    """Whether a wheel can be one of ``tyre_step4``'s lanes: loaded and rolling at or above
    ``v_low`` (no low-speed damper or offset fade in the lanes)."""
    auw = abs(uw)
    return fz > 0.0 and auw >= v_low and auw > 0.0


@njit(cache=True)
def set_friction(ws, i, mu_x, mu_y):
    """Write lane ``i``'s friction multipliers ``mu_x``, ``mu_y`` and the friction scaling's
    factors on its slip stiffnesses, ``surface_factor(kexp, mu)`` (1 / mu / mu^K for "peak" /
    "curve" / "curve^K"; the exponent from the tyre copy in ``ws``), into the work array: the
    ``pow`` of "curve^K" stays out of the lane loop. ``integrate.step_ws`` writes the same
    inline, with the exponent read once per step (as a call per wheel the step was ~3 % slower)."""
    kexp = ws[W_P + L.I_SURF_KEXP]
    ws[W_MUX + i] = mu_x
    ws[W_MUY + i] = mu_y
    ws[W_KSX + i] = surface_factor(kexp, mu_x)
    ws[W_KSY + i] = surface_factor(kexp, mu_y)


@njit(cache=True)
def lanes_cover(model, p, q):
    """Whether the lane step covers this model for rolling, loaded wheels: every tyre file and
    friction scaling; for the modified string sigma* at the kinematic slip
    (``sigma_star="kinematic"``, the default) only, the explicit and implicit closures run the
    scalar ``tyre_step``."""
    if model == 1:
        return q[Q_SIGMA_STAR] > 1.5
    return model == 0 or model == 2


_LANE_KW = {"cache": True, "fastmath": FASTMATH, "error_model": "numpy", "boundscheck": False}


@njit(cache=True)
def work_array(p):
    """A work array for ``tyre_step4`` / ``integrate.step_ws``: ``W_N`` float64 with the packed
    tyre ``p`` copied at ``W_P`` (the lane kernels read the tyre from there)."""
    ws = np.zeros(W_N)
    for k in range(L.N_PACKED):
        ws[W_P + k] = p[k]
    return ws


_as_tuple = block_loader(W_P, _N_PACKED)
"""``_as_tuple(ws)``: the packed tyre of the work array (its ``N_PACKED`` values from ``W_P``)
as one value (:class:`abs_gym.physics.packed_block.PackedBlock`, one aggregate load). The lane
helpers read the tyre from it: values, not loads that might alias the lane stores (with an
array LLVM needs run-time alias checks and does not vectorise); one argument per call where a
tuple is passed as 189 (compile time)."""


@njit(**_LANE_KW)
def ss_step4(ws, dt):
    """Stretched string, four lanes (``tyre_step4``)."""
    _strings4(ws, _as_tuple(ws), dt, False, 0.0)


@njit(**_LANE_KW)
def ms_step4(ws, dt, eps):
    """Modified string (sigma* at the kinematic slip), four lanes (``tyre_step4``)."""
    _strings4(ws, _as_tuple(ws), dt, True, eps)


@njit(**_LANE_KW)
def cm_step4(ws, dt, m, kx0, ky0, cx0, cy0, sc0, qra1, qra2, k_load, c_load):
    """Contact mass, four lanes (``tyre_step4``)."""
    _contact_mass4(ws, _as_tuple(ws), dt, m, kx0, ky0, cx0, cy0, sc0, qra1, qra2, k_load, c_load)


@njit(cache=True)
def tyre_step4(model, ws, q, dt):
    """``tyre_step_slips`` of the four wheels of ``ws`` (``work_array(p)``, blocks ``W_*``) as
    lanes: inputs U_w, V_w (the file's side), V_sx, F_z, mu_x, mu_y with their slip-stiffness
    factors (:func:`set_friction`) and the states ``W_S..``;
    writes the new states, the rim forces and the transient slips. Only for rolling, loaded
    wheels (every fz > 0, |U_w| >= v_low and > 0: no low-speed damper or offset fade) and
    ``lanes_cover``; the caller checks (integrate.step_ws) and runs the scalar
    ``tyre_step_slips`` otherwise. One kernel per model (each compiles on its own)."""
    if model == 0:
        ss_step4(ws, dt)
    elif model == 1:
        ms_step4(ws, dt, q[Q_EPS_F])
    else:
        cm_step4(
            ws, dt, q[Q_M_C], q[Q_K_CX], q[Q_K_CY], q[Q_C_CX], q[Q_C_CY], q[Q_SIGMA_C],
            q[Q_Q_RA1], q[Q_Q_RA2], q[Q_K_LOAD] > 0.5, q[Q_C_LOAD] > 0.5,
        )  # fmt: skip
