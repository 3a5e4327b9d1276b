"""Stable-Baselines3 training of brake controllers on the batched abs_gym environment.

The CLI is ``train.py`` at the repository root; this module holds the logic so that tests and
scripts can call it. Configs are YAML in the RL Zoo's hyperparameter style (``configs/train/``)
and are loaded strictly: an unknown key is an error naming the closest valid key, and the
algorithm's hyperparameters are checked against the SB3 constructor's signature.

Pipeline (:func:`train`): the batched SB3 VecEnv, wrapped by :func:`make_learner_vec_env`
(the :class:`PolicyIO` observation features / action mapping and the training-only reward
shaping) and VecNormalize; optional DAgger pre-training from the privileged ideal-slip oracle
(:class:`PretrainConfig`, :func:`pretrain_dagger`); then the RL algorithm (PPO, SAC, TD3) with
checkpoints and a periodic evaluation against the Bosch baseline on fixed seeds that keeps the
best model; at the end the score table of the best model vs Bosch and the oracle.

Run folder layout (``--out``, default ``runs/<algo>_<timestamp>``)::

    config.yaml            the resolved configuration of the run (used by --resume)
    tb/                    TensorBoard logs (one run continued by --resume)
    initial/, pretrained/  the untrained model; the model after DAgger pre-training
    checkpoints/           model_<N>_steps.zip + model_vecnormalize_<N>_steps.pkl (SB3
                           CheckpointCallback: weights, optimizer state, timestep counter),
                           policy_io.json, interrupted_<N>_steps/ after Ctrl-C
    best/                  model.zip + vecnormalize.pkl + policy_io.json + eval.json of the best
                           periodic evaluation (summed braking distance / Bosch)
    final/                 the same at the end of training
    eval_history.jsonl     every periodic evaluation
    scores.md / scores.csv / scores.json   the final evaluation (best/ vs Bosch vs oracle)
    summary.json           timesteps, pre-training steps, wall times
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import yaml

from abs_gym.errors import ConfigError
from abs_gym.params.loading import from_mapping, read_yaml, unknown_key_message

ALGOS = ("ppo", "sac", "td3")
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
)

_ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu", "gelu", "silu")


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    """Environment options passed to ``gymnasium.make_vec`` (see ``AbsBrakingEnv``)."""

    action_mode: str = "continuous"
    tyre_model: str = "random"
    surface: str = "random"
    manoeuvre: str = "straight"
    speed_range_kmh: tuple = (50.0, 90.0)
    extra: Mapping = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        from abs_gym.envs.core import ACTION_MODES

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

    def __post_init__(self):
        if self.freq <= 0 or self.episodes <= 0:
            raise ConfigError("eval.freq and eval.episodes must be positive")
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

    def __post_init__(self):
        if self.action not in ACTION_PARAMS:
            raise ConfigError(unknown_key_message(self.action, ACTION_PARAMS, "learner.action"))
        if not (isinstance(self.reward_shaping, (int, float)) and self.reward_shaping >= 0):
            raise ConfigError(f"learner.reward_shaping must be >= 0, got {self.reward_shaping!r}")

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


# ---- hyperparameters ------------------------------------------------------------------------


def _schedule(value: Any) -> Any:
    """RL Zoo schedules: ``lin_3e-4`` -> linear decay from 3e-4 to 0."""
    if isinstance(value, str) and value.startswith("lin_"):
        v0 = float(value[4:])

        def linear(progress_remaining: float) -> float:
            return progress_remaining * v0

        return linear
    return value


def _policy_kwargs(value: Mapping | None) -> dict[str, Any] | None:
    if value is None:
        return None
    import torch.nn as nn

    out = dict(value)
    act = out.get("activation_fn")
    if isinstance(act, str):
        table = {
            "tanh": nn.Tanh,
            "relu": nn.ReLU,
            "elu": nn.ELU,
            "leaky_relu": nn.LeakyReLU,
            "gelu": nn.GELU,
            "silu": nn.SiLU,
        }
        if act not in table:
            raise ConfigError(unknown_key_message(act, _ACTIVATIONS, "policy_kwargs.activation_fn"))
        out["activation_fn"] = table[act]
    return out


def algo_class(algo: str):
    from stable_baselines3 import PPO, SAC, TD3

    return {"ppo": PPO, "sac": SAC, "td3": TD3}[algo]


def build_hyperparams(algo: str, hp: Mapping[str, Any]) -> dict[str, Any]:
    """Validate ``hp`` against the SB3 constructor and convert schedules / policy_kwargs."""
    cls = algo_class(algo)
    valid = set(inspect.signature(cls.__init__).parameters) - {"self", "env", "_init_setup_model"}
    valid.add("noise_std")  # TD3/SAC action noise (converted below)
    out: dict[str, Any] = {}
    for k, v in hp.items():
        if k not in valid:
            raise ConfigError(unknown_key_message(k, valid, f"hyperparams.{algo}"))
        if k in ("learning_rate", "clip_range"):
            v = _schedule(v)
        if k == "policy_kwargs":
            v = _policy_kwargs(v)
        if k == "train_freq" and isinstance(v, list):
            v = tuple(v)
        out[k] = v
    out.setdefault("policy", "MlpPolicy")
    return out


# ---- learner I/O: observation features, action parameterisation, reward shaping -------------

P_REF = 160.0e5  # [Pa] pressure of action +1 in the "pressure" action parameterisation
P_BAND = 4.0e5  # [Pa] pressure error of a full-rate command (about two control periods)
R_NOM = 0.334  # [m] rolling radius the ECU uses (configs/abs/bosch.yaml r_nominal)
K_OBS = 20.0  # [1/s] pull of the speed observer towards the fastest wheel
ACTION_PARAMS = ("rate", "pressure")


@dataclasses.dataclass(frozen=True)
class PolicyIO:
    """What sits between the env and the network, in training and in evaluation alike.

    * ``slip_features``: append the ECU's slip estimate per wheel,
      ``omega_i r_nom / v_est - 1`` (wheel speeds and the reference-speed estimate are in the
      observation; nothing privileged), which the network would otherwise have to learn as a
      ratio of two inputs.
    * ``action``: ``"rate"`` sends ``clip(rate_gain a + rate_offset, -1, 1)`` (the env's
      continuous pressure-rate command); ``"pressure"`` reads the output as a log-spaced target
      caliper pressure ``p* = p_mid (P_REF/p_mid)^a`` per channel (a = 0: ``p_mid``, below the
      lock pressure on every surface, so an untrained policy under-brakes instead of locking
      the wheels, a state with no local learning signal) and sends the rate command
      ``clip((p* - p_measured)/P_BAND, -1, 1)`` (a proportional pressure loop on the measured
      caliper pressure, as the pressure sensors of an ESC unit allow).

    * ``speed_observer``: the slip features use an ECU speed observer instead of the env's
      reference-speed estimate, and the observer's speed is appended: ``v_hat`` integrates the
      measured longitudinal acceleration and is pulled up towards the fastest wheel,
      ``v_hat += dt_c (a_x + K_OBS max(0, r_nom max_i omega_i - v_hat))`` (initialised with the
      fastest wheel at brake application). The env's estimate (fastest wheel, falling at most
      1.2 g) cannot see the common slip of four braked wheels on wet and snow, so a student
      cannot tell "all wheels at the peak slip" from "all wheels barely braked"; the
      accelerometer can. Accelerometer + wheel speeds are what an ESC unit has.

    The observer is the only state (one speed per episode); the network itself is an MLP.
    """

    slip_features: bool = True
    action: str = "pressure"
    rate_gain: float = 1.0
    rate_offset: float = 0.0
    p_mid: float = 12.0e5  # [Pa] "pressure": target of a = 0
    speed_observer: bool = False
    dt: float = 0.002  # [s] control period (observer step)
    env: Mapping = dataclasses.field(default_factory=dict)  # POLICY_ENV_KEYS of the env

    def __post_init__(self):
        if not 0 < self.p_mid < P_REF:
            raise ConfigError(f"learner.p_mid must be in (0, {P_REF}) Pa, got {self.p_mid!r}")
        if self.action not in ACTION_PARAMS:
            raise ConfigError(unknown_key_message(self.action, ACTION_PARAMS, "learner.action"))
        if not self.rate_gain > 0:
            raise ConfigError(f"learner.rate_gain must be positive, got {self.rate_gain!r}")
        if not abs(self.rate_offset) < 1:
            raise ConfigError(f"learner.rate_offset must be in (-1, 1), got {self.rate_offset!r}")

    def n_obs(self, n_env_obs: int) -> int:
        return n_env_obs + (4 if self.slip_features else 0) + (1 if self.speed_observer else 0)

    @staticmethod
    def _wmax(o2):
        from abs_gym.envs import observation as ob

        return (o2[:, ob.O_OMEGA : ob.O_OMEGA + 4] / ob.S_OMEGA).max(axis=1) * R_NOM

    def observer_init(self, obs):
        """Observer speed(s) at brake application (the fastest wheel)."""
        import numpy as np

        o = np.asarray(obs, dtype=np.float64)
        return self._wmax(o[None] if o.ndim == 1 else o)

    def observer_step(self, v_hat, obs):
        """Advance the observer speed(s) by one control period with the new observation(s)."""
        import numpy as np

        from abs_gym.envs import observation as ob

        o = np.asarray(obs, dtype=np.float64)
        o2 = o[None] if o.ndim == 1 else o
        ax = o2[:, ob.O_AX] / ob.S_ACC
        wmax = self._wmax(o2)
        v = v_hat + self.dt * (ax + K_OBS * np.maximum(0.0, wmax - v_hat))
        return np.maximum(v, 0.0)

    def observe(self, obs, v_hat=None):
        """Network input(s) from the env observation(s) (and the observer speed(s))."""
        import numpy as np

        from abs_gym.envs import observation as ob

        o = np.asarray(obs, dtype=np.float64)
        if not self.slip_features and not self.speed_observer:
            return o
        one = o.ndim == 1
        o2 = o[None] if one else o
        parts = [o2]
        if self.speed_observer:
            if v_hat is None:
                raise ValueError("PolicyIO.observe: the speed observer needs v_hat")
            v = np.atleast_1d(np.asarray(v_hat, dtype=np.float64))
        else:
            v = o2[:, ob.O_VEST] / ob.S_SPEED
        if self.slip_features:
            omega = o2[:, ob.O_OMEGA : ob.O_OMEGA + 4] / ob.S_OMEGA
            slip = omega * R_NOM / np.maximum(v, 1.0)[:, None] - 1.0
            parts.append(np.clip(slip, -2.0, 2.0))
        if self.speed_observer:
            parts.append((v * ob.S_SPEED)[:, None])
        out = np.concatenate(parts, axis=1)
        return out[0] if one else out

    def act(self, action, obs):
        """Network output(s) -> the env's action, from the raw env observation(s)."""
        import numpy as np

        from abs_gym.envs import observation as ob

        a = np.asarray(action, dtype=np.float64)
        if self.action == "rate":
            return np.clip(self.rate_gain * a + self.rate_offset, -1.0, 1.0).astype(np.float32)
        o = np.asarray(obs, dtype=np.float64)
        one = a.ndim == 1
        a2 = a[None] if one else a
        o2 = o[None] if o.ndim == 1 else o
        ch = a2.shape[1]
        p = o2[:, ob.O_P : ob.O_P + ch] / ob.S_P
        if ch == 3:  # rear select-low channel: the lower rear pressure
            p = p.copy()
            p[:, 2] = np.minimum(o2[:, ob.O_P + 2], o2[:, ob.O_P + 3]) / ob.S_P
        # log-spaced target: a = -1 .. 0 .. 1 -> p_mid^2/P_REF .. p_mid .. P_REF
        target = self.p_mid * (P_REF / self.p_mid) ** np.clip(a2, -1.0, 1.0)
        cmd = np.clip((target - p) / P_BAND, -1.0, 1.0).astype(np.float32)
        return cmd[0] if one else cmd

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["env"] = dict(self.env)
        return d


def _base_core(venv):
    v = venv
    while not hasattr(v, "core"):
        if not hasattr(v, "venv"):
            raise TypeError("the VecEnv chain does not contain the abs_gym batched env")
        v = v.venv
    return v.core


def make_learner_vec_env(
    venv, io: PolicyIO, shaping: float = 1.0, slip_tracking: float = 0.0, slip_scale: float = 0.05
):
    """Wrap the batched SB3 VecEnv with :class:`PolicyIO` and the speed-potential shaping.

    Reward shaping (training only; the evaluation reports the env's own reward): with
    ``Phi = -(v/v0)^2`` (``v`` the true speed, ``v0`` the speed at brake application), each
    step gets ``shaping * (Phi(s') - Phi(s))`` added. Over an episode that ends at rest this adds
    the constant ``shaping`` (the distance terms then sum to ``1 - distance/ideal distance``,
    zero for ideal braking), so the ranking of episodes is unchanged; per step, the distance
    term plus shaping is ``2 v dt (a - mu g)/v0^2`` to first order: zero when the car decelerates
    at the surface's peak friction and negative otherwise. Without it, the benefit of braking
    harder now shows up only in later steps' distance, far beyond a 2 ms discount horizon.

    ``slip_tracking`` (training only, privileged like the oracle): each step also gets
    ``-slip_tracking dt_c mean_i min(|kappa_i - kappa_peak_i| / slip_scale, 4)`` while the car
    is faster than 3 m/s, with ``kappa`` the true slip and ``kappa_peak`` the Magic Formula's
    peak-braking-force slip (``BrakingCore.truth``): a dense signal of what the distance reward
    asks for, available within a few control periods of the action instead of over the
    whole stop. The policy itself never sees it.
    """
    import numpy as np
    from gymnasium import spaces
    from stable_baselines3.common.vec_env import VecEnvWrapper

    from abs_gym.envs import observation as ob
    from abs_gym.physics import state as S

    core = _base_core(venv)
    n_env_obs = venv.observation_space.shape[0]
    n = io.n_obs(n_env_obs)
    bound = max(ob.OBS_BOUND, 2.0)
    obs_space = spaces.Box(-bound, bound, (n,), np.float64)
    act_space = venv.action_space
    continuous = isinstance(act_space, spaces.Box)

    class LearnerVecEnv(VecEnvWrapper):
        def __init__(self):
            super().__init__(venv, observation_space=obs_space, action_space=act_space)
            self.io = io
            self.shaping = float(shaping)
            self._raw = None
            self._v0 = np.ones(venv.num_envs)
            self._v = np.ones(venv.num_envs)

        def _speeds(self):
            x = core.batch.X
            return np.hypot(x[:, S.S_U], x[:, S.S_V])

        def reset(self):
            self._raw = venv.reset()
            self._v0 = np.maximum(self._speeds(), 0.1)
            self._v = self._v0.copy()
            self._vhat = io.observer_init(self._raw)
            return io.observe(self._raw, self._vhat)

        def step_async(self, actions):
            if continuous:
                actions = io.act(actions, self._raw)
            venv.step_async(actions)  # valve mode: the discrete actions pass through

        def step_wait(self):
            obs, rew, dones, infos = venv.step_wait()
            v_now = self._speeds()
            v_end = v_now.copy()
            for i in np.nonzero(dones)[0]:
                info = infos[i]
                if info.get("numerical_failure", False):
                    v_end[i] = self._v0[i]  # no shaping credit for a failure
                elif info.get("TimeLimit.truncated", False):
                    v_end[i] = info["terminal_observation"][ob.O_VEST] / ob.S_SPEED
                else:
                    v_end[i] = 0.0
                term = info["terminal_observation"]
                vh = io.observer_step(self._vhat[i : i + 1], term)
                info["terminal_observation"] = io.observe(term, vh)
            shaped = rew + self.shaping * (self._v**2 - v_end**2) / self._v0**2
            if slip_tracking > 0:
                x = core.batch.X
                err = np.abs(x[:, S.O_KAPPA : S.O_KAPPA + 4] - core._kappa_peak)
                pen = np.minimum(err / slip_scale, 4.0).mean(axis=1)
                pen[(v_now < 3.0) | dones] = 0.0
                shaped = shaped - slip_tracking * core.control_period * pen
            self._v = v_now
            if dones.any():
                self._v0[dones] = np.maximum(v_now[dones], 0.1)
            self._raw = obs
            self._vhat = io.observer_step(self._vhat, obs)
            if dones.any():
                self._vhat[dones] = io.observer_init(obs[dones])
            return io.observe(obs, self._vhat), shaped.astype(np.float32), dones, infos

    return LearnerVecEnv()


# ---- teacher-student pre-training ----------------------------------------------------------


def teacher_actions(core, io: PolicyIO, obs_raw):
    """The ideal-slip oracle's command for every row, in the student's action space.

    Uses :class:`agents.baselines.IdealSlipPolicy`'s law on the true slip (privileged), then
    inverts :meth:`PolicyIO.act` so that the student's action reproduces the command.
    """
    import numpy as np

    from abs_gym.envs import observation as ob
    from abs_gym.physics import state as S
    from agents.baselines import IdealSlipPolicy

    law = IdealSlipPolicy()
    x = core.batch.X
    kappa = x[:, S.O_KAPPA : S.O_KAPPA + 4]
    speed = np.hypot(x[:, S.S_U], x[:, S.S_V])
    cmd = law.command(kappa, core._kappa_peak, speed[:, None])
    ch = core.channels
    if ch == 3:
        cmd = np.concatenate([cmd[:, :2], np.minimum(cmd[:, 2:3], cmd[:, 3:4])], axis=1)
    if io.action == "rate":
        return np.clip((cmd - io.rate_offset) / io.rate_gain, -1.0, 1.0)
    o = np.asarray(obs_raw, dtype=np.float64)
    p = o[:, ob.O_P : ob.O_P + ch] / ob.S_P
    if ch == 3:
        p = p.copy()
        p[:, 2] = np.minimum(o[:, ob.O_P + 2], o[:, ob.O_P + 3]) / ob.S_P
    target = np.maximum(p + cmd * P_BAND, 1.0)
    # a full apply/release command: any target beyond the band does; aim just past it
    target = np.where(cmd >= 1.0, p + 1.5 * P_BAND, target)
    target = np.where(cmd <= -1.0, np.maximum(p - 1.5 * P_BAND, 1.0), target)
    a = np.log(target / io.p_mid) / np.log(P_REF / io.p_mid)
    return np.clip(a, -1.0, 1.0)


def pretrain_dagger(model, venv, pc: PretrainConfig, log: Callable[[str], None] = print) -> int:
    """Fit the policy to the teacher (see :class:`PretrainConfig`); returns env steps used."""
    import numpy as np
    import torch as th

    core = _base_core(venv)
    learner = venv
    while not hasattr(learner, "io"):
        learner = learner.venv
    io = learner.io
    policy = model.policy
    rng = np.random.default_rng(int(model.seed or 0) + 12345)
    opt = th.optim.Adam(policy.parameters(), lr=pc.learning_rate)
    obs_buf, lab_buf = [], []
    obs = venv.reset()
    used = 0
    for k in range(pc.iterations):
        beta = pc.beta**k
        for _ in range(pc.steps):
            raw = learner._raw
            label = teacher_actions(core, io, raw)
            obs_buf.append(venv.get_original_obs().copy())
            lab_buf.append(label.astype(np.float32))
            if beta >= 1.0:
                act = label
            else:
                with th.no_grad():
                    student, _ = model.predict(obs, deterministic=True)
                use_teacher = rng.random(core.n) < beta
                act = np.where(use_teacher[:, None], label, student)
            obs, _, _, _ = venv.step(act.astype(np.float32))
            used += core.n
        X = np.concatenate(obs_buf)
        Y = th.as_tensor(np.concatenate(lab_buf))
        Xn = th.as_tensor(venv.normalize_obs(X), dtype=th.float32)
        policy.set_training_mode(True)
        n = Xn.shape[0]
        loss = th.zeros(())
        for _ in range(pc.epochs):
            perm = th.randperm(n)
            for s in range(0, n, pc.batch_size):
                idx = perm[s : s + pc.batch_size]
                pred = policy._predict(Xn[idx], deterministic=True)
                loss = th.mean((pred - Y[idx]) ** 2)
                opt.zero_grad()
                loss.backward()
                opt.step()
        policy.set_training_mode(False)
        log(
            f"pretrain round {k + 1}/{pc.iterations}: beta {beta:.2f}, {n} samples, mse {float(loss.detach()):.4f}"
        )
    if hasattr(policy, "log_std"):
        with th.no_grad():
            policy.log_std.fill_(pc.log_std)
    model._last_obs = None  # let learn() reset the env
    return used


# ---- environments ---------------------------------------------------------------------------


def make_train_env(
    cfg: TrainConfig, run_dir: Path | None = None, vecnormalize_path: Path | None = None
):
    """The SB3 VecEnv (batched numba env, no subprocesses) wrapped in VecNormalize."""
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from abs_gym.envs.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env(cfg.n_envs, seed=cfg.seed, **cfg.env_kwargs())
    venv = VecMonitor(venv)  # episode statistics of the env's own reward
    lc = cfg.learner
    venv = make_learner_vec_env(
        venv, cfg.io, lc.reward_shaping, slip_tracking=lc.slip_tracking, slip_scale=lc.slip_scale
    )
    if vecnormalize_path is not None:
        venv = VecNormalize.load(str(vecnormalize_path), venv)
        venv.training = True
    elif cfg.normalize_obs or cfg.normalize_reward:
        gamma = float(cfg.hyperparams.get("gamma", 0.99))
        venv = VecNormalize(
            venv, norm_obs=cfg.normalize_obs, norm_reward=cfg.normalize_reward, gamma=gamma
        )
    return venv


# ---- callbacks ------------------------------------------------------------------------------


def _callbacks(cfg: TrainConfig, run_dir: Path):
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback

    from agents.evaluate import SB3Policy, benchmark_suite, evaluate_policy, summarise

    ckpt = CheckpointCallback(
        save_freq=max(1, cfg.checkpoint_freq // cfg.n_envs),
        save_path=str(run_dir / "checkpoints"),
        name_prefix="model",
        save_vecnormalize=True,
    )

    class BoschEvalCallback(BaseCallback):
        """Every ``eval.freq`` steps: the learned policy (deterministic) and the Bosch baseline
        on the same fixed seeds; logs ``eval/distance_vs_bosch`` (sum of braking distances,
        learned / Bosch), ``eval/abs_efficiency``, ``eval/max_lateral_deviation_m``; saves
        ``best/`` when the distance ratio improves (the best value survives ``--resume``)."""

        def __init__(self):
            super().__init__()
            self.best_file = run_dir / "best" / "eval.json"
            self.best = float("inf")
            if self.best_file.exists():
                self.best = float(json.loads(self.best_file.read_text())["distance_vs_bosch"])
            self.suite = benchmark_suite(
                episodes=cfg.eval.episodes,
                surfaces=cfg.eval.surfaces,
                manoeuvres=cfg.eval.manoeuvres,
                seed=cfg.eval.seed,
            )
            self.bosch = None
            self.next_eval = cfg.eval.freq
            self.history: list[dict] = []

        def _on_training_start(self) -> None:
            f = cfg.eval.freq
            self.next_eval = (self.num_timesteps // f + 1) * f
            if self.num_timesteps == 0 and not self.best_file.exists():
                self._evaluate()  # the starting point (e.g. the pre-trained student) competes

        def _on_step(self) -> bool:
            if self.num_timesteps < self.next_eval:
                return True
            self.next_eval += cfg.eval.freq
            self._evaluate()
            return True

        def _evaluate(self) -> None:
            ekw = cfg.eval.env_kwargs()
            if self.bosch is None:
                self.bosch = summarise(
                    evaluate_policy("bosch", self.suite, env_kwargs={"action_mode": "valve", **ekw})
                )
            pol = SB3Policy(self.model, self.model.get_env(), io=cfg.io)
            rows = summarise(evaluate_policy(pol, self.suite, env_kwargs=ekw))
            ratio = sum(r["braking_distance_m"] for r in rows) / sum(
                r["braking_distance_m"] for r in self.bosch
            )
            eff = sum(r["abs_efficiency"] for r in rows) / len(rows)
            lat = max(r["max_lateral_deviation_m"] for r in rows)
            self.logger.record("eval/distance_vs_bosch", ratio)
            self.logger.record("eval/abs_efficiency", eff)
            self.logger.record("eval/max_lateral_deviation_m", lat)
            entry = {
                "num_timesteps": int(self.num_timesteps),
                "distance_vs_bosch": ratio,
                "abs_efficiency": eff,
            }
            self.history.append(entry)
            with open(run_dir / "eval_history.jsonl", "a") as f:
                f.write(json.dumps(entry) + "\n")
            if ratio < self.best:
                self.best = ratio
                save_model(self.model, run_dir / "best")
                self.best_file.write_text(json.dumps(entry))

    return [ckpt, BoschEvalCallback()]


def save_model(model, folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    model.save(str(folder / "model.zip"))
    venv = model.get_vec_normalize_env()
    if venv is not None:
        venv.save(str(folder / "vecnormalize.pkl"))
    (folder / "state.json").write_text(json.dumps({"num_timesteps": int(model.num_timesteps)}))
    io = _find_io(venv if venv is not None else model.get_env())
    if io is not None:
        (folder / "policy_io.json").write_text(json.dumps(io.to_dict()))


def _find_io(venv) -> PolicyIO | None:
    v = venv
    while v is not None:
        if hasattr(v, "io"):
            return v.io
        v = getattr(v, "venv", None)
    return None


def load_policy_io(path: Path) -> PolicyIO:
    """The :class:`PolicyIO` saved beside a model (identity for a model without one)."""
    path = Path(path)
    if not path.exists():
        return PolicyIO(slip_features=False, action="rate")
    data = json.loads(path.read_text())
    return from_mapping(PolicyIO, data, where=str(path))


def _find_vecnormalize(ckpt: Path) -> Path | None:
    """The VecNormalize file saved beside an SB3 checkpoint or in a model folder."""
    if ckpt.is_dir():
        p = ckpt / "vecnormalize.pkl"
        return p if p.exists() else None
    name = ckpt.name
    if name.startswith("model_") and name.endswith("_steps.zip"):
        p = ckpt.with_name("model_vecnormalize_" + name[len("model_") :].replace(".zip", ".pkl"))
        if p.exists():
            return p
    p = ckpt.with_name("vecnormalize.pkl")
    return p if p.exists() else None


def run_folder_of(checkpoint: Path) -> Path:
    """The run folder of a checkpoint (``<run>/checkpoints/model_N_steps.zip``, an
    ``<run>/checkpoints/interrupted_N_steps/`` folder, or ``<run>/final`` etc.)."""
    p = Path(checkpoint)
    folder = p if p.is_dir() else p.parent
    if folder.name == "checkpoints":
        return folder.parent
    if folder.parent.name == "checkpoints":
        return folder.parent.parent
    return folder.parent


def train(
    cfg: TrainConfig,
    run_dir: Path,
    *,
    resume: Path | None = None,
    device: str = "cpu",
    progress_bar: bool = True,
    evaluate_at_end: bool = True,
    final_episodes: int = 1,
    torch_threads: int | None = 1,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Train (or resume) and evaluate; returns a summary dict (wall time, paths, scores).

    ``resume``: a checkpoint (``checkpoints/model_<N>_steps.zip`` with its
    ``model_vecnormalize_<N>_steps.pkl``, or a folder with ``model.zip`` + ``vecnormalize.pkl``)
    of the same run: the model (weights, optimizer state, timestep counter) and the
    normalisation statistics are restored, and training continues up to ``total_timesteps``,
    logging into the same TensorBoard run. Ctrl-C (KeyboardInterrupt) saves
    ``checkpoints/interrupted_<N>_steps/`` and returns (``summary["interrupted"]``).
    """
    if torch_threads:
        import torch

        torch.set_num_threads(int(torch_threads))
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    cls = algo_class(cfg.algo)
    t0 = time.perf_counter()
    pre_steps = 0
    if resume is not None:
        resume = Path(resume)
        model_file = resume / "model.zip" if resume.is_dir() else resume
        if not model_file.exists():
            raise ConfigError(f"--resume: no checkpoint at {resume}")
        vn = _find_vecnormalize(resume)
        if vn is None and (cfg.normalize_obs or cfg.normalize_reward):
            raise ConfigError(f"--resume: no VecNormalize statistics beside {model_file}")
        venv = make_train_env(cfg, run_dir, vecnormalize_path=vn)
        model = cls.load(str(model_file), env=venv, device=device)
        model.tensorboard_log = str(run_dir / "tb")
        done = int(model.num_timesteps)
        log(f"resuming from {model_file} at {done} steps")
    else:
        (run_dir / "config.yaml").write_text(yaml.safe_dump(cfg.to_dict(), sort_keys=False))
        venv = make_train_env(cfg, run_dir)
        hp = build_hyperparams(cfg.algo, cfg.hyperparams)
        policy = hp.pop("policy")
        noise_std = hp.pop("noise_std", None)
        if noise_std is not None:
            import numpy as np
            from stable_baselines3.common.noise import NormalActionNoise

            n = venv.action_space.shape[0]
            hp["action_noise"] = NormalActionNoise(np.zeros(n), float(noise_std) * np.ones(n))
        model = cls(
            policy, venv, seed=cfg.seed, device=device, tensorboard_log=str(run_dir / "tb"), **hp
        )
        done = 0
        save_model(model, run_dir / "initial")
        if cfg.pretrain.method == "oracle" and cfg.env.action_mode not in (
            "continuous",
            "pressure_rate",
        ):
            raise ConfigError(
                "--pretrain oracle: the DAgger teacher needs env.action_mode 'pressure_rate' "
                "(configs/train/dagger.yaml)"
            )
        if cfg.pretrain.method == "oracle" and cfg.pretrain.steps > 0:
            tp = time.perf_counter()
            pre_steps = pretrain_dagger(model, venv, cfg.pretrain, log=log)
            log(f"pretraining: {pre_steps} env steps in {time.perf_counter() - tp:.1f} s")
            save_model(model, run_dir / "pretrained")
    io = cfg.io
    (run_dir / "checkpoints").mkdir(exist_ok=True)
    (run_dir / "checkpoints" / "policy_io.json").write_text(json.dumps(io.to_dict()))
    remaining = int(cfg.total_timesteps) - done
    interrupted = False
    t_learn = time.perf_counter()
    if remaining > 0:
        try:
            model.learn(
                total_timesteps=remaining,
                callback=_callbacks(cfg, run_dir),
                reset_num_timesteps=resume is None,
                progress_bar=progress_bar,
                tb_log_name=cfg.algo.upper(),
            )
        except KeyboardInterrupt:
            interrupted = True
            folder = run_dir / "checkpoints" / f"interrupted_{model.num_timesteps}_steps"
            save_model(model, folder)
            log(f"interrupted: checkpoint saved to {folder} (resume with --resume {folder})")
    t_learn = time.perf_counter() - t_learn
    if not interrupted:
        save_model(model, run_dir / "final")
    summary: dict[str, Any] = {
        "algo": cfg.algo,
        "num_timesteps": int(model.num_timesteps),
        "pretrain_env_steps": int(pre_steps),
        "learn_wall_time_s": t_learn,
        "run_dir": str(run_dir),
        "interrupted": interrupted,
    }
    if evaluate_at_end and not interrupted:
        from agents.evaluate import SB3Policy, benchmark_suite, evaluate_policy, write_scores

        suite = benchmark_suite(episodes=final_episodes, manoeuvres=("straight", "turn"))
        rows = []
        if (run_dir / "best" / "model.zip").exists():
            from agents.evaluate import load_sb3_policy

            learned = load_sb3_policy(run_dir / "best", name="learned")
            summary["evaluated_model"] = str(run_dir / "best")
        else:
            learned = SB3Policy(model, model.get_env(), name="learned", io=io)
            summary["evaluated_model"] = str(run_dir / "final")
        rows += evaluate_policy(learned, suite)
        rows += evaluate_policy("bosch", suite, env_kwargs={"action_mode": "valve"})
        rows += evaluate_policy("ideal_slip", suite, env_kwargs={"action_mode": "continuous"})
        write_scores(rows, run_dir / "scores")
        log((run_dir / "scores.md").read_text())
        summary["scores"] = str(run_dir / "scores.md")
    summary["wall_time_s"] = time.perf_counter() - t0
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    venv.close()
    return summary
