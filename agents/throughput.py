"""Training throughput of the default PPO configuration: env steps (decisions) per second and
CPU use (process CPU time / wall time = cores busy) for the env batch serial or under
``prange`` and 1 or 2 torch threads.

    python -m agents.throughput --steps 16384

Each variant trains a fresh PPO model from the default config (no evaluation) for ``--steps``
decisions after a warm-up of one update (numba compilation excluded). Machine load from other
processes changes the absolute figures: compare the variants of one run. As ``train.py``, it
sets ``OMP_WAIT_POLICY=PASSIVE`` unless the environment has a value (see there).
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch: train.py says why

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

from abs_gym._paths import config_path  # noqa: E402
from agents.algos import make_model  # noqa: E402
from agents.config import load_train_config  # noqa: E402
from agents.learner_env import make_train_env  # noqa: E402
from agents.training import set_torch_threads  # noqa: E402


def measure(parallel: bool, threads: int, steps: int, n_envs: int | None = None) -> dict:
    """One variant: env steps/s and cores busy of ``steps`` PPO decisions (see module doc);
    ``n_envs`` None: the default config's (its ``n_steps`` kept)."""
    set_torch_threads(threads)
    cfg = load_train_config(config_path("train", "default.yaml"), n_envs=n_envs)
    n_envs = cfg.n_envs
    extra = dict(cfg.env.extra)
    extra["parallel"] = parallel
    cfg = dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, extra=extra))
    venv = make_train_env(cfg)
    model = make_model(cfg.algo, cfg.hyperparams, venv, seed=0, device="cpu", tb_log=None)
    per_update = model.n_steps * n_envs
    model.learn(per_update)  # warm-up: compilation, first update
    c0 = os.times()
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    wall = time.perf_counter() - t0
    c1 = os.times()
    cpu = (c1.user - c0.user) + (c1.system - c0.system)
    venv.close()
    return {
        "parallel": parallel,
        "torch_threads": threads,
        "env_steps_per_s": steps / wall,
        "cpu_cores_busy": cpu / wall,
        "wall_s": wall,
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--steps", type=int, default=16384)
    ap.add_argument("--n-envs", type=int, default=None, help="default: the default config's")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    rows = []
    for parallel, threads in ((False, 1), (True, 1), (False, 2), (True, 2)):
        r = measure(parallel, threads, args.steps, args.n_envs)
        rows.append(r)
        print(
            f"env {'prange' if parallel else 'serial':6s} torch threads {threads}: "
            f"{r['env_steps_per_s']:7.0f} env steps/s, {r['cpu_cores_busy']:.2f} cores busy",
            flush=True,
        )
    print(f"load average at the end: {os.getloadavg()[0]:.2f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
