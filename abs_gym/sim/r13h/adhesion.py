"""Appendix 2: the adhesion coefficients k_f, k_r of a surface from braking-rate sweeps without
ABS (cached per car and tyre model; :func:`clear_cache`)."""

from __future__ import annotations

import math

from abs_gym.params.enums import TyreModel
from abs_gym.params.road import FrictionMap
from abs_gym.physics.magic_formula import mf_unloaded_radius
from abs_gym.sim.r13h.config import BAR, K_LOCK_SPEED, RECORD_EVERY, T_BRAKE, R13HConfig
from abs_gym.sim.r13h.measures import longest_lock, speed_fall_time
from abs_gym.sim.r13h.runs import _scenario
from abs_gym.sim.spec import RunSpec, resolve_surface
from abs_gym.units import KMH, G


def _vehicle_numbers(sim) -> dict:
    """P [kg], F_f, F_r [N] static axle loads, h [m] cg height, E [m] wheelbase."""
    vp = sim.vehicle
    loads = vp.static_wheel_loads
    m_u = 2.0 * (vp.front.unsprung_mass + vp.rear.unsprung_mass)
    r0 = mf_unloaded_radius(sim.p)
    h = (vp.sprung_mass * vp.h_G + m_u * r0) / vp.total_mass
    return {
        "P": vp.total_mass,
        "F_f": float(loads[:2].sum()),
        "F_r": float(loads[2:].sum()),
        "h": h,
        "E": vp.wheelbase,
    }


_K_CACHE: dict = {}


def _sim_key(sim) -> tuple:
    return (
        hash(sim.pv.tobytes()),
        hash(sim.p.tobytes()),
        hash(sim.q.tobytes()),
        hash(sim.qb.tobytes()),
        sim.dt,
    )


def axle_braking_rate(sim, model, mu: float, axle: str, p_max: float) -> dict:
    """Appendix 2: the largest braking rate z_m = 0.566 / t(40 -> 20 km/h) with only ``axle``
    ("front" / "rear") braked, without ABS and without wheel lock above 20 km/h, found by a
    pressure sweep (5 bar steps, then bisection of the lock boundary to 0.1 bar)."""
    return _axle_rate(sim, RunSpec.of(model, FrictionMap.uniform(mu)), axle, p_max)


def _axle_rate(sim, spec: RunSpec, axle: str, p_max: float) -> dict:
    """:func:`axle_braking_rate` on the resolved uniform surface of ``spec`` (every run of
    the sweep takes it)."""
    cmd = [1.0, 1.0, -1.0, -1.0] if axle == "front" else [-1.0, -1.0, 1.0, 1.0]
    wheels = (0, 1) if axle == "front" else (2, 3)
    runs = 0

    def z_of(p):
        nonlocal runs
        runs += 1
        scen = _scenario(f"k_{axle}", 50.0 * KMH, p, R13HConfig(), 19.0 * KMH, t_max=60.0)
        res = sim.run_spec(scen, spec, None, record_every=RECORD_EVERY, commands=cmd)
        tr = res.traces
        locked = longest_lock(tr, wheels, K_LOCK_SPEED) > 0.0
        t = speed_fall_time(tr, 40.0 * KMH, 20.0 * KMH, T_BRAKE)
        return (0.566 / t if math.isfinite(t) and t > 0 else 0.0), locked

    best = (0.0, 0.0)
    p_lo = 0.0  # no pressure: no lock (bisection below 5 bar on very low mu)
    p_hi = None
    p = 5.0 * BAR
    while p <= p_max + 1e-6:
        z, locked = z_of(p)
        if locked:
            p_hi = p
            break
        p_lo = p
        best = max(best, (z, p))
        p += 5.0 * BAR
    if p_hi is not None:
        while p_hi - p_lo > 0.1 * BAR:
            pm = 0.5 * (p_lo + p_hi)
            z, locked = z_of(pm)
            if locked:
                p_hi = pm
            else:
                p_lo = pm
                best = max(best, (z, pm))
    return {"z_m": best[0], "p": best[1], "runs": runs, "lock_found": p_hi is not None}


def adhesion_coefficients(sim, model, mu: float, p_max: float = 150.0 * BAR) -> dict:
    """Appendix 2: k_f, k_r of a surface of peak friction ``mu`` (cached per car and tyre
    model). k_f = (z_m P g - 0.015 F_r) / (F_f + h/E z_m P g), k_r = (z_m P g - 0.015 F_f) /
    (F_r - h/E z_m P g); ``k``: the surface's coefficient, (k_f F_f + k_r F_r) / (P g)."""
    return adhesion_of(sim, TyreModel.parse(model), mu, p_max)


def adhesion_of(sim, model: TyreModel, mu: float, p_max: float = 150.0 * BAR) -> dict:
    """:func:`adhesion_coefficients` of a parsed tyre model (the R13-H tests': parsed once)."""
    key = (_sim_key(sim), model, float(mu), float(p_max))
    if key in _K_CACHE:
        return _K_CACHE[key]
    vn = _vehicle_numbers(sim)
    P, F_f, F_r, h, E = vn["P"], vn["F_f"], vn["F_r"], vn["h"], vn["E"]
    spec = RunSpec(model, resolve_surface(FrictionMap.uniform(mu)))
    fr = _axle_rate(sim, spec, "front", p_max)
    rr = _axle_rate(sim, spec, "rear", p_max)
    zf, zr = fr["z_m"], rr["z_m"]
    k_f = (zf * P * G - 0.015 * F_r) / (F_f + h / E * zf * P * G)
    k_r = (zr * P * G - 0.015 * F_f) / (F_r - h / E * zr * P * G)
    out = {
        "z_f": zf,
        "z_r": zr,
        "p_f": fr["p"],
        "p_r": rr["p"],
        "k_f": round(k_f, 3),  # Appendix 2: rounded to three decimals
        "k_r": round(k_r, 3),
        "k": round((k_f * F_f + k_r * F_r) / (P * G), 3),
        "runs": fr["runs"] + rr["runs"],
        **vn,
    }
    _K_CACHE[key] = out
    return out


def clear_cache() -> None:
    """Forget the cached adhesion coefficients (Appendix 2 sweeps)."""
    _K_CACHE.clear()
