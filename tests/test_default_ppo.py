"""The main id is learnable by a standard algorithm out of the box: SB3's PPO with its own
default hyperparameters, trained briefly on ``gymnasium.make_vec(ENV_ID, ...)`` through the
documented adapter, brakes shorter than it did untrained (docs/training.md, "Default PPO on the
main id"; the full experiment: ``python -m studies.default_ppo``)."""

from __future__ import annotations

import gymnasium as gym
import torch
from stable_baselines3 import PPO

import abs_gym  # noqa: F401 - registers the ids
from abs_gym.envs import ENV_ID
from abs_gym.envs.sb3 import to_sb3
from agents.evaluate import SB3Policy, benchmark_suite, evaluate_policy
from agents.policy_io import PolicyIO

# contact mass, dry and snow, straight and turn, 70 km/h (the test episodes of train.py)
CELLS = benchmark_suite(1, ["contact_mass"], ["dry", "snow"], ["straight", "turn"])


def _distances(model, venv) -> list[float]:
    core = venv.core
    env = {"action_mode": core.action_mode, "decision_period": core.decision_period,
           "slip_target_mid": core.task.slip_target_mid}  # fmt: skip
    io = PolicyIO(slip_features=False, action="rate", env=env, semantics=core.action_semantics())
    rows = evaluate_policy(SB3Policy(model, None, io=io), CELLS)  # deterministic actions
    return [r["braking_distance_m"] for r in rows]


def _train(learning_rate: float, updates: int) -> tuple[list[float], list[float]]:
    torch.set_num_threads(1)
    venv = to_sb3(gym.make_vec(ENV_ID, num_envs=4))
    kw = {} if learning_rate is None else {"learning_rate": learning_rate}
    model = PPO("MlpPolicy", venv, seed=0, device="cpu", **kw)  # SB3's defaults otherwise
    before = _distances(model, venv)
    model.learn(updates * model.n_steps * venv.num_envs)
    return before, _distances(model, venv)


def test_default_ppo_learns_on_the_main_id():
    """4 PPO updates (32k decisions, 4 envs): the summed braking distance of the four cells
    falls by more than 3 % (measured: 234.6 -> 220.5 m, the snow turn 103.0 -> 88.7 m)."""
    before, after = _train(None, updates=4)
    assert sum(after) < 0.97 * sum(before), (before, after)


def test_the_check_fails_without_learning():
    """The same with learning rate 0: the policy and so every distance stay as they were, so
    the check above would fail; what it sees is learning."""
    before, after = _train(0.0, updates=1)
    assert after == before
    assert not sum(after) < 0.97 * sum(before)
