"""The spaces of the braking env and the check of its actions: what a policy may send and how
the core turns it into per-wheel actions for the task kernel."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from abs_gym.envs import observation as ob


def observation_space(n_obs: int) -> spaces.Box:
    """The observation space of one row (:mod:`abs_gym.envs.observation`)."""
    return spaces.Box(-ob.OBS_BOUND, ob.OBS_BOUND, (n_obs,), np.float64)


def action_space(action_mode: str, channels: int) -> spaces.Space:
    """The action space of one row: valve states per channel, else a box [-1, 1]."""
    if action_mode == "valve":
        return spaces.MultiDiscrete([3] * channels)
    return spaces.Box(-1.0, 1.0, (channels,), np.float32)


def per_wheel_actions(
    actions: Any, n: int, channels: int, action_mode: str, out: np.ndarray
) -> np.ndarray:
    """Validate the (n, channels) actions and expand them into ``out``, per-wheel actions
    (n, 4) in [-1, 1] (valve: -1 release, 0 hold, +1 apply); the kernel turns them into
    modulator commands each ECU period. Returns ``out``."""
    a = np.asarray(actions)
    want = (n, channels)
    if a.shape != want:
        if n == 1 and a.shape == (channels,):
            a = a.reshape(want)
        else:
            raise ValueError(
                f"action must have shape {want[1:] if n == 1 else want}, got {a.shape}"
            )
    if action_mode == "valve":
        if not np.issubdtype(a.dtype, np.integer):
            af = a.astype(np.float64)
            if not np.all(np.isfinite(af)) or np.any(af != np.round(af)):
                raise ValueError(
                    f"valve actions must be integers 0 (release), 1 (hold), 2 (apply); got {a.tolist()}"
                )
            a = af.astype(np.int64)
        if np.any((a < 0) | (a > 2)):
            raise ValueError(
                f"valve actions must be 0 (release), 1 (hold) or 2 (apply); got {a.tolist()}"
            )
        c = a.astype(np.float64) - 1.0
    else:
        c = a.astype(np.float64)
        if not np.isfinite(c).all():
            raise ValueError(f"{action_mode} actions must be finite, got {a.tolist()}")
        np.minimum(c, 1.0, out=c)  # documented: outside the box -> clipped
        np.maximum(c, -1.0, out=c)
    cmd = out
    if channels == 4:
        cmd[:] = c
    else:
        cmd[:, :3] = c
        cmd[:, 3] = c[:, 2]
    return cmd
