"""The env's sensors, faults and task constants (TaskParams, the env-owned ECU parameters)."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import abs_gym  # noqa: F401  (registers the env ids)
from abs_gym.envs import kernel as K
from abs_gym.envs import observation as ob
from abs_gym.envs.core import BrakingCore
from abs_gym.envs.task import EcuEstimator, RewardWeights, TaskParams
from abs_gym.envs.vector import AbsBrakingVectorEnv
from abs_gym.errors import ConfigError
from abs_gym.params.abs import default_bosch_abs
from abs_gym.params.sensors import SensorParams
from abs_gym.physics import state as S

ENV = "abs_gym/AbsBraking-v2"


def test_task_params_pack_every_slot_by_name():
    t = TaskParams(action_mode="slip_target", channels=3, slip_target_mid=0.08, n_ecu=5)
    cst = t.pack()
    assert cst.shape == (K.C_N,)
    assert cst[K.C_MODE] == K.M_SLIP and cst[K.C_N_CH] == 3 and cst[K.C_N_ECU] == 5
    assert cst[K.C_SLIP_MID] == 0.08 and cst[K.C_P_MAX] == 160e5
    assert cst[K.C_FC] == 15.0 and cst[K.C_R_NOM] == 0.334
    e = EcuEstimator()
    assert cst[K.C_VEST_DECEL] == e.vest_decel and cst[K.C_OBS_PFREE] == e.obs_pfree
    w = RewardWeights()
    assert cst[K.C_W_SWITCH] == w.switch and cst[K.C_LOCK_SLIP] == w.lock_slip


def test_core_constants_are_the_task_params():
    core = BrakingCore(1, action_mode="residual", reward_weights={"lock": 0.25})
    np.testing.assert_array_equal(core.cst, core.task.pack())
    assert core.weights.lock == 0.25 and core.task.n_ecu == 5
    # the residual mode's Bosch command goes to the valve modulator (a = 0 is Bosch)
    assert core.cmd_mode == 0 and core.action_mode == "residual"
    rate = BrakingCore(1, action_mode="residual", residual_modulator="rate")
    assert rate.cmd_mode == 1 and rate.cst[K.C_RES_VALVE] == 0.0 and core.cst[K.C_RES_VALVE] == 1


def test_observation_filter_is_the_envs_not_the_bosch_config():
    """The Bosch ABS's calibration no longer sets the agent's observation."""
    qp = dataclasses.replace(default_bosch_abs(), filter_cutoff=9.0, r_nominal=0.31)
    core = BrakingCore(1, abs_params=qp)
    assert core.cst[K.C_FC] == 15.0 and core.cst[K.C_R_NOM] == 0.334
    core = BrakingCore(1, sensor=SensorParams(filter_cutoff=9.0, r_nominal=0.31))
    assert core.cst[K.C_FC] == 9.0 and core.cst[K.C_R_NOM] == 0.31
    core = BrakingCore(1, sensor=SensorParams(ecu_period=4e-3))
    assert core.control_period == 4e-3 and core.n_sub == 4


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"sensor": "tone"}, "did you mean 'tone_ring'"),
        ({"sensor": 3}, "sensor must be"),
        ({"faults": {"kind": "valve_stuck"}}, "unknown fault kind"),
        ({"faults": "sensor_dropout"}, "faults must be"),
        ({"sensor": "tone_ring", "control_period": 3e-3}, "tone ring's read period"),
        ({"action_mode": "slip"}, "unknown action_mode"),
    ],
)
def test_bad_sensor_and_fault_options_raise_clear_errors(kw, match):
    with pytest.raises(ConfigError, match=match):
        gym.make(ENV, **kw)


def test_tone_ring_observation_is_the_sensor_not_the_truth():
    env = gym.make(ENV, sensor="tone_ring", surface="wet", action_mode="residual")
    obs, info = env.reset(seed=3)
    assert info["sensor"] == "tone_ring" and info["faults"] == []
    diffs = []
    for _ in range(40):
        obs, r, te, tr, info = env.step(np.zeros(4, np.float32))
        truth = env.unwrapped.truth()["omega"]
        x = env.unwrapped.core.batch.X[0]
        meas = x[S.S_WSS : S.S_WSS + 4]
        np.testing.assert_array_equal(ob.decode_observation(obs)["wheel_omega"], meas)
        diffs.append(np.abs(meas - truth).max())
    assert 0.0 < max(diffs) < 5.0


def test_tone_ring_episodes_are_seeded():
    def run(seed):
        env = gym.make(ENV, sensor="tone_ring", surface="dry")
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for _ in range(30):
            obs, *_ = env.step(np.full(4, 0.5, np.float32))
            out.append(obs)
        return np.array(out), env.unwrapped.core.batch.QS[0].copy()

    a, qa = run(1)
    b, qb = run(1)
    c, qc = run(2)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(qa, qb)
    assert not np.array_equal(qa, qc)  # other phases and pitch errors


def test_faults_per_episode_through_reset_options():
    env = gym.make(ENV, surface="dry", manoeuvre="straight")
    fault = {"kind": "sensor_dropout", "wheel": "FR", "t_start": 0.1}
    obs, info = env.reset(seed=0, options={"faults": [fault]})
    assert info["faults"] == [{"kind": "sensor_dropout", "wheel": "FR", "t_start_s": 0.1}]
    t_obs = []
    while True:
        obs, r, te, tr, info = env.step(np.ones(4, np.float32))
        t_obs.append(obs[ob.O_OMEGA + 1])
        if te or tr:
            break
    assert info["faults"][0]["kind"] == "sensor_dropout"  # reported in the final info
    assert t_obs[60] == 0.0 and t_obs[10] > 0.0  # 2 ms steps: 0.12 s and 0.02 s
    assert info["stopped"]
    obs, info = env.reset(seed=0)  # the next episode without options: healthy again
    assert info["faults"] == []
    with pytest.raises(ConfigError, match="did you mean 'faults'"):
        env.reset(options={"fault": [fault]})


def test_constructor_faults_and_vector_env_rows():
    venv = AbsBrakingVectorEnv(
        3, faults={"kind": "inlet_stuck", "wheel": "FL", "position": "closed"}, surface="dry"
    )
    obs, info = venv.reset(seed=1)
    for _ in range(20):
        obs, *_ = venv.step(np.ones((3, 4)))
    assert np.all(venv.core.batch.X[:, S.O_PCAL] == 0.0)  # FL inlet stuck closed
    assert np.all(venv.core.batch.X[:, S.O_PCAL + 1] > 5e5)  # FR fills


def test_sensor_per_episode_option():
    env = gym.make(ENV, surface="dry")
    _, info = env.reset(seed=0, options={"sensor": "tone_ring"})
    assert info["sensor"] == "tone_ring"
    _, info = env.reset(seed=0)
    assert info["sensor"] == "ideal"
    with pytest.raises(ConfigError, match="did you mean 'tone_ring'"):
        env.reset(options={"sensor": "tonering"})


def test_vector_rows_equal_single_envs_with_tone_ring_faults_and_a_suite():
    """Row i of the batch is the single env reset with seed s + i, step for step, with the
    tone ring's per-episode noise, a fault and the robust suite's draws."""
    from abs_gym.envs.braking import AbsBrakingEnv

    n = 3
    kw = dict(suite="robust", faults={"kind": "pump_weak", "wheel": "FL", "factor": 0.5})
    venv = AbsBrakingVectorEnv(n, **kw)
    singles = [AbsBrakingEnv(**kw) for _ in range(n)]
    vobs, vinfo = venv.reset(seed=7)
    for i, e in enumerate(singles):
        o, info = e.reset(seed=7 + i)
        assert np.array_equal(vobs[i], o) and vinfo["cell"][i] == info["cell"]
    np.testing.assert_array_equal(venv.core.batch.QS[1], singles[1].core.batch.QS[0])
    a = np.full((n, 4), 0.3, np.float32)
    for _ in range(200):
        vobs, vr, vte, vtr, _ = venv.step(a)
        for i, e in enumerate(singles):
            if vte[i] or vtr[i]:
                continue
            o, r, *_ = e.step(a[i])
            assert np.array_equal(vobs[i], o) and vr[i] == r


def test_check_env_with_tone_ring_faults_and_suite():
    from gymnasium.utils.env_checker import check_env

    env = gym.make(
        ENV, sensor="tone_ring", suite="robust", faults={"kind": "sensor_stuck", "wheel": "RL"}
    )
    check_env(env.unwrapped, skip_render_check=True)
