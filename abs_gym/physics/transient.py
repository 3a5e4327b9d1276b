"""The three transient single-point-contact tyre models of the paper (section 4), numba kernels.

Models (``model`` argument, = ``TyreModel.code``):

``MODEL_STRETCHED_STRING = 0``  eqs (7)-(12), load-dependent relaxation lengths (eqs 9-10).
``MODEL_MODIFIED_STRING = 1``   eqs (13)-(20), slip-dependent relaxation lengths sigma* (14), (17).
``MODEL_CONTACT_MASS = 2``      eqs (24)-(35), contact mass on carcass spring/damper.

Conventions (docs/architecture.md): ISO-W wheel axes (x forward, y left, z up). Inputs ``uw``,
``vw`` are the wheel-centre velocities along wheel x and ISO-W y, ``vsx = uw - re*omega`` (eq 30),
``vsy = vw`` (eq 31), ``fz >= 0``. Kinematic slips kappa = -vsx/|uw| (eq 32, negative when
braking) and tan(alpha) = vsy/|uw| (eq 33, positive alpha gives negative Fy). The paper writes the
right-hand sides of the lateral eqs (13) (|U_w| alpha = -V_sy) and (27) (-V_sy*, and |V_w| instead
of |U_w|) with the opposite sign to eqs (7) and (33); the longitudinal eqs (8), (16) (|U_w| kappa =
-V_sx) and (26) (-V_sx*) agree with eq (32) and are used as printed. Here every relaxation
equation is written so that in steady state the transient slip equals the kinematic slip of eqs
(32)-(33):

    sigma_kappa du1/dt + |U| u1 = -sigma_kappa V_sx        eq (8)  (and (16) with sigma*, as printed)
    sigma_alpha dv1/dt + |U| v1 = +sigma_alpha V_sy        eq (7)  (and (13) with sigma*, sign of (7))
    sigma_c dkappa'/dt + |U| kappa' = -V_sx*                eq (26), as printed
    sigma_c d(tan alpha')/dt + |U| tan alpha' = +V_sy*      eq (27), sign of (33), |U_w| as in (26)

Camber: the models take a camber ``gamma`` (eq (10)'s (1 - PKY3 |gamma|) in sigma_alpha, the
Magic Formula's camber terms in eq (22)), but the vehicle (``abs_gym.physics.integrate``) always
passes gamma = 0 -- no kinematic camber is modelled -- so those camber terms never act in a
simulation; only the single-wheel rig (``run_rig(..., gamma=...)``) exercises them.

The factor sign(U_w) of eq (11) is omitted: with eq (8) as written, u1/sigma_kappa already equals
kappa of eq (32) in steady state for either direction of travel; the factor would reverse the slip
when reversing and zero it at standstill.

State layout (``N_TYRE_STATE = 6`` slots per tyre):

* string models: ``[u1, v1, 0, 0, 0, 0]`` (deflections of the string's contact point) [m];
* contact mass: ``[u, v, vsx_c, vsy_c, kappa_c, tan_alpha_c]``: carcass deflections [m], slip
  velocities of the contact mass V_sx*, V_sy* [m/s], transient slip kappa' [-] and tan(alpha') [-]
  (the slot ``S_ALPHA_C`` holds tan(alpha'), which equals alpha' for small angles; the Magic
  Formula is evaluated at alpha' = atan(slot), as eq (12) does for the strings).

Forces: the Magic Formula (``mf_forces``, combined slip, surface multipliers ``mu_x``, ``mu_y``)
at the transient slips (eqs 21-23). Returned forces are those **on the rim** (ISO-W):
string models: the MF force at the transient slip (the contact point is massless, so the carcass
spring transmits it) plus the low-speed carcass damping below; contact mass: eqs (34)-(35),
``F_xa = c_cx du/dt + k_cx u``, ``F_ya = c_cy dv/dt + k_cy v``; Mz always the MF moment at the
transient slip.

Modified string, eq (17)/(14) as used here. sigma* depends on the transient slip and force it
produces, so eqs (17) and (20) are implicit in kappa' (an algebraic loop whose fixed point is not
unique beyond the force peak -- the "not numerically very stable" remark of the paper). We
evaluate sigma* at the linear string's transient slip x = u1/sigma_kappa0 (eq 11, one fixed-point
pass from the stretched string):

    F' = F_MF(x, atan y)                    x = u1/sigma_kappa0,  y = v1/sigma_alpha0
    sigma_kappa* = sigma_kappa0 (|F_x'| + C_Fkappa eps_F) / (C_Fkappa (|x| + eps_F))     eq (17)
    sigma_alpha* = sigma_alpha0 (|F_y'| + C_Falpha eps_F) / (C_Falpha (|y| + eps_F))     eq (14)
    kappa' = u1/sigma_kappa*  (20),   tan alpha' = v1/sigma_alpha*  (19)

which makes kappa'(u1) explicit and monotone increasing (for a force curve below its initial
tangent), hence unique and well posed; in steady state kappa' = kappa exactly, so the force is the
steady-state MF force, and sigma* shrinks as the force saturates (large slip or low friction).
sigma_kappa0, sigma_alpha0 are the load-dependent relaxation lengths of eqs (9)-(10)
(``mf_relaxation_lengths``, eq (9) with exp(-PTX3 dfz) as in PAC2002, see there; for MF 6.1 files
eqs (15), (18) with the load- and pressure-dependent carcass stiffness Cx(Fz), Cy(Fz) of
``mf_carcass_stiffness``), C_Fkappa = Kxk and C_Falpha = |Kya| at the current load.

Two alternatives (``TransientParams.sigma_star``, ``q[Q_SIGMA_STAR]``): ``"implicit"`` (1), the
exact fixed point sigma*(kappa') kappa' = u1 with the force at kappa' itself (safeguarded Newton,
first root from zero; past the maximum of sigma* kappa' there is no stable steady state, see
tests/test_sigma_star.py), and ``"kinematic"`` (2), sigma* at the kinematic slip of eqs (32)-(33)
and its steady-state force (slips limited to +-KIN_SLIP_MAX so that they exist at |U| -> 0), for
which eq (16) is linear in u1 for given inputs and is stepped exactly like the stretched string.

Contact mass: eqs (24)-(29) as the paper writes them, m_c dV_s*/dt = F(kappa', alpha') - c du/dt
- k u with du/dt = V_sx* - V_sx (k, c from ``q``; for an MF 6.1 file whose carcass comes from the
file, ``q[Q_K_LOAD]``, k = Cx(Fz), Cy(Fz) at the current load, the carcass of the strings'
relaxation lengths, and c in proportion when it is the default damp_residual k): the contact mass is tread material in contact, whose ground
velocity is its slip velocity V_s*. The rim force (34)-(35) includes the carcass damper, so an
idealised step of the wheel's slip velocity (impossible with a real wheel inertia) gives a force
jump c dV_sx and a short overshoot that may exceed the friction limit; with a wheel it does not. sigma_c defaults to the half contact length a(Fz) of the MF 6.1 contact
model, a = r0 (q_ra2 rho/r0 + q_ra1 sqrt(rho/r0)), rho = Fz/c_z (see
``abs_gym.params.transient``).

Vanishing speed (no division by zero, no NaN, no spurious force):

* every relaxation equation is used in the form ``ds/dt = rate_input - |U| s / sigma`` where
  |U| multiplies the state and never divides it; at |U| = 0 the deflection simply integrates the
  slip velocity (a standing tyre keeps its deflection and hence its static force; with zero slip
  velocity and zero initial state the force stays exactly zero);
* relaxation lengths are floored at ``SIGMA_MIN`` (small loads) so that u1/sigma stays finite;
* the string models have no physical carcass damper, so their wheel-tyre mode would be undamped at
  standstill. Below ``v_low`` (VXLOW of PAC2002) they get a carcass damper of time constant
  ``tau_d = damp_vlow`` faded in with w = 0.5 (1 + cos(pi |U|/v_low)) as PAC2002 fades its
  low-speed damping, added to the transient slip at which the Magic Formula is evaluated:
  kappa' + w tau_d (du1/dt)/sigma_kappa0, tan alpha' + w tau_d (dv1/dt)/sigma_alpha0 -- for small
  slip a damper c_low = w damp_vlow C (C = Kxk/sigma_kappa0, |Kya|/sigma_alpha0, the carcass
  stiffness of eqs (15)/(18)) parallel to the carcass spring, and bounded by the friction limit
  when the contact slides (a wheel spinning at standstill). It acts only on the deflection rate,
  so it adds no force in steady state; ``transient_slips`` returns the slips with this term;
* the Magic Formula's zero-slip offsets (PHX/PVX/PHY/PVY shifts, residual torque: conicity and
  ply-steer, rolling effects) are faded out below ``v_low`` with the same weight,
  F = MF(kappa', alpha') - w MF(0, 0), so an undeflected standing tyre has exactly zero force;
  above ``v_low`` the steady state is the plain Magic Formula;
* ``mf_forces`` limits the slips to the file's KPUMIN..KPUMAX / ALPMIN..ALPMAX, so a wheel
  spinning at standstill (deflection growing without bound, as in the models) gives the
  saturated, finite sliding force;
* a wheel with ``fz <= 0`` (lifted) transmits no force and its states relax to zero with time
  constant ``TAU_AIR``.

Time stepping (``tyre_step``, inputs held constant over ``dt``):

* stretched string: exact exponential integration of the linear eqs (7)-(8),
  ``u1(t+dt) = u1 e^{-a dt} + (-V_sx) dt phi1(a dt)``, a = |U|/sigma, phi1(z) = (1 - e^{-z})/z
  (series near 0): exact, unconditionally stable, finite at |U| = 0;
* modified string: exponential Rosenbrock-Euler on each deflection with the local rate
  a = |U| d kappa'/d u1 (analytic, from the MF partials of ``mf_fx_fy_jac``): unconditionally
  stable, exact for the linear string;
* contact mass: the 6-state system is stiff (m_c ~ 1 kg on k_c ~ 1e5 N/m, sigma_c/|U| ~ ms, the
  contact 'spring' C_Fkappa/sigma_c at standstill): two-stage L-stable linearly implicit
  Rosenbrock method ROS2 (gamma = 1 + 1/sqrt 2; Verwer, Spee, Blom & Hundsdorfer 1999, SIAM J.
  Sci. Comput. 20(4)) with the exact Jacobian of eqs (24)-(29) (analytic Magic Formula partials,
  ``mf_fx_fy_jac``) and its linear systems solved by block elimination to 2 x 2; second order.

The returned rim forces are evaluated at the new state (with the inputs of the step), which is what
the semi-implicit wheel update of the vehicle and the rig use.
"""

from __future__ import annotations

import math

import numpy as np

from abs_gym.physics.fastmath import FORMULA_INLINE, atan_f, exp_f
from abs_gym.physics.jit import njit
from abs_gym.physics.magic_formula import (
    as_block,
    carcass,
    forces_at,
    fx_at,
    fx_fy_at,
    fx_fy_jac,
    fy_at,
    load_terms_mu,
    mf_vertical_stiffness,
    relaxation_lengths,
    relaxation_load,
)
from abs_gym.physics.tyre_layout import (
    I_ALPMAX,
    I_ALPMIN,
    I_KPUMAX,
    I_KPUMIN,
    I_SURF_KEXP,
    I_SURF_SIGMA,
    I_UNLOADED_RADIUS,
)

__all__ = [
    "MODEL_CONTACT_MASS",
    "MODEL_MODIFIED_STRING",
    "MODEL_STRETCHED_STRING",
    "N_MODELS",
    "N_TYRE_STATE",
    "contact_half_length",
    "transient_slips",
    "tyre_init",
    "tyre_rhs",
    "tyre_step",
    "tyre_step_slips",
]

# ---- model codes (= TyreModel.code) ----------------------------------------------------------
MODEL_STRETCHED_STRING = 0
MODEL_MODIFIED_STRING = 1
MODEL_CONTACT_MASS = 2
N_MODELS = 3

# ---- state layout ------------------------------------------------------------------------------
N_TYRE_STATE = 6
S_U1 = 0  # string models: longitudinal deflection u1 [m]
S_V1 = 1  # string models: lateral deflection v1 [m]
S_U = 0  # contact mass: longitudinal carcass deflection u [m]
S_V = 1  # contact mass: lateral carcass deflection v [m]
S_VSX_C = 2  # contact mass: longitudinal slip velocity of the contact mass V_sx* [m/s]
S_VSY_C = 3  # contact mass: lateral slip velocity of the contact mass V_sy* [m/s]
S_KAPPA_C = 4  # contact mass: transient longitudinal slip kappa' [-]
S_ALPHA_C = 5  # contact mass: tan(alpha') [-]

# ---- layout of q = TransientParams.pack(tyre_params) -------------------------------------------
Q_M_C = 0  # contact mass m_c [kg]
Q_K_CX = 1  # longitudinal carcass stiffness k_cx [N/m]
Q_K_CY = 2  # lateral carcass stiffness k_cy [N/m]
Q_C_CX = 3  # longitudinal carcass damping c_cx [N s/m]
Q_C_CY = 4  # lateral carcass damping c_cy [N s/m]
Q_SIGMA_C = 5  # contact relaxation length sigma_c [m]; <= 0: half contact length a(Fz)
Q_Q_RA1 = 6  # contact length coefficient (sqrt term) [-]
Q_Q_RA2 = 7  # contact length coefficient (linear term) [-]
Q_EPS_F = 8  # eps_F of eqs (14), (17) [-]
Q_V_LOW = 9  # speed below which the string models' low-speed damping fades in [m/s]
Q_DAMP_VLOW = 10  # low-speed carcass damping of the string models / carcass stiffness [s]
Q_SIGMA_STAR = 11  # modified string sigma*: 0 at u1/sigma0, 1 exact fixed point, 2 kinematic slip
Q_K_LOAD = 12  # 1: k_cx, k_cy are the MF 6.1 file's carcass stiffnesses at the current load, else q
Q_C_LOAD = 13  # 1 (with Q_K_LOAD): c_cx, c_cy scale with them (damp_residual * k), else constant
Q_N = 14

# ---- numerical constants -----------------------------------------------------------------------
SIGMA_MIN = 1.0e-3  # floor of the string relaxation lengths [m]
SIGMA_C_MIN = 2.0e-3  # floor of the contact relaxation length [m]
TAU_AIR = 0.01  # relaxation time of the states of a lifted wheel (fz <= 0) [s]
CARCASS_MIN = 0.01  # floor of a load-dependent carcass stiffness, fraction of its FNOMIN value
STIFF_MIN = 1.0  # floor of slip/cornering stiffness used as divisors [N]
KIN_SLIP_MAX = 1.5  # |kappa|, |tan alpha| limit of the kinematic slip in sigma* ("kinematic")
_ROS2_GAMMA = 1.0 + 1.0 / math.sqrt(2.0)


# ---- the terms of the transient models, once ------------------------------------------------
# Straight-line helpers inlined by LLVM (``LANE_INLINE``): the scalar step below and the SIMD
# lanes of the vehicle step (``tyre_lanes``, four tyres per loop) call the same functions; in
# the lanes the low-speed weight ``w`` is the constant 0, so its branches fold away.


@njit(**FORMULA_INLINE)
def phi1(z):
    """(1 - exp(-z))/z, z >= 0: the series below 1e-3 (error < z^5/720), else the quotient
    (relative error ~1e-16/z <= 1e-13); both computed, one selected."""
    zs = z if z > 1.0e-3 else 1.0e-3
    q = (1.0 - exp_f(-zs)) / zs
    s = 1.0 - z * (0.5 - z * (1.0 / 6.0 - z * (1.0 / 24.0 - z * (1.0 / 120.0))))
    return q if z > 1.0e-3 else s


@njit(**FORMULA_INLINE)
def half_length(p, qra1, qra2, fz):
    """Half contact length a [m] of the MF 6.1 contact model (Besselink et al. 2010), fz > 0:
    a = r0 (q_ra2 rho/r0 + q_ra1 sqrt(rho/r0)), rho = Fz/c_z the vertical deflection."""
    r0 = p[I_UNLOADED_RADIUS]
    x = fz / mf_vertical_stiffness(p) / r0
    return r0 * (qra2 * x + qra1 * math.sqrt(x))


@njit(**FORMULA_INLINE)
def sigma_c_at(p, sc0, qra1, qra2, fz):
    """sigma_c: ``sc0`` (``q[Q_SIGMA_C]``) or, if <= 0, the half contact length a(Fz); floored at
    SIGMA_C_MIN (fz > 0)."""
    a = half_length(p, qra1, qra2, fz)
    s = sc0 if sc0 > 0.0 else a
    return s if s > SIGMA_C_MIN else SIGMA_C_MIN


@njit(**FORMULA_INLINE)
def carcass_at(p, fz, kx0, ky0, cx0, cy0, k_load, c_load, ksx, ksy):
    """Contact mass carcass (k_cx, k_cy, c_cx, c_cy) at load ``fz``: ``kx0 ... cy0`` (of ``q``),
    or with ``k_load`` the MF 6.1 file's load-dependent stiffnesses (``mf_carcass_stiffness``,
    floored at CARCASS_MIN times their FNOMIN values ``kx0``, ``ky0``) and, with ``c_load``,
    damping in the same proportion; with the "curve_file_sigma" friction scaling times the
    surface's slip-stiffness factors ``ksx``, ``ksy`` (stiffness and damping): the relaxation
    lengths stay the file's while the slip stiffness scales with mu, so the carcass C_F/sigma
    scales with it (as the strings' implied one)."""
    _, dfz = relaxation_load(p, fz)
    ccx, ccy = carcass(p, dfz)
    rx = ccx / kx0
    ry = ccy / ky0
    rx = rx if rx > CARCASS_MIN else CARCASS_MIN
    ry = ry if ry > CARCASS_MIN else CARCASS_MIN
    kx = kx0 * rx if k_load else kx0
    ky = ky0 * ry if k_load else ky0
    cx = cx0 * rx if (k_load and c_load) else cx0
    cy = cy0 * ry if (k_load and c_load) else cy0
    file_sigma = p[I_SURF_KEXP] != 0.0 and p[I_SURF_SIGMA] < 0.5
    kx = kx * ksx if file_sigma else kx
    cx = cx * ksx if file_sigma else cx
    ky = ky * ksy if file_sigma else ky
    cy = cy * ksy if file_sigma else cy
    return kx, ky, cx, cy


@njit(**FORMULA_INLINE)
def string_lengths(p, fz, gamma, ksx, ksy):
    """The string models' relaxation lengths sigma_kappa0, sigma_alpha0 (eqs 9-10; MF 6.1: 15,
    18) at load ``fz``; with the "curve" friction scaling (``p[I_SURF_SIGMA]``) they scale with
    the slip stiffness (factors ``ksx``, ``ksy`` of the MF load terms), so that the implied
    carcass stiffness C_F/sigma stays the tyre's on every surface; floored at SIGMA_MIN."""
    sk, sa = relaxation_lengths(p, fz, gamma)
    curve_sigma = p[I_SURF_SIGMA] > 0.5
    sk = abs(sk * ksx if curve_sigma else sk)
    sa = abs(sa * ksy if curve_sigma else sa)
    return (sk if sk > SIGMA_MIN else SIGMA_MIN), (sa if sa > SIGMA_MIN else SIGMA_MIN)


@njit(**FORMULA_INLINE)
def stiffnesses(ld):
    """(|Kxk|, |Kya|) floored at STIFF_MIN from the MF load terms ``ld``: mf_slip_stiffness and
    mf_cornering_stiffness at the same limited load and camber (same operations), times the
    surface's slip-stiffness factors ``ld.ksx``, ``ld.ksy`` (1 with "peak" friction scaling)."""
    ck = abs(ld.kxk * ld.scale)
    ca = abs(ld.kya * ld.scale)
    return (ck if ck > STIFF_MIN else STIFF_MIN), (ca if ca > STIFF_MIN else STIFF_MIN)


@njit(**FORMULA_INLINE)
def sigma_star(s0, f, c, eps, x):
    """sigma* = sigma_0 (|F'| + C eps_F) / (C (|x| + eps_F)), eqs (17), (14)."""
    return s0 * (abs(f) + c * eps) / (c * (abs(x) + eps))


@njit(**FORMULA_INLINE)
def kinematic_lengths(sk0, sa0, ck, ca, eps, auw, vsx, vsy, p, ld):
    """sigma_kappa*, sigma_alpha* of eqs (17), (14) evaluated at the kinematic slip of eqs (32),
    (33) and its steady-state force (``sigma_star = "kinematic"``). The slips are limited to
    +-KIN_SLIP_MAX, so that they stay defined at |U| -> 0."""
    lim = KIN_SLIP_MAX
    kap = -vsx / auw if auw * lim > abs(vsx) else (-lim if vsx > 0.0 else lim)
    tal = vsy / auw if auw * lim > abs(vsy) else (lim if vsy > 0.0 else -lim)
    fx, fy = fx_fy_at(p, ld, kap, atan_f(tal))
    return sigma_star(sk0, fx, ck, eps, kap), sigma_star(sa0, fy, ca, eps, tal)


@njit(**FORMULA_INLINE)
def string_forces(kt, ta, du1, dv1, sk, sa, w, tau_d, f0x, f0y, m0z, p, ld):
    """Rim forces of the string models at the transient slip (kt, ta = tan alpha') and the
    deflection rates (du1, dv1), with the low-speed damper (time constant ``tau_d`` = w
    damp_vlow) and offset fade of weight ``w`` (``f0x, f0y, m0z`` = MF(0, 0), used only when
    w > 0). Returns (fx, fy, mz, kappa', alpha')."""
    if w > 0.0:
        # low-speed carcass damper, inside the slip so that the force stays bounded by
        # the Magic Formula: F ~ C (u1 + tau_d du1/dt)/sigma = C_x u1 + c_low du1/dt
        kt += tau_d * du1 / sk
        ta += tau_d * dv1 / sa
    at = atan_f(ta)
    fx, fy, mz = forces_at(p, ld, kt, at)  # eqs (21)-(23)
    if w > 0.0:  # zero-slip offsets faded out, see _mf
        fx -= w * f0x
        fy -= w * f0y
        mz -= w * m0z
    return fx, fy, mz, kt, at


# ``kinematic`` (and ``lateral`` of _slip_residual, _solve_slip) typed as a plain bool: one
# specialisation for every caller, a branch where the lanes pass a constant (LLVM folds it after
# inlining). They were literal (one specialisation per value) while these helpers inherited FMA
# contraction; without fast-math flags the results are the same bit for bit either way
# (scripts/bit_hashes.py; docs/performance.md, "The cold start (eleventh session)").
@njit(**FORMULA_INLINE)
def string_step(p, ld, u1, v1, auw, vsx, vsy, sk, sa, dt, kinematic, eps):
    """The exact exponential step of the stretched string (``kinematic`` False; sigma = sigma0)
    or of the modified string with sigma* at the kinematic slip (``kinematic`` True), for inputs
    held over dt: du1/dt = -vsx - (|U|/sigma) u1, dv1/dt = vsy - (|U|/sigma) v1. Returns the new
    (u1, v1) and the lengths (sigma_kappa, sigma_alpha) that give the transient slips."""
    if kinematic:
        ck, ca = stiffnesses(ld)
        sk, sa = kinematic_lengths(sk, sa, ck, ca, eps, auw, vsx, vsy, p, ld)
    ak = auw / sk
    aa = auw / sa
    u1 = u1 + (-vsx - ak * u1) * dt * phi1(ak * dt)
    v1 = v1 + (vsy - aa * v1) * dt * phi1(aa * dt)
    return u1, v1, sk, sa


@njit(**FORMULA_INLINE)
def _cm_rhs(u, v, X, Y, K, A, vsx, vsy, auw, sc, m, kx, ky, cx, cy, fxc, fyc):
    """Eqs (24)-(29) with the carcass (kx, ky, cx, cy) of ``carcass_at``: (du, dv, dX, dY, dK,
    dA)/dt."""
    du = X - vsx  # eq (28)
    dv = Y - vsy  # eq (29)
    fxa = cx * du + kx * u  # eq (34)
    fya = cy * dv + ky * v  # eq (35)
    return du, dv, (fxc - fxa) / m, (fyc - fya) / m, (-X - auw * K) / sc, (Y - auw * A) / sc


@njit(**FORMULA_INLINE)
def _cm_solve(b0, b1, b2, b3, b4, b5, h, e, d, hm, kx, ky, jxk, jxa, jyk, jya, a11, a12, a21, a22):
    """Solve (I - h J) z = b for the Jacobian J of eqs (24)-(29), h = gamma dt.

    Block elimination: the rows of u, v, kappa', tan alpha' give those unknowns in terms of
    V_sx*, V_sy* (u = b_u + h V_sx*, kappa' = (b_k - e V_sx*)/d with e = h/sigma_c,
    d = 1 + h |U|/sigma_c, ...), which leaves the 2 x 2 system ``a`` in (V_sx*, V_sy*), solved by
    Cramer's rule: the solution of an LU of the 6 x 6 matrix, without pivoting or memory."""
    r1 = b2 - hm * kx * b0 + hm / d * (jxk * b4 + jxa * b5)
    r2 = b3 - hm * ky * b1 + hm / d * (jyk * b4 + jya * b5)
    det = a11 * a22 - a12 * a21
    z2 = (a22 * r1 - a12 * r2) / det
    z3 = (a11 * r2 - a21 * r1) / det
    return b0 + h * z2, b1 + h * z3, z2, z3, (b4 - e * z2) / d, (b5 + e * z3) / d


@njit(**FORMULA_INLINE)
def contact_mass_step(p, ld, auw, vsx, vsy, sc, m, kc, y, dt, w, f0x, f0y, m0z):
    """ROS2 (two-stage L-stable Rosenbrock) step of the contact mass model from the state
    ``y`` = (u, v, V_sx*, V_sy*, kappa', tan alpha'); returns the new state, the rim forces at the
    new state and the transient slip alpha'. ``ld``: MF load terms; ``sc``: sigma_c
    (``sigma_c_at``); ``kc``: the carcass (``carcass_at``); ``w``: low-speed weight, ``f0x, f0y,
    m0z`` = MF(0, 0).

    The Jacobian of eqs (24)-(29) is exact: its four Magic Formula entries are the analytic
    partials of ``fx_fy_jac`` (one evaluation gives the forces of the first stage and the
    partials); the linear solves are a block elimination (``_cm_solve``)."""
    g = _ROS2_GAMMA
    kx, ky, cx, cy = kc
    u, v, X, Y, K, A = y
    fxc, fyc, jxk, dxa, jyk, dya = fx_fy_jac(p, ld, K, atan_f(A))
    datan = 1.0 / (1.0 + A * A)  # d alpha'/d tan(alpha')
    jxa = dxa * datan
    jya = dya * datan
    # I - h J reduced to the 2 x 2 system of _cm_solve
    h = g * dt
    e = h / sc
    d = 1.0 + h * auw / sc
    hm = h / m
    c = hm * e / d
    a11 = 1.0 + hm * cx + h * hm * kx + c * jxk
    a12 = -c * jxa
    a21 = c * jyk
    a22 = 1.0 + hm * cy + h * hm * ky - c * jya
    if w > 0.0:  # zero-slip offsets faded out, see _mf
        fxc -= w * f0x
        fyc -= w * f0y
    # stage 1: k1 = W^-1 f(y0)
    r0, r1, r2, r3, r4, r5 = _cm_rhs(
        u, v, X, Y, K, A, vsx, vsy, auw, sc, m, kx, ky, cx, cy, fxc, fyc
    )
    k0, k1, k2, k3, k4, k5 = _cm_solve(
        r0, r1, r2, r3, r4, r5, h, e, d, hm, kx, ky, jxk, jxa, jyk, jya, a11, a12, a21, a22
    )
    # stage 2: l = W^-1 (f(y0 + dt k1) - 2 k1)
    K1 = K + dt * k4
    A1 = A + dt * k5
    fxc, fyc = fx_fy_at(p, ld, K1, atan_f(A1))
    if w > 0.0:
        fxc -= w * f0x
        fyc -= w * f0y
    r0, r1, r2, r3, r4, r5 = _cm_rhs(
        u + dt * k0, v + dt * k1, X + dt * k2, Y + dt * k3, K1, A1, vsx, vsy, auw, sc, m, kx, ky,
        cx, cy, fxc, fyc,
    )  # fmt: skip
    l0, l1, l2, l3, l4, l5 = _cm_solve(
        r0 - 2.0 * k0, r1 - 2.0 * k1, r2 - 2.0 * k2, r3 - 2.0 * k3, r4 - 2.0 * k4, r5 - 2.0 * k5,
        h, e, d, hm, kx, ky, jxk, jxa, jyk, jya, a11, a12, a21, a22,
    )  # fmt: skip
    u += dt * (1.5 * k0 + 0.5 * l0)
    v += dt * (1.5 * k1 + 0.5 * l1)
    X += dt * (1.5 * k2 + 0.5 * l2)
    Y += dt * (1.5 * k3 + 0.5 * l3)
    K += dt * (1.5 * k4 + 0.5 * l4)
    A += dt * (1.5 * k5 + 0.5 * l5)
    # rim forces at the new state, eqs (34)-(35); Mz the MF moment at the transient slip
    at = atan_f(A)
    _, _, mz = forces_at(p, ld, K, at)
    if w > 0.0:
        mz -= w * m0z
    return u, v, X, Y, K, A, cx * (X - vsx) + kx * u, cy * (Y - vsy) + ky * v, mz, at


# ---- the scalar step and its helpers -----------------------------------------------------------


@njit(cache=True)
def contact_half_length(p, q, fz):
    """Half contact length a [m] of the MF 6.1 contact model (:func:`half_length`); 0 for
    fz <= 0."""
    if fz <= 0.0:
        return 0.0
    return half_length(p, q[Q_Q_RA1], q[Q_Q_RA2], fz)


@njit(**FORMULA_INLINE)
def _sigma_c(p, q, fz):
    return sigma_c_at(p, q[Q_SIGMA_C], q[Q_Q_RA1], q[Q_Q_RA2], fz)


@njit(**FORMULA_INLINE)
def _carcass(p, q, fz, ld):
    """:func:`carcass_at` with the carcass of ``q`` and the surface factors of ``ld``."""
    return carcass_at(
        p, fz, q[Q_K_CX], q[Q_K_CY], q[Q_C_CX], q[Q_C_CY], q[Q_K_LOAD] > 0.5, q[Q_C_LOAD] > 0.5,
        ld.ksx, ld.ksy,
    )  # fmt: skip


@njit(**FORMULA_INLINE)
def _string_lengths(p, fz, gamma, ld):
    """:func:`string_lengths` with the surface factors of the MF load terms ``ld``."""
    return string_lengths(p, fz, gamma, ld.ksx, ld.ksy)


@njit(cache=True)
def _low_speed_weight(q, auw):
    """0.5 (1 + cos(pi |U|/v_low)) below v_low, 0 above (PAC2002-style fade)."""
    vl = q[Q_V_LOW]
    if vl <= 0.0 or auw >= vl:
        return 0.0
    return 0.5 * (1.0 + math.cos(math.pi * auw / vl))


@njit(cache=True)
def _mf(p, fz, kt, at, gamma, mu_x, mu_y, w):
    """MF forces at the transient slip with the zero-slip offsets faded out below v_low.

    ``w`` = the low-speed weight (1 at standstill, 0 above v_low): F = MF(kappa', alpha') -
    w MF(0, 0). The offsets of the Magic Formula at zero slip (PHX, PVX, PHY, PVY, ... : conicity,
    ply-steer, residual torque) are rolling effects; without this a standing, undeflected tyre
    would push with them.
    """
    ld = load_terms_mu(p, fz, gamma, mu_x, mu_y)
    fx, fy, mz = forces_at(p, ld, kt, at)
    if w > 0.0:
        f0x, f0y, m0z = forces_at(p, ld, 0.0, 0.0)
        fx -= w * f0x
        fy -= w * f0y
        mz -= w * m0z
    return fx, fy, mz


@njit(cache=True, inline="always")
def _dslip(x, f, df, c, eps):
    """d/dx of the transient slip x C (|x| + eps_F) / (|F(x)| + C eps_F) of eqs (17)/(20) (or
    (14)/(19)) at x = u1/sigma_0, with dF/dx = ``df`` (times 1/sigma_0: d kappa'/d u1)."""
    den = abs(f) + c * eps
    sf = 1.0 if f > 0.0 else (-1.0 if f < 0.0 else 0.0)
    ax = abs(x)
    return c * ((2.0 * ax + eps) * den - x * (ax + eps) * sf * df) / (den * den)


@njit(cache=True)
def _modified_slips(u1, v1, sk0, sa0, ck, ca, eps, p, ld):
    """Transient slips (kappa', tan alpha') of the modified string, eqs (14), (17), (19), (20).

    ``ld`` = ``mf_load_terms(p, fz, gamma, mu_x, mu_y)``."""
    x = u1 / sk0
    y = v1 / sa0
    fx0, fy0 = fx_fy_at(p, ld, x, atan_f(y))
    sks = sigma_star(sk0, fx0, ck, eps, x)  # eq (17)
    sas = sigma_star(sa0, fy0, ca, eps, y)  # eq (14)
    return u1 / sks, v1 / sas  # eqs (20), (19)


@njit(cache=True, inline="always")
def _g_of_slip(s0, f, c, eps, x):
    """Deflection sigma*(x) x = sigma_0 (|F'| + C eps_F) x / (C (|x| + eps_F)) of eqs (17)/(20)
    and (14)/(19) at the transient slip x with its force F' (monotone in x for a force curve that
    does not fall faster than the eps_F term rises)."""
    return s0 * (abs(f) + c * eps) * x / (c * (abs(x) + eps))


@njit(**FORMULA_INLINE)
def _slip_residual(x, target, s0, c, eps, other, lateral, p, ld):
    """(g(x) - target, F'(x)) with g = sigma*(x) x of eqs (17)/(20) or (14)/(19)."""
    if lateral:
        f = fy_at(p, ld, other, atan_f(x))
    else:
        f = fx_at(p, ld, x, other)
    return _g_of_slip(s0, f, c, eps, x) - target, f


@njit(cache=True)
def _solve_slip(target, s0, c, eps, lim, other, lateral, guess, p, ld):
    """Transient slip x with sigma*(x) x = target (eq 20 with eq 17, or eq 19 with eq 14), the
    force F'(x) of the Magic Formula at x and the other direction's transient slip ``other``
    (lateral: x = tan alpha', other = kappa'). Returns (x, dx/dtarget).

    g(x) = sigma*(x) x rises from 0, peaks past the force peak and falls slowly as the force
    falls to sliding, so the fixed point is not unique there (the paper's "not numerically very
    stable"): the root taken is the first one from x = 0 (the branch continuous with the linear
    string). It is bracketed from ``guess`` (the explicit evaluation): inwards to 0 if g(guess)
    is past the target, else outwards in steps of x1.3 up to the file's slip limit +-lim, then
    refined by safeguarded Newton. Where no slip holds the deflection (past the maximum of g:
    the contact slides), x continues linearly past +-lim with slope 1/SIGMA_MIN, so that the
    relaxation equation pulls the deflection back at once; the Magic Formula clips the slip."""
    if target == 0.0:
        f0 = fy_at(p, ld, other, 0.0) if lateral else fx_at(p, ld, 0.0, other)
        return 0.0, s0 * (abs(f0) + c * eps) / (c * eps)
    sgn = 1.0 if target > 0.0 else -1.0
    edge = sgn * lim
    x = guess
    if not (sgn * x > 0.0 and sgn * x < lim):
        x = 0.5 * edge
    r, _ = _slip_residual(x, target, s0, c, eps, other, lateral, p, ld)
    if sgn * r > 0.0:
        lo = 0.0  # sgn (g - target) < 0 at lo, > 0 at hi
        hi = x
    else:
        lo = x
        hi = x
        found = False
        while sgn * hi < lim:
            hi = sgn * min(lim, abs(hi) * 1.3)
            r, _ = _slip_residual(hi, target, s0, c, eps, other, lateral, p, ld)
            if sgn * r > 0.0:
                found = True
                break
            lo = hi
        if not found:
            re, _ = _slip_residual(edge, target, s0, c, eps, other, lateral, p, ld)
            return edge - re / SIGMA_MIN, 1.0 / SIGMA_MIN
        x = 0.5 * (lo + hi)
    dg = 1.0
    for _ in range(60):
        r, f = _slip_residual(x, target, s0, c, eps, other, lateral, p, ld)
        h = 1.0e-7 * max(1.0, abs(x))
        rh, _ = _slip_residual(x + h, target, s0, c, eps, other, lateral, p, ld)
        dg = (rh - r) / h
        if sgn * r > 0.0:
            hi = x
        else:
            lo = x
        if abs(r) <= 1.0e-13 * abs(target) + 1.0e-18:
            break
        xn = x - r / dg if dg > 0.0 else 0.5 * (lo + hi)
        if not (min(lo, hi) < xn < max(lo, hi)):
            xn = 0.5 * (lo + hi)
        if abs(xn - x) <= 1.0e-15 * (1.0 + abs(x)):
            x = xn
            break
        x = xn
    if dg <= 0.0:
        return x, 1.0 / SIGMA_MIN
    return x, 1.0 / dg


@njit(cache=True)
def _modified_slips_implicit(u1, v1, sk0, sa0, ck, ca, eps, p, ld):
    """Transient slips of the modified string as the exact fixed point of eqs (17), (20) and
    (14), (19): kappa' and tan alpha' such that sigma*(kappa') kappa' = u1 and
    sigma*(alpha') tan alpha' = v1 with the combined-slip forces at (kappa', alpha').

    Returns (kappa', tan alpha', d kappa'/d u1, d tan alpha'/d v1) (partials at fixed other slip).
    Gauss-Seidel over the two directions (coupled only through combined slip), each a scalar
    safeguarded Newton solve; starts from the explicit evaluation (``_modified_slips``)."""
    if not ld.scale > 0.0:
        return u1 / sk0, v1 / sa0, 1.0 / sk0, 1.0 / sa0
    kt, ta = _modified_slips(u1, v1, sk0, sa0, ck, ca, eps, p, ld)
    klim = min(abs(p[I_KPUMIN]), abs(p[I_KPUMAX]))
    tlim = math.tan(min(abs(p[I_ALPMIN]), abs(p[I_ALPMAX]), 1.5))
    dk = 1.0 / sk0
    da = 1.0 / sa0
    for _ in range(50):
        kn, dk = _solve_slip(u1, sk0, ck, eps, klim, atan_f(ta), False, kt, p, ld)
        tn, da = _solve_slip(v1, sa0, ca, eps, tlim, kn, True, ta, p, ld)
        conv = abs(kn - kt) <= 1.0e-12 * (1.0 + abs(kn)) and abs(tn - ta) <= 1.0e-12 * (
            1.0 + abs(tn)
        )
        kt = kn
        ta = tn
        if conv:
            break
    return kt, ta, dk, da


@njit(cache=True)
def _contact_mass_rhs(y, vsx, vsy, auw, sc, q, kc, fxc, fyc, ds):
    """ds/dt of eqs (24)-(29) (``_cm_rhs``) at state ``y`` with contact forces (fxc, fyc) and the
    carcass ``kc`` = (k_cx, k_cy, c_cx, c_cy) of ``_carcass``; returns the rim (fxa, fya)."""
    kx, ky, cx, cy = kc
    r = _cm_rhs(
        y[S_U], y[S_V], y[S_VSX_C], y[S_VSY_C], y[S_KAPPA_C], y[S_ALPHA_C], vsx, vsy, auw, sc,
        q[Q_M_C], kx, ky, cx, cy, fxc, fyc,
    )  # fmt: skip
    for i in range(N_TYRE_STATE):
        ds[i] = r[i]
    return cx * r[S_U] + kx * y[S_U], cy * r[S_V] + ky * y[S_V]  # eqs (34), (35)


@njit(cache=True)
def _eval(model, s, uw, vw, vsx, fz, gamma, mu_x, mu_y, p, q, ds):
    """Derivatives into ds; returns (fx, fy, mz, kappa', alpha') with rim forces."""
    pb = as_block(p)
    if model < 0 or model >= N_MODELS:
        raise ValueError("tyre model code must be 0, 1 or 2 (TyreModel.code)")
    auw = abs(uw)
    vsy = vw  # eq (31)
    if fz <= 0.0:
        for i in range(N_TYRE_STATE):
            ds[i] = -s[i] / TAU_AIR
        return 0.0, 0.0, 0.0, 0.0, 0.0
    ld = load_terms_mu(pb, fz, gamma, mu_x, mu_y)
    w = _low_speed_weight(q, auw)
    f0x = f0y = m0z = 0.0
    if w > 0.0:
        f0x, f0y, m0z = forces_at(pb, ld, 0.0, 0.0)
    if model == MODEL_STRETCHED_STRING or model == MODEL_MODIFIED_STRING:
        u1 = s[S_U1]
        v1 = s[S_V1]
        sk, sa = _string_lengths(pb, fz, gamma, ld)
        if model == MODEL_STRETCHED_STRING:
            kt = u1 / sk  # eq (11) (without sign(U_w), see module docstring)
            ta = v1 / sa  # tan(alpha'), eq (12)
        else:
            ck, ca = stiffnesses(ld)
            if q[Q_SIGMA_STAR] > 1.5:
                sks, sas = kinematic_lengths(sk, sa, ck, ca, q[Q_EPS_F], auw, vsx, vsy, pb, ld)
                kt = u1 / sks
                ta = v1 / sas
            elif q[Q_SIGMA_STAR] > 0.5:
                kt, ta, _, _ = _modified_slips_implicit(u1, v1, sk, sa, ck, ca, q[Q_EPS_F], pb, ld)
            else:
                kt, ta = _modified_slips(u1, v1, sk, sa, ck, ca, q[Q_EPS_F], pb, ld)
        du1 = -vsx - auw * kt  # eq (8) / (16): |U| u1/sigma = |U| kappa'
        dv1 = vsy - auw * ta  # eq (7) / (13)
        ds[S_U1] = du1
        ds[S_V1] = dv1
        for i in range(2, N_TYRE_STATE):
            ds[i] = 0.0
        tau_d = q[Q_DAMP_VLOW] * w
        return string_forces(kt, ta, du1, dv1, sk, sa, w, tau_d, f0x, f0y, m0z, pb, ld)
    # contact mass, eqs (24)-(35)
    kt = s[S_KAPPA_C]
    at = atan_f(s[S_ALPHA_C])
    sc = _sigma_c(pb, q, fz)
    fxc, fyc, mz = forces_at(pb, ld, kt, at)
    if w > 0.0:  # zero-slip offsets faded out, see _mf
        fxc -= w * f0x
        fyc -= w * f0y
        mz -= w * m0z
    fxa, fya = _contact_mass_rhs(s, vsx, vsy, auw, sc, q, _carcass(pb, q, fz, ld), fxc, fyc, ds)
    return fxa, fya, mz, kt, at


@njit(cache=True)
def tyre_rhs(model, s, uw, vw, vsx, fz, gamma, mu_x, mu_y, p, q, ds):
    """State derivative of one tyre: writes ds/dt into ``ds``; returns rim (fx, fy, mz), ISO-W.

    ``s``, ``ds``: (N_TYRE_STATE,) float64; ``p`` = TyreParams.pack(); ``q`` =
    TransientParams.pack(tyre_params). Finite at uw = 0 (see module docstring).
    """
    fx, fy, mz, _, _ = _eval(model, s, uw, vw, vsx, fz, gamma, mu_x, mu_y, p, q, ds)
    return fx, fy, mz


@njit(cache=True)
def transient_slips(model, s, uw, vw, vsx, fz, gamma, mu_x, mu_y, p, q):
    """Transient slips (kappa', alpha' [rad]) at which the Magic Formula is evaluated (traces)."""
    ds = np.empty(N_TYRE_STATE)
    _, _, _, kt, at = _eval(model, s, uw, vw, vsx, fz, gamma, mu_x, mu_y, p, q, ds)
    return kt, at


@njit(cache=True, inline="always")
def _step_contact_mass(s, uw, vw, vsx, fz, p, q, dt, ld, w, f0x, f0y, m0z):
    """:func:`contact_mass_step` on the state array ``s`` (in place), with the carcass and
    sigma_c of ``q``; returns the rim forces at the new state and the transient slips."""
    sc = _sigma_c(p, q, fz)
    y = (s[S_U], s[S_V], s[S_VSX_C], s[S_VSY_C], s[S_KAPPA_C], s[S_ALPHA_C])
    u, v, X, Y, K, A, fxa, fya, mz, at = contact_mass_step(
        p, ld, abs(uw), vsx, vw, sc, q[Q_M_C], _carcass(p, q, fz, ld), y, dt, w, f0x, f0y, m0z
    )
    s[S_U] = u
    s[S_V] = v
    s[S_VSX_C] = X
    s[S_VSY_C] = Y
    s[S_KAPPA_C] = K
    s[S_ALPHA_C] = A
    return fxa, fya, mz, K, at


@njit(cache=True, inline="always")
def _step_strings(model, s, uw, vw, vsx, fz, gamma, p, q, dt, ld, w, f0x, f0y, m0z):
    """Exponential (Rosenbrock-)Euler step of the string models, in place; returns the rim
    forces at the new state and the transient slips (kappa', alpha') they were evaluated at.
    ``ld``: MF load terms; ``w``: low-speed weight, ``f0x, f0y, m0z`` = MF(0, 0).

    The relaxation lengths and stiffnesses (functions of the load only) serve the step and the
    forces; the modified string's rates d kappa'/d u1, d tan(alpha')/d v1 come from one
    evaluation with analytic partials (``mf_fx_fy_jac``)."""
    auw = abs(uw)
    vsy = vw
    sk, sa = _string_lengths(p, fz, gamma, ld)
    u1 = s[S_U1]
    v1 = s[S_V1]
    ck = ca = 0.0
    eps = q[Q_EPS_F]
    explicit = model == MODEL_STRETCHED_STRING or q[Q_SIGMA_STAR] > 1.5
    if explicit:
        # exact for inputs held over dt, sigma = sigma0 or, for the "kinematic" modified string,
        # sigma* from the inputs (string_step)
        u1, v1, sks, sas = string_step(
            p, ld, u1, v1, auw, vsx, vsy, sk, sa, dt, model != MODEL_STRETCHED_STRING, eps
        )
    else:
        ck, ca = stiffnesses(ld)
        if q[Q_SIGMA_STAR] > 0.5:
            kt, ta, dk, da = _modified_slips_implicit(u1, v1, sk, sa, ck, ca, eps, p, ld)
            ak = max(auw * dk, 0.0)
            aa = max(auw * da, 0.0)
        else:
            # eqs (17), (20) and (14), (19) at (u1, v1) and their slopes d kappa'/d u1,
            # d tan(alpha')/d v1 from the analytic MF partials (fx_fy_jac)
            x = u1 / sk
            y = v1 / sa
            fx0, fy0, dfxk, _, _, dfya = fx_fy_jac(p, ld, x, atan_f(y))
            kt = u1 / sigma_star(sk, fx0, ck, eps, x)  # eqs (17), (20)
            ta = v1 / sigma_star(sa, fy0, ca, eps, y)  # eqs (14), (19)
            ak = max(auw * _dslip(x, fx0, dfxk, ck, eps) / sk, 0.0)
            aa = max(auw * _dslip(y, fy0, dfya / (1.0 + y * y), ca, eps) / sa, 0.0)
        # exponential Rosenbrock-Euler with the local rates ak, aa
        u1 = u1 + (-vsx - auw * kt) * dt * phi1(ak * dt)
        v1 = v1 + (vsy - auw * ta) * dt * phi1(aa * dt)
        sks, sas = sk, sa
    s[S_U1] = u1
    s[S_V1] = v1
    for i in range(2, N_TYRE_STATE):
        s[i] = 0.0
    # rim forces at the new state (as _eval)
    if explicit:
        kt = u1 / sks
        ta = v1 / sas
    elif q[Q_SIGMA_STAR] > 0.5:
        kt, ta, _, _ = _modified_slips_implicit(u1, v1, sk, sa, ck, ca, eps, p, ld)
    else:
        kt, ta = _modified_slips(u1, v1, sk, sa, ck, ca, eps, p, ld)
    du1 = -vsx - auw * kt
    dv1 = vsy - auw * ta
    tau_d = q[Q_DAMP_VLOW] * w
    return string_forces(kt, ta, du1, dv1, sk, sa, w, tau_d, f0x, f0y, m0z, p, ld)


@njit(cache=True)
def tyre_step_slips(model, s, uw, vw, vsx, fz, gamma, mu_x, mu_y, p, q, dt):
    """:func:`tyre_step` that also returns the transient slips (kappa', alpha' [rad]) of the new
    state, those of :func:`transient_slips` (for traces, at no extra cost).
    """
    pb = as_block(p)
    if model < 0 or model >= N_MODELS:
        raise ValueError("tyre model code must be 0, 1 or 2 (TyreModel.code)")
    if fz <= 0.0:
        dec = math.exp(-dt / TAU_AIR)
        for i in range(N_TYRE_STATE):
            s[i] *= dec
        return 0.0, 0.0, 0.0, 0.0, 0.0
    ld = load_terms_mu(pb, fz, gamma, mu_x, mu_y)
    w = _low_speed_weight(q, abs(uw))
    f0x = f0y = m0z = 0.0
    if w > 0.0:  # zero-slip offsets (load and camber only), faded out below v_low
        f0x, f0y, m0z = forces_at(pb, ld, 0.0, 0.0)
    if model == MODEL_CONTACT_MASS:
        return _step_contact_mass(s, uw, vw, vsx, fz, pb, q, dt, ld, w, f0x, f0y, m0z)
    return _step_strings(model, s, uw, vw, vsx, fz, gamma, pb, q, dt, ld, w, f0x, f0y, m0z)


@njit(cache=True)
def tyre_step(model, s, uw, vw, vsx, fz, gamma, mu_x, mu_y, p, q, dt):
    """Advance the tyre state ``s`` in place by ``dt`` (inputs held); return rim (fx, fy, mz).

    Schemes (module docstring): exact exponential (stretched string), exponential
    Rosenbrock-Euler (modified string), L-stable ROS2 (contact mass). The forces are evaluated
    at the new state with this step's inputs. The load-dependent terms of the Magic Formula are
    evaluated once per step (``mf_load_terms``); no heap allocation.
    """
    fx, fy, mz, _, _ = tyre_step_slips(model, s, uw, vw, vsx, fz, gamma, mu_x, mu_y, p, q, dt)
    return fx, fy, mz


@njit(cache=True)
def tyre_init(model, s, uw, vw, vsx, fz, gamma, mu_x, mu_y, p, q):
    """Write the steady-state state for constant inputs into ``s``.

    At |uw| = 0 the kinematic slip is undefined and no steady state exists unless the slip
    velocities vanish: the deflections are set to zero (contact mass: the contact moves with the
    rim, V_s* = V_s, kappa' = tan(alpha') = 0).
    """
    pb = as_block(p)
    if model < 0 or model >= N_MODELS:
        raise ValueError("tyre model code must be 0, 1 or 2 (TyreModel.code)")
    for i in range(N_TYRE_STATE):
        s[i] = 0.0
    auw = abs(uw)
    vsy = vw
    if fz <= 0.0:
        return
    if model == MODEL_CONTACT_MASS:
        s[S_VSX_C] = vsx
        s[S_VSY_C] = vsy
        if auw > 0.0:
            kap = -vsx / auw  # eq (32)
            tal = vsy / auw  # eq (33)
            w = _low_speed_weight(q, auw)
            fx, fy, _ = _mf(pb, fz, kap, atan_f(tal), gamma, mu_x, mu_y, w)
            s[S_KAPPA_C] = kap
            s[S_ALPHA_C] = tal
            kc = _carcass(pb, q, fz, load_terms_mu(pb, fz, gamma, mu_x, mu_y))
            s[S_U] = fx / kc[0]
            s[S_V] = fy / kc[1]
        return
    if auw <= 0.0:
        return
    ld = load_terms_mu(pb, fz, gamma, mu_x, mu_y)
    sk, sa = _string_lengths(pb, fz, gamma, ld)
    kap = -vsx / auw
    tal = vsy / auw
    s[S_U1] = sk * kap
    s[S_V1] = sa * tal
    if model == MODEL_MODIFIED_STRING and q[Q_SIGMA_STAR] > 1.5:
        ck, ca = stiffnesses(ld)
        if ld.scale > 0.0:
            sks, sas = kinematic_lengths(sk, sa, ck, ca, q[Q_EPS_F], auw, vsx, vsy, pb, ld)
            s[S_U1] = sks * kap
            s[S_V1] = sas * tal
        return
    if model == MODEL_MODIFIED_STRING and q[Q_SIGMA_STAR] > 0.5:
        # exact fixed point: kappa' = kappa, tan alpha' = tan alpha give the deflections directly
        ck, ca = stiffnesses(ld)
        eps = q[Q_EPS_F]
        if ld.scale > 0.0:
            fx, fy = fx_fy_at(pb, ld, kap, atan_f(tal))
            s[S_U1] = _g_of_slip(sk, fx, ck, eps, kap)
            s[S_V1] = _g_of_slip(sa, fy, ca, eps, tal)
        return
    if model == MODEL_MODIFIED_STRING:
        # Newton iterations on kappa'(u1) = kappa, tan alpha'(v1) = tan alpha (diagonal Jacobian)
        ck, ca = stiffnesses(ld)
        eps = q[Q_EPS_F]
        for _ in range(60):
            u1 = s[S_U1]
            v1 = s[S_V1]
            kt, ta = _modified_slips(u1, v1, sk, sa, ck, ca, eps, pb, ld)
            hu = 1.0e-7 * sk
            hv = 1.0e-7 * sa
            kt1, _ = _modified_slips(u1 + hu, v1, sk, sa, ck, ca, eps, pb, ld)
            _, ta1 = _modified_slips(u1, v1 + hv, sk, sa, ck, ca, eps, pb, ld)
            dk = (kt1 - kt) / hu
            da = (ta1 - ta) / hv
            ek = kt - kap
            ea = ta - tal
            if dk > 0.0:
                s[S_U1] = u1 - ek / dk
            if da > 0.0:
                s[S_V1] = v1 - ea / da
            if abs(ek) < 1e-13 * (1.0 + abs(kap)) and abs(ea) < 1e-13 * (1.0 + abs(tal)):
                break
