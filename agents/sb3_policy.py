"""A trained SB3 model as a policy of the single env: :class:`SB3Policy`, :func:`load_sb3_policy`.

stable_baselines3 (and with it torch) is imported inside the functions: evaluating the
built-in policies (``bosch``, ``no_abs``, ``ideal_slip``) does not need it.

A policy knows its env: the :class:`PolicyIO` saved with it records what the
action and the observation of its training env meant (``semantics``,
:meth:`abs_gym.envs.core.BrakingCore.action_semantics`). :meth:`SB3Policy.reset` with an env
whose semantics differ raises a :class:`ConfigError` naming every difference;
:meth:`SB3Policy.make_env` builds the env it was trained for (plus overrides of the episode
options). A policy saved before the record existed: its semantics are derived from its saved
env kwargs, with a warning.
"""

from __future__ import annotations

import dataclasses
import pickle
import warnings
from pathlib import Path

import numpy as np
from gymnasium import spaces

from abs_gym.errors import ConfigError
from agents.policy_io import PolicyIO, load_policy_io


def env_semantics(env_kwargs: dict) -> dict:
    """The action semantics of the env built from ``env_kwargs`` (on the plant id's defaults,
    as :func:`agents.evaluate.make_eval_env` builds it)."""
    from abs_gym.envs.core import BrakingCore

    kw = {k: v for k, v in env_kwargs.items() if k not in ("parallel",)}
    return BrakingCore(1, **kw).action_semantics()


def _env_of(env):
    """The env's object with ``action_semantics`` (through wrappers), or None."""
    u = getattr(env, "unwrapped", env)
    return u if hasattr(u, "action_semantics") else None


class SB3Policy:
    """Adapter: an SB3 model (+ VecNormalize statistics) acting in a single env."""

    def __init__(self, model, vec_normalize=None, name: str = "learned", io=None):
        from stable_baselines3.common.vec_env import VecNormalize

        self.model = model
        self.name = name
        # identity I/O for models trained on the bare env
        self.io = io if io is not None else PolicyIO(slip_features=False, action="rate")
        self.action_mode = "continuous" if isinstance(model.action_space, spaces.Box) else "valve"
        #: env kwargs the policy was trained with (action mode, decision period, ...)
        self.env_kwargs = dict(self.io.env) or {"action_mode": self.action_mode}
        #: what its action and observation meant in training (``PolicyIO.semantics``; derived
        #: from its env kwargs for a policy saved before the record, None for a bare model)
        self.semantics = dict(self.io.semantics) or None
        if self.semantics is None and self.io.env:
            warnings.warn(
                f"policy {name!r} has no record of its action semantics (policy_io.json "
                "'semantics': saved before the record existed); derived from its env kwargs "
                f"{dict(self.io.env)} on the current env defaults",
                stacklevel=2,
            )
            self.semantics = env_semantics(self.env_kwargs)
        elif self.semantics is None:
            warnings.warn(
                f"policy {name!r} records neither its env kwargs nor its action semantics: it is "
                "run in any env with a matching action space, unchecked",
                stacklevel=2,
            )
        self._box = isinstance(model.action_space, spaces.Box)
        #: a recurrent model (sb3-contrib RecurrentPPO): its LSTM state, carried over the
        #: episode and cleared at each reset
        self.recurrent = type(model).__name__ == "RecurrentPPO"
        self._lstm = None
        self._start = True
        self.vecnorm = None
        self._vhat = None
        if vec_normalize is not None:
            v = vec_normalize
            while v is not None and not isinstance(v, VecNormalize):
                v = getattr(v, "venv", None)
            self.vecnorm = v

    def check_env(self, env) -> None:
        """ConfigError naming every difference between the env's action semantics and the
        ones this policy was trained with (nothing to check: no record, or an env without
        ``action_semantics``)."""
        u = _env_of(env)
        if self.semantics is None or u is None:
            return
        diff = _differences(self.semantics, u.action_semantics(), self.io, self.vecnorm)
        if diff:
            raise ConfigError(
                f"policy {self.name!r} was trained in an env whose action / observation meant "
                f"something else: {'; '.join(diff)}. Build its env with policy.make_env(...) "
                f"or pass its env kwargs {self.env_kwargs}"
            )

    def make_env(self, env_id: str | None = None, **overrides):
        """The single env this policy was trained for: ``env_id`` (default the plant id,
        ``abs_gym.envs.PLANT_ID``, as the benchmark builds it) with the policy's env kwargs and
        ``overrides`` (tyre model, surface, speed, tyre, sensor, ...). An override that changes
        what the action or the observation means raises ConfigError naming it."""
        import gymnasium as gym

        from abs_gym.envs import PLANT_ID

        kw = {**self.env_kwargs, **overrides}
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*out of date.*")
            env = gym.make(env_id or PLANT_ID, **kw)
        self.check_env(env)
        return env

    def reset(self, env=None) -> None:
        self._vhat = None  # the PolicyIO speed observer (if any) starts with each episode
        self._lstm = None
        self._start = True
        if env is not None:
            u = _env_of(env)
            if u is not None and u is not getattr(self, "_checked", None):
                self.check_env(env)
                self._checked = u  # checked once per env object
            core = getattr(u, "core", None)
            if core is not None and (self.io.slip_features or self.io.speed_observer):
                # the features are the ECU's: its rolling radius for the env's tyre, this episode
                r = float(core.rolling_radius[0])
                if r != self.io.r_nominal:
                    self.io = dataclasses.replace(self.io, r_nominal=r)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        vhat = None
        if self.io.speed_observer:
            if self._vhat is None:
                self._vhat = self.io.observer_init(obs)
            else:
                self._vhat = self.io.observer_step(self._vhat, obs)
            vhat = self._vhat
        o = self.io.observe(obs, vhat)
        if self.vecnorm is not None and self.vecnorm.norm_obs:
            o = self.vecnorm.normalize_obs(o)
        if self.recurrent:
            action, self._lstm = self.model.predict(
                o,
                state=self._lstm,
                episode_start=np.array([self._start]),
                deterministic=deterministic,
            )
            self._start = False
        else:
            action, _ = self.model.predict(o, deterministic=deterministic)
        if self._box:
            action = self.io.act(action, obs)
        return action, state


def _differences(recorded: dict, actual: dict, io: PolicyIO, vecnorm) -> list[str]:
    from abs_gym.envs.core import semantics_differences

    out = semantics_differences(recorded, actual)
    if vecnorm is not None and getattr(vecnorm, "obs_rms", None) is not None:
        n_in = io.n_obs(int(actual.get("observation_size", 0)))
        shape = getattr(vecnorm.obs_rms, "mean", None)
        if shape is not None and n_in != shape.shape[0]:
            out.append(
                f"normalisation: its VecNormalize statistics are for {shape.shape[0]} inputs, "
                f"this env gives {n_in}"
            )
    return out


def _is_recurrent(model_file: Path) -> bool:
    """Whether the SB3 zip holds sb3-contrib's recurrent policy (its saved policy class)."""
    import zipfile

    try:
        with zipfile.ZipFile(model_file) as z:
            data = z.read("data").decode("utf-8", "replace")
    except (OSError, KeyError, zipfile.BadZipFile):
        return False  # the loaders below report what is wrong with the file
    return "RecurrentActorCriticPolicy" in data


def load_model(model_file: Path):
    """An SB3 model zip as PPO, SAC, TD3 or (with sb3-contrib) RecurrentPPO, whichever loads,
    on the CPU."""
    from stable_baselines3 import PPO, SAC, TD3

    classes = [PPO, SAC, TD3]
    if _is_recurrent(model_file):
        try:
            from sb3_contrib import RecurrentPPO
        except ImportError as exc:
            raise ConfigError(
                f'{model_file} is a RecurrentPPO model: pip install -e ".[contrib]"'
            ) from exc
        classes = [RecurrentPPO]
    errors = []
    for cls in classes:
        try:
            return cls.load(str(model_file), device="cpu")
        except Exception as exc:  # noqa: BLE001 - try the next algorithm
            errors.append(f"{cls.__name__}: {exc}")
    raise ConfigError(f"cannot load {model_file} as an SB3 model: {'; '.join(errors)}")


def load_vecnormalize(path: Path):
    """VecNormalize statistics for evaluation (frozen, no reward scaling), or None if ``path``
    does not exist; unpickled without a VecEnv (the benchmark steps one env per policy)."""
    if not Path(path).exists():
        return None
    with open(path, "rb") as f:
        vecnorm = pickle.load(f)
    vecnorm.training = False
    vecnorm.norm_reward = False
    return vecnorm


def load_sb3_policy(path: str | Path, name: str | None = None) -> SB3Policy:
    """Load an SB3 model zip (or folder with model.zip) and its VecNormalize statistics."""
    path = Path(path)
    model_file = path / "model.zip" if path.is_dir() else path
    if not model_file.exists():
        raise ConfigError(f"no SB3 model at {path} (expected a .zip or a folder with model.zip)")
    model = load_model(model_file)
    vecnorm = load_vecnormalize(model_file.with_name("vecnormalize.pkl"))
    io = load_policy_io(model_file.with_name("policy_io.json"))
    return SB3Policy(model, vecnorm, name=name or model_file.parent.name, io=io)
