"""Plain vectorised NumPy Magic Formula (PAC2002 / MF 5.2 and MF 6.1), the tests' reference.

Written from the equations (PAC2002 documentation; Pacejka 2006 sec. 4.3.2, eqs 4.E1-4.E78; MF 6.1
changes from Pacejka & Besselink 2012), not from the numba kernels: coefficients by name from
``TyreParams.coefficients``, whole arrays at a time, no shared helpers. Slow and obvious on
purpose. Same conventions and limits as ``abs_gym.physics.magic_formula`` (see its docstring).
"""

from __future__ import annotations

import numpy as np

EPS = 1e-6


def _away(x):
    """x pushed away from 0 by EPS with sign (sign(0) = +1)."""
    return x + EPS * np.where(x >= 0, 1.0, -1.0)


def _guard(x, tiny=1e-12):
    """x, or +-tiny where |x| < tiny (a guarded denominator)."""
    return np.where(np.abs(x) < tiny, np.where(x >= 0, tiny, -tiny), x)


def _range(c, lo, hi, x):
    if c[hi] > c[lo]:
        return np.clip(x, c[lo], c[hi])
    return x


def forces(tp, fz, kappa, alpha, gamma=0.0, mu_x=1.0, mu_y=1.0):
    """(fx, fy, mz) arrays for a TyreParams ``tp``; fz <= 0 gives zeros."""
    c = tp.coefficients
    mf61 = tp.format == "MF61"
    fz, kappa, alpha, gamma, mu_x, mu_y = np.broadcast_arrays(
        *(np.asarray(v, dtype=float) for v in (fz, kappa, alpha, gamma, mu_x, mu_y))
    )
    fz_in = fz
    # limits (useMode 111): kappa, alpha, gamma clamped; fz <= FZMAX; below FZMIN scaled
    kappa = _range(c, "KPUMIN", "KPUMAX", kappa)
    alpha = _range(c, "ALPMIN", "ALPMAX", alpha)
    gamma = _range(c, "CAMMIN", "CAMMAX", gamma)
    Fz = fz_in.copy()
    Fz = np.minimum(Fz, c["FZMAX"] if c["FZMAX"] > c["FZMIN"] else 10.0 * c["FNOMIN"])
    scale = np.ones_like(Fz)
    if c["FZMIN"] > 0:
        low = Fz < c["FZMIN"]
        scale = np.where(low, Fz / c["FZMIN"], 1.0)
        Fz = np.where(low, c["FZMIN"], Fz)
    pos = fz_in > 0
    Fz = np.where(pos, Fz, 1.0)  # dummy load where the result is zeroed anyway

    Fz0p = c["FNOMIN"] * c["LFZO"]
    dfz = (Fz - Fz0p) / Fz0p
    nom = c["NOMPRES"]
    dpi = (c["INFLPRES"] - nom) / nom if nom > 0 else 0.0
    LMUX = c["LMUX"] * mu_x
    LMUY = c["LMUY"] * mu_y
    A = 10.0
    if mf61:
        LMUXv = A * LMUX / (1 + (A - 1) * LMUX)
        LMUYv = A * LMUY / (1 + (A - 1) * LMUY)
        gx = gy = gz = gamma
    else:
        LMUXv, LMUYv = LMUX, LMUY
        gx, gy, gz = gamma * c["LGAX"], gamma * c["LGAY"], gamma * c["LGAZ"]

    # ---------------- Fx0 -------------------------------------------------------------------
    Cx = c["PCX1"] * c["LCX"]
    mux = (c["PDX1"] + c["PDX2"] * dfz) * (1 - c["PDX3"] * gx**2) * LMUX
    Kxk = Fz * (c["PKX1"] + c["PKX2"] * dfz) * np.exp(c["PKX3"] * dfz) * c["LKX"]
    if mf61:
        mux = mux * (1 + c["PPX3"] * dpi + c["PPX4"] * dpi**2)
        Kxk = Kxk * (1 + c["PPX1"] * dpi + c["PPX2"] * dpi**2)
    Dx = mux * Fz
    Bx = Kxk / _away(Cx * Dx)
    SHx = (c["PHX1"] + c["PHX2"] * dfz) * c["LHX"]
    SVx = Fz * (c["PVX1"] + c["PVX2"] * dfz) * c["LVX"] * LMUXv
    kx = kappa + SHx
    Ex = (
        (c["PEX1"] + c["PEX2"] * dfz + c["PEX3"] * dfz**2)
        * (1 - c["PEX4"] * np.sign(kx))
        * c["LEX"]
    )
    Ex = np.minimum(Ex, 1.0)
    Fx0 = Dx * np.sin(Cx * np.arctan(Bx * kx - Ex * (Bx * kx - np.arctan(Bx * kx)))) + SVx

    # ---------------- Fy0 -------------------------------------------------------------------
    def fy0(g):
        if mf61:
            Kya = (
                c["PKY1"]
                * Fz0p
                * (1 + c["PPY1"] * dpi)
                * (1 - c["PKY3"] * np.abs(g))
                * np.sin(
                    c["PKY4"]
                    * np.arctan(
                        Fz / Fz0p / _guard((c["PKY2"] + c["PKY5"] * g**2) * (1 + c["PPY2"] * dpi))
                    )
                )
                * c["LKY"]
            )
            SVyg = Fz * (c["PVY3"] + c["PVY4"] * dfz) * g * c["LKYC"] * LMUYv
            Kyg0 = Fz * (c["PKY6"] + c["PKY7"] * dfz) * (1 + c["PPY5"] * dpi) * c["LKYC"]
            SHy = (c["PHY1"] + c["PHY2"] * dfz) * c["LHY"] + (Kyg0 * g - SVyg) / _away(Kya)
            SVy = Fz * (c["PVY1"] + c["PVY2"] * dfz) * c["LVY"] * LMUYv + SVyg
            muy = (
                (c["PDY1"] + c["PDY2"] * dfz)
                * (1 + c["PPY3"] * dpi + c["PPY4"] * dpi**2)
                * (1 - c["PDY3"] * g**2)
                * LMUY
            )
            ay = alpha + SHy
            Ey = (
                (c["PEY1"] + c["PEY2"] * dfz)
                * (1 + c["PEY5"] * g**2 - (c["PEY3"] + c["PEY4"] * g) * np.sign(ay))
                * c["LEY"]
            )
        else:
            Kya = (
                c["PKY1"]
                * Fz0p
                * np.sin(2 * np.arctan(Fz / _guard(c["PKY2"] * Fz0p)))
                * (1 - c["PKY3"] * np.abs(g))
                * c["LKY"]
            )
            SHy = (c["PHY1"] + c["PHY2"] * dfz) * c["LHY"] + c["PHY3"] * g
            SVy = (
                Fz
                * ((c["PVY1"] + c["PVY2"] * dfz) * c["LVY"] + (c["PVY3"] + c["PVY4"] * dfz) * g)
                * LMUY
            )
            muy = (c["PDY1"] + c["PDY2"] * dfz) * (1 - c["PDY3"] * g**2) * LMUY
            ay = alpha + SHy
            Ey = (
                (c["PEY1"] + c["PEY2"] * dfz)
                * (1 - (c["PEY3"] + c["PEY4"] * g) * np.sign(ay))
                * c["LEY"]
            )
        Ey = np.minimum(Ey, 1.0)
        Cy = c["PCY1"] * c["LCY"]
        Dy = muy * Fz
        By = Kya / _away(Cy * Dy)
        F = Dy * np.sin(Cy * np.arctan(By * ay - Ey * (By * ay - np.arctan(By * ay)))) + SVy
        return F, muy, Kya, By, Cy, SHy, SVy

    Fy0, muy, Kya, By, Cy, SHy, SVy = fy0(gy)

    # ---------------- combined slip ---------------------------------------------------------
    g2 = gamma**2 if mf61 else 0.0
    Bxa = (c["RBX1"] + c["RBX3"] * g2) * np.cos(np.arctan(c["RBX2"] * kappa)) * c["LXAL"]
    Cxa = c["RCX1"]
    Exa = np.minimum(c["REX1"] + c["REX2"] * dfz, 1.0)
    SHxa = c["RHX1"]
    As = alpha + SHxa
    Gxa = np.cos(Cxa * np.arctan(Bxa * As - Exa * (Bxa * As - np.arctan(Bxa * As)))) / _guard(
        np.cos(Cxa * np.arctan(Bxa * SHxa - Exa * (Bxa * SHxa - np.arctan(Bxa * SHxa))))
    )
    Fx = Gxa * Fx0

    gs = gamma if mf61 else gy
    DVyk = (
        muy
        * Fz
        * (c["RVY1"] + c["RVY2"] * dfz + c["RVY3"] * gs)
        * np.cos(np.arctan(c["RVY4"] * alpha))
    )
    SVyk = DVyk * np.sin(c["RVY5"] * np.arctan(c["RVY6"] * kappa)) * c["LVYKA"]
    SHyk = c["RHY1"] + c["RHY2"] * dfz
    Eyk = np.minimum(c["REY1"] + c["REY2"] * dfz, 1.0)
    Cyk = c["RCY1"]
    Byk = (
        (c["RBY1"] + c["RBY4"] * g2)
        * np.cos(np.arctan(c["RBY2"] * (alpha - c["RBY3"])))
        * c["LYKA"]
    )
    Ks = kappa + SHyk
    Gyk = np.cos(Cyk * np.arctan(Byk * Ks - Eyk * (Byk * Ks - np.arctan(Byk * Ks)))) / _guard(
        np.cos(Cyk * np.arctan(Byk * SHyk - Eyk * (Byk * SHyk - np.arctan(Byk * SHyk))))
    )
    Fy = Gyk * Fy0 + SVyk

    # ---------------- Mz --------------------------------------------------------------------
    R0 = c["UNLOADED_RADIUS"]
    if mf61:
        Bt = (
            (c["QBZ1"] + c["QBZ2"] * dfz + c["QBZ3"] * dfz**2)
            * (1 + c["QBZ4"] * gz + c["QBZ5"] * np.abs(gz) + c["QBZ6"] * gz**2)
            * c["LKY"]
            / _guard(LMUY)
        )
        Dt = (
            Fz
            * (R0 / Fz0p)
            * (c["QDZ1"] + c["QDZ2"] * dfz)
            * (1 - c["PPZ1"] * dpi)
            * c["LTR"]
            * (1 + c["QDZ3"] * np.abs(gz) + c["QDZ4"] * gz**2)
        )
        Dr = (
            Fz
            * R0
            * (
                (c["QDZ6"] + c["QDZ7"] * dfz) * c["LRES"]
                + (
                    (c["QDZ8"] + c["QDZ9"] * dfz) * (1 + c["PPZ2"] * dpi)
                    + (c["QDZ10"] + c["QDZ11"] * dfz) * np.abs(gz)
                )
                * gz
                * c["LKZC"]
            )
            * LMUY
        )
        Fyp = Gyk * fy0(np.zeros_like(gamma))[0]
    else:
        Bt = (
            (c["QBZ1"] + c["QBZ2"] * dfz + c["QBZ3"] * dfz**2)
            * (1 + c["QBZ4"] * gz + c["QBZ5"] * np.abs(gz))
            * c["LKY"]
            / _guard(LMUY)
        )
        Dt = (
            Fz
            * (c["QDZ1"] + c["QDZ2"] * dfz)
            * (1 + c["QDZ3"] * gz + c["QDZ4"] * gz**2)
            * (R0 / Fz0p)
            * c["LTR"]
        )
        Dr = (
            Fz
            * ((c["QDZ6"] + c["QDZ7"] * dfz) * c["LRES"] + (c["QDZ8"] + c["QDZ9"] * dfz) * gz)
            * R0
            * LMUY
        )
        Fyp = Fy - SVyk
    SHt = c["QHZ1"] + c["QHZ2"] * dfz + (c["QHZ3"] + c["QHZ4"] * dfz) * gz
    at = alpha + SHt
    ar = alpha + SHy + SVy / _away(Kya)
    Ct = c["QCZ1"]
    Et = (c["QEZ1"] + c["QEZ2"] * dfz + c["QEZ3"] * dfz**2) * (
        1 + (c["QEZ4"] + c["QEZ5"] * gz) * (2 / np.pi) * np.arctan(Bt * Ct * at)
    )
    Et = np.minimum(Et, 1.0)
    Br = c["QBZ9"] * c["LKY"] / _guard(LMUY) + c["QBZ10"] * By * Cy
    ratio = Kxk / _away(Kya)
    at_eq = np.sqrt(at**2 + (ratio * kappa) ** 2) * np.where(at >= 0, 1.0, -1.0)
    ar_eq = np.sqrt(ar**2 + (ratio * kappa) ** 2) * np.where(ar >= 0, 1.0, -1.0)
    t = (
        Dt
        * np.cos(Ct * np.arctan(Bt * at_eq - Et * (Bt * at_eq - np.arctan(Bt * at_eq))))
        * np.cos(alpha)
    )
    Mzr = Dr * np.cos(np.arctan(Br * ar_eq)) * np.cos(alpha)
    s = (c["SSZ1"] + c["SSZ2"] * (Fy / Fz0p) + (c["SSZ3"] + c["SSZ4"] * dfz) * gz) * R0 * c["LS"]
    Mz = -t * Fyp + Mzr + s * Fx

    z = np.where(pos, scale, 0.0)
    return Fx * z, Fy * z, Mz * z


def _relaxation_load(c, fz):
    """The load of the relaxation lengths: FZMIN (1 % FNOMIN without one) .. FZMAX (10 FNOMIN)."""
    lo = c["FZMIN"] if c["FZMIN"] > 0 else 0.01 * c["FNOMIN"]
    Fz = np.maximum(fz, lo)
    return np.minimum(Fz, c["FZMAX"] if c["FZMAX"] > lo else 10.0 * c["FNOMIN"])


def carcass_stiffness(tp, fz):
    """(Cx, Cy) [N/m]: MF 6.1 Cx0 (1 + PCFX1 dfz + PCFX2 dfz^2)(1 + PCFX3 dpi), same for y
    (Besselink, Schmeitz & Pacejka 2010, eqs 17-18), dfz with Fz0' = FNOMIN LFZO, dpi =
    (INFLPRES - NOMPRES)/NOMPRES; other formats: the file's values."""
    c = tp.coefficients
    Fz = _relaxation_load(c, np.asarray(fz, float))
    cx0 = np.full_like(Fz, c["LONGITUDINAL_STIFFNESS"])
    cy0 = np.full_like(Fz, c["LATERAL_STIFFNESS"])
    if tp.format != "MF61":
        return cx0, cy0
    Fz0p = c["FNOMIN"] * c["LFZO"]
    dfz = (Fz - Fz0p) / Fz0p
    dpi = (c["INFLPRES"] - c["NOMPRES"]) / c["NOMPRES"] if c["NOMPRES"] > 0 else 0.0
    cx = cx0 * (1 + c["PCFX1"] * dfz + c["PCFX2"] * dfz**2) * (1 + c["PCFX3"] * dpi)
    cy = cy0 * (1 + c["PCFY1"] * dfz + c["PCFY2"] * dfz**2) * (1 + c["PCFY3"] * dpi)
    return cx, cy


def relaxation_lengths(tp, fz, gamma=0.0):
    """(sigma_kappa, sigma_alpha): eqs (9)-(10) with exp(-PTX3 dfz), or |Kxk/Cx|, |Kya/Cy|."""
    c = tp.coefficients
    fz, gamma = np.broadcast_arrays(np.asarray(fz, float), np.asarray(gamma, float))
    Fz = _relaxation_load(c, fz)
    g = _range(c, "CAMMIN", "CAMMAX", gamma)
    Fz0 = c["FNOMIN"]
    Fz0p = Fz0 * c["LFZO"]
    dfz = (Fz - Fz0p) / Fz0p
    R0 = c["UNLOADED_RADIUS"]
    if tp.has_relaxation_coefficients:
        sk = Fz * (c["PTX1"] + c["PTX2"] * dfz) * np.exp(-c["PTX3"] * dfz) * R0 / Fz0 * c["LSGKP"]
        sa = (
            c["PTY1"]
            * np.sin(2 * np.arctan(Fz / (c["PTY2"] * Fz0 * c["LFZO"])))
            * (1 - c["PKY3"] * np.abs(g))
            * R0
            * c["LFZO"]
            * c["LSGAL"]
        )
        return sk, sa
    # slip stiffness / carcass stiffness (eqs 15, 18): through forces() at the clamped load
    kxk = slip_stiffness_fd(tp, Fz)
    kya = cornering_stiffness_fd(tp, Fz, g)
    cx, cy = carcass_stiffness(tp, Fz)
    return np.abs(kxk / cx), np.abs(kya / cy)


def slip_stiffness_fd(tp, fz, h=1e-7):
    """dFx0/dkappa at kappa = -SHx by central differences (independent of the Kxk formula)."""
    c = tp.coefficients
    fz = np.asarray(fz, float)
    Fz0p = c["FNOMIN"] * c["LFZO"]
    shx = (c["PHX1"] + c["PHX2"] * (fz - Fz0p) / Fz0p) * c["LHX"]
    fp = forces(tp, fz, -shx + h, 0.0)[0]
    fm = forces(tp, fz, -shx - h, 0.0)[0]
    return (fp - fm) / (2 * h)


def cornering_stiffness_fd(tp, fz, gamma=0.0, h=1e-7):
    """dFy0/dalpha at alpha = -SHy by central differences (gamma = 0 branch of SHy)."""
    c = tp.coefficients
    fz = np.asarray(fz, float)
    Fz0p = c["FNOMIN"] * c["LFZO"]
    dfz = (fz - Fz0p) / Fz0p
    shy = (c["PHY1"] + c["PHY2"] * dfz) * c["LHY"]
    fp = forces(tp, fz, 0.0, -shy + h, gamma)[1]
    fm = forces(tp, fz, 0.0, -shy - h, gamma)[1]
    return (fp - fm) / (2 * h)
