"""A trained SB3 model as a policy of the single env: :class:`SB3Policy`, :func:`load_sb3_policy`.

stable_baselines3 (and with it torch) is imported inside the functions: evaluating the
built-in policies (``bosch``, ``no_abs``, ``ideal_slip``) does not need it.
"""

from __future__ import annotations

import pickle
from pathlib import Path

from gymnasium import spaces

from abs_gym.errors import ConfigError
from agents.policy_io import PolicyIO, load_policy_io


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

    def reset(self, env=None) -> None:
        self._vhat = None  # the PolicyIO speed observer (if any) starts with each episode
        self._lstm = None
        self._start = True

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
            import numpy as np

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
