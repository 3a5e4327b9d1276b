"""The vehicle step across the rows of a batch (struct of arrays): a measured prototype (docs/performance.md).

Question: can the batch reach 4x ac49223's physics steps/s per core at N = 256 for the string
models if the whole step, not only the four tyres of a vehicle, is vectorised across rows?
docs/performance.md ("Tried: the step across rows") has the answer and the figures; this module
reproduces them::

    python -m studies.batch_soa [--rows 256] [--rounds 5] [--training-share]

It prints (one run, the variants interleaved, best of the rounds, process CPU time, one thread):

* the prototype's state after 400 steps against ``integrate.step_batch_serial`` (the product
  kernel; largest relative difference over every integrated slot and output);
* microseconds per row and physics step of both, and their ratio;
* the prototype's phases, each timed alone over every block;
* the four tyres alone across rows (one lane loop over 4 N tyres) against ``tyre_step4`` per row,
  for the stretched and the modified string;
* with ``--training-share``: the share of a default PPO training's wall time spent in the env's
  kernel (16 envs, serial, one torch thread; cProfile), i.e. what a faster batch can give
  training at most.

Compare its figures with ``python -m abs_gym.bench --baseline ac49223 --items batch256`` run in
the same session (the targets are ratios to ac49223).

The prototype (not part of the package, never called by it): the rows in blocks of ``C`` = 32,
each block one flat arena (state ``XS[k * C + row]``, row settings, per-row and per-tyre
temporaries, commands) with compile-time offsets, so that LLVM proves the loops' loads and
stores independent and vectorises them four rows wide; every phase a loop over the block's rows
(per corner, the corner a constant), parameters read once outside the loops, the suspension
force and the wheel spin's stick/slip as selects, the stretched-string tyre step over the block's
4 C tyres as one lane loop (the lane helpers of :mod:`abs_gym.physics.tyre_lanes` /
:mod:`abs_gym.physics.mf_lanes`), the modulators by the product's scalar
``modulator_step_faulty`` per channel (valve timing), the finite check on the slots the step
wrote. It covers the benchmark's rows only: stretched string, ABS off, flat uniform road, ideal
wheel-speed sensor, no faults, every wheel rolling above v_low (a product version would need
fall-backs for all of these, the other two tyre models and the runaway bounds of the health
check). Built to measure, not to ship: docs/performance.md says why it was not taken.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from numba import njit
from numba.np.unsafe.ndarray import to_fixed_tuple

from abs_gym.physics import state as S
from abs_gym.physics import tyre_lanes as TL
from abs_gym.physics.body import (
    C_ARB,
    C_BS_CLR,
    C_BS_K,
    C_CB,
    C_CR,
    C_DT0,
    C_FSP0,
    C_KS,
    C_MR0,
    C_MR_SLOPE,
    C_MU,
    C_PROG,
    C_RS_CLR,
    C_RS_K,
    C_X,
    C_Y,
    PV_CORNER,
    PV_CORNER_STRIDE,
    PV_CRUISE_GAIN,
    PV_CT,
    PV_DRAG,
    PV_FR,
    PV_G,
    PV_IW,
    PV_KT,
    PV_MT,
    PV_SIZE,
    body_accelerations_sc,
    euler_rates_sc,
    iso_to_sae_force_cs,
    level_to_body,
    road_wheel_angles,
)
from abs_gym.physics.brakes import MOD_N_STATE, QB_GAIN_F, QB_GAIN_R, modulator_step_faulty
from abs_gym.physics.fastmath import atan_f, sincos_f
from abs_gym.physics.integrate import LOW_SPEED_SLIP, interp_program, step_batch_serial
from abs_gym.physics.magic_formula import (
    effective_radius,
    load_terms,
    mf_vertical_stiffness,
    surface_factor,
)
from abs_gym.physics.mf_lanes import FASTMATH, packed_tuple
from abs_gym.physics.transient import (
    N_TYRE_STATE,
    Q_EPS_F,
    string_forces,
    string_lengths,
    string_step,
)
from abs_gym.physics.tyre_layout import (
    I_BREFF,
    I_DREFF,
    I_FNOMIN,
    I_FREFF,
    I_SURF_KEXP,
    I_UNLOADED_RADIUS,
)

_KW = {"cache": False, "fastmath": FASTMATH, "error_model": "numpy", "boundscheck": False}

C = 32  # rows per block: a compile-time constant, so that LLVM proves the blocks of the
# arena independent from their constant offsets (with run-time offsets it needs alias checks for
# every pair of the loops' pointers, gives up and leaves the loops scalar)
C4 = 4 * C  # tyres per block
# per-row temporaries (block R of the arena: R[k * C + row])
T_SPH, T_CPH, T_STH, T_CTH, T_SFL, T_CFL, T_SFR, T_CFR, T_FDR, T_HW, T_PM, T_DFL, T_DFR = range(13)
T_FX, T_FY, T_FZ, T_MX, T_MY, T_MZ, T_SUM = range(13, 20)
NR = 20
# per-tyre blocks (block W: W[k * C4 + lane], lane = corner * C + row)
(L_UW, L_VW, L_VSX, L_FZ, L_MUX, L_MUY, L_KSX, L_KSY, L_S0, L_S1, L_FXO, L_FYO, L_MZO, L_RE,
 L_TD, L_TF, L_FS, L_ZR, L_S, L_SD, L_PC, L_TB, L_VWR, L_SUM) = range(24)  # fmt: skip
NW = 24
# one flat arena per block: state XS[k * C + row], row settings, R, W, commands, master pressure
OX = 0
ORS = OX + S.N_STATE * C
OR = ORS + S.RS_N * C
OW = OR + NR * C
OC = OW + NW * C4
OPM = OC + 4 * C
NA = OPM + C
PHASES = (
    "programmes, steer",
    "trig, drive, pass 1",
    "modulators (scalar)",
    "pass 2",
    "tyres (lanes)",
    "pass 3",
    "body, finite check",
)


@njit(**_KW)
def _spin(om, t_act, t_fric, iw, dt):
    """``integrate.wheel_spin_update`` as selects."""
    stuck = abs(t_act) <= t_fric
    sg0 = 1.0 if t_act > 0.0 else -1.0
    from0 = 0.0 if stuck else dt / iw * (t_act - t_fric * sg0)
    sgn = 1.0 if om > 0.0 else -1.0
    net = t_act - t_fric * sgn
    om_new = om + dt / iw * net
    t0 = -om * iw / net
    cross = 0.0 if stuck else (dt - t0) / iw * (t_act + t_fric * sgn)
    moving = om_new if om_new * sgn > 0.0 else cross
    return from0 if om == 0.0 else moving


@njit(**{**_KW, "forceinline": True})
def _attitude(A, r):
    """sin, cos of roll and pitch of row ``r`` (written by pass 1)."""
    return (
        A[OR + T_SPH * C + r],
        A[OR + T_CPH * C + r],
        A[OR + T_STH * C + r],
        A[OR + T_CTH * C + r],
    )


@njit(**_KW)
def _programmes(A, pv, ST, SV, PT, PVV, dt):
    for r in range(C):  # scalar: programme lookup, steer geometry
        t = A[OX + S.S_T * C + r] + 0.5 * dt
        hw = interp_program(ST[r], SV[r], t)
        pm = A[OPM + r]
        if pm < 0.0:
            pm = interp_program(PT[r], PVV[r], t)
        A[OR + T_HW * C + r] = hw
        A[OR + T_PM * C + r] = pm
        A[OR + T_DFL * C + r], A[OR + T_DFR * C + r] = road_wheel_angles(pv, hw)


@njit(**_KW)
def _pass1(A, pv):
    n = C
    g = pv[PV_G]
    mT = pv[PV_MT]
    fr = pv[PV_FR]
    drag = pv[PV_DRAG]
    cg = pv[PV_CRUISE_GAIN]
    for r in range(n):
        sph, cph = sincos_f(A[OX + S.S_PHI * C + r])
        sth, cth = sincos_f(A[OX + S.S_THETA * C + r])
        (
            A[OR + T_SPH * C + r],
            A[OR + T_CPH * C + r],
            A[OR + T_STH * C + r],
            A[OR + T_CTH * C + r],
        ) = sph, cph, sth, cth
        A[OR + T_SFL * C + r], A[OR + T_CFL * C + r] = sincos_f(A[OR + T_DFL * C + r])
        A[OR + T_SFR * C + r], A[OR + T_CFR * C + r] = sincos_f(A[OR + T_DFR * C + r])
        U = A[OX + S.S_U * C + r]
        vset = A[ORS + S.RS_V_SET * C + r]
        fd = mT * cg * (vset - U) + (drag * U * abs(U) + fr * mT * g if vset > 0.0 else 0.0)
        fd = fd if fd > 0.0 else 0.0
        A[OR + T_FDR * C + r] = (
            fd if A[OX + S.S_T * C + r] < A[ORS + S.RS_T_DRIVE_OFF * C + r] else 0.0
        )
        for i in range(4):
            A[OX + (S.S_CMD + i) * C + r] = A[OC + i * C + r]
    for i in range(4):  # suspension travel and rate
        base = PV_CORNER + i * PV_CORNER_STRIDE
        xc = pv[base + C_X]
        yc = pv[base + C_Y]
        for r in range(n):
            sph, cph, sth, cth = _attitude(A, r)
            zc = A[OX + S.S_Z * C + r] - xc * sth + yc * cth * sph
            vxc = A[OX + S.S_U * C + r] - A[OX + S.S_R * C + r] * yc
            vyc = A[OX + S.S_V * C + r] + A[OX + S.S_R * C + r] * xc
            vzc = A[OX + S.S_W * C + r] + A[OX + S.S_P * C + r] * yc - A[OX + S.S_Q * C + r] * xc
            dzc = -sth * vxc + cth * sph * vyc + cth * cph * vzc
            A[OW + L_S * C4 + i * C + r] = zc - A[OX + (S.S_ZU + i) * C + r]
            A[OW + L_SD * C4 + i * C + r] = dzc - A[OX + (S.S_WU + i) * C + r]


@njit(cache=False)
def _modulators(A, qb, dt):
    n = C
    for i in range(4):
        for r in range(n):
            k0 = OX + (S.S_MOD + i * MOD_N_STATE) * C + r
            ms = A[k0 : k0 + MOD_N_STATE * C : C]
            mode = int(A[ORS + S.RS_CMD_MODE * C + r])
            cmd = A[OX + (S.S_CMD + i) * C + r]
            A[OW + L_PC * C4 + i * C + r] = modulator_step_faulty(
                ms, qb, i, cmd, mode, A[OR + T_PM * C + r], dt, -1.0, -1.0, 1.0
            )
            tot = 0.0  # for the finite check: the channel's new state
            for k in range(MOD_N_STATE):
                tot += ms[k]
            A[OW + L_SUM * C4 + i * C + r] = tot


@njit(**{**_KW, "forceinline": True})
def _corner2(A, pv, qb, dt, i, j, kc, ksn, iw, fr, kt, ct, fz0, cz, r0, dreff, breff, freff, kexp):
    """Pass 2 of corner ``i`` (a constant at each call: LLVM inlines it and sees constant
    offsets; with the corner as a loop variable it leaves the loop scalar)."""
    n = C
    base = PV_CORNER + i * PV_CORNER_STRIDE
    xc, yc, karb = pv[base + C_X], pv[base + C_Y], pv[base + C_ARB]
    mr0, slope, ks = pv[base + C_MR0], pv[base + C_MR_SLOPE], pv[base + C_KS]
    prog, fsp0 = pv[base + C_PROG], pv[base + C_FSP0]
    cb, cr = pv[base + C_CB], pv[base + C_CR]
    bsc, bsk = pv[base + C_BS_CLR], pv[base + C_BS_K]
    rsc, rsk = pv[base + C_RS_CLR], pv[base + C_RS_K]
    dt0 = pv[base + C_DT0]
    gain = qb[QB_GAIN_F] if i < 2 else qb[QB_GAIN_R]
    for r in range(n):
        lane = i * n + r
        sph, cph, sth, cth = _attitude(A, r)
        s = A[OW + L_S * C4 + lane]
        sd = A[OW + L_SD * C4 + lane]
        # suspension.suspension_force as selects, plus the anti-roll bar
        mr = mr0 * (1.0 + slope * s)
        x = mr0 * (s + 0.5 * slope * s * s)
        fsp = fsp0 + ks * x * ((1.0 + 0.5 * prog * s) if s > 0.0 else 1.0)
        fsp = fsp if fsp > 0.0 else 0.0
        vd = mr * sd
        f = mr * (fsp + (cb if vd > 0.0 else cr) * vd)
        f += bsk * (s - bsc) * (s - bsc) if s > bsc else 0.0
        f -= rsk * (s + rsc) * (s + rsc) if s < -rsc else 0.0
        f_s = f + karb * (s - A[OW + L_S * C4 + j * C + r])
        zu = A[OX + (S.S_ZU + i) * C + r]
        wu = A[OX + (S.S_WU + i) * C + r]
        zc = A[OX + S.S_Z * C + r] - xc * sth + yc * cth * sph
        zroad = -zc / (cth * cph)
        vx = A[OX + S.S_U * C + r] + A[OX + S.S_Q * C + r] * zroad - A[OX + S.S_R * C + r] * yc
        vy = A[OX + S.S_V * C + r] + A[OX + S.S_R * C + r] * xc - A[OX + S.S_P * C + r] * zroad
        defl = dt0 + zu
        A[OX + (S.O_DEFL + i) * C + r] = defl  # the tyre deflection output (flat road)
        fz = kt * defl + ct * wu
        fz = fz if (defl > 0.0 and fz > 0.0) else 0.0
        cd = A[OR + kc * C + r] if kc >= 0 else 1.0
        sd_ = A[OR + ksn * C + r] if ksn >= 0 else 0.0
        uw = vx * cd + vy * sd_
        vw = vx * sd_ - vy * cd
        re = effective_radius(r0, fz0, cz, dreff, breff, freff, fz)
        re = re if fz > 0.0 else r0
        pc = A[OW + L_PC * C4 + lane]
        tb = gain * pc if pc > 0.0 else 0.0
        t_drive = 0.5 * A[OR + T_FDR * C + r] * re if i >= 2 else 0.0
        t_fric = tb + fr * fz * re
        om = A[OX + (S.S_OMEGA + i) * C + r]
        om_mid = _spin(om, -A[OX + (S.O_FX + i) * C + r] * re + t_drive, t_fric, iw, 0.5 * dt)
        mux = A[ORS + (S.RS_MUX + i) * C + r]
        muy = A[ORS + (S.RS_MUY + i) * C + r]
        A[OW + L_UW * C4 + lane] = uw
        A[OW + L_VW * C4 + lane] = A[ORS + (S.RS_TYRE_SIDE + i) * C + r] * vw
        A[OW + L_VSX * C4 + lane] = uw - re * om_mid
        A[OW + L_FZ * C4 + lane] = fz
        A[OW + L_MUX * C4 + lane] = mux
        A[OW + L_MUY * C4 + lane] = muy
        A[OW + L_KSX * C4 + lane] = mux  # times mu^(K-1) below when K != 1
        A[OW + L_KSY * C4 + lane] = muy
        A[OW + L_RE * C4 + lane] = re
        A[OW + L_TD * C4 + lane] = t_drive
        A[OW + L_TF * C4 + lane] = t_fric
        A[OW + L_FS * C4 + lane] = f_s
        A[OW + L_ZR * C4 + lane] = zroad
        A[OW + L_TB * C4 + lane] = tb
        A[OW + L_VWR * C4 + lane] = vw
        A[OW + L_S0 * C4 + lane] = A[OX + (S.S_TYRE + i * N_TYRE_STATE) * C + r]
        A[OW + L_S1 * C4 + lane] = A[OX + (S.S_TYRE + i * N_TYRE_STATE + 1) * C + r]


@njit(**_KW)
def _pass2(A, pv, p, qb, dt):
    iw = pv[PV_IW]
    fr = pv[PV_FR]
    kt = pv[PV_KT]
    ct = pv[PV_CT]
    fz0 = p[I_FNOMIN]
    cz = mf_vertical_stiffness(p)
    cz = cz if cz != 0.0 else 1e-12
    r0 = p[I_UNLOADED_RADIUS]
    dreff = p[I_DREFF]
    breff = p[I_BREFF]
    freff = p[I_FREFF]
    kexp = p[I_SURF_KEXP]
    a = (iw, fr, kt, ct, fz0, cz, r0, dreff, breff, freff, kexp)
    _corner2(A, pv, qb, dt, 0, 1, T_CFL, T_SFL, *a)
    _corner2(A, pv, qb, dt, 1, 0, T_CFR, T_SFR, *a)
    _corner2(A, pv, qb, dt, 2, 3, -1, -1, *a)
    _corner2(A, pv, qb, dt, 3, 2, -1, -1, *a)
    if kexp != 1.0:  # "curve^K": the pow out of the vector loops
        for k in range(C4):
            A[OW + L_KSX * C4 + k] = surface_factor(kexp, A[OW + L_MUX * C4 + k])
            A[OW + L_KSY * C4 + k] = surface_factor(kexp, A[OW + L_MUY * C4 + k])


@njit(**{**_KW, "forceinline": True})
def _string_lane(pt, uw, vsy, vsx, fz, mux, muy, ksx, ksy, u1, v1, dt, modified, eps):
    """One tyre of ``tyre_lanes._strings4`` (the product's helpers of ``transient``): new states
    and rim forces."""
    ld = load_terms(pt, fz, 0.0, mux, muy, ksx, ksy)
    sk, sa = string_lengths(pt, fz, 0.0, ksx, ksy)
    u1, v1, sk, sa = string_step(pt, ld, u1, v1, abs(uw), vsx, vsy, sk, sa, dt, modified, eps)
    fx, fy, mz, _, _ = string_forces(
        u1 / sk, v1 / sa, 0.0, 0.0, sk, sa, 0.0, 0.0, 0.0, 0.0, 0.0, pt, ld
    )
    return u1, v1, fx, fy, mz


@njit(**{**_KW, "forceinline": True})
def _tyres_rows(pt, W, dt, modified, eps):
    """The tyres of ``W[k, tyre]`` (2-d, for :func:`tyres_across_rows`) as one lane loop."""
    uw, vw, vsx, fz = W[L_UW], W[L_VW], W[L_VSX], W[L_FZ]
    mux, muy, ksx, ksy = W[L_MUX], W[L_MUY], W[L_KSX], W[L_KSY]
    s0, s1, fxo, fyo, mzo = W[L_S0], W[L_S1], W[L_FXO], W[L_FYO], W[L_MZO]
    for k in range(uw.shape[0]):
        u1, v1, fx, fy, mz = _string_lane(
            pt, uw[k], vw[k], vsx[k], fz[k], mux[k], muy[k], ksx[k], ksy[k], s0[k], s1[k], dt,
            modified, eps,
        )  # fmt: skip
        s0[k], s1[k], fxo[k], fyo[k], mzo[k] = u1, v1, fx, fy, mz


@njit(**_KW)
def _tyres_ss(pt, W, dt):
    """Stretched string (``modified`` a constant, so that its branch is folded away)."""
    _tyres_rows(pt, W, dt, False, 0.0)


@njit(**_KW)
def _tyres_ms(pt, W, dt, eps):
    """Modified string (sigma* at the kinematic slip)."""
    _tyres_rows(pt, W, dt, True, eps)


@njit(**_KW)
def _tyres_block(pt, A, dt):
    """The block's 4 C stretched-string tyres as one lane loop (in the block's arena)."""
    for k in range(C4):
        u1, v1, fx, fy, mz = _string_lane(
            pt, A[OW + L_UW * C4 + k], A[OW + L_VW * C4 + k], A[OW + L_VSX * C4 + k],
            A[OW + L_FZ * C4 + k], A[OW + L_MUX * C4 + k], A[OW + L_MUY * C4 + k],
            A[OW + L_KSX * C4 + k], A[OW + L_KSY * C4 + k], A[OW + L_S0 * C4 + k],
            A[OW + L_S1 * C4 + k], dt, False, 0.0,
        )  # fmt: skip
        A[OW + L_S0 * C4 + k] = u1
        A[OW + L_S1 * C4 + k] = v1
        A[OW + L_FXO * C4 + k] = fx
        A[OW + L_FYO * C4 + k] = fy
        A[OW + L_MZO * C4 + k] = mz


@njit(**_KW)
def _pass3(A, pv, dt):
    n = C
    g = pv[PV_G]
    iw = pv[PV_IW]
    for r in range(n):
        for k in range(T_FX, T_MZ + 1):
            A[OR + k * C + r] = 0.0
    for i in range(4):
        base = PV_CORNER + i * PV_CORNER_STRIDE
        xc, yc, mu_ = pv[base + C_X], pv[base + C_Y], pv[base + C_MU]
        kc = T_CFL if i == 0 else (T_CFR if i == 1 else -1)
        ksn = T_SFL if i == 0 else (T_SFR if i == 1 else -1)
        for r in range(n):
            lane = i * n + r
            sph, cph, sth, cth = _attitude(A, r)
            f_s = A[OW + L_FS * C4 + lane]
            side = A[ORS + (S.RS_TYRE_SIDE + i) * C + r]
            fx = A[OW + L_FXO * C4 + lane]
            fy = side * A[OW + L_FYO * C4 + lane]
            mz = side * A[OW + L_MZO * C4 + lane]
            fz = A[OW + L_FZ * C4 + lane]
            cd = A[OR + kc * C + r] if kc >= 0 else 1.0
            sd_ = A[OR + ksn * C + r] if ksn >= 0 else 0.0
            zroad = A[OW + L_ZR * C4 + lane]
            re = A[OW + L_RE * C4 + lane]
            fxh, fyh, mzh = iso_to_sae_force_cs(fx, fy, mz, cd, sd_)
            fxb, fyb, fzb = level_to_body(sph, cph, sth, cth, fxh, fyh, 0.0)
            nxb, nyb, _ = level_to_body(sph, cph, sth, cth, 0.0, 0.0, -fz)
            mxb, myb, mzb = level_to_body(sph, cph, sth, cth, 0.0, 0.0, mzh)
            A[OR + T_FX * C + r] += fxb + nxb
            A[OR + T_FY * C + r] += fyb + nyb
            A[OR + T_FZ * C + r] += fzb - f_s
            A[OR + T_MX * C + r] += yc * fzb - zroad * fyb + mxb - yc * f_s
            A[OR + T_MY * C + r] += zroad * fxb - xc * fzb + myb + xc * f_s
            A[OR + T_MZ * C + r] += xc * fyb - yc * fxb + mzb
            omn = _spin(
                A[OX + (S.S_OMEGA + i) * C + r],
                -fx * re + A[OW + L_TD * C4 + lane],
                A[OW + L_TF * C4 + lane],
                iw,
                dt,
            )
            A[OX + (S.S_OMEGA + i) * C + r] = omn
            A[OX + (S.S_WSS + i) * C + r] = omn  # the ideal sensor
            wu_new = A[OX + (S.S_WU + i) * C + r] + dt * (g + (f_s - fz) / mu_)
            A[OX + (S.S_WU + i) * C + r] = wu_new
            A[OX + (S.S_ZU + i) * C + r] += dt * wu_new
            A[OX + (S.S_TYRE + i * N_TYRE_STATE) * C + r] = A[OW + L_S0 * C4 + lane]
            A[OX + (S.S_TYRE + i * N_TYRE_STATE + 1) * C + r] = A[OW + L_S1 * C4 + lane]
            A[OW + L_SUM * C4 + lane] += (  # the finite check: this corner's new state
                omn
                + wu_new
                + A[OX + (S.S_ZU + i) * C + r]
                + A[OW + L_S0 * C4 + lane]
                + A[OW + L_S1 * C4 + lane]
                + A[OX + (S.S_CMD + i) * C + r]
            )
            A[OX + (S.O_FX + i) * C + r] = fx
            A[OX + (S.O_FY + i) * C + r] = fy
            A[OX + (S.O_MZ + i) * C + r] = mz
            A[OX + (S.O_FZ + i) * C + r] = fz
            uw = A[OW + L_UW * C4 + lane]
            auw = abs(uw)
            big = auw > LOW_SPEED_SLIP
            A[OX + (S.O_KAPPA + i) * C + r] = -A[OW + L_VSX * C4 + lane] / auw if big else 0.0
            A[OX + (S.O_ALPHA + i) * C + r] = (
                atan_f(A[OW + L_VWR * C4 + lane] / auw) if big else 0.0
            )
            A[OX + (S.O_PCAL + i) * C + r] = A[OW + L_PC * C4 + lane]
            A[OX + (S.O_TB + i) * C + r] = A[OW + L_TB * C4 + lane]
            A[OX + (S.O_RE + i) * C + r] = re
            A[OX + (S.O_UW + i) * C + r] = uw
            A[OX + (S.O_SUSP + i) * C + r] = A[OW + L_S * C4 + lane]
            if i == 2:
                A[OX + S.O_TDRIVE * C + r] = A[OW + L_TD * C4 + lane]


@njit(**_KW)
def _body(A, pvt, dt):
    """Sprung mass, eqs (1)-(6), and the finite check (``pvt``: the packed vehicle as a tuple,
    so that its reads are values LLVM can keep in registers)."""
    n = C
    drag = pvt[PV_DRAG]
    for r in range(n):
        U, V, Wv = A[OX + S.S_U * C + r], A[OX + S.S_V * C + r], A[OX + S.S_W * C + r]
        pr, qr, rr = A[OX + S.S_P * C + r], A[OX + S.S_Q * C + r], A[OX + S.S_R * C + r]
        sph, cph, sth, cth = _attitude(A, r)
        Fx = A[OR + T_FX * C + r] - drag * U * abs(U)
        a1, a2, a3, a4, a5, a6 = body_accelerations_sc(
            pvt, U, V, Wv, pr, qr, rr, sph, cph, sth, cth,
            Fx, A[OR + T_FY * C + r], A[OR + T_FZ * C + r], A[OR + T_MX * C + r], A[OR + T_MY * C + r], A[OR + T_MZ * C + r],
        )  # fmt: skip
        A[OX + S.O_AX * C + r] = a1 - V * rr + Wv * qr
        A[OX + S.O_AY * C + r] = a2 - Wv * pr + U * rr
        U += dt * a1
        V += dt * a2
        Wv += dt * a3
        pr += dt * a4
        qr += dt * a5
        rr += dt * a6
        A[OX + S.S_U * C + r], A[OX + S.S_V * C + r], A[OX + S.S_W * C + r] = U, V, Wv
        A[OX + S.S_P * C + r], A[OX + S.S_Q * C + r], A[OX + S.S_R * C + r] = pr, qr, rr
        dphi, dtheta, dpsi = euler_rates_sc(sph, cph, cth, sth / cth, pr, qr, rr)
        psi = A[OX + S.S_PSI * C + r]
        sps, cps = sincos_f(psi)
        dX = U * cps * cth + V * (cps * sth * sph - sps * cph) + Wv * (cps * sth * cph + sps * sph)
        dY = U * sps * cth + V * (sps * sth * sph + cps * cph) + Wv * (sps * sth * cph - cps * sph)
        dZ = -U * sth + V * cth * sph + Wv * cth * cph
        A[OX + S.S_PHI * C + r] += dt * dphi
        A[OX + S.S_THETA * C + r] += dt * dtheta
        A[OX + S.S_PSI * C + r] = psi + dt * dpsi
        A[OX + S.S_X * C + r] += dt * dX
        A[OX + S.S_Y * C + r] += dt * dY
        A[OX + S.S_Z * C + r] += dt * dZ
        A[OX + S.S_DIST * C + r] += dt * math.sqrt(dX * dX + dY * dY)
        A[OX + S.S_T * C + r] += dt
        # the finite check: every slot the step wrote (the others are as at the last check)
        tot = U + V + Wv + pr + qr + rr + A[OX + S.S_DIST * C + r] + A[OX + S.S_T * C + r]
        for k in (S.S_X, S.S_Y, S.S_Z, S.S_PHI, S.S_THETA, S.S_PSI):
            tot += A[OX + k * C + r]
        for i in range(4):
            tot += A[OW + L_SUM * C4 + i * C + r]
        A[OR + T_SUM * C + r] = tot
        A[OX + S.O_DELTA * C + r] = A[OR + T_DFL * C + r]
        A[OX + (S.O_DELTA + 1) * C + r] = A[OR + T_DFR * C + r]
        A[OX + S.O_HW * C + r] = A[OR + T_HW * C + r]
        A[OX + S.O_PM * C + r] = A[OR + T_PM * C + r]


@njit(cache=False)
def _pv_tuple(pv):
    return to_fixed_tuple(pv, PV_SIZE)


@njit(cache=False)
def _phase(k, A, pv, pvt, p, pt, qb, ST, SV, PT, PVV, dt):
    if k == 0:
        _programmes(A, pv, ST, SV, PT, PVV, dt)
    elif k == 1:
        _pass1(A, pv)
    elif k == 2:
        _modulators(A, qb, dt)
    elif k == 3:
        _pass2(A, pv, p, qb, dt)
    elif k == 4:
        _tyres_block(pt, A, dt)
    elif k == 5:
        _pass3(A, pv, dt)
    else:
        _body(A, pvt, dt)


@njit(cache=False)
def soa_block(A, pv, pvt, p, pt, qb, ST, SV, PT, PVV, dt, n_sub):
    """``n_sub`` steps of one block of ``C`` rows (its arena ``A``, :data:`NA` float64): the
    phases of :data:`PHASES` in order. Returns the number of rows whose state is not finite."""
    for _ in range(n_sub):
        for k in range(len(PHASES)):
            _phase(k, A, pv, pvt, p, pt, qb, ST, SV, PT, PVV, dt)
    bad = 0
    for r in range(C):
        bad += not math.isfinite(A[OR + T_SUM * C + r])
    return bad


@njit(cache=False)
def phase_time(k, AB, pv, p, pt, qb, STB, SVB, PTB, PVB, dt, reps):
    """Phase ``k`` alone, ``reps`` times over every block (the state drifts; for timing)."""
    pvt = _pv_tuple(pv)
    for _ in range(reps):
        for b in range(AB.shape[0]):
            _phase(k, AB[b], pv, pvt, p, pt, qb, STB[b], SVB[b], PTB[b], PVB[b], dt)


@njit(cache=False)
def soa_blocks(AB, pv, p, pt, qb, STB, SVB, PTB, PVB, dt, n_sub):
    """Every block of the batch (``AB[n_blocks, NA]``) by :func:`soa_block`."""
    pvt = _pv_tuple(pv)
    bad = 0
    for b in range(AB.shape[0]):
        bad += soa_block(AB[b], pv, pvt, p, pt, qb, STB[b], SVB[b], PTB[b], PVB[b], dt, n_sub)
    return bad


@njit(cache=False)
def pack_blocks(AB, X, RS):
    """Rows of ``X`` [n, N_STATE] and ``RS`` [n, RS_N] into the blocks' arenas."""
    for b in range(AB.shape[0]):
        for r in range(C):
            for k in range(X.shape[1]):
                AB[b, OX + k * C + r] = X[b * C + r, k]
            for k in range(RS.shape[1]):
                AB[b, ORS + k * C + r] = RS[b * C + r, k]


@njit(cache=False)
def unpack_state(AB, X):
    for b in range(AB.shape[0]):
        for r in range(C):
            for k in range(X.shape[1]):
                X[b * C + r, k] = AB[b, OX + k * C + r]


@njit(cache=False)
def set_inputs(AB, cmd, pm):
    """The commands [n, 4] and master pressures [n] of a call into the arenas."""
    for b in range(AB.shape[0]):
        for r in range(C):
            for i in range(4):
                AB[b, OC + i * C + r] = cmd[b * C + r, i]
            AB[b, OPM + r] = pm[b * C + r]


class Prototype:
    """The benchmark's batch (``abs_gym.bench.items._batch``: straight, dry, 70 km/h, valve
    commands cycling apply, apply, hold, release, 10 steps per call) in both layouts."""

    def __init__(self, rows: int = 256):
        from abs_gym.sim.batch import VehicleBatch

        if rows % C:
            raise ValueError(f"rows ({rows}) must be a multiple of the block size {C}")
        b = VehicleBatch(rows)
        for i in range(rows):
            b.configure(i, "straight", "stretched_string", "dry")  # the tyres it covers
        b.reset()
        if np.any(b.RS[:, S.RS_ABS_ON] > 0.5):
            raise ValueError("the prototype covers ABS-off rows only")
        self.b = b
        self.n = rows
        self.nb = rows // C
        self.args = b.plant_args()
        pv, p, q, qb, qa, ROAD, QS, ST, SV, PT, PVV = self.args
        self.pt = packed_tuple(p)
        self.cmds = [np.full((rows, 4), c) for c in (1.0, 1.0, 0.0, -1.0)]
        self.pm = np.full(rows, 100e5)
        self.n_sub = 10
        self.X = b.X.copy()  # the product kernel's state
        self.AB = np.zeros((self.nb, NA))  # the prototype's arenas
        pack_blocks(self.AB, b.X, b.RS)
        self.prog = [np.ascontiguousarray(a.reshape(self.nb, C, -1)) for a in (ST, SV, PT, PVV)]
        self.BAD = np.zeros(rows, np.int64)

    def state(self) -> np.ndarray:
        """The prototype's state as (n, N_STATE)."""
        X = np.empty_like(self.X)
        unpack_state(self.AB, X)
        return X

    def product_call(self, k: int) -> None:
        pv, p, q, qb, qa, ROAD, QS, ST, SV, PT, PVV = self.args
        step_batch_serial(
            self.X, self.b.RS, pv, p, q, qb, qa, ROAD, QS, ST, SV, PT, PVV, self.cmds[k % 4],
            self.pm, self.b.dt, self.n_sub, self.BAD,
        )  # fmt: skip

    def prototype_call(self, k: int) -> int:
        """One call (``n_sub`` steps), the inputs' transposition included."""
        pv, p, q, qb = self.args[:4]
        set_inputs(self.AB, self.cmds[k % 4], self.pm)
        return soa_blocks(self.AB, pv, p, self.pt, qb, *self.prog, self.b.dt, self.n_sub)

    def phase_time(self, k: int, reps: int) -> float:
        """Process CPU time of phase ``k`` alone, ``reps`` times over every block."""
        pv, p, q, qb = self.args[:4]
        t = time.process_time()
        phase_time(k, self.AB, pv, p, self.pt, qb, *self.prog, self.b.dt, reps)
        return time.process_time() - t

    def max_difference(self) -> tuple[float, int]:
        """Largest relative difference (floor 1) of the prototype's state against the product's
        over the integrated slots and the outputs, and the slot."""
        keys = np.r_[0 : S.N_DYN, S.O_FX : S.N_STATE]
        a = self.state()[:, keys]
        ref = self.X[:, keys]
        d = np.abs(a - ref) / np.maximum(np.abs(ref), 1.0)
        k = int(np.argmax(d.max(axis=0)))
        return float(d.max()), int(keys[k])


def _tyre_inputs(m: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    uw = rng.uniform(5.0, 30.0, m)
    kap = rng.uniform(-0.3, 0.0, m)
    mu = np.full(m, 0.7)
    return uw, 0.02 * uw * rng.uniform(-1.0, 1.0, m), -kap * uw, rng.uniform(2000.0, 6000.0, m), mu


@njit(cache=False)
def _tyres_rep(model, pt, W, dt, eps, reps):
    for _ in range(reps):
        if model == 0:
            _tyres_ss(pt, W, dt)
        else:
            _tyres_ms(pt, W, dt, eps)


@njit(cache=False)
def _rows4_rep(model, ws, W, q, dt, reps):
    """The same tyres by ``tyre_step4`` one row (four lanes) at a time, with the copies in/out."""
    m = W.shape[1]
    for _ in range(reps):
        for r in range(m // 4):
            for i in range(4):
                k = 4 * r + i
                ws[TL.W_UW + i] = W[L_UW, k]
                ws[TL.W_VW + i] = W[L_VW, k]
                ws[TL.W_VSX + i] = W[L_VSX, k]
                ws[TL.W_FZ + i] = W[L_FZ, k]
                ws[TL.W_MUX + i] = W[L_MUX, k]
                ws[TL.W_MUY + i] = W[L_MUY, k]
                ws[TL.W_KSX + i] = W[L_KSX, k]
                ws[TL.W_KSY + i] = W[L_KSY, k]
                ws[TL.W_S + i] = W[L_S0, k]
                ws[TL.W_S + 4 + i] = W[L_S1, k]
            TL.tyre_step4(model, ws, q, dt)
            for i in range(4):
                k = 4 * r + i
                W[L_S0, k] = ws[TL.W_S + i]
                W[L_S1, k] = ws[TL.W_S + 4 + i]
                W[L_FXO, k] = ws[TL.W_FX + i]
                W[L_FYO, k] = ws[TL.W_FY + i]
                W[L_MZO, k] = ws[TL.W_MZ + i]


def tyres_across_rows(rows: int = 256, rounds: int = 5, reps: int = 200) -> dict:
    """us per row (four tyres) of one lane loop over ``4 rows`` tyres against ``tyre_step4`` per
    row, stretched and modified string; the largest relative force difference."""
    from abs_gym.params.surface import packed_for_scaling
    from abs_gym.params.tir import default_tyre
    from abs_gym.params.transient import default_transient

    tyre = default_tyre()
    p = packed_for_scaling(tyre.pack(), "curve")
    q = default_transient().pack(tyre)
    pt = packed_tuple(p)
    out = {}
    for model, name in ((0, "stretched_string"), (1, "modified_string")):
        m = 4 * rows
        Ws = []
        for _ in range(2):
            W = np.zeros((NW, m))
            W[L_UW], W[L_VW], W[L_VSX], W[L_FZ], mu = _tyre_inputs(m)
            W[L_MUX] = W[L_MUY] = W[L_KSX] = W[L_KSY] = mu
            Ws.append(W)
        ws = TL.work_array(p)
        _tyres_rep(model, pt, Ws[0], 1e-3, q[Q_EPS_F], 20)
        _rows4_rep(model, ws, Ws[1], q, 1e-3, 20)
        f = np.r_[L_FXO, L_FYO, L_MZO]
        diff = float((np.abs(Ws[0][f] - Ws[1][f]) / np.maximum(np.abs(Ws[1][f]), 1.0)).max())
        best = [math.inf, math.inf]
        w0 = Ws[0].copy()
        w0[L_S0] = w0[L_S1] = 0.0
        for _ in range(rounds):
            # fresh states each round: with the same inputs over and over the states settle
            # to values whose arithmetic is slower (1.5x after a few thousand repetitions)
            Ws[0][:] = w0
            Ws[1][:] = w0
            t = time.process_time()
            _tyres_rep(model, pt, Ws[0], 1e-3, q[Q_EPS_F], reps)
            best[0] = min(best[0], time.process_time() - t)
            t = time.process_time()
            _rows4_rep(model, ws, Ws[1], q, 1e-3, reps)
            best[1] = min(best[1], time.process_time() - t)
        out[name] = {
            "across rows": best[0] / reps / rows * 1e6,
            "tyre_step4 per row": best[1] / reps / rows * 1e6,
            "max_rel": diff,
        }
    return out


def measure(rows: int = 256, rounds: int = 5, calls: int = 30) -> dict:
    """Agreement after 40 calls (400 steps), then the per-row step and the prototype timed
    interleaved, then each phase alone; figures in us per row and physics step."""
    pr = Prototype(rows)
    bad = 0
    for k in range(40):
        pr.product_call(k)
        bad += pr.prototype_call(k)
    diff, slot = pr.max_difference()
    steps = calls * pr.n_sub * rows
    best = [math.inf, math.inf]
    for _ in range(rounds):
        t = time.process_time()
        for k in range(calls):
            pr.product_call(k)
        best[0] = min(best[0], time.process_time() - t)
        t = time.process_time()
        for k in range(calls):
            pr.prototype_call(k)
        best[1] = min(best[1], time.process_time() - t)
    x0 = pr.AB.copy()
    phases = {}
    reps = calls * pr.n_sub
    for k, name in enumerate(PHASES):
        bt = math.inf
        for _ in range(rounds):
            pr.AB[:] = x0
            bt = min(bt, pr.phase_time(k, reps))
        phases[name] = bt / (reps * rows) * 1e6
    pr.AB[:] = x0
    return {
        "rows": rows,
        "block": C,
        "max_rel": diff,
        "slot": S.state_names()[slot],
        "not_finite": bad,
        "product us/row-step": best[0] / steps * 1e6,
        "prototype us/row-step": best[1] / steps * 1e6,
        "phases us/row-step": phases,
    }


def training_share(decisions: int = 16384) -> dict:
    """Wall time of a default PPO training (16 envs, env batch serial, one torch thread) and the
    part of it inside the env's kernels (cProfile's own time of ``env_step_serial`` and
    ``step_batch_serial``), after a warm-up update (compilation excluded)."""
    import cProfile
    import dataclasses
    import pstats

    import torch

    from abs_gym._paths import config_path
    from agents.algos import make_model
    from agents.config import load_train_config
    from agents.learner_env import make_train_env

    torch.set_num_threads(1)
    cfg = load_train_config(config_path("train", "default.yaml"), n_envs=16)
    extra = {**cfg.env.extra, "parallel": False}
    cfg = dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, extra=extra))
    venv = make_train_env(cfg)
    model = make_model(cfg.algo, cfg.hyperparams, venv, seed=0, device="cpu", tb_log=None)
    model.learn(model.n_steps * 16)
    prof = cProfile.Profile()
    t0 = time.perf_counter()
    prof.enable()
    model.learn(decisions, reset_num_timesteps=False)
    prof.disable()
    wall = time.perf_counter() - t0
    venv.close()
    kernels = 0.0
    for (_, _, name), row in pstats.Stats(prof).stats.items():
        if name in ("env_step_serial", "step_batch_serial"):
            kernels += row[2]  # own time
    return {"decisions": decisions, "wall_s": wall, "kernels_s": kernels}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rows", type=int, default=256)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument(
        "--training-share",
        action="store_true",
        help="also the env kernels' share of a PPO training",
    )
    a = ap.parse_args(argv)
    res = measure(a.rows, a.rounds)
    print(f"N = {res['rows']}, blocks of {res['block']} rows, stretched string, one thread")
    print(
        f"prototype vs step_batch_serial after 400 steps: largest relative difference "
        f"{res['max_rel']:.1e} ({res['slot']}), rows not finite {res['not_finite']}"
    )
    pp, sp = res["product us/row-step"], res["prototype us/row-step"]
    print("| kernel | us per row and step | steps/s per core | ratio |")
    print("|---|---|---|---|")
    print(f"| step_batch_serial (per-row step) | {pp:.3f} | {1e3 / pp:,.0f} k | 1.00 |")
    print(f"| prototype (step across rows) | {sp:.3f} | {1e3 / sp:,.0f} k | {pp / sp:.2f} |")
    print("\nphases of the prototype, each timed alone:")
    for name, v in res["phases us/row-step"].items():
        print(f"  {name:22s} {v:6.3f} us per row and step")
    print("\nthe four tyres of a row alone (us per row):")
    for name, v in tyres_across_rows(a.rows, a.rounds).items():
        print(
            f"  {name:17s} across rows {v['across rows']:.3f}, tyre_step4 per row "
            f"{v['tyre_step4 per row']:.3f} (ratio {v['tyre_step4 per row'] / v['across rows']:.2f}"
            f"; largest relative difference {v['max_rel']:.1e})"
        )

    if a.training_share:
        sh = training_share()
        print(
            f"\nPPO training (default config, 16 envs, serial, one torch thread): "
            f"{sh['decisions']} decisions in {sh['wall_s']:.2f} s, of which the env kernels "
            f"{sh['kernels_s']:.2f} s ({100 * sh['kernels_s'] / sh['wall_s']:.0f} %)"
        )


if __name__ == "__main__":
    main()
