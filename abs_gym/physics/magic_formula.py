"""Steady-state Magic Formula kernels (PAC2002 / MF 5.2 and MF 6.1), numba, ISO-W axes.

Contract: docs/architecture.md, "Steady-state Magic Formula". ``p`` is ``TyreParams.pack()``
(layout in :mod:`abs_gym.physics.tyre_layout`); all inputs are float64 scalars in SI units.

Axes and slips (TYDEX / ISO-W, as `.tir` files define them): x forward in the wheel plane, y left,
z up; ``kappa = -vsx/|uw|`` (negative when braking, -1 = locked wheel, eq (32)), ``alpha`` with
``tan(alpha) = vsy/|uw|`` (eq (33)): positive alpha gives negative Fy for the PAC2002 sample.

Equations: the PAC2002 documentation (MSC Adams/Tire, "PAC2002 Magic Formula tire model") and
Pacejka, *Tire and Vehicle Dynamics*, 2nd ed. (2006), sec. 4.3.2 (eqs 4.E1-4.E78, MF 5.2 / PAC2002);
for MF 6.1 files the MF 6.1 changes as in Pacejka & Besselink, *Tire and Vehicle Dynamics*, 3rd ed.
(2012), sec. 4.3.2: the pressure terms (PPX*, PPY*, PPZ*, PFZ1) at the file's INFLPRES, the MF 6.1
cornering stiffness Kya (PKY4, PKY5, PPY1, PPY2), the camber stiffness path of SHy/SVy (PKY6, PKY7,
LKYC), and the camber terms of the combined-slip weighting functions (RBX3, RBY4). MFeval (Marco
Furlan, BSD-3) was used as the independent reference (``../shared/refdata``); its ``useMode = 111``
is reproduced: limit checks on (inputs clamped to the file's ranges), no alpha* (alpha used
directly, not tan(alpha)), no turn slip (all zeta = 1).

Limits, the way MFeval's limit check treats them (each range applies only if the file gives it):
``kappa`` to [KPUMIN, KPUMAX], ``alpha`` to [ALPMIN, ALPMAX], ``gamma`` to [CAMMIN, CAMMAX], ``fz``
to at most FZMAX (10 FNOMIN when the file has no FZMAX, so that no load overflows). Below FZMIN
the forces, moment and stiffnesses are evaluated at FZMIN and scaled by fz/FZMIN (our choice:
continuous, zero at fz = 0, no force on a lifted wheel; the reference data start above FZMIN, so
this is not compared with MFeval's own low-load treatment). ``fz <= 0`` returns zeros. Every
denominator is kept away from zero (``B = K / (C D + _EPS sgn)`` as in the PAC2002
documentation; the others by ``_safe``), so that no finite input produces NaN or inf.

Friction scaling ``mu_x``, ``mu_y`` multiply LMUX, LMUY (the surface, see
:func:`abs_gym.params.surface.friction_scale`; 1.0 = the file as written). In MF 6.1 the vertical
shifts use the degressive factor LMU' = 10 LMU / (1 + 9 LMU) (Pacejka 2012, eq 4.E8); PAC2002 /
MF 5.2 use LMU itself, as the PAC2002 documentation writes them.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from abs_gym.physics import tyre_layout as L
from abs_gym.physics.fastmath import FORMULA_INLINE, atan_f, cos_f, exp_f, sin_f, sincos_f
from abs_gym.physics.jit import entry, njit
from abs_gym.physics.packed_block import block_loader

_EPS = 1.0e-6
"""Keeps denominators away from zero (the epsilon_x, epsilon_y, epsilon_K of the PAC2002 docs)."""

_TINY = 1.0e-12
"""Smallest magnitude of a guarded denominator (see _safe)."""

_AMU = 10.0
"""A_mu of the MF 6.1 degressive friction scaling LMU' (Pacejka 2012, eq 4.E8)."""

_HALF_PI = 0.5 * math.pi
_TWO_OVER_PI = 2.0 / math.pi

_FZ_CAP = 10.0
"""Without FZMAX in the file, loads are limited to _FZ_CAP * FNOMIN (keeps exp(PKX3 dfz) finite)."""

as_block = block_loader(0, L.N_PACKED)
"""``as_block(p)``: the packed tyre ``p`` (an array) as one ``PackedBlock`` value, or ``p``
itself if it is one. The public scalar kernels pass the tyre to the helpers as that block, as
the lane kernels do, so that each helper is compiled once for both (one specialisation fewer per
helper at the cold start)."""

# Every term below is written once, as straight-line code: each data-dependent ``if`` is a
# select on values computed anyway, the format flag (MF 6.1 or not) selects between both
# variants of a term, the transcendental functions are the polynomials of
# :mod:`abs_gym.physics.fastmath`. So the same helpers serve the scalar kernels (this module's
# public functions, the scalar transient step) and the SIMD lanes (``tyre_lanes``, ``mf_lanes``),
# where LLVM vectorises them across tyres. They are inlined by LLVM (``LANE_INLINE``) and take
# the packed tyre ``p`` as an array, a tuple or a ``PackedBlock`` (constant-index reads).


@njit(**FORMULA_INLINE)
def _sgn(x):
    """Sign with sgn(0) = +1 (for keeping denominators away from zero)."""
    return 1.0 if x >= 0.0 else -1.0


@njit(**FORMULA_INLINE)
def _sign(x):
    """Mathematical sign (sign(0) = 0), as in the Magic Formula's sgn(kappa_x), sgn(alpha_y)."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit(**FORMULA_INLINE)
def _nz(x):
    """x moved away from zero by _EPS, keeping its sign."""
    return x + _EPS * _sgn(x)


@njit(**FORMULA_INLINE)
def _safe(x):
    """x itself unless |x| < _TINY, then _TINY with the sign of x (a guarded denominator)."""
    return (_TINY * _sgn(x)) if abs(x) < _TINY else x


@njit(**FORMULA_INLINE)
def _clip(x, lo, hi):
    """Clamp x to [lo, hi] when the file gives that range (hi > lo), else x unchanged."""
    has = hi > lo
    y = lo if x < lo else x
    y = hi if y > hi else y
    return y if has else x


@njit(**FORMULA_INLINE)
def _min1(x):
    return 1.0 if x > 1.0 else x


@njit(**FORMULA_INLINE)
def _cos_atan(x):
    """cos(atan(x)) = 1 / sqrt(1 + x^2) (the same value, without two transcendental calls)."""
    return 1.0 / math.sqrt(1.0 + x * x)


@njit(**FORMULA_INLINE)
def _mf(b, c, d, e, x):
    """The Magic Formula sine form D sin(C atan(Bx - E(Bx - atan Bx)))."""
    bx = b * x
    return d * sin_f(c * atan_f(bx - e * (bx - atan_f(bx))))


@njit(**FORMULA_INLINE)
def _degressive(lmu):
    """MF 6.1 LMU' = A LMU / (1 + (A - 1) LMU)."""
    return _AMU * lmu / (1.0 + (_AMU - 1.0) * lmu)


@njit(**FORMULA_INLINE)
def _mf61(p):
    """Whether ``p`` is an MF 6.1 file (its equations), else PAC2002 / MF 5.2."""
    return p[L.I_FORMAT] > 0.5


@njit(**FORMULA_INLINE)
def _limit_load(p, fz):
    """(fz_eval, scale): fz limited to FZMAX (_FZ_CAP FNOMIN without it); below FZMIN evaluated
    at FZMIN and scaled by fz/FZMIN."""
    fzmin = p[L.I_FZMIN]
    fzmax = p[L.I_FZMAX] if p[L.I_FZMAX] > fzmin else _FZ_CAP * p[L.I_FNOMIN]
    fz = fzmax if fz > fzmax else fz
    below = fzmin > 0.0 and fz < fzmin
    scale = fz / fzmin if below else 1.0
    return (fzmin if below else fz), scale


@njit(**FORMULA_INLINE)
def _kxk_e(p, fz, dfz, e, mf61):
    """Longitudinal slip stiffness Kxk = Fz (PKX1 + PKX2 dfz) exp(PKX3 dfz) LKX [N] (4.E15), MF 6.1
    with the pressure factor; ``e`` = exp(PKX3 dfz), computed by the caller."""
    dpi = p[L.I_DPI]
    k = fz * (p[L.I_PKX1] + p[L.I_PKX2] * dfz) * e * p[L.I_LKX]
    return k * ((1.0 + p[L.I_PPX1] * dpi + p[L.I_PPX2] * dpi * dpi) if mf61 else 1.0)


@njit(**FORMULA_INLINE)
def _kya(p, fz, gamma, mf61):
    """Cornering stiffness Kya [N/rad], signed as in the file (4.E25; MF 6.1: with PKY4,
    PKY5, PPY1/2); both variants computed, one selected."""
    fz0p = p[L.I_FZ0P]
    dpi = p[L.I_DPI]
    den = _safe((p[L.I_PKY2] + p[L.I_PKY5] * gamma * gamma) * (1.0 + p[L.I_PPY2] * dpi))
    gy = gamma * p[L.I_LGAY]
    # the argument of the sine: PKY4 atan(Fz/Fz0'/den) (MF 6.1) or 2 atan(Fz/(PKY2 Fz0')) (PAC2002)
    u = fz / fz0p / den if mf61 else fz / _safe(p[L.I_PKY2] * fz0p)
    c = p[L.I_PKY4] if mf61 else 2.0
    s = sin_f(c * atan_f(u))
    k61 = p[L.I_PKY1] * fz0p * (1.0 + p[L.I_PPY1] * dpi) * (1.0 - p[L.I_PKY3] * abs(gamma)) * s
    k52 = p[L.I_PKY1] * fz0p * s * (1.0 - p[L.I_PKY3] * abs(gy))
    return (k61 if mf61 else k52) * p[L.I_LKY]


@njit(**FORMULA_INLINE)
def _fy_load(p, fz, dfz, gamma, lmuy, ksy, mf61):
    """Load/camber terms of pure lateral slip Fy0 (4.E19-4.E30; MF 6.1 camber path via Kyg0):
    (kya, cy, shy, svy, muy, ey_poly, ey_cam, ey_g, gs, dy, by), ``gs`` the camber of the
    combined-slip SVyk. ``ksy``: the surface's factor on the cornering stiffness."""
    dpi = p[L.I_DPI]
    kya = _kya(p, fz, gamma, mf61) * ksy
    kyap = _nz(kya)
    cy = p[L.I_PCY1] * p[L.I_LCY]
    # MF 6.1
    lmuy_v = _degressive(lmuy)
    svyg = fz * (p[L.I_PVY3] + p[L.I_PVY4] * dfz) * gamma * p[L.I_LKYC] * lmuy_v
    kyg0 = fz * (p[L.I_PKY6] + p[L.I_PKY7] * dfz) * (1.0 + p[L.I_PPY5] * dpi) * p[L.I_LKYC]
    shy61 = (p[L.I_PHY1] + p[L.I_PHY2] * dfz) * p[L.I_LHY] + (kyg0 * gamma - svyg) / kyap
    svy61 = fz * (p[L.I_PVY1] + p[L.I_PVY2] * dfz) * p[L.I_LVY] * lmuy_v + svyg
    muy61 = (
        (p[L.I_PDY1] + p[L.I_PDY2] * dfz)
        * (1.0 + p[L.I_PPY3] * dpi + p[L.I_PPY4] * dpi * dpi)
        * (1.0 - p[L.I_PDY3] * gamma * gamma)
        * lmuy
    )
    # PAC2002 / MF 5.2
    gy = gamma * p[L.I_LGAY]
    shy52 = (p[L.I_PHY1] + p[L.I_PHY2] * dfz) * p[L.I_LHY] + p[L.I_PHY3] * gy
    svy52 = (
        fz
        * ((p[L.I_PVY1] + p[L.I_PVY2] * dfz) * p[L.I_LVY] + (p[L.I_PVY3] + p[L.I_PVY4] * dfz) * gy)
        * lmuy
    )
    muy52 = (p[L.I_PDY1] + p[L.I_PDY2] * dfz) * (1.0 - p[L.I_PDY3] * gy * gy) * lmuy
    shy = shy61 if mf61 else shy52
    svy = svy61 if mf61 else svy52
    muy = muy61 if mf61 else muy52
    ey_cam = (1.0 + p[L.I_PEY5] * gamma * gamma) if mf61 else 1.0
    ey_g = (p[L.I_PEY3] + p[L.I_PEY4] * gamma) if mf61 else (p[L.I_PEY3] + p[L.I_PEY4] * gy)
    gs = gamma if mf61 else gy
    ey_poly = p[L.I_PEY1] + p[L.I_PEY2] * dfz
    dy = muy * fz
    by = kya / _nz(cy * dy)
    return kya, cy, shy, svy, muy, ey_poly, ey_cam, ey_g, gs, dy, by


@njit(**FORMULA_INLINE)
def _fy0(p, ay, kya, cy, by, dy, svy, ey_poly, ey_cam, ey_g):
    """Pure lateral slip Fy0 at ``ay`` = alpha + SHy (4.E19-4.E30)."""
    ey = _min1(ey_poly * (ey_cam - ey_g * _sign(ay)) * p[L.I_LEY])
    return _mf(by, cy, dy, ey, ay) + svy


class MfLoad(NamedTuple):
    """The terms of the Magic Formula that depend on the load, camber and friction scaling only
    (not on the slips), from :func:`load_terms` / :func:`mf_load_terms`: evaluated once per tyre
    and step, they serve every slip at that load (:func:`mf_forces_at`, :func:`mf_fx_fy_at`,
    :func:`mf_fx_fy_jac`). All floats; ``scale`` = the load scale (fz/FZMIN below FZMIN, else 1),
    0 when fz <= 0 (every force of that load is then zero)."""

    scale: float
    fz: float  # load limited to FZMIN..FZMAX
    dfz: float
    g2: float  # gamma^2 in the combined-slip B (MF 6.1), else 0
    ksx: float  # the surface's factor on Kxk (1 with "peak" friction scaling; I_SURF_KEXP)
    ksy: float  # the surface's factor on Kya
    # pure longitudinal slip (4.E9-4.E18)
    cx: float
    dx: float
    kxk: float
    bx: float
    shx: float
    svx: float
    ex_poly: float  # PEX1 + PEX2 dfz + PEX3 dfz^2
    # pure lateral slip (4.E19-4.E30)
    kya: float
    cy: float
    shy: float
    svy: float
    ey_poly: float  # PEY1 + PEY2 dfz
    ey_cam: float  # MF 6.1: 1 + PEY5 gamma^2; else 1
    ey_g: float  # PEY3 + PEY4 gamma (MF 6.1), PEY3 + PEY4 gamma LGAY (PAC2002)
    dy: float
    by: float
    # combined slip (4.E50-4.E67)
    exa: float
    dvyk0: float  # muy fz (RVY1 + RVY2 dfz + RVY3 gamma_s)
    eyk: float
    shyk: float  # RHY1 + RHY2 dfz
    # aligning moment (4.E31-4.E49, combined 4.E71-4.E78)
    kyap: float
    bt: float
    dtz: float
    dr: float
    sht: float
    et_poly: float
    et_g: float
    br: float
    s0: float
    s1: float
    # MF 6.1: Fy0 at zero camber for the moment arm
    shy0: float
    svy0: float
    ey_cam0: float
    ey_g0: float
    dy0: float
    by0: float


@njit(**FORMULA_INLINE)
def load_terms(p, fz_in, gamma, mu_x, mu_y, ksx, ksy):
    """:class:`MfLoad` at load ``fz_in``, camber ``gamma`` and friction multipliers ``mu_x``,
    ``mu_y``, with the friction scaling's factors ``ksx``, ``ksy`` on the slip stiffnesses
    (``surface_factor(p[I_SURF_KEXP], mu)``, computed by the caller: :func:`mf_load_terms`, or
    per wheel outside the lane loop, ``tyre_lanes.set_friction``)."""
    mf61 = _mf61(p)
    ok = fz_in > 0.0
    fz, scale = _limit_load(p, fz_in if ok else 1.0)
    gamma = _clip(gamma, p[L.I_CAMMIN], p[L.I_CAMMAX])
    fz0p = p[L.I_FZ0P]
    dfz = (fz - fz0p) / fz0p
    lmux = p[L.I_LMUX] * mu_x
    lmuy = p[L.I_LMUY] * mu_y
    dpi = p[L.I_DPI]
    g2 = gamma * gamma if mf61 else 0.0
    # Fx0
    gx = gamma if mf61 else gamma * p[L.I_LGAX]
    lmux_v = _degressive(lmux) if mf61 else lmux
    pres_x = (1.0 + p[L.I_PPX3] * dpi + p[L.I_PPX4] * dpi * dpi) if mf61 else 1.0
    mux = (p[L.I_PDX1] + p[L.I_PDX2] * dfz) * pres_x * (1.0 - p[L.I_PDX3] * gx * gx) * lmux
    cx = p[L.I_PCX1] * p[L.I_LCX]
    dx = mux * fz
    kxk = _kxk_e(p, fz, dfz, exp_f(p[L.I_PKX3] * dfz), mf61) * ksx
    bx = kxk / _nz(cx * dx)
    shx = (p[L.I_PHX1] + p[L.I_PHX2] * dfz) * p[L.I_LHX]
    svx = fz * (p[L.I_PVX1] + p[L.I_PVX2] * dfz) * p[L.I_LVX] * lmux_v
    ex_poly = p[L.I_PEX1] + p[L.I_PEX2] * dfz + p[L.I_PEX3] * dfz * dfz
    # Fy0
    kya, cy, shy, svy, muy, ey_poly, ey_cam, ey_g, gs, dy, by = _fy_load(
        p, fz, dfz, gamma, lmuy, ksy, mf61
    )
    # combined slip
    exa = _min1(p[L.I_REX1] + p[L.I_REX2] * dfz)
    dvyk0 = muy * fz * (p[L.I_RVY1] + p[L.I_RVY2] * dfz + p[L.I_RVY3] * gs)
    eyk = _min1(p[L.I_REY1] + p[L.I_REY2] * dfz)
    shyk = p[L.I_RHY1] + p[L.I_RHY2] * dfz
    # ---- the aligning moment's load terms ----
    r0 = p[L.I_UNLOADED_RADIUS]
    kyap = _nz(kya)
    lmuyp = _safe(lmuy)
    gz = gamma if mf61 else gamma * p[L.I_LGAZ]
    agz = abs(gz)
    qbz = p[L.I_QBZ1] + p[L.I_QBZ2] * dfz + p[L.I_QBZ3] * dfz * dfz
    # camber in Bt: QBZ4 g + QBZ5 |g| (Pacejka 2012, 4.E40) + QBZ6 g^2 (MF-Tyre 6.1 files); a
    # file gives the subset its convention uses, the others default to 0
    bt61 = qbz * (1.0 + p[L.I_QBZ4] * gz + p[L.I_QBZ5] * agz + p[L.I_QBZ6] * gz * gz)
    bt52 = qbz * (1.0 + p[L.I_QBZ4] * gz + p[L.I_QBZ5] * agz)
    bt = (bt61 if mf61 else bt52) * p[L.I_LKY] / lmuyp
    qdz = p[L.I_QDZ1] + p[L.I_QDZ2] * dfz
    dt61 = (
        fz
        * (r0 / fz0p)
        * qdz
        * (1.0 - p[L.I_PPZ1] * dpi)
        * p[L.I_LTR]
        * (1.0 + p[L.I_QDZ3] * agz + p[L.I_QDZ4] * gz * gz)
    )
    dt52 = fz * qdz * (1.0 + p[L.I_QDZ3] * gz + p[L.I_QDZ4] * gz * gz) * (r0 / fz0p) * p[L.I_LTR]
    dtz = dt61 if mf61 else dt52
    qdr = (p[L.I_QDZ6] + p[L.I_QDZ7] * dfz) * p[L.I_LRES]
    dr61 = (
        fz
        * r0
        * (
            qdr
            + (
                (p[L.I_QDZ8] + p[L.I_QDZ9] * dfz) * (1.0 + p[L.I_PPZ2] * dpi)
                + (p[L.I_QDZ10] + p[L.I_QDZ11] * dfz) * agz
            )
            * gz
            * p[L.I_LKZC]
        )
        * lmuy
    )
    dr52 = fz * (qdr + (p[L.I_QDZ8] + p[L.I_QDZ9] * dfz) * gz) * r0 * lmuy
    dr = dr61 if mf61 else dr52
    sht = p[L.I_QHZ1] + p[L.I_QHZ2] * dfz + (p[L.I_QHZ3] + p[L.I_QHZ4] * dfz) * gz
    et_poly = p[L.I_QEZ1] + p[L.I_QEZ2] * dfz + p[L.I_QEZ3] * dfz * dfz
    et_g = (p[L.I_QEZ4] + p[L.I_QEZ5] * gz) * _TWO_OVER_PI
    br = p[L.I_QBZ9] * p[L.I_LKY] / lmuyp + p[L.I_QBZ10] * by * cy
    s0 = (p[L.I_SSZ1] + (p[L.I_SSZ3] + p[L.I_SSZ4] * dfz) * gz) * r0 * p[L.I_LS]
    s1 = p[L.I_SSZ2] / fz0p * r0 * p[L.I_LS]
    # MF 6.1: the moment arm acts on Fy0 at zero camber (equal to Fy0 at gamma = 0)
    _, _, shy0, svy0, _, _, eyc0, eyg0, _, dy0, by0 = _fy_load(p, fz, dfz, 0.0, lmuy, ksy, mf61)
    sc = scale if ok else 0.0
    return MfLoad(
        sc, fz, dfz, g2, ksx, ksy, cx, dx, kxk, bx, shx, svx, ex_poly,
        kya, cy, shy, svy, ey_poly, ey_cam, ey_g, dy, by,
        exa, dvyk0, eyk, shyk,
        kyap, bt, dtz, dr, sht, et_poly, et_g, br, s0, s1,
        shy0, svy0, eyc0, eyg0, dy0, by0,
    )  # fmt: skip


@njit(cache=True, inline="always")
def surface_factor(kexp, mu):
    """The friction scaling's factor on the slip stiffnesses (and, with it, the relaxation
    lengths): ``mu**kexp`` for the surface's friction multiplier ``mu`` (``p[I_SURF_KEXP]``:
    0 "peak" -> 1, 1 "curve" -> mu, else "curve^K"; abs_gym.params.surface). The one place it is
    computed, for the scalar kernels and the lanes' inputs (``tyre_lanes.set_friction``)."""
    if kexp == 0.0:
        return 1.0
    if kexp == 1.0:
        return mu
    return mu**kexp


@njit(**FORMULA_INLINE)
def load_terms_mu(p, fz, gamma, mu_x, mu_y):
    """:func:`load_terms` with the friction scaling's factors of ``p`` (friction scaling beyond
    the peak factor, abs_gym.params.surface: the slip stiffnesses scale with mu^kexp; 0 "peak":
    D only; 1 "curve": the whole force-slip curve scales with mu)."""
    kexp = p[L.I_SURF_KEXP]
    ksx = surface_factor(kexp, mu_x)
    return load_terms(p, fz, gamma, mu_x, mu_y, ksx, surface_factor(kexp, mu_y))


@njit(cache=True)
def mf_load_terms(p, fz, gamma, mu_x, mu_y):
    """:class:`MfLoad` at load ``fz``, camber ``gamma`` and friction scalings ``mu_x, mu_y``
    (:func:`load_terms_mu`)."""
    return load_terms_mu(as_block(p), fz, gamma, mu_x, mu_y)


@njit(**FORMULA_INLINE)
def fx_fy_at(p, ld, kappa, alpha):
    """(fx, fy) of :func:`mf_forces` at the load terms ``ld`` (:func:`_slip_core`)."""
    fx, fy, _, _, _, _, _, _, _, _ = _slip_core(p, ld, kappa, alpha)
    return fx * ld.scale, fy * ld.scale


@njit(**FORMULA_INLINE)
def fx_at(p, ld, kappa, alpha):
    """Fx of :func:`mf_fx_fy_at` (the Newton solves of the modified string need one force)."""
    fx, _ = fx_fy_at(p, ld, kappa, alpha)
    return fx


@njit(**FORMULA_INLINE)
def fy_at(p, ld, kappa, alpha):
    """Fy of :func:`mf_fx_fy_at`."""
    _, fy = fx_fy_at(p, ld, kappa, alpha)
    return fy


@njit(**FORMULA_INLINE)
def forces_at(p, ld, kappa, alpha):
    """(fx, fy, mz) of :func:`mf_forces` at the load terms ``ld``."""
    mf61 = _mf61(p)
    fx, fy, _, _, _, _, gyk, svyk, kappa, alpha = _slip_core(p, ld, kappa, alpha)
    # aligning moment (4.E31-4.E49, combined 4.E71-4.E78); MF 6.1: the moment arm acts on Fy
    # at zero camber
    fy0g0 = _fy0(
        p, alpha + ld.shy0, ld.kya, ld.cy, ld.by0, ld.dy0, ld.svy0, ld.ey_poly, ld.ey_cam0,
        ld.ey_g0,
    )  # fmt: skip
    fyp = gyk * fy0g0 if mf61 else fy - svyk
    alphat = alpha + ld.sht
    alphar = alpha + ld.shy + ld.svy / ld.kyap
    ct = p[L.I_QCZ1]
    et = _min1(ld.et_poly * (1.0 + ld.et_g * atan_f(ld.bt * ct * alphat)))
    kr = ld.kxk / ld.kyap * kappa
    ateq = math.sqrt(alphat * alphat + kr * kr) * _sgn(alphat)
    areq = math.sqrt(alphar * alphar + kr * kr) * _sgn(alphar)
    ca = cos_f(alpha)
    bta = ld.bt * ateq
    t = ld.dtz * cos_f(ct * atan_f(bta - et * (bta - atan_f(bta)))) * ca
    mzr = ld.dr * _cos_atan(ld.br * areq) * ca
    s = ld.s0 + ld.s1 * fy
    mz = -t * fyp + mzr + s * fx
    sc = ld.scale
    return fx * sc, fy * sc, mz * sc


@njit(cache=True)
def mf_fx_fy_at(p, ld, kappa, alpha):
    """(fx, fy) of :func:`mf_forces` at the load terms ``ld`` (same operations)."""
    return fx_fy_at(as_block(p), ld, kappa, alpha)


@njit(cache=True)
def mf_forces_at(p, ld, kappa, alpha):
    """(fx, fy, mz) of :func:`mf_forces` at the load terms ``ld`` (same operations)."""
    return forces_at(as_block(p), ld, kappa, alpha)


@njit(cache=True)
def mf_fx_fy(p, fz, kappa, alpha, gamma, mu_x, mu_y):
    """(fx, fy) of :func:`mf_forces` (the same operations, bit-identical) without the moment."""
    pb = as_block(p)
    return fx_fy_at(pb, mf_load_terms(pb, fz, gamma, mu_x, mu_y), kappa, alpha)


@njit(cache=True)
def mf_forces(p, fz, kappa, alpha, gamma, mu_x, mu_y):
    """Combined-slip steady-state forces and aligning moment (fx, fy, mz) [N, N, N m], ISO-W.

    Pure slip Fx0, Fy0, Mz0 with load (dfz) and camber dependence and all scaling factors, and the
    combined-slip weighting functions Gxa, Gyk and the kappa-induced side force SVyk (PAC2002 /
    MF 5.2, 4.E50-4.E67; MF 6.1 with RBX3, RBY4). ``mu_x``, ``mu_y`` multiply LMUX, LMUY.
    ``fz <= 0`` returns zeros. See the module docstring for limits and conventions.
    ``mf_fx_fy`` returns the forces alone; ``mf_load_terms`` + ``mf_forces_at`` split off the
    slip-independent part (same operations, bit-identical).
    """
    pb = as_block(p)
    return forces_at(pb, mf_load_terms(pb, fz, gamma, mu_x, mu_y), kappa, alpha)


@entry(cache=True)
def mf_slip_stiffness(p, fz):
    """Longitudinal slip stiffness Kxk = dFx0/dkappa at kappa = -SHx [N] (4.E15).

    Same load limits as :func:`mf_forces` (scaled by fz/FZMIN below FZMIN); 0 for fz <= 0.
    """
    if not fz > 0.0:
        return 0.0
    pb = as_block(p)  # the helpers' specialisations of the step's Magic Formula (compile time)
    fz, scale = _limit_load(pb, fz)
    dfz = (fz - pb[L.I_FZ0P]) / pb[L.I_FZ0P]
    return _kxk_e(pb, fz, dfz, exp_f(pb[L.I_PKX3] * dfz), _mf61(pb)) * scale


@entry(cache=True)
def mf_cornering_stiffness(p, fz, gamma):
    """Cornering stiffness Kya = dFy0/dalpha [N/rad], signed as in the file (4.E25).

    Negative for the PAC2002 sample (positive alpha gives negative Fy). Same limits as
    :func:`mf_forces`; 0 for fz <= 0.
    """
    if not fz > 0.0:
        return 0.0
    pb = as_block(p)  # as mf_slip_stiffness
    fz, scale = _limit_load(pb, fz)
    gamma = _clip(gamma, pb[L.I_CAMMIN], pb[L.I_CAMMAX])
    return _kya(pb, fz, gamma, _mf61(pb)) * scale


@njit(**FORMULA_INLINE)
def relaxation_load(p, fz):
    """(fz, dfz): fz limited to [FZMIN, FZMAX] for the relaxation lengths and carcass
    stiffnesses (FZMIN, or 1 % of FNOMIN when the file has no FZMIN, also for fz <= 0; FZMAX, or
    _FZ_CAP FNOMIN), dfz = (fz - Fz0')/Fz0'."""
    fzmin = p[L.I_FZMIN] if p[L.I_FZMIN] > 0.0 else 0.01 * p[L.I_FNOMIN]
    fz = fz if fz > fzmin else fzmin
    fzmax = p[L.I_FZMAX] if p[L.I_FZMAX] > fzmin else _FZ_CAP * p[L.I_FNOMIN]
    fz = fzmax if fz > fzmax else fz
    fz0p = p[L.I_FZ0P]
    return fz, (fz - fz0p) / fz0p


@njit(**FORMULA_INLINE)
def carcass(p, dfz):
    """(Cx, Cy) [N/m] at the limited load's ``dfz`` (:func:`relaxation_load`; see
    :func:`mf_carcass_stiffness`)."""
    mf61 = _mf61(p)
    dpi = p[L.I_DPI]
    cx = p[L.I_LONGITUDINAL_STIFFNESS]
    cy = p[L.I_LATERAL_STIFFNESS]
    fcx = (1.0 + p[L.I_PCFX1] * dfz + p[L.I_PCFX2] * dfz * dfz) * (1.0 + p[L.I_PCFX3] * dpi)
    fcy = (1.0 + p[L.I_PCFY1] * dfz + p[L.I_PCFY2] * dfz * dfz) * (1.0 + p[L.I_PCFY3] * dpi)
    return (cx * fcx if mf61 else cx), (cy * fcy if mf61 else cy)


@entry(cache=True)
def mf_carcass_stiffness(p, fz):
    """Carcass stiffnesses (cx, cy) [N/m] at load ``fz``.

    MF 6.1 files (Besselink, Schmeitz & Pacejka 2010, "An improved Magic Formula/Swift tyre model
    that can handle inflation pressure changes", eqs 17-18; as MFeval computes them)::

        Cx = LONGITUDINAL_STIFFNESS (1 + PCFX1 dfz + PCFX2 dfz^2) (1 + PCFX3 dpi)
        Cy = LATERAL_STIFFNESS      (1 + PCFY1 dfz + PCFY2 dfz^2) (1 + PCFY3 dpi)

    with dfz = (Fz - Fz0')/Fz0', Fz0' = FNOMIN LFZO (the dfz of the force equations) and
    dpi = (INFLPRES - NOMPRES)/NOMPRES. PCF* default to 0 (stiffness independent of load and
    pressure). PAC2002 / MF 5.2 files have no such terms: the file's values at every load.
    ``fz`` is limited as in :func:`mf_relaxation_lengths`. When the file lacks the stiffnesses
    the reader fills MFeval's defaults (3e5, 1e5 N/m), which are the ``Cx``/``Cy`` columns of
    the reference data.
    """
    pb = as_block(p)
    _, dfz = relaxation_load(pb, fz)
    return carcass(pb, dfz)


@njit(**FORMULA_INLINE)
def relaxation_lengths(p, fz, gamma):
    """(sigma_kappa, sigma_alpha) of :func:`mf_relaxation_lengths` (the file's, without
    the friction scaling or a floor)."""
    fz, dfz = relaxation_load(p, fz)
    gamma = _clip(gamma, p[L.I_CAMMIN], p[L.I_CAMMAX])
    has_pt = p[L.I_HAS_PT] > 0.5
    mf61 = _mf61(p)
    fz0 = p[L.I_FNOMIN]
    r0 = p[L.I_UNLOADED_RADIUS]
    lfzo = p[L.I_LFZO]
    # one exp: exp(-PTX3 dfz) (eq 9) or exp(PKX3 dfz) of Kxk (eq 15)
    e = exp_f(-p[L.I_PTX3] * dfz if has_pt else p[L.I_PKX3] * dfz)
    # eq (9), with exp(-PTX3 dfz) (see mf_relaxation_lengths)
    sk_pt = fz * (p[L.I_PTX1] + p[L.I_PTX2] * dfz) * e * (r0 / fz0) * p[L.I_LSGKP]
    # eq (10), with sin(2 atan u) = 2 u / (1 + u^2) (an exact identity)
    u = fz / _safe(p[L.I_PTY2] * fz0 * lfzo)
    sa_pt = (
        p[L.I_PTY1]
        * (2.0 * u / (1.0 + u * u))
        * (1.0 - p[L.I_PKY3] * abs(gamma))
        * r0
        * lfzo
        * p[L.I_LSGAL]
    )
    # eqs (15), (18): sigma = slip stiffness / carcass stiffness
    cx, cy = carcass(p, dfz)
    sk61 = abs(_kxk_e(p, fz, dfz, e, mf61) / _safe(cx))
    sa61 = abs(_kya(p, fz, gamma, mf61) / _safe(cy))
    return (sk_pt if has_pt else sk61), (sa_pt if has_pt else sa61)


@entry(cache=True)
def mf_relaxation_lengths(p, fz, gamma):
    """Relaxation lengths (sigma_kappa, sigma_alpha) [m].

    Files with PTX/PTY (PAC2002, MF 5.2), eqs (9)-(10) as in the PAC2002 documentation and MFeval::

        sigma_kappa = Fz (PTX1 + PTX2 dfz) exp(-PTX3 dfz) (R0 / Fz0) LSGKP
        sigma_alpha = PTY1 sin(2 atan(Fz / (PTY2 Fz0 LFZO))) (1 - PKY3 |gamma|) R0 LFZO LSGAL

    Deviation: the paper's eq (9) prints exp(+PTX3 dfz); the PAC2002 documentation and MFeval
    (the reference data) use exp(-PTX3 dfz), which we follow. Here Fz0 = FNOMIN. On the default
    tyre (FNOMIN 4850 N, PTX3 0.56626) that makes sigma_kappa exp(-2 PTX3 dfz) = 1.37-1.95 times
    the printed form's at 3500-2000 N (1.0 at FNOMIN, 0.61 at 7000 N).
    MF 6.1 files (no PTX/PTY): sigma_kappa = |Kxk / Cx|, sigma_alpha = |Kya / Cy| (eqs 15, 18)
    with the load- and pressure-dependent carcass stiffnesses of :func:`mf_carcass_stiffness`
    (Besselink et al. 2010, eq 19). Camber enters sigma_alpha through (1 - PKY3 |gamma|) and
    Kya; the vehicle always passes gamma = 0 (no kinematic camber), the rig any gamma.

    The lengths are evaluated at fz limited to [FZMIN, FZMAX] (FZMIN, or 1 % of FNOMIN when the
    file has no FZMIN, also for fz <= 0), so they stay positive for every load: the transient
    models divide by them.
    """
    return relaxation_lengths(as_block(p), fz, gamma)


@njit(**FORMULA_INLINE)
def mf_vertical_stiffness(p):
    """Vertical stiffness cz [N/m]: VERTICAL_STIFFNESS (MF 6.1: times 1 + PFZ1 dpi)."""
    return p[L.I_VERTICAL_STIFFNESS] * ((1.0 + p[L.I_PFZ1] * p[L.I_DPI]) if _mf61(p) else 1.0)


@entry(cache=True)
def mf_unloaded_radius(p):
    """Unloaded (free) radius r0 [m]: UNLOADED_RADIUS."""
    return p[L.I_UNLOADED_RADIUS]


@njit(cache=True)
def mf_effective_radius(p, fz):
    """Effective rolling radius re [m] (PAC2002 form, deflection from the vertical stiffness)::

        re = R0 - (Fz0 / Cz) (DREFF atan(BREFF Fz / Fz0) + FREFF Fz / Fz0)

    with Fz0 = FNOMIN, Cz = :func:`mf_vertical_stiffness` (the normalised deflection rho / rho_Fz0
    equals Fz / Fz0 for a linear vertical spring). fz < 0 is taken as 0 (re = R0). Speed terms of
    the free radius (Q_RE0, Q_V1) are not modelled.
    """
    fz0 = p[L.I_FNOMIN]
    cz = _safe(mf_vertical_stiffness(p))
    r0 = p[L.I_UNLOADED_RADIUS]
    return effective_radius(r0, fz0, cz, p[L.I_DREFF], p[L.I_BREFF], p[L.I_FREFF], fz)


@njit(**FORMULA_INLINE)
def effective_radius(r0, fz0, cz, dreff, breff, freff, fz):
    """:func:`mf_effective_radius` from the file's values (``cz`` the guarded vertical
    stiffness), for kernels that hold them as scalars."""
    rho = (0.0 if fz < 0.0 else fz) / fz0
    return r0 - (fz0 / cz) * (dreff * atan_f(breff * rho) + freff * rho)


@entry(cache=True)
def mf_peak_friction(p, fz, mu_x, mu_y):
    """Peak pure-slip friction coefficients (max |Fx0|/Fz over kappa, max |Fy0|/Fz over alpha).

    Evaluated with :func:`mf_forces` at gamma = 0 (alpha = 0 for Fx, where Gxa = 1; kappa = 0 for
    Fy, where Gyk = 1 and SVyk = 0) over the file's slip ranges (|kappa| <= 1.5 and
    |alpha| <= pi/2 when it gives none): a 601-point grid, then a golden-section refinement of
    every local maximum of the grid (braking and driving peaks). Used by
    :func:`abs_gym.params.surface.friction_scale`.
    """
    if not fz > 0.0:
        return 0.0, 0.0
    out = np.zeros(2)
    n = 601
    f = np.empty(n)
    gr = 0.5 * (math.sqrt(5.0) - 1.0)
    for axis in range(2):
        if axis == 0:
            lo, hi = p[L.I_KPUMIN], p[L.I_KPUMAX]
            if not hi > lo:
                lo, hi = -1.5, 1.5
        else:
            lo, hi = p[L.I_ALPMIN], p[L.I_ALPMAX]
            if not hi > lo:
                lo, hi = -_HALF_PI, _HALF_PI
        h = (hi - lo) / (n - 1)
        best = 0.0
        for i in range(n):
            f[i] = _abs_force(p, fz, lo + i * h, axis, mu_x, mu_y)
            best = max(best, f[i])
        for i in range(n):
            left = f[i - 1] if i > 0 else -1.0
            right = f[i + 1] if i < n - 1 else -1.0
            if not (f[i] >= left and f[i] >= right):
                continue
            a = lo + max(i - 1, 0) * h
            b = lo + min(i + 1, n - 1) * h
            c = b - gr * (b - a)
            d = a + gr * (b - a)
            fc = _abs_force(p, fz, c, axis, mu_x, mu_y)
            fd = _abs_force(p, fz, d, axis, mu_x, mu_y)
            for _ in range(60):
                if fc > fd:
                    b, d, fd = d, c, fc
                    c = b - gr * (b - a)
                    fc = _abs_force(p, fz, c, axis, mu_x, mu_y)
                else:
                    a, c, fc = c, d, fd
                    d = a + gr * (b - a)
                    fd = _abs_force(p, fz, d, axis, mu_x, mu_y)
            best = max(best, fc, fd)
        out[axis] = best / fz
    return out[0], out[1]


@njit(cache=True)
def _abs_force(p, fz, x, axis, mu_x, mu_y):
    """|Fx0| at kappa = x (axis 0) or |Fy0| at alpha = x (axis 1), camber 0 (the forces of
    :func:`mf_forces`; the moment is not needed)."""
    if axis == 0:
        fx, _fy = mf_fx_fy(p, fz, x, 0.0, 0.0, mu_x, mu_y)
        return abs(fx)
    _fx, fy = mf_fx_fy(p, fz, 0.0, x, 0.0, mu_x, mu_y)
    return abs(fy)


# ---- analytic slip partials (the Jacobians of the transient models) ------------------------


@njit(**FORMULA_INLINE)
def _mf_d(b, c, d, e, x):
    """The Magic Formula sine form and its derivative in x (E held: it is piecewise constant).

    y = D sin(C atan(t)), t = Bx - E(Bx - atan Bx); dy/dx = D C cos(C atan t) / (1 + t^2)
    B (1 - E + E / (1 + (Bx)^2)). The value is bit for bit that of :func:`_mf`."""
    bx = b * x
    t = bx - e * (bx - atan_f(bx))
    s, co = sincos_f(c * atan_f(t))
    return d * s, d * c * co / (1.0 + t * t) * b * (1.0 - e + e / (1.0 + bx * bx))


@njit(**FORMULA_INLINE)
def _g_d(b, c, e, xs):
    """The weighting-function shape cos(C atan(B xs - E(B xs - atan B xs))) (4.E52, 4.E60)
    and its derivative in z = b xs."""
    z = b * xs
    t = z - e * (z - atan_f(z))
    s, co = sincos_f(c * atan_f(t))
    return co, -s * c / (1.0 + t * t) * (1.0 - e + e / (1.0 + z * z))


@njit(**FORMULA_INLINE)
def _slip_core(p, ld, kappa, alpha):
    """The slip-dependent part of the Magic Formula at the load terms ``ld``, once for every
    caller: the unscaled combined-slip (fx, fy), their analytic slip partials (dfx/dkappa,
    dfx/dalpha, dfy/dkappa, dfy/dalpha), the weight Gyk and SVyk of the moment, and the limited
    slips. :func:`fx_fy_at`, :func:`forces_at` and :func:`fx_fy_jac` all take their forces from
    here, so they are the same bits in every kernel (LLVM removes what a caller does not use).

    Formulas: PAC2002 4.E9-4.E30 and the combined-slip weights 4.E50-4.E67; the partials are the
    analytic derivatives of those formulas, with the curvature factors E (piecewise constant in
    the sign of the slip) held and zero derivative where the slip is clipped to the file's range
    (as a one-sided difference there would give)."""
    kk = _clip(kappa, p[L.I_KPUMIN], p[L.I_KPUMAX])
    aa = _clip(alpha, p[L.I_ALPMIN], p[L.I_ALPMAX])
    dk_in = 1.0 if kk == kappa else 0.0
    da_in = 1.0 if aa == alpha else 0.0
    # pure longitudinal slip Fx0(kappa)
    kx = kk + ld.shx
    ex = _min1(ld.ex_poly * (1.0 - p[L.I_PEX4] * _sign(kx)) * p[L.I_LEX])
    fx0, dfx0 = _mf_d(ld.bx, ld.cx, ld.dx, ex, kx)
    fx0 += ld.svx
    # Gxa(kappa, alpha): B_xa depends on kappa
    r2 = p[L.I_RBX2] * kk
    bxa = (p[L.I_RBX1] + p[L.I_RBX3] * ld.g2) * _cos_atan(r2) * p[L.I_LXAL]
    dbxa = -bxa * p[L.I_RBX2] * r2 / (1.0 + r2 * r2)
    rcx = p[L.I_RCX1]
    rhx1 = p[L.I_RHX1]
    xs_x = aa + rhx1
    n_x, dn_x = _g_d(bxa, rcx, ld.exa, xs_x)
    g0x, dg0x = _g_d(bxa, rcx, ld.exa, rhx1)
    g0x = _safe(g0x)
    gxa = n_x / g0x
    dgxa_db = (dn_x * xs_x * g0x - n_x * dg0x * rhx1) / (g0x * g0x)
    fx = gxa * fx0
    dfx_dk = (dgxa_db * dbxa * fx0 + gxa * dfx0) * dk_in
    dfx_da = dn_x * bxa / g0x * fx0 * da_in
    # pure lateral slip Fy0(alpha)
    ay = aa + ld.shy
    ey = _min1(ld.ey_poly * (ld.ey_cam - ld.ey_g * _sign(ay)) * p[L.I_LEY])
    fy0, dfy0 = _mf_d(ld.by, ld.cy, ld.dy, ey, ay)
    fy0 += ld.svy
    # SVyk(kappa, alpha)
    r4 = p[L.I_RVY4] * aa
    dvyk = ld.dvyk0 * _cos_atan(r4)
    ddvyk = -dvyk * p[L.I_RVY4] * r4 / (1.0 + r4 * r4)
    r6 = p[L.I_RVY6] * kk
    s5, c5 = sincos_f(p[L.I_RVY5] * atan_f(r6))
    dsvyk_k = c5 * p[L.I_RVY5] * p[L.I_RVY6] / (1.0 + r6 * r6)
    lvyka = p[L.I_LVYKA]
    svyk = dvyk * s5 * lvyka
    # Gyk(kappa, alpha): B_yk depends on alpha
    ra = p[L.I_RBY2] * (aa - p[L.I_RBY3])
    byk = (p[L.I_RBY1] + p[L.I_RBY4] * ld.g2) * _cos_atan(ra) * p[L.I_LYKA]
    dbyk = -byk * p[L.I_RBY2] * ra / (1.0 + ra * ra)
    rcy = p[L.I_RCY1]
    xs_y = kk + ld.shyk
    n_y, dn_y = _g_d(byk, rcy, ld.eyk, xs_y)
    g0y, dg0y = _g_d(byk, rcy, ld.eyk, ld.shyk)
    g0y = _safe(g0y)
    gyk = n_y / g0y
    dgyk_db = (dn_y * xs_y * g0y - n_y * dg0y * ld.shyk) / (g0y * g0y)
    fy = gyk * fy0 + svyk
    dfy_dk = (dn_y * byk / g0y * fy0 + dvyk * dsvyk_k * lvyka) * dk_in
    dfy_da = (dgyk_db * dbyk * fy0 + gyk * dfy0 + ddvyk * s5 * lvyka) * da_in
    return fx, fy, dfx_dk, dfx_da, dfy_dk, dfy_da, gyk, svyk, kk, aa


@njit(**FORMULA_INLINE)
def fx_fy_jac(p, ld, kappa, alpha):
    """(fx, fy, dfx/dkappa, dfx/dalpha, dfy/dkappa, dfy/dalpha) at the load terms ``ld``: the
    forces of :func:`mf_fx_fy_at` and their analytic slip partials (:func:`_slip_core`), the
    Jacobians of the transient models (they replace finite differences)."""
    fx, fy, dxk, dxa, dyk, dya, _, _, _, _ = _slip_core(p, ld, kappa, alpha)
    sc = ld.scale
    return fx * sc, fy * sc, dxk * sc, dxa * sc, dyk * sc, dya * sc


@njit(cache=True)
def mf_fx_fy_jac(p, ld, kappa, alpha):
    """:func:`fx_fy_jac` (the forces of :func:`mf_fx_fy_at` and their analytic slip
    partials)."""
    return fx_fy_jac(as_block(p), ld, kappa, alpha)
