"""Gymnasium environments: ``abs_gym/AbsBraking-v2`` (and fixed-manoeuvre variants).

Registered on ``import abs_gym``. ``gymnasium.make(id, **kwargs)`` gives
:class:`~abs_gym.envs.braking.AbsBrakingEnv`; ``gymnasium.make_vec(id, num_envs=N,
vectorization_mode="vector_entry_point", **kwargs)`` gives the batched numba
:class:`~abs_gym.envs.vector.AbsBrakingVectorEnv`; :func:`abs_gym.envs.sb3.make_sb3_vec_env`
gives the same batch as a Stable-Baselines3 VecEnv.

The ``-v2`` ids run the package defaults (docs/paper.md, "The plant"). Version history (the
dynamics for the same kwargs, Gymnasium's convention; CHANGELOG.md):

* ``-v2`` (2026-12-24): the contact mass's carcass damping 0.0045 s x stiffness (TMeasy's
  xi = 0.5 estimate, configs/tyre/transient.yaml) instead of 0.002 s; the string models are
  unchanged.
* ``-v1`` (2026-12-16, ``PLANT_V1``): "curve" friction scaling, configs/abs/bosch.yaml, the
  kinematic sigma*, the 20 deg turn; carcass damping 0.002 s (MF-Swift's DAMP_RESIDUAL).
* ``-v0`` (first release, ``PLANT_V0``): "peak" friction scaling, configs/abs/bosch_v0.yaml,
  sigma* at the linear string's slip, the 90 deg turn, 0.15 s pedal ramp, damping 0.002 s.
"""

from gymnasium.envs.registration import register, registry

ENV_ID = "abs_gym/AbsBraking-v2"
"""The current id of the braking env."""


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

#: The training configuration of ``python train.py`` (configs/train/default.yaml) as env
#: defaults: the slip-target action every 10 ms, the potential-based shaping, no lateral/yaw
#: terms, random tyre model / surface / manoeuvre, 50-90 km/h. Registered as
#: ``abs_gym/AbsBrakingSlip-v2`` for frameworks that can only pass an env id to every env they
#: build (RL Baselines3 Zoo 2.9 hands the hyperparameter file's ``env_kwargs`` to its training
#: envs but not to its evaluation env, which the Zoo's best model and Optuna tuning rely on).
SLIP_TRAINING = {
    "action_mode": "slip_target",
    "decision_period": 0.01,
    "slip_target_mid": 0.1,
    "shaping": 1.0,
    "shaping_gamma": 1.0,
    "reward_weights": {"lateral": 0.0, "yaw": 0.0},
    "tyre_model": "random",
    "surface": "random",
    "manoeuvre": "random",
    "speed": (50.0 / 3.6, 90.0 / 3.6),
}

ENV_IDS = {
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
