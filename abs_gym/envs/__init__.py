"""Gymnasium environments: ``abs_gym/AbsBraking-v3`` (and fixed-manoeuvre variants).

Registered on ``import abs_gym``. ``gymnasium.make(id, **kwargs)`` gives
:class:`~abs_gym.envs.braking.AbsBrakingEnv`; ``gymnasium.make_vec(id, num_envs=N,
vectorization_mode="vector_entry_point", **kwargs)`` gives the batched numba
:class:`~abs_gym.envs.vector.AbsBrakingVectorEnv`; :func:`abs_gym.envs.sb3.to_sb3` turns that
into a Stable-Baselines3 VecEnv (:func:`abs_gym.envs.sb3.make_sb3_vec_env`: the same from
kwargs).

The ids (``-v3`` the main one, ``-v2`` the current plant with the env class's own defaults,
``-v1`` and ``-v0`` the earlier plants, still registered) and what changed between them: the
one version history, CHANGELOG.md, "Env ids: versions".
"""

from gymnasium.envs.registration import register, registry

ENV_ID = "abs_gym/AbsBraking-v3"
"""The current id of the braking env: the current plant with :data:`TASK_V3` as defaults."""

PLANT_ID = "abs_gym/AbsBraking-v2"
"""The current plant with the env class's own defaults and nothing else registered: the
benchmark (``agents.evaluate``) builds its episodes from it, so that a policy and the baselines
run with exactly the options they name (their action mode, the cell, the 70 km/h test speed)."""

#: the plant of each id version (``-v3`` changed the task's defaults, not the plant)
PLANT_VERSIONS = {"v0": "v0", "v1": "v1", "v2": "v2", "v3": "v2"}


def plant_version(env_id: str) -> str:
    """The plant version (``"v2"`` ...) of an abs_gym id: ids of one plant version give the
    same dynamics for the same (complete) kwargs."""
    return PLANT_VERSIONS[env_id.rsplit("-", 1)[1]]


def plant_v1() -> dict:
    """Env kwargs that give the ``-v1`` plant: the defaults with the contact mass's carcass
    damping of 2026-12-16 (``DAMP_RESIDUAL_V1`` = 0.002 s)."""
    import dataclasses

    from abs_gym.params.transient import DAMP_RESIDUAL_V1, default_transient

    return {"transient": dataclasses.replace(default_transient(), damp_residual=DAMP_RESIDUAL_V1)}


def plant_v0() -> dict:
    """Env kwargs that give the first release's plant (the ``-v0`` ids)."""
    import dataclasses

    from abs_gym._paths import config_path

    # the -v1 plant's transient parameters (its carcass damping) with the explicit sigma*
    tr = dataclasses.replace(plant_v1()["transient"], sigma_star="explicit")
    return {
        "friction_scaling": "peak",
        "abs_params": str(config_path("abs", "bosch_v0.yaml")),
        "transient": tr,
        "turn_hand_wheel_deg": 90.0,
        "pedal_apply_time": 0.15,
    }


PLANT_V0 = plant_v0()
PLANT_V1 = plant_v1()

#: The defaults of ``abs_gym/AbsBraking-v3``: the task that SB3's PPO with its own default
#: hyperparameters learns from scratch (docs/training.md, "Default PPO on the main id"). The
#: slip-target action (an inner wheel-slip loop tracks the target every 2 ms ECU period on the
#: ECU's slip estimate; log scale around 0.1, decision period the mode's 10 ms); the
#: potential-based shaping F = Phi(s') - Phi(s) with ``shaping_gamma = 1``, which is NOT Ng et
#: al.'s invariant form for a learner discounting with gamma < 1: its terms of an episode that
#: stops sum to exactly ``shaping`` (the undiscounted return, i.e. the score, is shifted by a
#: constant, so the ranking of policies by braking distance is unchanged), and per step
#: distance term + F = v dt (|a|/(mu g) - 1)/d_ideal, a local signal of how far the
#: deceleration is from the surface's peak (with ``shaping_gamma`` = the learner's gamma = 0.99
#: the shaping is invariant and default PPO did not learn the snow cells: measured, docs); no
#: lateral / yaw terms (not observable by the ECU); random tyre model / surface / manoeuvre,
#: 50-90 km/h. The other action modes (``action_mode=``) keep their own decision periods
#: (valve and pressure rate: 2 ms) and are the harder tasks.
TASK_V3 = {
    "action_mode": "slip_target",
    "slip_target_mid": 0.1,
    "shaping": 1.0,
    "shaping_gamma": 1.0,
    "reward_weights": {"lateral": 0.0, "yaw": 0.0},
    "tyre_model": "random",
    "surface": "random",
    "manoeuvre": "random",
    "speed": (50.0 / 3.6, 90.0 / 3.6),
}

#: The training configuration of the ``-v2`` default run (configs/train/default.yaml of
#: 2026-12-24) as env defaults, registered as ``abs_gym/AbsBrakingSlip-v2`` (and ``-v1``) for
#: frameworks that can only pass an env id to every env they build (RL Baselines3 Zoo 2.9
#: hands the hyperparameter file's ``env_kwargs`` to its training envs but not to its
#: evaluation env). ``abs_gym/AbsBraking-v3`` has the same task as defaults (the decision
#: period left to the mode's default, 10 ms for the slip target): use that.
SLIP_TRAINING = {**TASK_V3, "decision_period": 0.01}

ENV_IDS = {
    "abs_gym/AbsBraking-v3": dict(TASK_V3),
    "abs_gym/AbsBrakingStraight-v3": {**TASK_V3, "manoeuvre": "straight"},
    "abs_gym/AbsBrakingTurn-v3": {**TASK_V3, "manoeuvre": "turn"},
    "abs_gym/AbsBraking-v2": {},
    "abs_gym/AbsBrakingStraight-v2": {"manoeuvre": "straight"},
    "abs_gym/AbsBrakingTurn-v2": {"manoeuvre": "turn"},
    "abs_gym/AbsBrakingSlip-v2": dict(SLIP_TRAINING),
    "abs_gym/AbsBraking-v1": dict(PLANT_V1),
    "abs_gym/AbsBrakingStraight-v1": {"manoeuvre": "straight", **PLANT_V1},
    "abs_gym/AbsBrakingTurn-v1": {"manoeuvre": "turn", **PLANT_V1},
    "abs_gym/AbsBrakingSlip-v1": {**SLIP_TRAINING, **PLANT_V1},
    "abs_gym/AbsBraking-v0": dict(PLANT_V0),
    "abs_gym/AbsBrakingStraight-v0": {"manoeuvre": "straight", **PLANT_V0},
    "abs_gym/AbsBrakingTurn-v0": {"manoeuvre": "turn", **PLANT_V0},
}


def register_envs() -> None:
    for env_id, kwargs in ENV_IDS.items():
        if env_id in registry:
            continue
        register(
            id=env_id,
            entry_point="abs_gym.envs.braking:AbsBrakingEnv",
            vector_entry_point="abs_gym.envs.vector:AbsBrakingVectorEnv",
            kwargs=dict(kwargs),
        )


register_envs()
