"""The SB3 algorithms and their hyperparameters (RL Zoo style) for :mod:`agents.training`."""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any

import numpy as np
import torch.nn as nn
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.utils import LinearSchedule

from abs_gym.errors import ConfigError
from abs_gym.params.loading import unknown_key_message

ALGO_CLASSES = {"ppo": PPO, "sac": SAC, "td3": TD3}
#: algorithms of the optional extra ``contrib`` (sb3-contrib), imported when used
CONTRIB_ALGOS = {"recurrent_ppo": "RecurrentPPO"}
#: the SB3 policy a config gets when it names none
DEFAULT_POLICY = {"recurrent_ppo": "MlpLstmPolicy"}
ACTIVATIONS = {
    "tanh": nn.Tanh,
    "relu": nn.ReLU,
    "elu": nn.ELU,
    "leaky_relu": nn.LeakyReLU,
    "gelu": nn.GELU,
    "silu": nn.SiLU,
}


def schedule(value: Any) -> Any:
    """RL Zoo schedules: ``lin_3e-4`` -> linear decay from 3e-4 to 0 (SB3's LinearSchedule)."""
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            v0 = float(value[4:])
        except ValueError as exc:
            raise ConfigError(f"schedule {value!r}: expected lin_<initial value>") from exc
        return LinearSchedule(v0, 0.0, 1.0)
    return value


def policy_kwargs(value: Mapping | None) -> dict[str, Any] | None:
    """``policy_kwargs`` with ``activation_fn`` given by name (``tanh``, ``relu``, ...)."""
    if value is None:
        return None
    out = dict(value)
    act = out.get("activation_fn")
    if isinstance(act, str):
        if act not in ACTIVATIONS:
            raise ConfigError(unknown_key_message(act, ACTIVATIONS, "policy_kwargs.activation_fn"))
        out["activation_fn"] = ACTIVATIONS[act]
    return out


def algo_class(algo: str):
    """The SB3 class of ``algo`` (``ppo``, ``sac``, ``td3``; ``recurrent_ppo``: sb3-contrib's
    ``RecurrentPPO``, an LSTM policy, with the optional extra ``contrib``)."""
    if algo in ALGO_CLASSES:
        return ALGO_CLASSES[algo]
    if algo in CONTRIB_ALGOS:
        try:
            import sb3_contrib
        except ImportError as exc:
            raise ConfigError(
                f'algorithm {algo!r} needs sb3-contrib: pip install -e ".[contrib]"'
            ) from exc
        return getattr(sb3_contrib, CONTRIB_ALGOS[algo])
    raise ConfigError(unknown_key_message(algo, (*ALGO_CLASSES, *CONTRIB_ALGOS), "algo"))


def build_hyperparams(algo: str, hp: Mapping[str, Any]) -> dict[str, Any]:
    """Validate ``hp`` against the SB3 constructor and convert schedules / policy_kwargs."""
    cls = algo_class(algo)
    valid = set(inspect.signature(cls.__init__).parameters) - {"self", "env", "_init_setup_model"}
    valid.add("noise_std")  # TD3/SAC action noise (converted by make_model)
    out: dict[str, Any] = {}
    for k, v in hp.items():
        if k not in valid:
            raise ConfigError(unknown_key_message(k, valid, f"hyperparams.{algo}"))
        if k in ("learning_rate", "clip_range"):
            v = schedule(v)
        if k == "policy_kwargs":
            v = policy_kwargs(v)
        if k == "train_freq" and isinstance(v, list):
            v = tuple(v)
        out[k] = v
    out.setdefault("policy", DEFAULT_POLICY.get(algo, "MlpPolicy"))
    return out


def make_model(
    algo: str, hp: Mapping[str, Any], venv, *, seed: int, device: str, tb_log: str | None
):
    """A new SB3 model of ``algo`` on ``venv`` with the (validated) hyperparameters ``hp``;
    ``noise_std`` becomes Gaussian action noise of that standard deviation."""
    hp = build_hyperparams(algo, hp)
    policy = hp.pop("policy")
    noise_std = hp.pop("noise_std", None)
    if noise_std is not None:
        n = venv.action_space.shape[0]
        hp["action_noise"] = NormalActionNoise(np.zeros(n), float(noise_std) * np.ones(n))
    return algo_class(algo)(policy, venv, seed=seed, device=device, tensorboard_log=tb_log, **hp)
