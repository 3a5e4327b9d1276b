"""agents.per_wheel: one network shared by the four wheels; mirror equivariance, the shapes SB3
needs, a short PPO training, save / load and ONNX-style prediction."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from gymnasium import spaces

from abs_gym.envs import observation as ob
from abs_gym.errors import ConfigError
from agents.per_wheel import N_FEATURES, PerWheelPolicy

OBS = spaces.Box(-8.0, 8.0, (ob.N_OBS,), np.float64)
ACT = spaces.Box(-1.0, 1.0, (4,), np.float32)


def _policy(**kw):
    return PerWheelPolicy(OBS, ACT, lambda _: 3e-4, net_arch=[16, 16], **kw)


def _mirror(o: torch.Tensor) -> torch.Tensor:
    """Left and right wheels swapped, the lateral signals negated."""
    m = o.clone()
    for base in (ob.O_OMEGA, ob.O_ALPHA, ob.O_P, ob.O_PREV, ob.O_KHAT):
        m[:, base : base + 4] = o[:, [base + 1, base, base + 3, base + 2]]
    for i in (ob.O_AY, ob.O_YAW, ob.O_STEER):
        m[:, i] = -o[:, i]
    return m


def test_per_wheel_policy_is_mirror_equivariant_and_local():
    torch.manual_seed(0)
    pol = _policy()
    o = torch.randn(64, ob.N_OBS, dtype=torch.float32)
    with torch.no_grad():
        a = pol._predict(o, deterministic=True)
        b = pol._predict(_mirror(o), deterministic=True)
    assert a.shape == (64, 4)
    torch.testing.assert_close(b, a[:, [1, 0, 3, 2]], rtol=0, atol=1e-6)
    # locality: the rear wheels' pressures and accelerations do not move the front actions
    o2 = o.clone()
    o2[:, ob.O_P + 2 : ob.O_P + 4] += 3.0
    o2[:, ob.O_ALPHA + 2 : ob.O_ALPHA + 4] -= 2.0
    with torch.no_grad():
        c = pol._predict(o2, deterministic=True)
    torch.testing.assert_close(c[:, :2], a[:, :2], rtol=0, atol=0)
    assert not torch.allclose(c[:, 2:], a[:, 2:])
    # one weight set for the four wheels, on N_FEATURES inputs each
    n_actor = sum(p.numel() for p in pol.mlp_extractor.pi.parameters())
    assert n_actor == (N_FEATURES * 16 + 16) + (16 * 16 + 16)


def test_per_wheel_policy_refuses_what_it_cannot_run():
    with pytest.raises(ConfigError, match="4 channels"):
        PerWheelPolicy(OBS, spaces.Box(-1.0, 1.0, (3,), np.float32), lambda _: 3e-4)
    with pytest.raises(ConfigError, match="27-entry observation"):
        PerWheelPolicy(spaces.Box(-8.0, 8.0, (31,)), ACT, lambda _: 3e-4)
    with pytest.raises(ConfigError, match="net_arch"):
        PerWheelPolicy(OBS, ACT, lambda _: 3e-4, net_arch=dict(pi=[8]))


def test_per_wheel_ppo_trains_saves_and_loads(tmp_path):
    """A short PPO run on the slip-target env through the package's make_model; the loaded
    model predicts the same actions."""
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    from agents.algos import make_model

    venv = DummyVecEnv([lambda: gym.make("abs_gym/AbsBraking-v3", surface="dry")] * 2)
    hp = {"policy": "PerWheelPolicy", "n_steps": 32, "batch_size": 32, "n_epochs": 1,
          "policy_kwargs": {"net_arch": [8, 8], "activation_fn": "tanh"}}  # fmt: skip
    model = make_model("ppo", hp, venv, seed=0, device="cpu", tb_log=None)
    assert isinstance(model.policy, PerWheelPolicy)
    model.learn(64)
    model.save(tmp_path / "m")
    loaded = PPO.load(tmp_path / "m", device="cpu")
    o = np.random.default_rng(1).uniform(-1, 1, (5, ob.N_OBS))
    np.testing.assert_array_equal(
        loaded.predict(o, deterministic=True)[0], model.predict(o, deterministic=True)[0]
    )
    with pytest.raises(ConfigError, match="actor-critic"):
        make_model("sac", {"policy": "PerWheelPolicy"}, venv, seed=0, device="cpu", tb_log=None)
