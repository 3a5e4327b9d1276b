"""SB3 PPO with its own default hyperparameters on an env id, scored against Bosch on the 18
cells (docs/training.md, "Default PPO on the main id").

    python -m studies.default_ppo --env abs_gym/AbsBraking-v3 --seeds 0,1,2 --out runs/dppo/v3
    python -m studies.default_ppo --env abs_gym/AbsBraking-v3 --kwargs '{"action_mode": "valve"}' \\
        --out runs/dppo/v3_valve
    python -m studies.default_ppo --summary runs/dppo/v3 runs/dppo/v3_valve

Each seed is what a user writes, nothing tuned::

    venv = to_sb3(gymnasium.make_vec(ENV, num_envs=16, **KWARGS))
    model = PPO("MlpPolicy", venv, seed=SEED, device="cpu").learn(TIMESTEPS)

(no VecNormalize, SB3's defaults: gamma 0.99, n_steps 2048, batch 64, 10 epochs, lr 3e-4).
The final model (there is no periodic evaluation to choose a checkpoint) is scored
deterministically on the test cells of ``python train.py``'s final table (every tyre model x
dry / wet / snow x straight / turn, 70 km/h, seed 1000), with the env options that fix the
meaning of its action (action mode, decision period, slip scale). ``--steps0`` also scores
the untrained policy. One JSON per seed in ``--out``; ``--summary`` prints the tables of
docs/training.md from those folders.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import abs_gym  # noqa: F401 - registers the ids
from abs_gym.envs.sb3 import to_sb3
from agents.config import POLICY_ENV_KEYS
from agents.evaluate import SB3Policy, benchmark_suite, evaluate_policy
from agents.policy_io import PolicyIO
from agents.sb3_policy import env_semantics
from agents.training import set_torch_threads

SURFACES = ("dry", "wet", "snow")


def policy_env_kwargs(venv_core) -> dict:
    """The env kwargs that fix what the trained network's action means (explicit values)."""
    t = venv_core.task
    kw = {"action_mode": t.action_mode, "decision_period": venv_core.decision_period}
    for k in POLICY_ENV_KEYS:
        if k not in kw and hasattr(t, k):
            kw[k] = getattr(t, k)
    return kw


def score(model, env_kw: dict) -> list[dict]:
    """The 18 test cells (seed 1000, 70 km/h) of ``model`` (deterministic)."""
    io = PolicyIO(slip_features=False, action="rate", env=env_kw, semantics=env_semantics(env_kw))
    pol = SB3Policy(model, None, name="default_ppo", io=io)
    return evaluate_policy(pol, benchmark_suite(1))


def bosch_rows(out: Path) -> list[dict]:
    f = out / "bosch.json"
    if f.exists():
        return json.loads(f.read_text())
    rows = evaluate_policy("bosch", benchmark_suite(1), env_kwargs={"action_mode": "valve"})
    f.write_text(json.dumps(rows))
    return rows


def ratios(rows: list[dict], bosch: list[dict]) -> dict:
    """Per cell: distance / Bosch's, and in the turn lateral deviation / Bosch's."""
    ref = {(r["tyre_model"], r["surface"], r["manoeuvre"]): r for r in bosch}
    out = {}
    for r in rows:
        key = (r["tyre_model"], r["surface"], r["manoeuvre"])
        b = ref[key]
        d = {"distance": r["braking_distance_m"] / b["braking_distance_m"]}
        if r["manoeuvre"] == "turn":
            d["lateral"] = r["max_lateral_deviation_m"] / b["max_lateral_deviation_m"]
        out["/".join(key)] = d
    return out


def run_seed(env_id: str, kwargs: dict, seed: int, timesteps: int, n_envs: int, steps0: bool):
    venv = to_sb3(gym.make_vec(env_id, num_envs=n_envs, **kwargs))
    env_kw = policy_env_kwargs(venv.core)
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", venv, seed=seed, device="cpu")
    res = {"env": env_id, "kwargs": kwargs, "seed": seed, "timesteps": timesteps,
           "n_envs": n_envs, "policy_env": env_kw}  # fmt: skip
    if steps0:
        res["rows0"] = score(model, env_kw)
    c0, t0 = os.times(), time.perf_counter()
    model.learn(timesteps)
    res["learn_wall_s"] = time.perf_counter() - t0
    c1 = os.times()
    res["learn_cpu_s"] = (c1.user - c0.user) + (c1.system - c0.system)
    res["rows"] = score(model, env_kw)
    res["load"] = os.getloadavg()[0]
    return res


def figures(res: dict, bosch: list[dict]) -> dict:
    """A seed's figures: cells no longer than Bosch, the mean and worst distance ratio, the mean
    ratio per surface, the turn cells with lateral deviation within 1.1 x Bosch's."""
    rt = ratios(res["rows"], bosch)
    d = np.array([v["distance"] for v in rt.values()])
    lat = [v["lateral"] for v in rt.values() if "lateral" in v]
    by_s = " / ".join(
        f"{np.mean([v['distance'] for k, v in rt.items() if k.split('/')[1] == s]):.2f}"
        for s in SURFACES
    )
    return {"cells": int((d <= 1.0).sum()), "mean": d.mean(), "max": d.max(), "by_surface": by_s,
            "lateral": sum(x <= 1.1 for x in lat)}  # fmt: skip


def _line(res: dict, bosch: list[dict]) -> str:
    f = figures(res, bosch)
    return (
        f"seed {res['seed']}: no longer than Bosch in {f['cells']:2d}/18 cells, distance / Bosch "
        f"mean {f['mean']:.3f} max {f['max']:.2f} (dry / wet / snow {f['by_surface']}), "
        f"lateral <= 1.1 x Bosch in {f['lateral']}/9 turn cells; "
        f"learning {res['learn_wall_s']:.0f} s"
    )


def summary(folders: list[Path]) -> None:
    """Per folder and seed: cells no longer than Bosch, ratios by surface (markdown rows)."""
    print("| run | seed | cells <= Bosch | distance / Bosch dry / wet / snow (mean) | max | "
          "lateral <= 1.1 x Bosch | learning s |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for folder in folders:
        bosch = json.loads((folder / "bosch.json").read_text())
        for path in sorted(folder.glob("seed*.json")):
            res = json.loads(path.read_text())
            f = figures(res, bosch)
            print(
                f"| {folder.name} | {res['seed']} | {f['cells']}/18 | {f['by_surface']} | "
                f"{f['max']:.2f} | {f['lateral']}/9 | {res['learn_wall_s']:.0f} |"
            )


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--env", default="abs_gym/AbsBraking-v3")
    ap.add_argument("--kwargs", default="{}", help="env kwargs as JSON (over the id's defaults)")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--timesteps", type=int, default=300_000)
    ap.add_argument("--n-envs", type=int, default=16)
    ap.add_argument("--threads", type=int, default=1, help="torch threads")
    ap.add_argument("--steps0", action="store_true", help="also score the untrained policy")
    ap.add_argument("--out", type=Path, default=Path("runs/dppo"))
    ap.add_argument("--summary", type=Path, nargs="+", default=None, help="run folders")
    args = ap.parse_args(argv)
    if args.summary:
        summary(args.summary)
        return
    set_torch_threads(args.threads)
    kwargs = json.loads(args.kwargs)
    if "speed" in kwargs and isinstance(kwargs["speed"], list):
        kwargs["speed"] = tuple(kwargs["speed"])
    args.out.mkdir(parents=True, exist_ok=True)
    bosch = bosch_rows(args.out)
    for seed in [int(s) for s in args.seeds.split(",")]:
        res = run_seed(args.env, kwargs, seed, args.timesteps, args.n_envs, args.steps0)
        (args.out / f"seed{seed}.json").write_text(json.dumps(res, indent=1))
        print(_line(res, bosch), flush=True)


if __name__ == "__main__":
    main()
