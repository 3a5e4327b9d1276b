"""Training across plants (abs_gym.envs.mixture) and the training-only lateral-excess term."""

from __future__ import annotations

import numpy as np
import pytest

from abs_gym.envs.mixture import PlantMixtureVecEnv, split_rows
from abs_gym.envs.sb3 import AbsBrakingSB3VecEnv
from abs_gym.errors import ConfigError
from agents.lateral_reference import LateralReference

KW = dict(action_mode="slip_target", slip_target_mid=0.1, decision_period=0.01,
          tyre_model="random", surface="random", manoeuvre="random")  # fmt: skip
SMALL = "tyre/pac2002_185_65R15.tir"


def test_split_rows():
    assert split_rows(16, 6) == [3, 3, 3, 3, 2, 2]
    assert split_rows(8, 8) == [1] * 8
    with pytest.raises(ConfigError, match="cannot hold"):
        split_rows(3, 4)


def test_each_plants_rows_are_that_plants_env_bit_for_bit():
    mix = PlantMixtureVecEnv(5, [{}, {"tyre": SMALL}], seed=7, **KW)
    assert mix.rows == [3, 2]
    parts = [AbsBrakingSB3VecEnv(3, seed=7, **KW),
             AbsBrakingSB3VecEnv(2, seed=10, tyre=mix.plants[1]["tyre"], **KW)]  # fmt: skip
    obs = mix.reset()
    ref = np.concatenate([p.reset() for p in parts])
    np.testing.assert_array_equal(obs, ref)
    rng = np.random.default_rng(0)
    for _ in range(60):
        a = rng.uniform(-1, 1, (5, 4)).astype(np.float32)
        mix.step_async(a)
        o, r, d, _ = mix.step_wait()
        outs = []
        for p, sl in zip(parts, (slice(0, 3), slice(3, 5)), strict=True):
            p.step_async(a[sl])
            outs.append(p.step_wait())
        np.testing.assert_array_equal(o, np.concatenate([x[0] for x in outs]))
        np.testing.assert_array_equal(r, np.concatenate([x[1] for x in outs]))
        np.testing.assert_array_equal(d, np.concatenate([x[2] for x in outs]))
    # the view a training wrapper reads: every row, in order
    assert mix.core.n == 5 and mix.core.batch.speed().shape == (5,)
    assert mix.core.radii[1] < mix.core.radii[0]  # the smaller tyre's calibrated ECU radius


def test_bad_plant_lists_are_refused_by_name():
    with pytest.raises(ConfigError, match="tyer"):
        PlantMixtureVecEnv(2, [{"tyer": SMALL}], **KW)
    with pytest.raises(ConfigError, match="also given as common"):
        PlantMixtureVecEnv(2, [{"tyre": SMALL}], tyre=SMALL, **KW)
    with pytest.raises(ConfigError, match="not found"):
        PlantMixtureVecEnv(2, [{"tyre": "tyre/no_such.tir"}], **KW)
    with pytest.raises(ConfigError, match="non-empty list"):
        PlantMixtureVecEnv(2, [], **KW)


def test_learner_env_and_lateral_excess_over_a_mixture():
    from agents.learner_env import LearnerVecEnv
    from agents.policy_io import PolicyIO

    ref = LateralReference((0.2, 1.0), (40.0, 90.0), ((1.0, 4.0), (0.5, 2.0)), floor=0.25)
    mix = PlantMixtureVecEnv(4, [{}, {"tyre": SMALL}], seed=1, **KW)
    io = PolicyIO(slip_features=False, action="rate")
    env = LearnerVecEnv(mix, io, shaping=0.0, lateral_excess=1.0, lateral_reference=ref)
    env.reset()
    curv = mix.core.batch.path_curvature()
    assert np.all(np.isinf(env._lat_ref[curv == 0.0]))  # straight stops: no lateral term
    assert np.all(np.isfinite(env._lat_ref[curv != 0.0]))
    for _ in range(30):
        env.step_async(np.zeros((4, 4), np.float32))
        env.step_wait()
    pen = env._lateral_penalty()
    assert np.all(pen >= 0.0) and np.all(pen[np.isinf(env._lat_ref)] == 0.0)


def test_lateral_reference_interpolates_the_table():
    ref = LateralReference((0.2, 0.5, 1.0), (40.0, 90.0), ((1.0, 8.0), (0.5, 2.0), (0.3, 1.0)),
                           floor=0.1)  # fmt: skip
    np.testing.assert_allclose(ref(np.array([0.2, 0.5, 1.0]), np.array([40, 90, 40]) / 3.6),
                               [1.0, 2.0, 0.3])  # fmt: skip
    # log-linear between grid points: the geometric mean half-way in speed
    assert ref(np.array([0.2]), np.array([65 / 3.6]))[0] == pytest.approx(np.sqrt(8.0))
    # clamped outside the grid, floored below
    assert ref(np.array([0.05]), np.array([200 / 3.6]))[0] == pytest.approx(8.0)
    assert LateralReference((0.2, 1.0), (40.0, 90.0), ((0.01, 0.01), (0.01, 0.01)))(
        np.array([0.5]), np.array([20.0])
    )[0] == pytest.approx(0.25)
    for bad in (dict(mu=(0.5, 0.2)), dict(m=((1.0,), (1.0,))), dict(m=((1.0, -1.0), (1.0, 1.0)))):
        kw = dict(mu=(0.2, 0.5), kmh=(40.0, 90.0), m=((1.0, 2.0), (1.0, 2.0)))
        kw.update(bad)
        with pytest.raises(ConfigError, match="lateral_reference"):
            LateralReference(**kw)


@pytest.mark.slow
def test_lateral_reference_is_the_bosch_abs_deviation():
    """One grid point of the shipped table (agents.lateral_reference.BOSCH_TURN), re-measured."""
    from agents.benchmark.lateral import bosch_deviation
    from agents.lateral_reference import BOSCH_TURN

    i, j = 3, 2  # mu 0.6, 70 km/h
    got = bosch_deviation(BOSCH_TURN.mu[i], BOSCH_TURN.kmh[j])
    assert got == pytest.approx(BOSCH_TURN.m[i][j], abs=1e-4)


def test_lateral_excess_config():
    from agents.config import LearnerConfig
    from agents.lateral_reference import BOSCH_TURN

    assert LearnerConfig(lateral_excess=1.0, lateral_reference="bosch").reference() is BOSCH_TURN
    with pytest.raises(ConfigError, match="needs learner.lateral_reference"):
        LearnerConfig(lateral_excess=1.0)
    with pytest.raises(ConfigError, match="lateral_reference must be"):
        LearnerConfig(lateral_excess=1.0, lateral_reference="boshc")


def test_robust_config_samples_only_the_train_split():
    """configs/train/robust.yaml's env options, every plant of it, lie inside the benchmark's
    train split (never a test_out tyre file, vehicle, road, mu or speed)."""
    from agents.benchmark.splits import TRAIN
    from agents.config import load_train_config

    cfg = load_train_config("configs/train/robust.yaml")
    assert len(cfg.env.plants) == 8 and cfg.n_envs % len(cfg.env.plants) == 0
    TRAIN.check_env_options({**cfg.env_kwargs(), "plants": list(cfg.env.plants)})
    kw = cfg.io.env  # saved with the policy: the ECU features it was trained with
    assert kw["radius_adaptation"] is True and kw["sensor_monitor"] is True
