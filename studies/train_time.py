"""Where the wall time of a ``python train.py`` run goes (docs/training.md, "Training time").

    python -m studies.train_time                       # the default run, timed by phase
    python -m studies.train_time --config configs/train/published.yaml --seed 1
    PYTHONPATH=. python <this file> --json t.json      # in another checkout (its own code)

Runs exactly ``python train.py [ARGS]`` (``train.parse`` and ``agents.training.train``; the
same models and tables) with timers around the phases, wrapped at the class level so the run
is unchanged: the rollouts (``collect_rollouts``), inside them the env's step
(``BrakingCore.step``: the numba kernel and its few lines of Python) and the policy's forward
pass, the PPO update (``train``), the periodic evaluations (``BoschEvalCallback._evaluate``,
called from inside the rollouts; with ``eval.background`` only the snapshot and its hand-over,
plus the wait for the last results at the end of learning) and, after learning, the final
evaluation. Each phase's time
is exclusive of the phases nested in it ("rollout" is the rest of the rollouts: SB3's buffers,
the VecEnv wrappers, the callbacks' bookkeeping). Wall times (``time.perf_counter``) and the
process CPU time (cores busy = CPU / wall, of the training process: a background evaluator's
process is not counted); the env share is the env step's time during
learning (rollouts and periodic evaluations) over the learning wall time. Extra arguments go
to train.py (``--no-progress`` is added).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections import defaultdict
from contextlib import contextmanager

TIMES: dict[str, float] = defaultdict(float)  # exclusive time per phase (nested ones apart)
CALLS: dict[str, int] = defaultdict(int)
_STACK: list[list] = []  # [key, time spent in nested timed calls]
PHASES = ("rollout", "update", "evaluation", "waiting for evaluations")


def _wrap(cls, name: str, label: str) -> None:
    fn = getattr(cls, name)

    def timed(*args, **kwargs):
        # the env step and the forward pass are counted per enclosing phase
        parent = next((k for k, _ in reversed(_STACK) if k in PHASES), "after learning")
        key = label if label in PHASES else f"{label} in {parent}"
        _STACK.append([key, 0.0])
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            dt = time.perf_counter() - t0
            _, nested = _STACK.pop()
            TIMES[key] += dt - nested
            CALLS[key] += 1
            if _STACK:
                _STACK[-1][1] += dt

    setattr(cls, name, timed)


@contextmanager
def _timers():
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.ppo import PPO

    from abs_gym.envs.core import BrakingCore
    from agents.callbacks import BoschEvalCallback

    saved = [
        (OnPolicyAlgorithm, "collect_rollouts"),
        (PPO, "train"),
        (BoschEvalCallback, "_evaluate"),
        (BoschEvalCallback, "_on_training_end"),
        (BrakingCore, "step"),
        (ActorCriticPolicy, "forward"),
    ]
    originals = [(c, n, getattr(c, n)) for c, n in saved]
    _wrap(OnPolicyAlgorithm, "collect_rollouts", "rollout")
    _wrap(PPO, "train", "update")
    _wrap(BoschEvalCallback, "_evaluate", "evaluation")
    _wrap(BoschEvalCallback, "_on_training_end", "waiting for evaluations")
    _wrap(BrakingCore, "step", "env step")
    _wrap(ActorCriticPolicy, "forward", "policy forward")
    try:
        yield
    finally:
        for c, n, f in originals:
            setattr(c, n, f)


def run(argv: list[str]) -> dict:
    import train as train_cli
    from agents.training import train

    args, cfg, run_dir = train_cli.parse([*argv, "--no-progress"])
    c0, t0 = os.times(), time.perf_counter()
    with _timers():
        summary = train(
            cfg, run_dir, resume=args.resume, device=args.device, progress_bar=False,
            final_episodes=args.final_episodes, torch_threads=args.threads,
            log=lambda s: None,
        )  # fmt: skip
    wall = time.perf_counter() - t0
    c1 = os.times()
    learn = summary["learn_wall_time_s"]
    env_learn = TIMES.get("env step in rollout", 0.0) + TIMES.get("env step in evaluation", 0.0)
    out = {
        "argv": argv,
        "run_dir": str(run_dir),
        "n_envs": cfg.n_envs,
        "decisions": summary["num_timesteps"],
        "wall_s": wall,
        "learn_s": learn,
        "final_evaluation_s": wall - learn,
        "cpu_cores_busy": ((c1.user - c0.user) + (c1.system - c0.system)) / wall,
        "decisions_per_s": summary["num_timesteps"] / learn,
        "env_share_of_learning": env_learn / learn,
        "phases_s": dict(TIMES),
        "calls": dict(CALLS),
        "load": os.getloadavg(),
        "scores": str(run_dir / "scores.md"),
    }
    return out


def report(r: dict) -> str:
    p = r["phases_s"]
    lines = [
        f"{r['decisions']} decisions, {r['n_envs']} envs: wall {r['wall_s']:.1f} s, learning "
        f"{r['learn_s']:.1f} s ({r['decisions_per_s']:.0f} decisions/s), final evaluation "
        f"{r['final_evaluation_s']:.1f} s; cores busy {r['cpu_cores_busy']:.2f}; env step "
        f"{r['env_share_of_learning'] * 100:.0f} % of learning",
    ]
    for k in sorted(p):
        lines.append(f"  {k:28s} {p[k]:7.1f} s  ({r['calls'].get(k, 0)} calls)")
    lines.append(f"  load average {r['load'][0]:.2f}; scores: {r['scores']}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--json", default=None, help="write the figures here")
    args, rest = ap.parse_known_args(argv)
    sys.path.insert(0, os.getcwd())  # train.py of the checkout it runs in
    r = run(rest)
    print(report(r), flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(r, f, indent=1)


if __name__ == "__main__":
    main()
