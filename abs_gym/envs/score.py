"""The score of an episode: the metrics added to ``info`` at its end (:func:`episode_score`),
their old names, and the friction-limit ratio (``AbsBrakingEnv`` "Episode End")."""

from __future__ import annotations

from typing import Any

import numpy as np

from abs_gym.envs import kernel as K
from abs_gym.params.sensors import WHEEL_NAMES
from abs_gym.physics import state as S

#: the episode's score, added to ``info`` at its end (see AbsBrakingEnv "Episode End")
SCORE_METRICS = (
    "braking_distance_m",
    "ideal_distance_m",
    "friction_limit_ratio",
    "stopping_time_s",
    "max_lateral_deviation_m",
    "final_heading_error_rad",
    "wheel_lock_time_s",
)
#: old names of score keys, still in ``info`` (as aliases) and read from old result files:
#: ``abs_efficiency`` was v0^2 / (2 mu g) / distance, which is no bound (rolling resistance,
#: drag and the load dependence of mu are in the plant: it reaches 1.005), so it is now
#: ``friction_limit_ratio``; the benchmark's efficiency is the ceiling's
#: (``agents.benchmark.ceiling.ceiling_efficiency``)
LEGACY_METRICS = {"abs_efficiency": "friction_limit_ratio"}
FINAL_FLAGS = ("stopped", "numerical_failure")


def friction_limit_ratio(distance: float, ideal_distance: float) -> float:
    """``ideal_distance / distance``: the stop's length against the friction limit v0^2 /
    (2 mu_peak g) of a point mass (formerly ``abs_efficiency``; not a bound: drag, rolling
    resistance and the load dependence of mu let a stop reach it). NaN when ``distance <= 0``."""
    return ideal_distance / distance if distance > 0 else float("nan")


def episode_score(
    x: np.ndarray,
    e: np.ndarray,
    done: bool,
    failed: bool,
    error: str | None,
    faults,
    sensor_monitor: bool,
) -> dict[str, Any]:
    """The score of an episode that ended (``info`` at its end): from the row's state ``x``
    and task bookkeeping ``e``, whether it ended (``done``) or failed numerically (``failed``,
    with its ``error``), its faults (FaultSpecs) and, with ``sensor_monitor``, the wheels whose
    sensor the ECU rejected."""
    dist = float(x[S.S_DIST] - e[K.E_DIST0])
    d_ideal = float(e[K.E_D_IDEAL])
    out = {
        "braking_distance_m": dist,
        "ideal_distance_m": d_ideal,
        "friction_limit_ratio": friction_limit_ratio(dist, d_ideal),
        "stopping_time_s": float(x[S.S_T] - e[K.E_T0]),
        "max_lateral_deviation_m": float(e[K.E_MAXLAT]),
        "final_heading_error_rad": float(e[K.E_HEAD]),
        "wheel_lock_time_s": float(e[K.E_LOCK]),
        "episode_return": float(e[K.E_RET]),
        "stopped": bool(done and not failed),
        "numerical_failure": bool(failed),
        "faults": [f.describe() for f in faults],
    }
    if sensor_monitor:  # the wheels whose sensor the ECU judged faulty
        out["sensors_rejected"] = [WHEEL_NAMES[w] for w in range(4) if e[K.E_SFLAG + w] > 0.5]
    for old, new in LEGACY_METRICS.items():
        out[old] = out[new]
    if failed:
        out["error"] = error
    return out
