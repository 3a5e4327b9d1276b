"""The deployable controller (docs/deploy.md): the ONNX export reproduces the SB3 policy.

Needs the optional extra ``export`` (onnx, onnxruntime); skipped without it.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")
pytest.importorskip("stable_baselines3")

from abs_gym.errors import ConfigError  # noqa: E402
from agents.cases import benchmark_suite  # noqa: E402
from agents.evaluate import evaluate_policy, resolve_policy  # noqa: E402
from agents.export import OnnxPolicy, compare, export_onnx, main, sample_observations  # noqa: E402
from agents.policy_io import PolicyIO  # noqa: E402
from agents.sb3_policy import SB3Policy, load_sb3_policy  # noqa: E402

SHIPPED = Path(__file__).resolve().parents[1] / "agents" / "pretrained" / "ppo_slip_published"


@pytest.fixture(scope="module")
def shipped():
    return load_sb3_policy(SHIPPED)


@pytest.fixture(scope="module")
def exported(shipped, tmp_path_factory):
    return export_onnx(shipped, tmp_path_factory.mktemp("onnx") / "ship.onnx")


def test_exported_controller_reproduces_the_braking_distances(shipped, exported):
    """Four cells of the paper's table (70 km/h, seed 1000): the same distances as the SB3
    policy (VecNormalize folded in; the float32 network gives the same actions to ~1e-7; over
    the 18 cells the distances agreed within 7.7e-9 relative when this was written)."""
    suite = benchmark_suite(1, ["contact_mass", "stretched_string"], ["dry", "snow"], ["turn"])
    ref = evaluate_policy(shipped, suite)
    got = evaluate_policy(resolve_policy(str(exported)), suite)  # a .onnx path: OnnxPolicy
    for r, g in zip(ref, got, strict=True):
        assert g["braking_distance_m"] == pytest.approx(r["braking_distance_m"], rel=1e-6)
        assert g["max_lateral_deviation_m"] == pytest.approx(
            r["max_lateral_deviation_m"], rel=1e-5, abs=1e-6
        )


def test_actions_agree_and_the_controller_knows_its_env(shipped, exported):
    onnx_pol = OnnxPolicy(exported)
    obs = sample_observations(shipped, 300)
    assert compare(shipped, onnx_pol, obs) < 1e-5
    assert onnx_pol.env_kwargs == shipped.env_kwargs and onnx_pol.semantics == shipped.semantics
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        wrong = gym.make("abs_gym/AbsBraking-v2", action_mode="slip_target")
    with pytest.raises(ConfigError, match="slip_target_mid: trained with 0.1"):
        onnx_pol.reset(wrong)


def test_slip_features_and_pressure_action_are_folded_in(tmp_path):
    """The other PolicyIO branches: slip features computed in the graph, the log-pressure
    action mapping (an untrained network on the 27 + 4 inputs, with normalisation statistics)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from abs_gym.envs.core import BrakingCore

    io = PolicyIO(
        slip_features=True,
        action="pressure",
        env={"action_mode": "pressure_rate"},
        semantics=BrakingCore(1, action_mode="pressure_rate").action_semantics(),
    )

    class Fake(gym.Env):
        observation_space = gym.spaces.Box(-8.0, 8.0, (31,), np.float64)
        action_space = gym.spaces.Box(-1.0, 1.0, (4,), np.float32)

    venv = VecNormalize(DummyVecEnv([Fake]))
    rng = np.random.default_rng(0)
    venv.obs_rms.mean = rng.normal(0, 0.5, 31)
    venv.obs_rms.var = rng.uniform(0.1, 2.0, 31)
    model = PPO("MlpPolicy", venv, seed=0, device="cpu")
    venv.training = False
    pol = SB3Policy(model, venv, name="untrained", io=io)
    path = export_onnx(pol, tmp_path / "u.onnx")
    obs = sample_observations(pol, 200)
    assert compare(pol, OnnxPolicy(path), obs) < 1e-4  # rate commands in [-1, 1]


def test_a_stateful_policy_is_refused(shipped, tmp_path):
    obs_io = dataclasses.replace(shipped.io, speed_observer=True)
    stateful = SB3Policy(shipped.model, shipped.vecnorm, name="observer", io=obs_io)
    with pytest.raises(ConfigError, match="speed observer"):
        export_onnx(stateful, tmp_path / "x.onnx")
    lstm = SB3Policy(shipped.model, shipped.vecnorm, name="lstm", io=shipped.io)
    lstm.recurrent = True  # as a RecurrentPPO model's policy is
    with pytest.raises(ConfigError, match="recurrent"):
        export_onnx(lstm, tmp_path / "y.onnx")


def test_cli_writes_the_file_and_checks_it(exported, tmp_path, capsys):
    out = tmp_path / "cli.onnx"
    assert main(["--policy", str(SHIPPED), "--onnx", str(out), "--check", "100"]) == 0
    text = capsys.readouterr().out
    assert out.exists() and "largest |action difference|" in text
    diff = float(text.rsplit(":", 1)[1])
    assert diff < 1e-5
