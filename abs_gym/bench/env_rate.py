"""Env throughput: ``python -m abs_gym.bench env [--seconds S] [--models ...] [--sizes ...]``.

Prints env steps per second for the single ``AbsBrakingEnv`` and for the batched
``AbsBrakingVectorEnv`` with N = 1, 16, 64, 256 per tyre model, next to the raw rate of the
physics kernel ``integrate.step_batch`` for the same number of physics substeps (the
"within 1.5x of the kernel" goal). Constant full-apply actions; episodes autoreset.
"""

from __future__ import annotations

import time

import numpy as np

from abs_gym.envs.braking import AbsBrakingEnv
from abs_gym.envs.vector import AbsBrakingVectorEnv
from abs_gym.params.enums import TYRE_MODELS
from abs_gym.physics.integrate import step_batch, step_batch_serial

MODELS = TYRE_MODELS


def single_env_rate(model: str, seconds: float = 2.0) -> float:
    """Env steps per second of the single ``AbsBrakingEnv`` (wall clock)."""
    env = AbsBrakingEnv(tyre_model=model, surface="dry", action_mode="continuous")
    a = np.ones(4, np.float32)
    env.reset(seed=0)
    for _ in range(200):  # warm-up (compilation)
        _, _, te, tr, _ = env.step(a)
        if te or tr:
            env.reset()
    n = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(200):
            _, _, te, tr, _ = env.step(a)
            if te or tr:
                env.reset()
        n += 200
    return n / (time.perf_counter() - t0)


def vector_env_rate(model: str, n_envs: int, seconds: float = 2.0) -> tuple[float, float]:
    """``(env, kernel)``: env steps per second of ``AbsBrakingVectorEnv(n_envs)`` and of the raw
    ``step_batch`` kernel doing the same physics (same rows, substeps, serial/parallel choice)."""
    venv = AbsBrakingVectorEnv(n_envs, tyre_model=model, surface="dry", action_mode="continuous")
    a = np.ones((n_envs, 4), np.float32)
    venv.reset(seed=0)
    for _ in range(20):
        venv.step(a)
    k = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        venv.step(a)
        k += 1
    env_rate = k * n_envs / (time.perf_counter() - t0)
    # raw kernel: the same rows, the same substeps per control period, the same
    # serial/parallel choice as the env
    core = venv.core
    kern = step_batch if core.parallel else step_batch_serial
    b = core.batch
    X = b.X.copy()
    cmd = np.ones((n_envs, 4))
    pm = np.full(n_envs, -1.0)
    bad = np.full(n_envs, -1, dtype=np.int64)
    args = (
        b.RS,
        *b.plant_args(),
        cmd,
        pm,
        b.dt,
        core.n_sub,
        bad,
    )
    kern(X, *args)
    k = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        X[:] = b.X
        kern(X, *args)
        k += 1
    kern_rate = k * n_envs / (time.perf_counter() - t0)
    return env_rate, kern_rate


def env_rate_table(models, sizes, seconds: float = 2.0) -> str:
    """The report of ``python -m abs_gym.bench env`` (one line per tyre model)."""
    lines = [
        "control period 2 ms = 2 physics steps of 1 ms per env step",
        f"{'tyre model':18s} {'single env':>12s} "
        + " ".join(f"{'N=' + str(n):>22s}" for n in sizes),
    ]
    for m in models:
        s = single_env_rate(m, seconds)
        cells = []
        for n in sizes:
            e, k = vector_env_rate(m, n, seconds)
            cells.append(f"{e:9.0f} ({k / e:4.2f}x kern)")
        lines.append(f"{m:18s} {s:10.0f}/s " + " ".join(f"{c:>22s}" for c in cells))
    lines.append("vector cells: env-steps/s (env time / raw step_batch time for the same work)")
    return "\n".join(lines)
