"""Measurement items of ``python -m abs_gym.bench --baseline REF`` (the worker side).

Run as a script of the current tree by :mod:`abs_gym.bench.compare`, once with the ``abs_gym``
of a checkout of ``REF`` first on ``sys.path`` and once with the current one; it uses only APIs
that both sides have (``Simulator.run``, ``VehicleBatch``, ``AbsBrakingEnv``,
``AbsBrakingVectorEnv``) and nothing of :mod:`abs_gym.bench`, so the old kernels are measured by
the same code as the new ones.

Protocol: one item name per line on stdin; one JSON line per item on stdout with the value of
one timing (the parent keeps the best over its interleaved rounds). ``"where"`` answers the
path of the imported ``abs_gym`` (the parent checks it). Items (``MODEL`` one of the three tyre
models; straight manoeuvre, dry, 70 km/h, dt = 1 ms, one numba thread):

* ``sim/MODEL``: ``Simulator.run`` open loop (driver's full apply, traces recorded every step,
  metrics): simulated seconds per wall second;
* ``sim_abs/MODEL``: the same with the Bosch ABS in the loop;
* ``step/MODEL``: one ``VehicleBatch`` row, 10 physics steps per call with commands cycling
  apply, apply, hold, release (as ``python -m abs_gym.bench``'s "single" rows): x real time;
* ``batch256/MODEL``: 256 rows on one thread (``step_batch_serial``), the same commands:
  physics steps per second per core;
* ``env/MODEL``: the single ``AbsBrakingEnv``, full apply, autoreset: env steps per second;
* ``venv256/MODEL``: ``AbsBrakingVectorEnv(256)`` (serial rows), full apply: env steps/s;
* ``peer``: the CommonRoad multi-body model (``vehiclemodels``, pure Python, SciPy RK45 with
  max_step 1 ms), 1 s of braking from 70 km/h: simulated s per wall s (``null`` when
  ``vehiclemodels`` or SciPy is not installed).
"""

from __future__ import annotations

import json
import sys
import time

import numba
import numpy as np

import abs_gym
from abs_gym.envs.braking import AbsBrakingEnv
from abs_gym.envs.vector import AbsBrakingVectorEnv
from abs_gym.params.enums import TYRE_MODELS
from abs_gym.sim.batch import VehicleBatch
from abs_gym.sim.simulator import Simulator

MODELS = TYRE_MODELS
N_SUB = 10
QUICK = {"step_s": 1.0, "batch_s": 0.1, "env_steps": 1000, "venv_calls": 20}


def _threads_one():
    numba.set_num_threads(1)


def _sim(model, controller):
    sim = Simulator()
    t0 = time.process_time()
    res = sim.run("straight", model, "dry", controller)
    wall = time.process_time() - t0
    return float(res.traces["t"][-1]) / wall


def _batch(model, n, sim_seconds):
    b = VehicleBatch(n)
    for i in range(n):
        b.configure(i, "straight", model, "dry")
    b.parallel_min_rows = n + 1  # serial kernel, one thread
    cmds = [np.full((n, 4), c) for c in (1.0, 1.0, 0.0, -1.0)]
    pm = np.full(n, 100e5)
    n_calls = max(1, int(round(sim_seconds / (N_SUB * b.dt))))
    b.reset()
    t0 = time.process_time()
    for k in range(n_calls):
        b.step(cmds[k % 4], pm, N_SUB)
    wall = time.process_time() - t0
    steps = n_calls * N_SUB * n
    return steps, wall, b.dt


def _step(model):
    steps, wall, dt = _batch(model, 1, QUICK["step_s"])
    return steps * dt / wall


def _batch256(model):
    steps, wall, _ = _batch(model, 256, QUICK["batch_s"])
    return steps / wall


_ENVS: dict = {}


def _env(model):
    key = ("env", model)
    if key not in _ENVS:
        env = AbsBrakingEnv(tyre_model=model, surface="dry", action_mode="continuous")
        env.reset(seed=0)
        _ENVS[key] = env
    env = _ENVS[key]
    a = np.ones(4, np.float32)
    n = QUICK["env_steps"]
    t0 = time.process_time()
    for _ in range(n):
        _, _, te, tr, _ = env.step(a)
        if te or tr:
            env.reset()
    return n / (time.process_time() - t0)


def _venv(model, n_envs=256):
    key = ("venv", model)
    if key not in _ENVS:
        venv = AbsBrakingVectorEnv(
            n_envs, tyre_model=model, surface="dry", action_mode="continuous"
        )
        venv.reset(seed=0)
        _ENVS[key] = venv
    venv = _ENVS[key]
    a = np.ones((n_envs, 4), np.float32)
    k = QUICK["venv_calls"]
    t0 = time.process_time()
    for _ in range(k):
        venv.step(a)
    return k * n_envs / (time.process_time() - t0)


def _peer():
    try:  # optional: the bench extra (pyproject.toml)
        from scipy.integrate import solve_ivp
        from vehiclemodels.init_mb import init_mb
        from vehiclemodels.parameters_vehicle2 import parameters_vehicle2
        from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb
    except ImportError:
        return None
    p = parameters_vehicle2()  # BMW 320i, the vehicle of configs/vehicle/bmw320i.yaml
    x0 = init_mb([0.0, 0.0, 0.0, 70.0 / 3.6, 0.0, 0.0, 0.0], p)
    u = [0.0, -6.0]  # steering rate 0, braking -6 m/s^2
    t0 = time.process_time()
    solve_ivp(lambda t, x: vehicle_dynamics_mb(x, u, p), (0.0, 1.0), x0, "RK45", max_step=1e-3)
    return 1.0 / (time.process_time() - t0)


def measure(item: str):
    if item == "where":
        return abs_gym.__file__
    if item == "peer":
        return _peer()
    kind, model = item.split("/")
    fn = {
        "sim": lambda m: _sim(m, None),
        "sim_abs": lambda m: _sim(m, "bosch"),
        "step": _step,
        "batch256": _batch256,
        "env": _env,
        "venv256": _venv,
    }[kind]
    return fn(model)


def main() -> None:
    _threads_one()
    for line in sys.stdin:
        item = line.strip()
        if not item:
            continue
        if item == "quit":
            break
        try:
            out = {"item": item, "value": measure(item)}
        except Exception as exc:  # reported to the parent, which prints it
            out = {"item": item, "error": f"{type(exc).__name__}: {exc}"}
        sys.stdout.write(json.dumps(out) + "\n")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
