"""Micro-benchmark of ``tyre_step`` per model: ``python -m abs_gym.bench tyre [--steps N]``.

Four tyres stepped at dt = 1 ms through a braking-like input sequence (speed 20 m/s, slip swept
over -0.3..0, small side slip, loads 3..5 kN, a part below v_low at 1 m/s), called from a numba
loop, as the vehicle integrator calls it. Prints the wall time per vehicle step (4 tyre calls),
best of seven runs (wall and process CPU time: the machine may be shared).
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from abs_gym.params.enums import TYRE_MODELS
from abs_gym.params.tir import default_tyre
from abs_gym.params.transient import default_transient
from abs_gym.physics.transient import N_TYRE_STATE, tyre_step


@njit
def _run(model, n, p, q, dt):
    s = np.zeros((4, N_TYRE_STATE))
    acc = 0.0
    for k in range(n):
        ph = (k % 1000) / 1000.0
        uw = 20.0 if k % 10000 < 9000 else 1.0
        for i in range(4):
            kap = -0.3 * ph * (1.0 + 0.1 * i)
            vsx = -kap * uw
            vw = 0.02 * uw * (i - 1.5) / 1.5
            fz = 3000.0 + 500.0 * i
            fx, fy, mz = tyre_step(model, s[i], uw, vw, vsx, fz, 0.0, 1.0, 1.0, p, q, dt)
            acc += fx + fy + mz
    return acc


MODELS = TYRE_MODELS


def tyre_step_time(model, n: int = 20000, repeats: int = 7) -> tuple[float, float]:
    """``(wall, cpu)`` microseconds per vehicle step (4 x ``tyre_step``) of tyre model
    ``model`` (name or code), best of ``repeats`` runs of ``n`` steps."""
    code = MODELS.index(model) if isinstance(model, str) else int(model)
    tyre = default_tyre()
    p = np.ascontiguousarray(tyre.pack())
    q = default_transient().pack(tyre)
    _run(code, 10, p, q, 1e-3)  # compile
    best = best_cpu = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        c0 = time.process_time()
        _run(code, n, p, q, 1e-3)
        best_cpu = min(best_cpu, time.process_time() - c0)
        best = min(best, time.perf_counter() - t0)
    return best / n * 1e6, best_cpu / n * 1e6
