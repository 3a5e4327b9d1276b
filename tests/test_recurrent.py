"""The history-based policy of the leaderboard: sb3-contrib's RecurrentPPO (extra ``contrib``)."""

import numpy as np
import pytest

from abs_gym.errors import ConfigError
from agents.algos import algo_class, build_hyperparams
from agents.config import ALGOS

sb3_contrib = pytest.importorskip("sb3_contrib", reason='pip install -e ".[contrib]"')


def test_recurrent_ppo_is_an_algorithm_with_an_lstm_policy():
    assert "recurrent_ppo" in ALGOS
    assert algo_class("recurrent_ppo") is sb3_contrib.RecurrentPPO
    hp = build_hyperparams("recurrent_ppo", {"n_steps": 8})
    assert hp["policy"] == "MlpLstmPolicy"
    with pytest.raises(ConfigError, match="rnn_size"):
        build_hyperparams("recurrent_ppo", {"rnn_size": 8})


def test_policy_carries_its_lstm_state_over_an_episode(tmp_path):
    """A saved RecurrentPPO model loads as one (not as PPO) and its actions depend on the
    episode's history: the same observation gives another action after other observations,
    and the same action again after a reset."""
    from abs_gym.envs.sb3 import make_sb3_vec_env
    from agents.sb3_policy import load_sb3_policy

    venv = make_sb3_vec_env(2, action_mode="slip_target", decision_period=0.01)
    model = sb3_contrib.RecurrentPPO("MlpLstmPolicy", venv, n_steps=8, batch_size=16, seed=0)
    model.learn(16)
    model.save(tmp_path / "model.zip")
    pol = load_sb3_policy(tmp_path)
    assert type(pol.model).__name__ == "RecurrentPPO" and pol.recurrent
    obs0 = venv.reset()[0]
    pol.reset()
    a0, _ = pol.predict(obs0)
    for k in range(5):
        pol.predict(obs0 * (1.0 + 0.5 * k))
    a_later, _ = pol.predict(obs0)
    pol.reset()
    a_again, _ = pol.predict(obs0)
    np.testing.assert_array_equal(a0, a_again)
    assert not np.array_equal(a0, a_later)
