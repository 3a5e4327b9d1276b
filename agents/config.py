"""Training configuration: the YAML of ``configs/train/`` as frozen dataclasses, loaded strictly.

Configs are in the RL Zoo's hyperparameter style: one ``hyperparams`` entry per algorithm, of
which the selected algorithm's is used (checked against the SB3 constructor's signature by
:func:`agents.algos.build_hyperparams`). An unknown key is an error naming the closest valid
key.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from abs_gym.envs.core import ACTION_MODES
from abs_gym.errors import ConfigError
from abs_gym.params.loading import from_mapping, read_yaml, unknown_key_message
from agents.policy_io import ACTION_PARAMS, PolicyIO

#: the RL algorithms (SB3; ``recurrent_ppo``: sb3-contrib's RecurrentPPO, extra ``contrib``)
ALGOS = ("ppo", "sac", "td3", "recurrent_ppo")
PRETRAIN_METHODS = ("none", "oracle")
#: env kwargs that define what the policy's action and observation mean: saved with the model
#: (policy_io.json "env") and used whenever it is evaluated
POLICY_ENV_KEYS = (
    "action_mode",
    "channels",
    "control_period",
    "decision_period",
    "slip_source",
    "slip_target_max",
    "slip_target_mid",
    "slip_gain",
    "slip_gain_speed",
    "pressure_target_max_bar",
    "residual_scale",
    "residual_modulator",
    "radius_adaptation",
    "sensor_monitor",
    "free_wheel_reference",
)


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    """Environment options passed to ``gymnasium.make_vec`` (see ``AbsBrakingEnv``)."""

    action_mode: str = "continuous"
    tyre_model: str = "random"
    surface: str = "random"
    manoeuvre: str = "straight"
    speed_range_kmh: tuple = (50.0, 90.0)
    extra: Mapping = dataclasses.field(default_factory=dict)
    #: the plants trained on, each a mapping of ``abs_gym.envs.mixture.PLANT_KEYS`` (tyre,
    #: vehicle, sensor, ...) sharing the other options; empty: one plant, the env's defaults and
    #: ``extra`` (:class:`abs_gym.envs.mixture.PlantMixtureVecEnv`)
    plants: tuple = ()

    def __post_init__(self):
        if self.plants:
            from abs_gym.envs.mixture import PLANT_KEYS, check_plants

            plants = check_plants(list(self.plants))
            clash = sorted({k for p in plants for k in p if k in dict(self.extra)})
            if clash:
                raise ConfigError(f"env.plants and env.extra both set {clash}")
            bad = [k for k in PLANT_KEYS if k in dict(self.extra)]
            if bad:
                raise ConfigError(f"env.extra sets plant options {bad}: put them in env.plants")
        if self.action_mode not in ACTION_MODES:
            raise ConfigError(
                unknown_key_message(self.action_mode, ACTION_MODES, "env.action_mode")
            )
        if (
            len(self.speed_range_kmh) != 2
            or not 0 < self.speed_range_kmh[0] <= self.speed_range_kmh[1]
        ):
            raise ConfigError(
                f"env.speed_range_kmh must be (lo, hi) with 0 < lo <= hi, got {self.speed_range_kmh!r}"
            )

    def make_kwargs(self) -> dict[str, Any]:
        lo, hi = self.speed_range_kmh
        kw = dict(
            action_mode=self.action_mode,
            tyre_model=self.tyre_model,
            surface=self.surface,
            manoeuvre=self.manoeuvre,
            speed=(lo / 3.6, hi / 3.6),
        )
        kw.update(dict(self.extra))
        return kw

    def policy_env_kwargs(self) -> dict[str, Any]:
        """The env kwargs that fix the meaning of the policy's action and observation (not the
        training distribution of tyres, surfaces, speeds, nor the reward)."""
        kw = {"action_mode": self.action_mode}
        kw.update({k: v for k, v in dict(self.extra).items() if k in POLICY_ENV_KEYS})
        return kw


#: ranking of the periodic evaluations (:class:`EvalConfig.criterion`)
EVAL_CRITERIA = ("total", "worst_cell", "goals", "episode_goals")


@dataclasses.dataclass(frozen=True)
class EvalConfig:
    """Periodic evaluation against the Bosch baseline on fixed seeds."""

    freq: int = 25_000  # environment steps (summed over envs) between evaluations
    episodes: int = 1  # per tyre model x surface x manoeuvre cell
    seed: int = 10_000
    surfaces: tuple = ("dry", "wet", "snow")
    manoeuvres: tuple = ("straight",)
    #: initial speed range [km/h] drawn per episode; None = the scenario's 70 km/h, i.e. the very
    #: episodes of the final evaluation (then the best checkpoint is chosen on the test cells)
    speed_kmh: tuple | None = None
    #: how the checkpoint kept in best/ is ranked: "total" = summed braking distance, learned /
    #: Bosch, over the validation cells; "worst_cell" = the largest per-cell ratio learned /
    #: Bosch (a checkpoint that fails one cell is not kept for its mean); "goals" = the number
    #: of validation cells longer than Bosch or, in a turn, beyond 1.1 x its lateral deviation,
    #: then "total"; "episode_goals" = the validation episodes longer than Bosch (each episode a
    #: goal of its own) plus the turn cells beyond the lateral goal (each as its episodes), then
    #: "total"
    #: (agents.scores.validation_scores)
    criterion: str = "total"
    #: a validation turn cell misses its lateral goal beyond this factor of the Bosch ABS's
    #: deviation (criterion "goals"; the benchmark's goal is agents.scores.LATERAL_GOAL = 1.1: a
    #: smaller factor keeps a margin, the three episodes a cell being a small sample of it)
    lateral_goal: float = 1.1
    #: run the evaluations (and the final table's Bosch and oracle rows) in a second process
    #: while training goes on (:mod:`agents.background`); the same rows
    background: bool = False
    #: the plants and roads of the validation episodes: "default" = the default plant (tyre
    #: file, car, ideal sensors) on a flat road; "train" = spread over the config's own
    #: env.plants and env.extra.road, as many episodes (agents.validation)
    plants: str = "default"

    def __post_init__(self):
        from agents.validation import check_eval_plants

        check_eval_plants(self.plants)
        if not isinstance(self.background, bool):
            raise ConfigError(f"eval.background must be true or false, got {self.background!r}")
        if self.freq <= 0 or self.episodes <= 0:
            raise ConfigError("eval.freq and eval.episodes must be positive")
        if self.criterion not in EVAL_CRITERIA:
            raise ConfigError(
                f"eval.criterion must be one of {', '.join(EVAL_CRITERIA)}, got {self.criterion!r}"
            )
        if not (isinstance(self.lateral_goal, (int, float)) and 0.5 <= self.lateral_goal <= 2.0):
            raise ConfigError(f"eval.lateral_goal must be in [0.5, 2], got {self.lateral_goal!r}")
        if self.speed_kmh is not None and not (
            len(self.speed_kmh) == 2 and 10 < self.speed_kmh[0] <= self.speed_kmh[1] <= 200
        ):
            raise ConfigError(f"eval.speed_kmh must be (lo, hi) km/h, got {self.speed_kmh!r}")

    def env_kwargs(self) -> dict[str, Any]:
        if self.speed_kmh is None:
            return {}
        return {"speed": (self.speed_kmh[0] / 3.6, self.speed_kmh[1] / 3.6)}


@dataclasses.dataclass(frozen=True)
class LearnerConfig:
    """Between env and network (see :class:`PolicyIO`, :func:`make_learner_vec_env`)."""

    slip_features: bool = True
    action: str = "pressure"  # "rate" | "pressure"
    reward_shaping: float = 1.0  # weight of the speed-potential shaping (training only)
    rate_gain: float = 1.0  # "rate": env command = clip(rate_gain * a + rate_offset, -1, 1)
    rate_offset: float = 0.0
    p_mid_bar: float = 12.0  # "pressure": target caliper pressure of a = 0
    speed_observer: bool = False  # accelerometer + wheel-speed observer for the slip features
    slip_tracking: float = 0.0  # [1/s] weight of the privileged peak-slip tracking term
    slip_scale: float = 0.05  # slip error of one unit of that term
    #: [1/s] weight of the lateral-excess term in the turn: -w dt max(0, |e_lat|/ref - hinge)^2
    #: with ref the Bosch ABS's deviation at the episode's mu and speed (lateral_reference)
    lateral_excess: float = 0.0
    lateral_hinge: float = 0.9
    #: "bosch" (agents.lateral_reference.BOSCH_TURN) or a mapping of LateralReference's fields
    lateral_reference: Any = None

    def __post_init__(self):
        if not (isinstance(self.lateral_excess, (int, float)) and self.lateral_excess >= 0):
            raise ConfigError(f"learner.lateral_excess must be >= 0, got {self.lateral_excess!r}")
        if not (isinstance(self.lateral_hinge, (int, float)) and self.lateral_hinge > 0):
            raise ConfigError(f"learner.lateral_hinge must be > 0, got {self.lateral_hinge!r}")
        if self.lateral_excess > 0 and self.lateral_reference is None:
            raise ConfigError(
                "learner.lateral_excess needs learner.lateral_reference ('bosch': the "
                "shipped table; python -m agents.benchmark.lateral measures one)"
            )
        if self.lateral_reference is not None:
            self.reference()  # checked now: a bad table fails at load time
        if self.action not in ACTION_PARAMS:
            raise ConfigError(unknown_key_message(self.action, ACTION_PARAMS, "learner.action"))
        if not (isinstance(self.reward_shaping, (int, float)) and self.reward_shaping >= 0):
            raise ConfigError(f"learner.reward_shaping must be >= 0, got {self.reward_shaping!r}")

    def reference(self):
        """The :class:`~agents.lateral_reference.LateralReference` (None without one)."""
        if self.lateral_reference is None:
            return None
        from agents.lateral_reference import resolve_reference

        return resolve_reference(self.lateral_reference)

    @property
    def io(self) -> PolicyIO:
        return PolicyIO(
            slip_features=bool(self.slip_features),
            action=self.action,
            rate_gain=float(self.rate_gain),
            rate_offset=float(self.rate_offset),
            p_mid=float(self.p_mid_bar) * 1.0e5,
            speed_observer=bool(self.speed_observer),
        )


@dataclasses.dataclass(frozen=True)
class PretrainConfig:
    """Teacher-student pre-training (DAgger) from the privileged ideal-slip oracle.

    The teacher (:class:`agents.IdealSlipPolicy`'s control law on the true slip) labels the
    states; the student (the SB3 policy network, ECU observation only) is fitted to the labels
    by regression of its deterministic action. ``iterations`` rounds of ``steps`` batched env
    steps each; in round ``k`` the rows follow the teacher with probability ``beta**k`` and the
    student otherwise (DAgger's mixture), so the data cover the student's own mistakes.
    ``steps = 0`` disables it. Its env steps come on top of ``total_timesteps`` (which counts
    the RL algorithm's steps) and are reported separately.
    """

    method: str = "none"  # "none": from scratch; "oracle": DAgger from the ideal-slip oracle
    steps: int = 0  # batched steps per round (x n_envs env steps)
    iterations: int = 4
    beta: float = 0.5
    epochs: int = 4
    batch_size: int = 2048
    learning_rate: float = 1.0e-3
    log_std: float = -1.6  # exploration of the PPO phase that follows

    def __post_init__(self):
        if self.method not in PRETRAIN_METHODS:
            raise ConfigError(unknown_key_message(self.method, PRETRAIN_METHODS, "pretrain.method"))
        if self.steps < 0 or self.iterations < 1 or self.epochs < 1 or self.batch_size < 1:
            raise ConfigError("pretrain: steps >= 0, iterations, epochs, batch_size >= 1")
        if not 0.0 <= self.beta <= 1.0:
            raise ConfigError(f"pretrain.beta must be in [0, 1], got {self.beta!r}")
        if not self.learning_rate > 0:
            raise ConfigError("pretrain.learning_rate must be positive")


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    algo: str = "ppo"
    total_timesteps: int = 150_000
    n_envs: int = 16
    seed: int = 0
    normalize_obs: bool = True
    normalize_reward: bool = True
    checkpoint_freq: int = 50_000
    env: EnvConfig = dataclasses.field(default_factory=EnvConfig)
    eval: EvalConfig = dataclasses.field(default_factory=EvalConfig)
    learner: LearnerConfig = dataclasses.field(default_factory=LearnerConfig)
    pretrain: PretrainConfig = dataclasses.field(default_factory=PretrainConfig)
    hyperparams: Mapping = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        if self.algo not in ALGOS:
            raise ConfigError(f"unknown algorithm {self.algo!r}; valid: {', '.join(ALGOS)}")
        if self.algo in ("sac", "td3") and self.env.action_mode == "valve":
            raise ConfigError(
                f"{self.algo.upper()} needs a continuous (Box) env.action_mode, not 'valve'"
            )
        for name in ("total_timesteps", "n_envs", "checkpoint_freq"):
            if int(getattr(self, name)) <= 0:
                raise ConfigError(f"{name} must be a positive integer")
        if self.eval.plants == "train":
            from agents.validation import train_roads

            train_roads(self.env)  # the roads the validation episodes draw from, checked now

    @property
    def io(self) -> PolicyIO:
        """The learner I/O, with the env kwargs that define the policy's spaces."""
        return dataclasses.replace(self.learner.io, env=self.env.policy_env_kwargs())

    @property
    def gamma(self) -> float:
        return float(self.hyperparams.get("gamma", 0.99))

    def env_kwargs(self) -> dict[str, Any]:
        """Training env kwargs; the env's shaping discounts with the algorithm's gamma unless
        ``env.extra.shaping_gamma`` is given (the invariance condition of the shaping)."""
        kw = self.env.make_kwargs()
        if kw.get("shaping", 0.0) and "shaping_gamma" not in kw:
            kw["shaping_gamma"] = self.gamma
        return kw

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["env"]["speed_range_kmh"] = list(self.env.speed_range_kmh)
        d["env"]["extra"] = dict(self.env.extra)
        d["env"]["plants"] = [dict(p) for p in self.env.plants]
        d["eval"]["surfaces"] = list(self.eval.surfaces)
        d["eval"]["manoeuvres"] = list(self.eval.manoeuvres)
        if self.eval.speed_kmh is not None:
            d["eval"]["speed_kmh"] = list(self.eval.speed_kmh)
        d["hyperparams"] = {self.algo: _plain(dict(self.hyperparams))}
        return d


def _plain(v: Any) -> Any:
    """Tuples -> lists, mappings -> dicts (for yaml.safe_dump)."""
    if isinstance(v, Mapping):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


def load_train_config(path: str | Path, **overrides: Any) -> TrainConfig:
    """Load a training YAML strictly and apply CLI overrides (None values are ignored).

    The YAML's ``hyperparams`` mapping holds one entry per algorithm (RL Zoo style); the one of
    the selected algorithm is used.
    """
    data = read_yaml(path)
    hp_all = data.pop("hyperparams", {}) or {}
    env_over = {k: overrides.pop(k) for k in list(overrides) if k.startswith("env.")}
    pre_over = {k: overrides.pop(k) for k in list(overrides) if k.startswith("pretrain.")}
    for k, v in overrides.items():
        if v is not None:
            data[k] = v
    pre = dict(data.get("pretrain", {}) or {})
    for k, v in pre_over.items():
        if v is not None:
            pre[k[9:]] = v
    if pre:
        data["pretrain"] = pre
    env = dict(data.get("env", {}) or {})
    for k, v in env_over.items():
        if v is not None:
            env[k[4:]] = v
    data["env"] = env
    algo = data.get("algo", TrainConfig.algo)
    if not isinstance(hp_all, Mapping):
        raise ConfigError(f"{path}: hyperparams must be a mapping of algorithm -> settings")
    for k in hp_all:
        if k not in ALGOS:
            raise ConfigError(unknown_key_message(k, ALGOS, f"{path}: hyperparams"))
    data["hyperparams"] = dict(hp_all.get(algo, {}) or {})
    return from_mapping(TrainConfig, data, where=str(path))
