"""Micro-benchmark of the vectorised Magic Formula (the SIMD-lanes spike, docs/performance.md):
``python -m abs_gym.bench lanes [--rounds R]``.

One combined-slip evaluation (load terms + Fx, Fy, Mz) per tyre: the scalar kernel
(:func:`abs_gym.physics.magic_formula.mf_forces`, libm ``sin``/``cos``/``atan``/``exp``) against
the branch-free lane kernel (:func:`abs_gym.physics.mf_lanes.mf_forces_lanes`, polynomial
transcendentals of :mod:`abs_gym.physics.fastmath`), called on chunks of m tyres (m = 4: the
four wheels of one vehicle; larger m: chunks of a batch's tyres) over 4096 braking-like inputs
(loads 1.5-7 kN, kappa -1..0.2, alpha +-0.2 rad, mu 0.2-1). Process CPU time, the variants
interleaved in each round, best of the rounds; ns per tyre and the ratio to the scalar kernel
measured in the same run. Also the four functions alone (ns per element in a vectorised loop).
"""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit

from abs_gym.params.surface import packed_for_scaling
from abs_gym.params.tir import default_tyre
from abs_gym.params.transient import default_transient
from abs_gym.physics import fastmath as fm
from abs_gym.physics import tyre_lanes as TL
from abs_gym.physics.magic_formula import mf_forces
from abs_gym.physics.mf_lanes import FASTMATH, mf_forces_lanes, packed_tuple
from abs_gym.physics.transient import N_TYRE_STATE, tyre_step

CHUNKS = (4, 16, 64, 4096)


@njit(cache=True)
def _scalar(p, fz, ka, al, ga, mx, my, fx, fy, mz, reps):
    for _ in range(reps):
        for i in range(fz.shape[0]):
            a, b, c = mf_forces(p, fz[i], ka[i], al[i], ga[i], mx[i], my[i])
            fx[i] = a
            fy[i] = b
            mz[i] = c


@njit(cache=True)
def _lanes(p, m, fz, ka, al, ga, mx, my, fx, fy, mz, reps):
    pt = packed_tuple(p)
    for _ in range(reps):
        for j in range(fz.shape[0] // m):
            s = m * j
            e = s + m
            mf_forces_lanes(
                pt, fz[s:e], ka[s:e], al[s:e], ga[s:e], mx[s:e], my[s:e], fx[s:e], fy[s:e], mz[s:e]
            )


@njit(cache=True)
def _inputs_at(k, i):
    """The tyre_step benchmark's inputs of step k, wheel i (20 m/s: above v_low)."""
    ph = (k % 1000) / 1000.0
    kap = -0.3 * ph * (1.0 + 0.1 * i)
    uw = 20.0
    return uw, 0.02 * uw * (i - 1.5) / 1.5, -kap * uw, 3000.0 + 500.0 * i, 0.5 + 0.1 * i


@njit(cache=True)
def _step_scalar(n, p, q, dt, out):
    s = np.zeros((4, N_TYRE_STATE))
    for k in range(n):
        for i in range(4):
            uw, vw, vsx, fz, mu = _inputs_at(k, i)
            fx, fy, mz = tyre_step(0, s[i], uw, vw, vsx, fz, 0.0, mu, mu, p, q, dt)
            out[k, i, 0] = fx
            out[k, i, 1] = fy
            out[k, i, 2] = mz


@njit(cache=True)
def _step_lanes(n, p, q, dt, out):
    """The vehicle step's lane kernel: ``tyre_lanes.tyre_step4`` for the stretched string."""
    ws = TL.work_array(p)
    for k in range(n):
        for i in range(4):
            uw, vw, vsx, fz, mu = _inputs_at(k, i)
            ws[TL.W_UW + i] = uw
            ws[TL.W_VW + i] = vw
            ws[TL.W_VSX + i] = vsx
            ws[TL.W_FZ + i] = fz
            TL.set_friction(ws, i, mu, mu)
        TL.tyre_step4(0, ws, q, dt)
        for i in range(4):
            out[k, i, 0] = ws[TL.W_FX + i]
            out[k, i, 1] = ws[TL.W_FY + i]
            out[k, i, 2] = ws[TL.W_MZ + i]


def string_step_benchmark(rounds: int = 7, steps: int = 20000) -> dict:
    """Stretched-string ``tyre_step`` x 4 (one vehicle step) against the vehicle step's lane
    kernel ``tyre_lanes.tyre_step4`` on the four wheels (the inputs of ``python -m abs_gym.bench tyre`` above v_low), us per vehicle
    step, interleaved, best of ``rounds``; ``max_rel``: largest relative force difference."""
    tyre = default_tyre()
    p = packed_for_scaling(tyre.pack(), "curve")
    q = default_transient().pack(tyre)
    o = [np.empty((steps, 4, 3)) for _ in range(2)]
    ks = (_step_scalar, _step_lanes)
    for j, k in enumerate(ks):
        k(steps, p, q, 1e-3, o[j])
    best = [math.inf, math.inf]
    for _ in range(rounds):
        for j, k in enumerate(ks):
            t = time.process_time()
            k(steps, p, q, 1e-3, o[j])
            best[j] = min(best[j], time.process_time() - t)
    rel = np.abs(o[1] - o[0]) / np.maximum(np.abs(o[0]), 1.0)
    return {
        "tyre_step x 4": best[0] / steps * 1e6,
        "tyre_step4": best[1] / steps * 1e6,
        "max_rel": float(rel.max()),
    }


def _fn_kernel(f):
    @njit(fastmath=FASTMATH, error_model="numpy", boundscheck=False)
    def k(x, out, reps):
        for _ in range(reps):
            for i in range(x.size):
                out[i] = f(x[i])

    return k


FUNCTIONS = (
    ("atan", math.atan, fm.atan_f),
    ("sin", math.sin, fm.sin_f),
    ("cos", math.cos, fm.cos_f),
    ("exp", math.exp, fm.exp_f),
)


def inputs(n: int = 4096, seed: int = 0):
    """The benchmark's inputs (fz, kappa, alpha, gamma, mu_x, mu_y), each (n,)."""
    rng = np.random.default_rng(seed)
    mu = rng.uniform(0.2, 1.0, n)
    return (
        rng.uniform(1500.0, 7000.0, n),
        rng.uniform(-1.0, 0.2, n),
        rng.uniform(-0.2, 0.2, n),
        np.zeros(n),
        mu,
        mu.copy(),
    )


def lanes_benchmark(rounds: int = 7, reps: int = 10, scaling: str = "curve") -> dict:
    """{variant: ns per tyre}, the variants interleaved, best of ``rounds``; also the largest
    relative difference of the lane kernel's forces from the scalar kernel's (``max_rel``)."""
    p = packed_for_scaling(default_tyre().pack(), scaling)
    x = inputs()
    n = x[0].shape[0]
    ref = [np.empty(n) for _ in range(3)]
    out = [np.empty(n) for _ in range(3)]
    _scalar(p, *x, *ref, 1)
    variants = [("scalar libm", None)] + [(f"lanes, m = {m}", m) for m in CHUNKS]
    max_rel = 0.0
    for _, m in variants[1:]:
        _lanes(p, m, *x, *out, 1)
        for a, b in zip(out, ref, strict=True):
            max_rel = max(max_rel, float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1.0))))
    best = {name: math.inf for name, _ in variants}
    for _ in range(rounds):
        for name, m in variants:
            t = time.process_time()
            if m is None:
                _scalar(p, *x, *ref, reps)
            else:
                _lanes(p, m, *x, *out, reps)
            best[name] = min(best[name], time.process_time() - t)
    res = {name: best[name] / reps / n * 1e9 for name, _ in variants}
    res["max_rel"] = max_rel
    return res


def functions_benchmark(rounds: int = 7, reps: int = 200) -> dict:
    """{name: (ns per element libm, ns per element polynomial)} in a vectorisable loop."""
    x = np.random.default_rng(0).uniform(-3.0, 3.0, 4096)
    out = np.empty_like(x)
    res = {}
    for name, lib, poly in FUNCTIONS:
        ks = (_fn_kernel(lib), _fn_kernel(poly))
        for k in ks:
            k(x, out, 1)
        best = [math.inf, math.inf]
        for _ in range(rounds):
            for j, k in enumerate(ks):
                t = time.process_time()
                k(x, out, reps)
                best[j] = min(best[j], time.process_time() - t)
        res[name] = tuple(b / reps / x.size * 1e9 for b in best)
    return res


def lanes_table(res: dict, fres: dict, sres: dict | None = None) -> str:
    base = res["scalar libm"]
    lines = ["one combined-slip MF evaluation (load terms + Fx, Fy, Mz), ns per tyre:"]
    for name, v in res.items():
        if name == "max_rel":
            continue
        lines.append(f"  {name:18s} {v:8.1f}   scalar / this {base / v:5.2f}")
    lines.append(f"  largest relative difference lanes vs scalar: {res['max_rel']:.1e}")
    lines.append("functions alone, ns per element (libm / polynomial, ratio):")
    for name, (a, b) in fres.items():
        lines.append(f"  {name:5s} {a:6.2f} / {b:6.2f}   {a / b:5.2f}")
    if sres is not None:
        a, b = sres["tyre_step x 4"], sres["tyre_step4"]
        lines.append("stretched-string tyre step, four wheels, us per vehicle step:")
        lines.append(f"  tyre_step x 4 {a:6.3f}   tyre_step4 {b:6.3f}   ratio {a / b:5.2f}")
        lines.append(f"  largest relative force difference: {sres['max_rel']:.1e}")
    return "\n".join(lines)
