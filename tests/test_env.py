"""The Gymnasium env: API conformance, determinism, rewards, bad input, batch == single env."""

from __future__ import annotations

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest

import abs_gym  # noqa: F401  (registers the ids)
from abs_gym.envs import ENV_IDS
from abs_gym.envs.braking import AbsBrakingEnv
from abs_gym.envs.observation import N_OBS, N_OBS_PRIV, decode_observation
from abs_gym.envs.vector import AbsBrakingVectorEnv
from abs_gym.errors import ConfigError

FAST = dict(tyre_model="stretched_string", surface="dry", speed=10.0)


def _run(env, actions, seed=0, options=None):
    obs, info = env.reset(seed=seed, options=options)
    out = [obs]
    rewards = []
    for a in actions:
        obs, r, te, tr, info = env.step(a)
        out.append(obs)
        rewards.append(r)
        if te or tr:
            break
    return np.array(out), np.array(rewards), info


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
@pytest.mark.parametrize("mode", ["continuous", "valve"])
def test_check_env_gymnasium_and_sb3(env_id, mode):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id, action_mode=mode, speed=10.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=True)
    env.close()


def test_spaces():
    env = AbsBrakingEnv(action_mode="valve", channels=3)
    assert env.action_space == gym.spaces.MultiDiscrete([3, 3, 3])
    assert env.observation_space.shape == (N_OBS,)
    env = AbsBrakingEnv(privileged=True)
    assert env.observation_space.shape == (N_OBS_PRIV,)
    assert env.action_space.shape == (4,)
    assert np.all(np.isfinite(env.observation_space.low)) and np.all(
        np.isfinite(env.observation_space.high)
    )


def test_info_choice_plain_strings_and_reset_override():
    env = gym.make("abs_gym/AbsBraking-v2", tyre_model="random", surface="random", speed=10.0)
    obs, info = env.reset(
        seed=3, options={"tyre_model": "contact_mass", "surface": "snow", "manoeuvre": "turn"}
    )
    assert info["tyre_model"] == "contact_mass" and type(info["tyre_model"]) is str
    assert info["surface"] == "snow" and type(info["surface"]) is str
    assert info["manoeuvre"] == "turn" and type(info["manoeuvre"]) is str
    _, _, _, _, info = env.step(env.action_space.sample())
    assert info["tyre_model"] == "contact_mass"


def test_random_choice_covers_all_models():
    env = AbsBrakingEnv(tyre_model="random", surface="random", speed=10.0)
    seen = set()
    for s in range(30):
        _, info = env.reset(seed=s)
        seen.add((info["tyre_model"], info["surface"]))
    assert {t for t, _ in seen} == {"stretched_string", "modified_string", "contact_mass"}
    assert {s for _, s in seen} == {"dry", "wet", "snow"}


def test_mu_range_surface():
    env = AbsBrakingEnv(surface=(0.3, 0.6), speed=10.0)
    for s in range(5):
        _, info = env.reset(seed=s)
        assert 0.3 <= info["mu"] <= 0.6


def test_determinism_same_seed_same_trajectory():
    env = AbsBrakingEnv(tyre_model="random", surface="random", action_mode="continuous", speed=12.0)
    rng = np.random.default_rng(5)
    acts = rng.uniform(-1, 1, (300, 4)).astype(np.float32)
    o1, r1, _ = _run(env, acts, seed=11)
    o2, r2, _ = _run(env, acts, seed=11)
    assert np.array_equal(o1, o2) and np.array_equal(r1, r2)


def test_pickle_roundtrip_continues_identically():
    env = AbsBrakingEnv(**FAST)
    env.reset(seed=1)
    for _ in range(20):
        env.step(np.array([1.0, 0.5, -0.5, 1.0], np.float32))
    clone = pickle.loads(pickle.dumps(env))
    a = np.array([0.2, 0.2, 0.2, 0.2], np.float32)
    for _ in range(50):
        o1, r1, *_ = env.step(a)
        o2, r2, *_ = clone.step(a)
        assert np.array_equal(o1, o2) and r1 == r2


def test_reward_terms_sum_to_reward():
    env = AbsBrakingEnv(
        tyre_model="contact_mass", surface="wet", manoeuvre="turn", action_mode="valve", speed=14.0
    )
    env.reset(seed=2)
    rng = np.random.default_rng(0)
    total = 0.0
    for _ in range(3000):
        obs, r, te, tr, info = env.step(rng.integers(0, 3, 4))
        terms = [v for k, v in info.items() if k.startswith("reward_")]
        assert len(terms) == 6  # distance, lock, lateral, yaw, switch, shaping
        assert r == pytest.approx(sum(terms), abs=1e-12)
        total += r
        if te or tr:
            break
    assert (te or tr) and info["episode_return"] == pytest.approx(total, rel=1e-9, abs=1e-9)


def test_distance_terms_sum_to_distance_ratio():
    env = AbsBrakingEnv(tyre_model="contact_mass", surface="dry", action_mode="valve", speed=15.0)
    env.reset(seed=0)
    s = 0.0
    while True:
        _, _, te, tr, info = env.step(np.array([2, 2, 2, 2]))
        s += info["reward_distance"]
        if te or tr:
            break
    assert te and info["stopped"]
    assert -s == pytest.approx(info["braking_distance_m"] / info["ideal_distance_m"], rel=1e-9)
    # locked wheels: longer than the ideal distance, and the lock counted
    assert info["friction_limit_ratio"] < 0.9 and info["wheel_lock_time_s"] > 0.3


def test_bad_actions():
    env = AbsBrakingEnv(**FAST)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0, 0, 0], np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3, np.float32))
    venv = AbsBrakingEnv(action_mode="valve", **FAST)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="0 .release"):
        venv.step(np.array([3, 1, 1, 1]))
    with pytest.raises(ValueError, match="integers"):
        venv.step(np.array([0.5, 1, 1, 1]))


def test_continuous_actions_outside_box_are_clipped():
    e1 = AbsBrakingEnv(**FAST)
    e2 = AbsBrakingEnv(**FAST)
    e1.reset(seed=0)
    e2.reset(seed=0)
    for _ in range(30):
        o1, *_ = e1.step(np.array([5.0, -7.0, 1.0, 2.0], np.float32))
        o2, *_ = e2.step(np.array([1.0, -1.0, 1.0, 1.0], np.float32))
    assert np.array_equal(o1, o2)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"tyre_model": "string"}, "stretched_string"),
        ({"surface": "ice"}, "dry"),
        ({"manoeuvre": "slalom"}, "straight"),
        ({"action_mode": "discrete"}, "valve"),
        ({"channels": 2}, "channels"),
        ({"surface": 2.0}, "mu"),
        ({"speed": -1.0}, "speed"),
        ({"reward_weights": {"distanse": 1.0}}, "did you mean 'distance'"),
        ({"control_period": 0.0025}, "multiple"),
    ],
)
def test_bad_options_name_valid_values(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        AbsBrakingEnv(**kwargs)


def test_bad_reset_option():
    env = AbsBrakingEnv(**FAST)
    with pytest.raises(ConfigError, match="did you mean 'surface'"):
        env.reset(seed=0, options={"surfce": "dry"})
    with pytest.raises(ConfigError, match="contact_mass"):
        env.reset(seed=0, options={"tyre_model": "mass"})


def test_step_before_reset_raises():
    env = AbsBrakingEnv(**FAST)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(4, np.float32))


def test_observation_decodes_exactly():
    env = AbsBrakingEnv(**FAST)
    obs, _ = env.reset(seed=0)
    for _ in range(40):
        obs, *_ = env.step(np.ones(4, np.float32))
    sig = decode_observation(obs)
    b = env.core.batch
    assert np.array_equal(sig["wheel_omega"], b.wheel_speeds()[0])
    assert sig["p_master"] == b.master_pressure()[0]
    assert np.array_equal(sig["p_caliper"], b.caliper_pressures()[0])


def test_episode_ends_and_needs_reset():
    env = AbsBrakingEnv(**FAST)
    _, _, info = _run(env, [np.ones(4, np.float32)] * 100000)
    assert info["stopped"] and not info["numerical_failure"]
    with pytest.raises(RuntimeError):
        env.step(np.ones(4, np.float32))


def test_truncation_at_time_limit():
    env = AbsBrakingEnv(max_episode_time=0.1, **FAST)
    env.reset(seed=0)
    steps = 0
    for _ in range(100):
        _, _, te, tr, info = env.step(-np.ones(4, np.float32))  # full release: never stops
        steps += 1
        if te or tr:
            break
    assert tr and not te and steps == 50  # 0.1 s / 2 ms


def test_render_rgb_array():
    env = AbsBrakingEnv(render_mode="rgb_array", **FAST)
    env.reset(seed=0)
    for _ in range(10):
        env.step(np.ones(4, np.float32))
    img = env.render()
    assert img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8 and img.std() > 0


def test_make_vec_returns_batched_env():
    venv = gym.make_vec(
        "abs_gym/AbsBraking-v2", num_envs=3, vectorization_mode="vector_entry_point", **FAST
    )
    assert isinstance(venv.unwrapped, AbsBrakingVectorEnv)
    obs, info = venv.reset(seed=0)
    assert obs.shape == (3, N_OBS)
    assert list(info["tyre_model"]) == ["stretched_string"] * 3


def _vec_trajectory(env_id, n_steps, **kw):
    venv = gym.make_vec(env_id, num_envs=3, **kw)
    obs, _ = venv.reset(seed=7)
    rng = np.random.default_rng(2)
    out = [obs]
    for _ in range(n_steps):
        obs, r, te, tr, _ = venv.step(rng.uniform(-1, 1, (3, 4)).astype(np.float32))
        out += [obs, r, te, tr]
    return out


def test_v3_is_the_v2_plant_with_the_task_as_defaults():
    """``-v3`` changed the defaults only: with no kwargs it is ``-v2`` with ``TASK_V3`` as
    kwargs, and with the task options set back to the env class's defaults it is ``-v2``
    itself (bit for bit: observations, rewards, episode ends over random actions)."""
    from abs_gym.envs import ENV_ID, ENV_IDS, TASK_V3

    assert ENV_ID == "abs_gym/AbsBraking-v3" and ENV_IDS[ENV_ID] == TASK_V3
    env = gym.make(ENV_ID)
    assert env.unwrapped.action_mode == "slip_target" and env.unwrapped.decision_period == 0.01
    assert env.unwrapped.core.shaping == 1.0 and env.unwrapped.core.shaping_gamma == 1.0
    v3 = _vec_trajectory(ENV_ID, 60)
    for a, b in zip(v3, _vec_trajectory("abs_gym/AbsBraking-v2", 60, **TASK_V3), strict=True):
        np.testing.assert_array_equal(a, b)
    class_defaults = dict(
        action_mode="continuous", slip_target_mid=None, shaping=0.0, shaping_gamma=0.99,
        reward_weights=None, tyre_model="random", surface="random", manoeuvre="straight",
        speed=None,
    )  # fmt: skip
    assert set(class_defaults) == set(TASK_V3)
    v3 = _vec_trajectory(ENV_ID, 150, **class_defaults)
    for a, b in zip(v3, _vec_trajectory("abs_gym/AbsBraking-v2", 150), strict=True):
        np.testing.assert_array_equal(a, b)
    for v in ("Straight", "Turn"):
        assert ENV_IDS[f"abs_gym/AbsBraking{v}-v3"] == {**TASK_V3, "manoeuvre": v.lower()}


def test_vector_row_equals_single_env_step_for_step():
    n = 4
    kw = dict(
        tyre_model="random",
        surface="random",
        manoeuvre="random",
        speed=(8.0, 11.0),
        action_mode="continuous",
    )
    venv = AbsBrakingVectorEnv(n, **kw)
    singles = [AbsBrakingEnv(**kw) for _ in range(n)]
    vobs, vinfo = venv.reset(seed=100)
    sobs = [e.reset(seed=100 + i)[0] for i, e in enumerate(singles)]
    for i in range(n):
        assert np.array_equal(vobs[i], sobs[i])
        assert vinfo["tyre_model"][i] == singles[i].core.choices[0].tyre_model.value
    rng = np.random.default_rng(1)
    pending_reset = np.zeros(n, bool)
    episodes = 0
    for _ in range(1500):
        a = rng.uniform(-0.3, 1.0, (n, 4)).astype(np.float32)
        vobs, vr, vte, vtr, _ = venv.step(a)
        for i, e in enumerate(singles):
            if pending_reset[i]:  # NEXT_STEP autoreset: this step reset row i
                o, _ = e.reset()
                assert np.array_equal(vobs[i], o) and vr[i] == 0.0
                pending_reset[i] = False
                continue
            o, r, te, tr, _ = e.step(a[i])
            assert np.array_equal(vobs[i], o) and vr[i] == r and vte[i] == te and vtr[i] == tr
            if te or tr:
                pending_reset[i] = True
                episodes += 1
    assert episodes >= 2  # rows finished episodes and were autoreset (compared after it)


def test_vector_next_step_autoreset():
    venv = AbsBrakingVectorEnv(2, max_episode_time=0.02, **FAST)
    venv.reset(seed=0)
    a = np.ones((2, 4), np.float32)
    for _ in range(9):
        _, _, te, tr, _ = venv.step(a)
        assert not (te | tr).any()
    _, _, te, tr, info = venv.step(a)  # 10th step: 0.02 s
    assert tr.all() and info["_braking_distance_m"].all()
    obs, r, te, tr, info = venv.step(a)  # reset step
    assert not (te | tr).any() and np.all(r == 0.0)


def test_sb3_vecenv_adapter():
    from abs_gym.envs.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env(3, seed=0, max_episode_time=0.02, **FAST)
    obs = venv.reset()
    assert obs.shape == (3, N_OBS)
    for _ in range(9):
        obs, r, d, infos = venv.step(np.ones((3, 4), np.float32))
        assert not d.any()
    obs, r, d, infos = venv.step(np.ones((3, 4), np.float32))
    assert d.all()
    assert infos[0]["TimeLimit.truncated"] and infos[0]["terminal_observation"].shape == (N_OBS,)
    assert "braking_distance_m" in infos[0]


def test_to_sb3_wraps_make_vec_with_the_ids_defaults():
    """SB3 does not take a Gymnasium VectorEnv; ``to_sb3(gym.make_vec(id, num_envs=N))`` is the
    SB3 VecEnv on the same core, with the id's registered defaults (here -v3's slip target)."""
    from abs_gym.envs import ENV_ID, TASK_V3
    from abs_gym.envs.sb3 import make_sb3_vec_env, to_sb3

    venv = to_sb3(gym.make_vec(ENV_ID, num_envs=3, speed=10.0), seed=4)
    ref = make_sb3_vec_env(3, seed=4, **{**TASK_V3, "speed": 10.0})
    assert venv.core.action_mode == "slip_target" and venv.num_envs == 3
    np.testing.assert_array_equal(venv.reset(), ref.reset())
    a = np.zeros((3, 4), np.float32)
    for _ in range(50):
        o, r, d, _ = venv.step(a)
        o2, r2, d2, _ = ref.step(a)
        np.testing.assert_array_equal(o, o2)
        np.testing.assert_array_equal(r, r2)
    with pytest.raises(TypeError, match="make_vec"):
        to_sb3(gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync"))


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["continuous", "valve"])
def test_soak_random_actions_all_combinations(mode):
    """100 000 env steps of random actions over every tyre model x surface x manoeuvre:
    no exception, no NaN, no numerical failure."""
    n = 36
    venv = AbsBrakingVectorEnv(
        n,
        action_mode=mode,
        tyre_model="random",
        surface="random",
        manoeuvre="random",
        speed=(5.0, 40.0),
        max_episode_time=1.5,  # many episodes (random actions seldom stop the car)
    )
    obs, info = venv.reset(seed=1234)
    venv.action_space.seed(5)
    seen = set()
    ended = 0
    for _ in range(100_000 // n + 1):
        obs, r, te, tr, info = venv.step(venv.action_space.sample())
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(r))
        assert np.all(np.abs(obs) <= 8.0)
        if "numerical_failure" in info:
            assert not np.any(info["numerical_failure"][info["_numerical_failure"]]), info.get(
                "error"
            )
            ended += int(info["_numerical_failure"].sum())
        seen.update(zip(info["tyre_model"], info["surface"], info["manoeuvre"], strict=True))
    assert len(seen) == 18 and ended > n


def test_step_infos_are_independent_and_follow_the_episode():
    """The per-episode part of ``info`` is built once per episode (speed), but every step returns
    a fresh dict: changing one does not change the next, and a reset brings the new choices."""
    env = AbsBrakingEnv(tyre_model="random", surface="random", action_mode="continuous")
    _, info0 = env.reset(seed=3)
    a = np.ones(4, np.float32)
    _, _, _, _, i1 = env.step(a)
    i1["tyre_model"] = "changed"
    i1["faults"].append("changed")
    _, r2, _, _, i2 = env.step(a)
    assert i2["tyre_model"] == info0["tyre_model"] and i2["faults"] == info0["faults"]
    terms = [v for k, v in i2.items() if k.startswith("reward_")]
    assert terms and sum(terms) == pytest.approx(r2)
    seen = set()
    for s in range(12):
        _, info = env.reset(seed=100 + s)
        _, _, _, _, i = env.step(a)
        assert (i["tyre_model"], i["surface"]) == (info["tyre_model"], info["surface"])
        seen.add((i["tyre_model"], i["surface"]))
    assert len(seen) > 1


def test_lateral_huber_penalty_shape_and_validation():
    """``lat_huber`` makes the lateral term the Huber form of e_lat/lat_scale: equal to the
    square up to the joint, the same value and slope there, linear beyond; 0 keeps the square."""
    from abs_gym.envs.kernel import lateral_penalty
    from abs_gym.envs.task import RewardWeights
    from abs_gym.errors import ConfigError

    for z in (-0.7, 0.0, 0.3, 1.0):
        assert lateral_penalty(z, 1.0) == z * z
    for z in (-3.0, 0.5, 4.0):
        assert lateral_penalty(z, 0.0) == z * z
    eps = 1e-6
    assert lateral_penalty(1.0 + eps, 1.0) == pytest.approx(1.0 + 2 * eps, rel=1e-9)
    assert lateral_penalty(5.0, 1.0) == pytest.approx(9.0) and lateral_penalty(-5.0, 1.0) == 9.0
    with pytest.raises(ConfigError, match="lat_huber"):
        RewardWeights(lat_huber=-1.0)


def test_yaw_time_scales_only_the_yaw_term_by_the_ideal_stopping_time():
    """``yaw_time`` T: the same episode, the yaw term of every step x T / t_ideal, t_ideal =
    v0/(mu g) of the episode (so a short dry stop's yaw errors weigh as a long snow stop's);
    the trajectory and the other terms unchanged; a negative T is an error."""
    from abs_gym.envs import kernel as K
    from abs_gym.envs.task import RewardWeights
    from abs_gym.errors import ConfigError
    from abs_gym.physics.state import RS_MU_PEAK, S_U, S_V
    from abs_gym.units import G

    kw = dict(tyre_model="contact_mass", surface="dry", manoeuvre="turn", action_mode="valve")
    runs = []
    for rw in ({"yaw": 2.0}, {"yaw": 2.0, "yaw_time": 4.0}):
        env = gym.make("abs_gym/AbsBraking-v2", reward_weights=rw, **kw)
        env.reset(seed=5)
        core = env.unwrapped.core
        v0 = float(np.hypot(core.batch.X[0, S_U], core.batch.X[0, S_V]))
        t_ideal = v0 / (core.batch.RS[0, RS_MU_PEAK] * G)
        assert core.E[0, K.E_T_IDEAL] == pytest.approx(t_ideal, rel=1e-12)
        yaw, dist = [], []
        for _ in range(20000):
            _, _, te, tr, info = env.step(np.array([0, 0, 0, 0]))
            yaw.append(info["reward_yaw"])
            dist.append(info["reward_distance"])
            if te or tr:
                break
        runs.append((np.array(yaw), dist, info["braking_distance_m"], t_ideal))
    (y0, d0, b0, t0), (y1, d1, b1, t1) = runs
    assert d0 == d1 and b0 == b1 and t0 == t1 and 1.0 < t0 < 3.0
    assert y0.sum() < 0.0
    np.testing.assert_allclose(y1, y0 * 4.0 / t0, rtol=1e-12, atol=0.0)
    with pytest.raises(ConfigError, match="yaw_time"):
        RewardWeights(yaw_time=-1.0)


def test_lateral_huber_changes_only_the_lateral_term():
    """The same episode with and without ``lat_huber``: identical trajectory and distance terms,
    the lateral term never larger in magnitude, smaller once the deviation passes the joint."""
    kw = dict(tyre_model="contact_mass", surface="snow", manoeuvre="turn", action_mode="valve")
    sums = []
    for rw in ({"lateral": 1.0}, {"lateral": 1.0, "lat_huber": 0.5}):
        env = gym.make("abs_gym/AbsBraking-v2", reward_weights=rw, **kw)
        env.reset(seed=3)
        lat, dist = 0.0, 0.0
        for _ in range(20000):
            _, _, te, tr, info = env.step(np.array([0, 0, 0, 0]))
            lat += info["reward_lateral"]
            dist += info["reward_distance"]
            if te or tr:
                break
        sums.append((lat, dist, info["max_lateral_deviation_m"]))
    (lat0, d0, m0), (lat1, d1, m1) = sums
    assert d0 == d1 and m0 == m1 and m0 > 0.5
    assert lat0 < lat1 <= 0.0
