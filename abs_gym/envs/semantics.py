"""What an env's action and observation mean, as a record a saved policy keeps and is
checked against: :func:`action_semantics` (``BrakingCore.action_semantics``) and
:func:`semantics_differences`."""

from __future__ import annotations

import math
from typing import Any

from abs_gym.envs import observation as ob
from abs_gym.envs.task import TaskParams

#: version of :func:`action_semantics`'s record
SEMANTICS_VERSION = 1


def semantics_differences(recorded: dict, actual: dict) -> list[str]:
    """The differences between a policy's recorded action semantics and an env's, one line
    each (``"decision_period: trained with 0.01, this env 0.002"``); empty when they agree.
    A key missing on one side counts as a difference (a setting the other mode reads)."""
    out = []
    for k in sorted(set(recorded) | set(actual)):
        if k == "version":
            continue
        a, b = recorded.get(k, "<not set>"), actual.get(k, "<not set>")
        if isinstance(a, float) and isinstance(b, float):
            same = math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
        else:
            same = a == b
        if not same:
            out.append(f"{k}: trained with {a!r}, this env {b!r}")
    return out


def action_semantics(
    task: TaskParams, control_period: float, decision_period: float, n_obs: int
) -> dict[str, Any]:
    """What the env's action and observation mean, as plain JSON values: the record a saved
    policy keeps (``policy_io.json`` "semantics") and is checked against
    (:func:`semantics_differences`). The action mode (``"continuous"`` as its current name
    ``"pressure_rate"``), channels, control and decision periods, the observation layout
    (version, size, privileged) and the settings of the mode's inner loop; settings another
    mode does not read are left out."""
    t = task
    mode = "pressure_rate" if t.action_mode == "continuous" else t.action_mode
    out: dict[str, Any] = {
        "version": SEMANTICS_VERSION,
        "action_mode": mode,
        "channels": int(t.channels),
        "control_period": float(control_period),
        "decision_period": float(decision_period),
        "observation_layout": ob.OBS_LAYOUT_VERSION,
        "observation_size": int(n_obs),
        "privileged": bool(t.privileged),
    }
    if mode == "slip_target":
        out.update(
            slip_source=t.slip_source,
            slip_target_max=float(t.slip_target_max),
            slip_target_mid=None if t.slip_target_mid is None else float(t.slip_target_mid),
            slip_gain=float(t.slip_gain),
            slip_gain_speed=float(t.slip_gain_speed),
        )
    elif mode == "pressure_target":
        out["pressure_target_max_bar"] = float(t.pressure_target_max_bar)
    elif mode == "residual":
        out["residual_scale"] = float(t.residual_scale)
        out["residual_modulator"] = t.residual_modulator
    return out
