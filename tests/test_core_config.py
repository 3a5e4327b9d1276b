"""The env's options as one value: every env builds one CoreConfig from its keyword arguments
and hands it to the core (abs_gym.envs.config)."""

from __future__ import annotations

import dataclasses
import inspect

import gymnasium as gym
import pytest

import abs_gym  # noqa: F401  (registers the ids)
from abs_gym.envs import ENV_ID, TASK_V3
from abs_gym.envs.braking import AbsBrakingEnv
from abs_gym.envs.config import FIELDS, CoreConfig
from abs_gym.envs.core import BrakingCore
from abs_gym.errors import ConfigError


def test_the_config_holds_the_kwargs_of_gym_make():
    env = gym.make(ENV_ID, speed=12.0, channels=3)
    c = env.unwrapped.core.config
    assert isinstance(c, CoreConfig) and c.speed == 12.0 and c.channels == 3
    assert c.action_mode == TASK_V3["action_mode"]
    assert c == CoreConfig.of(**{**TASK_V3, "speed": 12.0, "channels": 3})
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.speed = 1.0  # type: ignore[misc]


def test_unknown_options_name_the_closest():
    with pytest.raises(TypeError, match="did you mean 'speed'"):
        AbsBrakingEnv(sped=10.0)
    with pytest.raises(TypeError, match="did you mean 'surface'"):
        BrakingCore(1, surfce="dry")
    with pytest.raises(ConfigError, match="parallel"):
        CoreConfig(parallel="yes")


def test_a_config_and_kwargs_give_the_same_core():
    base = CoreConfig.of(action_mode="slip_target", speed=15.0)
    a = BrakingCore(1, base, channels=3)
    b = BrakingCore(1, action_mode="slip_target", speed=15.0, channels=3)
    assert a.config == b.config == base.replace(channels=3)
    assert a.action_semantics() == b.action_semantics()
    assert base.channels == 4  # replace makes a copy


def test_the_fields_are_the_envs_arguments():
    """Every documented env argument is a field (the env's docstring names them)."""
    doc = inspect.getdoc(AbsBrakingEnv) or ""
    assert len(FIELDS) == 39
    missing = [f for f in FIELDS if f"``{f}``" not in doc and f not in ("dt", "parallel")]
    assert not missing, f"fields not in AbsBrakingEnv's docstring: {missing}"
