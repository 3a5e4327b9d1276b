"""Action modes, decision period, the ECU speed/slip estimate and the shaping term of the env."""

from __future__ import annotations

import numpy as np
import pytest

import abs_gym  # noqa: F401  (registers the ids)
from abs_gym.envs import kernel as K
from abs_gym.envs import observation as ob
from abs_gym.envs.braking import AbsBrakingEnv
from abs_gym.envs.vector import AbsBrakingVectorEnv
from abs_gym.errors import ConfigError
from abs_gym.params.sensors import SensorParams
from abs_gym.physics import state as S

BOX_MODES = ("pressure_rate", "pressure_target", "slip_target", "residual", "continuous")
FAST = dict(tyre_model="stretched_string", surface="dry", speed=10.0)


def _episode(env, action, seed=0, max_steps=20000):
    env.reset(seed=seed)
    rows = []
    for _ in range(max_steps):
        obs, r, te, tr, info = env.step(action)
        x = env.core.batch.X[0]
        rows.append((obs, r, info, x.copy()))
        if te or tr:
            break
    return rows


@pytest.mark.parametrize("mode", BOX_MODES)
def test_box_modes_spaces_and_clipping(mode):
    env = AbsBrakingEnv(action_mode=mode, **FAST)
    assert env.action_space.shape == (4,)
    assert float(env.action_space.low[0]) == -1.0 and float(env.action_space.high[0]) == 1.0
    a = _episode(env, np.full(4, 5.0, dtype=np.float32), max_steps=30)
    b = _episode(env, np.full(4, 1.0, dtype=np.float32), max_steps=30)
    for (o1, r1, _, _), (o2, r2, _, _) in zip(a, b, strict=True):
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2
    with pytest.raises(ValueError, match="finite"):
        env.reset(seed=0)
        env.step(np.array([np.nan, 0, 0, 0], dtype=np.float32))


def test_continuous_is_an_alias_of_pressure_rate():
    a = _episode(AbsBrakingEnv(action_mode="continuous", **FAST), np.full(4, 0.3, np.float32))
    b = _episode(AbsBrakingEnv(action_mode="pressure_rate", **FAST), np.full(4, 0.3, np.float32))
    assert len(a) == len(b)
    for (o1, r1, _, _), (o2, r2, _, _) in zip(a, b, strict=True):
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2


def test_zero_action_pressure_rate_holds():
    """pressure_rate 0 = hold: once the proportional valve's lag (tau_continuous) has decayed,
    the caliper pressure stays."""
    env = AbsBrakingEnv(action_mode="pressure_rate", **FAST)
    env.reset(seed=0)
    for _ in range(20):
        env.step(np.ones(4, np.float32))
    for _ in range(30):
        env.step(np.zeros(4, np.float32))
    p0 = env.core.batch.X[0, S.O_PCAL : S.O_PCAL + 4].copy()
    assert np.all(p0 > 1e5)
    for _ in range(20):
        env.step(np.zeros(4, np.float32))
    np.testing.assert_allclose(env.core.batch.X[0, S.O_PCAL : S.O_PCAL + 4], p0, rtol=1e-4)


def test_zero_action_pressure_target_tracks_the_mid_pressure():
    """pressure_target 0 = half the range (80 bar), reached within 1 bar after 0.3 s."""
    env = AbsBrakingEnv(action_mode="pressure_target", tyre_model="contact_mass", surface="dry")
    env.reset(seed=0)
    for _ in range(30):  # 0.3 s of 10 ms decisions
        env.step(np.zeros(4, np.float32))
    p = env.core.batch.X[0, S.O_PCAL : S.O_PCAL + 4]
    np.testing.assert_allclose(p, 80.0e5, atol=1.0e5)


def _bosch_and_zero_residual(opts, seed=1000, **kw):
    """Step the Bosch policy (valve mode) and the residual mode with a = 0, both every ECU
    period, side by side; yield both envs' full states after each step."""
    from agents.baselines import BoschAbsPolicy

    valve = AbsBrakingEnv(action_mode="valve", **kw)
    res = AbsBrakingEnv(action_mode="residual", decision_period=0.002, **kw)
    obs, _ = valve.reset(seed=seed, options=opts)
    res.reset(seed=seed, options=opts)
    pol = BoschAbsPolicy()
    pol.reset(valve)
    zero = np.zeros(4, np.float32)
    while True:
        obs, _, te, tr, info = valve.step(pol.predict(obs)[0])
        _, _, te_r, tr_r, info_r = res.step(zero)
        yield valve.core.batch.X[0].copy(), res.core.batch.X[0].copy(), info, info_r
        assert (te, tr) == (te_r, tr_r)
        if te or tr:
            return


@pytest.mark.parametrize(
    "opts, kw",
    [
        ({"tyre_model": "contact_mass", "surface": "dry", "manoeuvre": "straight"}, {}),
        # the case that was up to 7 % apart on low friction through the pressure-rate path
        ({"tyre_model": "stretched_string", "surface": "snow", "manoeuvre": "turn"}, {}),
        ({"tyre_model": "modified_string", "surface": "wet", "manoeuvre": "straight",
          "speed": 120 / 3.6}, {}),
        # tone-ring noise, and the ECU's adapted rolling radius in both Bosch ABSs
        ({"tyre_model": "contact_mass", "surface": "wet", "manoeuvre": "turn"},
         {"sensor": SensorParams.tone_ring(r_nominal=0.32), "radius_adaptation": True}),
    ],
)  # fmt: skip
def test_zero_action_residual_is_the_bosch_abs_bit_for_bit(opts, kw):
    """residual 0 = the Bosch ABS (valve command on the valve modulator): the whole state
    trajectory equals the Bosch baseline's in valve mode, every ECU period, bit for bit."""
    steps = list(_bosch_and_zero_residual(opts, **kw))
    for xv, xr, _, _ in steps:
        np.testing.assert_array_equal(xv, xr)
    assert len(steps) > 500  # a whole stop (> 1 s of 2 ms periods)
    info, info_r = steps[-1][2:]
    assert info["braking_distance_m"] == info_r["braking_distance_m"]


def test_zero_action_residual_default_decision_period_is_the_bosch_distance():
    """With the default 10 ms decision period the stop is the same one (the Bosch ABS runs
    every ECU period inside the decision)."""
    from agents.evaluate import benchmark_suite, evaluate_policy

    suite = benchmark_suite(1, ["contact_mass"], ["snow"], ["turn"])
    bosch = evaluate_policy("bosch", suite, env_kwargs={"action_mode": "valve"})[0]
    env = AbsBrakingEnv(action_mode="residual", tyre_model="contact_mass", manoeuvre="turn")
    env.reset(seed=suite[0].seed, options={"surface": "snow"})
    while True:
        _, _, te, tr, info = env.step(np.zeros(4, np.float32))
        if te or tr:
            break
    assert info["braking_distance_m"] == bosch["braking_distance_m"]


def test_residual_rate_modulator_is_the_previous_path_and_corrections_act():
    """``residual_modulator="rate"``: the sum as a pressure rate (the residual mode's behaviour before the valve modulator,
    a = 0 several per cent from Bosch on snow); ``"valve"``: a correction of at least 0.5 moves
    the valve command by one step (hold instead of apply keeps the pressure)."""
    opts = {"tyre_model": "contact_mass", "surface": "snow", "manoeuvre": "turn"}
    env = AbsBrakingEnv(action_mode="residual", residual_modulator="rate", **opts)
    assert env.core.cmd_mode == 1
    env.reset(seed=1000)
    while True:
        _, _, te, tr, info = env.step(np.zeros(4, np.float32))
        if te or tr:
            break
    # docs: 87.28 m against the valve-mode Bosch ABS's 93.30 m
    assert info["braking_distance_m"] == pytest.approx(87.284, rel=1e-3)
    env = AbsBrakingEnv(action_mode="residual", **opts)
    assert env.core.cmd_mode == 0
    p = {}
    for a in (0.0, -0.6):  # Bosch applies in the first 50 ms; -0.6 turns that into hold
        env.reset(seed=1000)
        for _ in range(5):
            env.step(np.full(4, a, np.float32))
        p[a] = env.core.batch.X[0, S.O_PCAL : S.O_PCAL + 4].copy()
    assert p[0.0].min() > 15e5  # applied: ~20 bar after 50 ms of the pedal ramp
    assert p[-0.6].max() < 3e5  # held from the first ECU period on (3 ms valve delay)
    with pytest.raises(ConfigError, match="unknown residual_modulator"):
        AbsBrakingEnv(action_mode="residual", residual_modulator="pwm")


def test_residual_needs_the_ecu_period():
    with pytest.raises(ConfigError, match="ECU period"):
        AbsBrakingEnv(action_mode="residual", control_period=0.004)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"decision_period": 0.005}, "whole multiple"),
        ({"decision_period": 0.0}, "whole multiple"),
        ({"slip_source": "truth"}, "slip_source"),
        ({"action_mode": "slip"}, "action_mode"),
        ({"slip_target_max": 0.0}, "slip_target_max"),
        ({"shaping": -1.0}, "shaping"),
        ({"shaping_gamma": 1.5}, "shaping_gamma"),
    ],
)
def test_bad_mode_options_are_named(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        AbsBrakingEnv(**{"action_mode": "slip_target", **kwargs})


def test_decision_period_holds_the_action_over_ecu_periods():
    """A 10 ms decision with a pressure-rate action = five 2 ms steps with the same action."""
    a = np.full(4, -0.4, np.float32)
    env10 = AbsBrakingEnv(action_mode="pressure_rate", decision_period=0.01, **FAST)
    env2 = AbsBrakingEnv(action_mode="pressure_rate", **FAST)
    assert env10.decision_period == pytest.approx(0.01) and env2.decision_period == 0.002
    env10.reset(seed=3)
    env2.reset(seed=3)
    for _ in range(6):
        o10, r10, te, _, _ = env10.step(a)
        r2 = 0.0
        for _ in range(5):
            o2, r, _, _, _ = env2.step(a)
            r2 += r
        np.testing.assert_array_equal(o10, o2)
        assert r10 == pytest.approx(r2, abs=1e-12)


@pytest.mark.parametrize("mode", ["valve", "pressure_target", "slip_target", "residual"])
def test_vector_row_equals_single_env(mode):
    n = 3
    venv = AbsBrakingVectorEnv(
        n, action_mode=mode, tyre_model="random", surface="random", speed=8.0
    )
    envs = [AbsBrakingEnv(action_mode=mode, tyre_model="random", surface="random", speed=8.0)]
    rng = np.random.default_rng(0)
    obs_v, _ = venv.reset(seed=11)
    singles = []
    for i in range(n):
        e = AbsBrakingEnv(action_mode=mode, tyre_model="random", surface="random", speed=8.0)
        o, _ = e.reset(seed=11 + i)
        np.testing.assert_array_equal(o, obs_v[i])
        singles.append(e)
    del envs
    done = np.zeros(n, bool)
    for _ in range(40):
        if mode == "valve":
            acts = rng.integers(0, 3, size=(n, 4))
        else:
            acts = rng.uniform(-1, 1, size=(n, 4)).astype(np.float32)
        obs_v, r_v, te_v, tr_v, _ = venv.step(acts)
        for i, e in enumerate(singles):
            if done[i]:
                continue
            o, r, te, tr, _ = e.step(acts[i])
            np.testing.assert_array_equal(o, obs_v[i])
            assert r == r_v[i] and te == te_v[i] and tr == tr_v[i]
            done[i] = te or tr


@pytest.mark.parametrize("source", ["true", "estimate"])
@pytest.mark.parametrize(
    "surface, target, tol",
    [
        ("dry", 0.08, 0.01),
        ("wet", 0.06, 0.01),
        ("snow", 0.06, 0.01),
        ("wet", 0.12, 0.025),
        ("snow", 0.12, 0.035),
    ],
)
def test_inner_slip_loop_tracks_a_constant_target(source, surface, target, tol):
    """slip_target: the inner loop holds the true slip of every wheel within ``tol`` (mean
    absolute error over wheels and time) of a constant target between 0.3 s and 10 m/s (contact
    mass, straight): 0.01 below the peak, 0.025 (wet) and 0.035 (snow) at 0.12, close to the
    peak slip (~0.16), where
    the loop cycles around the target."""
    env = AbsBrakingEnv(
        action_mode="slip_target",
        tyre_model="contact_mass",
        surface=surface,
        slip_source=source,
    )
    a = np.full(4, 2.0 * target / 0.25 - 1.0, np.float32)
    rows = _episode(env, a)
    errs = []
    for k, (_, _, _, x) in enumerate(rows):
        t = (k + 1) * env.decision_period
        if t > 0.3 and np.hypot(x[S.S_U], x[S.S_V]) > 10.0:
            errs.append(np.abs(x[S.O_KAPPA : S.O_KAPPA + 4] + target))
    err = np.mean(errs)
    assert len(errs) > 20
    assert err < tol, err


@pytest.mark.parametrize("tyre_model", ["stretched_string", "modified_string", "contact_mass"])
@pytest.mark.parametrize("surface", ["wet", "snow"])
def test_ecu_speed_estimate_holds_when_all_wheels_slip(tyre_model, surface):
    """With all four wheels held at a braking slip, the fastest-wheel reference speed (obs 17)
    reads low by about the slip; the fused estimate (obs 22) stays within 3 % of the true speed
    above 5 m/s, and its slip estimates within 0.01 of the true slips on average."""
    env = AbsBrakingEnv(action_mode="slip_target", tyre_model=tyre_model, surface=surface)
    target = {"wet": 0.1, "snow": 0.1}[surface]
    rows = _episode(env, np.full(4, 2.0 * target / 0.25 - 1.0, np.float32))
    e_hat, e_ref, e_slip = [], [], []
    for obs, _, _, x in rows[20:]:
        v = np.hypot(x[S.S_U], x[S.S_V])
        if v < 5.0:
            break
        e_hat.append(abs(obs[ob.O_VHAT] / ob.S_SPEED / v - 1.0))
        e_ref.append(abs(obs[ob.O_VEST] / ob.S_SPEED / v - 1.0))
        e_slip.append(np.abs(obs[ob.O_KHAT : ob.O_KHAT + 4] - x[S.O_KAPPA : S.O_KAPPA + 4]))
    assert max(e_hat) < 0.03, max(e_hat)
    assert np.mean(e_slip) < 0.01
    assert np.mean(e_ref) > 0.5 * target  # the old reference cannot see the common slip
    assert rows[-1][2]["stopped"]


@pytest.mark.parametrize("mode", ["slip_target", "pressure_rate"])
def test_shaping_terms_sum_and_telescope(mode):
    """Terms in info sum to the reward; distance terms sum to -distance/ideal; with gamma = 1
    the shaping terms telescope to w (Phi = -1 at brake application, 0 at rest)."""
    w = 0.7
    env = AbsBrakingEnv(action_mode=mode, shaping=w, shaping_gamma=1.0, **FAST)
    a = np.full(4, -0.3 if mode == "slip_target" else 0.5, np.float32)
    rows = _episode(env, a)
    dist = shape = 0.0
    for _, r, info, _ in rows:
        terms = [info[f"reward_{n}"] for n in K.TERM_NAMES]
        assert r == pytest.approx(sum(terms), abs=1e-12)
        dist += info["reward_distance"]
        shape += info["reward_shaping"]
    final = rows[-1][2]
    assert final["stopped"]
    assert dist == pytest.approx(-final["braking_distance_m"] / final["ideal_distance_m"], rel=1e-9)
    assert shape == pytest.approx(w, abs=1e-9)
    # gamma < 1: F = gamma Phi(s') - Phi(s) per step
    env = AbsBrakingEnv(action_mode=mode, shaping=1.0, shaping_gamma=0.9, **FAST)
    env.reset(seed=0)
    phi0 = K.potential(env.core.batch.X[0], env.core.batch.RS[0], env.core.E[0])
    assert phi0 == pytest.approx(-1.0, rel=1e-12)
    _, _, _, _, info = env.step(a)
    phi1 = K.potential(env.core.batch.X[0], env.core.batch.RS[0], env.core.E[0])
    assert info["reward_shaping"] == pytest.approx(0.9 * phi1 - phi0, abs=1e-12)


def test_default_env_has_no_shaping():
    rows = _episode(AbsBrakingEnv(**FAST), np.ones(4, np.float32), max_steps=50)
    assert all(info["reward_shaping"] == 0.0 for _, _, info, _ in rows)


def test_prange_batch_equals_serial_batch():
    """The training configs run the env rows under prange: bit-identical to the serial rows."""
    kw = dict(action_mode="slip_target", tyre_model="random", surface="random", speed=8.0)
    a = AbsBrakingVectorEnv(4, parallel=True, **kw)
    b = AbsBrakingVectorEnv(4, parallel=False, **kw)
    oa, _ = a.reset(seed=5)
    ob_, _ = b.reset(seed=5)
    rng = np.random.default_rng(1)
    for _ in range(30):
        act = rng.uniform(-1, 1, size=(4, 4)).astype(np.float32)
        oa, ra, _, _, _ = a.step(act)
        ob_, rb, _, _, _ = b.step(act)
        np.testing.assert_array_equal(oa, ob_)
        np.testing.assert_array_equal(ra, rb)


@pytest.mark.parametrize("mode", ["pressure_target", "slip_target", "residual"])
def test_check_env_new_modes(mode):
    import warnings

    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    from abs_gym.envs import ENV_ID

    env = gym.make(ENV_ID, action_mode=mode, speed=10.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=True)
    env.close()
