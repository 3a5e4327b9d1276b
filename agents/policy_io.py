"""What sits between the env and the network: observation features and action mapping.

:class:`PolicyIO` is saved beside every trained model (``policy_io.json``) and applied in
training (:mod:`agents.learner_env`) and in evaluation (:mod:`agents.sb3_policy`) alike.
"""

from __future__ import annotations

import dataclasses
import functools
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from abs_gym.envs import observation as ob
from abs_gym.errors import ConfigError
from abs_gym.params.abs import default_bosch_abs
from abs_gym.params.loading import from_mapping, unknown_key_message

P_REF = 160.0e5  # [Pa] pressure of action +1 in the "pressure" action parameterisation
P_BAND = 4.0e5  # [Pa] pressure error of a full-rate command (about two control periods)
K_OBS = 20.0  # [1/s] pull of the speed observer towards the fastest wheel
ACTION_PARAMS = ("rate", "pressure")


@functools.lru_cache(maxsize=1)
def default_r_nominal() -> float:
    """[m] the rolling radius the default ECU uses (``configs/abs/bosch.yaml`` r_nominal)."""
    return float(default_bosch_abs().r_nominal)


@dataclasses.dataclass(frozen=True)
class PolicyIO:
    """What sits between the env and the network, in training and in evaluation alike.

    * ``slip_features``: append the ECU's slip estimate per wheel,
      ``omega_i r_nominal / v_est - 1`` (wheel speeds and the reference-speed estimate are in
      the observation; nothing privileged), which the network would otherwise have to learn as
      a ratio of two inputs.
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
      ``v_hat += dt_c (a_x + K_OBS max(0, r_nominal max_i omega_i - v_hat))`` (initialised
      with the fastest wheel at brake application). The env's estimate (fastest wheel, falling
      at most 1.2 g) cannot see the common slip of four braked wheels on wet and snow, so a
      student cannot tell "all wheels at the peak slip" from "all wheels barely braked"; the
      accelerometer can. Accelerometer + wheel speeds are what an ESC unit has.
    * ``r_nominal``: the rolling radius [m] the features turn wheel speeds into peripheral
      speeds with; default the ECU's (:func:`default_r_nominal`).
    * ``semantics``: what the action and observation of the env it was trained in meant
      (:meth:`abs_gym.envs.core.BrakingCore.action_semantics`: action mode, channels, control
      and decision period, the mode's inner-loop settings, the observation layout); recorded by
      the training env (:class:`agents.learner_env.LearnerVecEnv`) and checked whenever the
      policy acts in an env (:class:`agents.sb3_policy.SB3Policy`). Empty: saved before the
      record existed.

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
    r_nominal: float = dataclasses.field(default_factory=default_r_nominal)  # [m]
    semantics: Mapping = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        if not 0 < self.p_mid < P_REF:
            raise ConfigError(f"learner.p_mid must be in (0, {P_REF}) Pa, got {self.p_mid!r}")
        if self.action not in ACTION_PARAMS:
            raise ConfigError(unknown_key_message(self.action, ACTION_PARAMS, "learner.action"))
        if not self.rate_gain > 0:
            raise ConfigError(f"learner.rate_gain must be positive, got {self.rate_gain!r}")
        if not abs(self.rate_offset) < 1:
            raise ConfigError(f"learner.rate_offset must be in (-1, 1), got {self.rate_offset!r}")
        if not 0.15 <= self.r_nominal <= 0.6:
            raise ConfigError(f"r_nominal must be in [0.15, 0.6] m, got {self.r_nominal!r}")

    def n_obs(self, n_env_obs: int) -> int:
        return n_env_obs + (4 if self.slip_features else 0) + (1 if self.speed_observer else 0)

    def _wmax(self, o2: np.ndarray) -> np.ndarray:
        return (o2[:, ob.O_OMEGA : ob.O_OMEGA + 4] / ob.S_OMEGA).max(axis=1) * self.r_nominal

    def observer_init(self, obs):
        """Observer speed(s) at brake application (the fastest wheel)."""
        o = np.asarray(obs, dtype=np.float64)
        return self._wmax(o[None] if o.ndim == 1 else o)

    def observer_step(self, v_hat, obs):
        """Advance the observer speed(s) by one control period with the new observation(s)."""
        o = np.asarray(obs, dtype=np.float64)
        o2 = o[None] if o.ndim == 1 else o
        ax = o2[:, ob.O_AX] / ob.S_ACC
        wmax = self._wmax(o2)
        v = v_hat + self.dt * (ax + K_OBS * np.maximum(0.0, wmax - v_hat))
        return np.maximum(v, 0.0)

    def observe(self, obs, v_hat=None):
        """Network input(s) from the env observation(s) (and the observer speed(s))."""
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
            slip = omega * self.r_nominal / np.maximum(v, 1.0)[:, None] - 1.0
            parts.append(np.clip(slip, -2.0, 2.0))
        if self.speed_observer:
            parts.append((v * ob.S_SPEED)[:, None])
        out = np.concatenate(parts, axis=1)
        return out[0] if one else out

    def act(self, action, obs):
        """Network output(s) -> the env's action, from the raw env observation(s)."""
        a = np.asarray(action, dtype=np.float64)
        if self.action == "rate":
            return np.clip(self.rate_gain * a + self.rate_offset, -1.0, 1.0).astype(np.float32)
        one = a.ndim == 1
        a2 = a[None] if one else a
        p = channel_pressures(obs, a2.shape[1])
        # log-spaced target: a = -1 .. 0 .. 1 -> p_mid^2/P_REF .. p_mid .. P_REF
        target = self.p_mid * (P_REF / self.p_mid) ** np.clip(a2, -1.0, 1.0)
        cmd = np.clip((target - p) / P_BAND, -1.0, 1.0).astype(np.float32)
        return cmd[0] if one else cmd

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["env"] = dict(self.env)
        d["semantics"] = dict(self.semantics)
        return d


def channel_pressures(obs, channels: int) -> np.ndarray:
    """Measured caliper pressure [Pa] per brake channel, rows of ``obs`` (2-D result); with 3
    channels the rear select-low channel reads the lower rear pressure."""
    o = np.asarray(obs, dtype=np.float64)
    o2 = o[None] if o.ndim == 1 else o
    p = o2[:, ob.O_P : ob.O_P + channels] / ob.S_P
    if channels == 3:
        p = p.copy()
        p[:, 2] = np.minimum(o2[:, ob.O_P + 2], o2[:, ob.O_P + 3]) / ob.S_P
    return p


def load_policy_io(path: str | Path) -> PolicyIO:
    """The :class:`PolicyIO` saved beside a model (identity for a model without one)."""
    path = Path(path)
    if not path.exists():
        return PolicyIO(slip_features=False, action="rate")
    data = json.loads(path.read_text())
    return from_mapping(PolicyIO, data, where=str(path))


def find_policy_io(venv) -> PolicyIO | None:
    """The :class:`PolicyIO` of the first wrapper in a VecEnv chain that has one."""
    v = venv
    while v is not None:
        if hasattr(v, "io"):
            return v.io
        v = getattr(v, "venv", None)
    return None
