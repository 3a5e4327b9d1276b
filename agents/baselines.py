"""Baseline brake-control policies acting through the abs_gym env's action space.

All follow the SB3 calling convention: ``reset(env=None)`` at the start of an episode, then
``action, state = predict(obs)`` once per env step.

* :class:`BoschAbsPolicy`: the paper's 8-phase ABS (section 3) from the env's observation only:
  it decodes the measured wheel speeds and the master-cylinder pressure (the observation uses
  power-of-two scales, so the decoding is exact) and runs the same numba kernel as the
  simulator's closed loop (:class:`abs_gym.sim.controllers.BoschAbs`). With the env's control
  period equal to the ECU period (the env's default) it reproduces ``abs_gym.simulate(...,
  controller="bosch")`` for the same episode.
* :class:`NoAbsPolicy`: full apply on every channel (the pressure follows the master cylinder;
  wheels lock).
* :class:`IdealSlipPolicy`: privileged oracle that holds each wheel at the slip of its peak
  friction (read from the env's truth, not from the observation): the practical upper
  reference of what modulation can achieve.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from gymnasium import spaces

from abs_gym.envs.observation import decode_observation
from abs_gym.sim.controllers import BoschAbs


def _to_action(cmd: np.ndarray, action_space) -> np.ndarray:
    """Valve commands -1/0/+1 per wheel -> the env's action (valve or continuous, 4 or 3 ch)."""
    if isinstance(action_space, spaces.MultiDiscrete):
        a = (cmd + 1.0).astype(np.int64)
        return a[: len(action_space.nvec)]
    n = action_space.shape[0]
    return cmd[:n].astype(action_space.dtype)


class _Policy:
    name = "policy"
    action_mode = "valve"

    def __init__(self):
        self._space = None

    def reset(self, env=None) -> None:
        if env is not None:
            self._space = env.action_space

    def _space_or_default(self):
        if self._space is None:
            self._space = spaces.MultiDiscrete([3, 3, 3, 3])
        return self._space


class BoschAbsPolicy(_Policy):
    """The Bosch-style ABS baseline (see module docstring).

    Without ``abs_controller`` it is the env's own ECU: at ``reset(env)`` it takes the env
    ECU's rolling radius (calibrated for the env's tyre, ``BrakingCore.r_nominal``) and, with
    ``radius_adaptation``, the episode's wheel-speed correction (``wheel_speed_scale``), exactly
    as the residual mode's Bosch ABS does. A given ``abs_controller`` is used as it is.
    """

    name = "bosch"
    action_mode = "valve"

    def __init__(self, abs_controller: BoschAbs | None = None):
        super().__init__()
        self._own = abs_controller is not None
        self.abs = abs_controller or BoschAbs()
        self._scale = 1.0

    def _calibrate(self, core) -> None:
        """Take the env ECU's rolling radius and the episode's wheel-speed correction."""
        r = float(core.r_nominal)
        if self.abs.params.r_nominal != r:
            self.abs = BoschAbs(dataclasses.replace(self.abs.params, r_nominal=r))
        self._scale = float(core.wheel_speed_scale[0])

    def reset(self, env=None) -> None:
        super().reset(env)
        core = getattr(getattr(env, "unwrapped", None), "core", None)
        if core is not None and not self._own:
            self._calibrate(core)
        self.abs.reset()
        if env is not None:
            period = float(getattr(env.unwrapped, "decision_period", env.unwrapped.control_period))
            if abs(period - self.abs.period) > 1e-12:
                raise ValueError(
                    f"BoschAbsPolicy needs the env's control period ({period} s) to equal the "
                    f"ECU period ({self.abs.period} s)"
                )

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        sig = decode_observation(np.asarray(obs, dtype=np.float64))
        omega = sig["wheel_omega"]
        if self._scale != 1.0:
            omega = omega * self._scale
        cmd = self.abs.step(omega, sig["p_master"])
        return _to_action(cmd, self._space_or_default()), state


class NoAbsPolicy(_Policy):
    """Full apply on every channel: no ABS, the wheels lock."""

    name = "no_abs"
    action_mode = "valve"

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return _to_action(np.ones(4), self._space_or_default()), state


class IdealSlipPolicy(_Policy):
    """Privileged oracle holding each wheel at its peak-friction slip.

    Continuous mode: ``cmd_i = clip(gain * (kappa_i - target * kappa_peak_i), -1, 1)`` on the
    true longitudinal slip (negative when braking), with ``kappa_peak`` the slip of the
    steady-state Magic Formula's peak braking force at the wheel's load at brake application on
    the episode's surface (from the env's truth). In valve mode the same law is quantised to
    release / hold / apply.

    ``gain = 10``, ``target = 0.75``: tuned on the straight stop at 70 km/h (contact mass, dry
    and snow; grid gain 2-80 x target 0.3-1.15, ``docs/results.md``). Aiming at the steady-state
    peak itself (target 1, gain 40: 26.3 m dry, 89.6 m snow) is worse than aiming below it
    (25.0 m, 78.2 m): the transient tyre's force lags the wheel slip, the loads shift during the
    stop and the hydraulic rate limit makes a high-gain loop overshoot past the peak.
    """

    name = "ideal_slip"
    action_mode = "continuous"

    def __init__(self, gain: float = 10.0, target: float = 0.75, deadband: float = 0.01):
        super().__init__()
        self.gain = float(gain)
        self.target = float(target)
        self.deadband = float(deadband)
        self._env = None

    def command(self, kappa, kappa_peak, speed):
        """Continuous command(s) of the control law (NumPy-broadcasting)."""
        err = np.asarray(kappa) - self.target * np.asarray(kappa_peak)
        cmd = np.clip(self.gain * err, -1.0, 1.0)
        return np.where(np.asarray(speed) < 0.5, 1.0, cmd)

    def reset(self, env=None) -> None:
        super().reset(env)
        if env is None:
            raise ValueError("IdealSlipPolicy is privileged: reset(env) must be given the env")
        self._env = env.unwrapped

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        truth = self._env.truth()
        space = self._space_or_default()
        if isinstance(space, spaces.MultiDiscrete):
            err = truth["kappa"] - self.target * truth["kappa_peak"]
            cmd = np.where(err > self.deadband, 1.0, np.where(err < -self.deadband, -1.0, 0.0))
            cmd = np.where(truth["speed"] < 0.5, 1.0, cmd)
        else:
            cmd = self.command(truth["kappa"], truth["kappa_peak"], truth["speed"])
        return _to_action(cmd, space), state
