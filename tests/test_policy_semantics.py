"""A saved policy knows its env: the action semantics recorded with it, the
clear error in an env that differs, ``make_env``, and the policies saved before the record."""

from __future__ import annotations

import json
import shutil
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from abs_gym.envs import PLANT_ID
from abs_gym.envs.core import BrakingCore, semantics_differences
from abs_gym.errors import ConfigError

pytest.importorskip("stable_baselines3")

from agents.cases import Case  # noqa: E402
from agents.evaluate import run_episode  # noqa: E402
from agents.sb3_policy import load_sb3_policy  # noqa: E402

SHIPPED = Path(__file__).resolve().parents[1] / "agents" / "pretrained" / "ppo_slip_published"
CASE = Case("contact_mass", "dry", "straight", 1000)


@pytest.fixture(scope="module")
def shipped():
    return load_sb3_policy(SHIPPED)


def _env(**kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return gym.make(PLANT_ID, **kw)


def test_record_names_mode_periods_inner_loop_and_layout():
    s = BrakingCore(1, action_mode="slip_target", slip_target_mid=0.1).action_semantics()
    assert s["action_mode"] == "slip_target" and s["decision_period"] == pytest.approx(0.01)
    assert s["control_period"] == 0.002 and s["observation_size"] == 27 and not s["privileged"]
    assert s["slip_target_mid"] == 0.1 and s["slip_target_max"] == 0.25
    json.dumps(s)  # plain JSON values
    # settings another mode does not read are not part of it; "continuous" is "pressure_rate"
    v = BrakingCore(1, action_mode="continuous", slip_target_mid=0.1).action_semantics()
    assert v["action_mode"] == "pressure_rate" and "slip_target_mid" not in v
    assert semantics_differences(s, s) == []
    d = semantics_differences(s, v)
    assert any(line.startswith("action_mode: trained with 'slip_target'") for line in d)


def test_shipped_policy_records_its_semantics(shipped):
    rec = json.loads((SHIPPED / "policy_io.json").read_text())["semantics"]
    assert shipped.semantics == rec
    assert rec["action_mode"] == "slip_target" and rec["slip_target_mid"] == 0.1


@pytest.mark.parametrize(
    "kw, names",
    [
        ({}, ["action_mode"]),  # the plant's default mode: pressure rate every 2 ms
        ({"action_mode": "slip_target"}, ["slip_target_mid"]),  # the class's own mid: 1.6 x Bosch
        ({"action_mode": "slip_target", "slip_target_mid": 0.1, "decision_period": 0.002},
         ["decision_period"]),
        ({"action_mode": "slip_target", "slip_target_mid": 0.1, "slip_target_max": 0.3},
         ["slip_target_max"]),
        ({"action_mode": "slip_target", "slip_target_mid": 0.1, "privileged": True},
         ["observation_size", "privileged"]),
    ],
)  # fmt: skip
def test_an_env_that_differs_raises_naming_the_difference(shipped, kw, names):
    env = _env(**kw)
    with pytest.raises(ConfigError, match="trained in an env") as exc:
        run_episode(env, shipped, CASE)
    for n in names:
        assert f"{n}: trained with" in str(exc.value)
    assert "make_env" in str(exc.value)


def test_make_env_builds_the_right_env_and_refuses_a_semantic_override(shipped):
    env = shipped.make_env(surface="wet", speed=20.0, manoeuvre="straight")
    assert env.unwrapped.action_semantics() == shipped.semantics
    obs, info = env.reset(seed=0)
    assert info["surface"] == "wet" and info["initial_speed_mps"] == 20.0
    shipped.reset(env)
    while True:
        obs, _, te, tr, info = env.step(shipped.predict(obs)[0])
        if te or tr:
            break
    # it brakes as trained: within 10 % of the ideal (peak-friction) distance
    assert info["stopped"] and info["abs_efficiency"] > 0.9
    with pytest.raises(ConfigError, match="decision_period: trained with 0.01"):
        shipped.make_env(decision_period=0.002)


def test_old_policy_without_record_warns_and_derives_it(tmp_path, shipped):
    old = tmp_path / "old"
    shutil.copytree(SHIPPED, old)
    io = json.loads((old / "policy_io.json").read_text())
    del io["semantics"]
    (old / "policy_io.json").write_text(json.dumps(io))
    with pytest.warns(UserWarning, match="no record of its action semantics"):
        pol = load_sb3_policy(old)
    assert pol.semantics == shipped.semantics
    with pytest.raises(ConfigError, match="slip_target_mid"):
        run_episode(_env(action_mode="slip_target"), pol, CASE)
    # in its own env it runs as before
    a = run_episode(pol.make_env(), pol, CASE)
    b = run_episode(shipped.make_env(), shipped, CASE)
    assert a["braking_distance_m"] == b["braking_distance_m"]
    assert np.isfinite(a["braking_distance_m"])
