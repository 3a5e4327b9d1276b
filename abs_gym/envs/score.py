"""The score of an episode: the metrics added to ``info`` at its end, their old names, and
the friction-limit ratio (``AbsBrakingEnv`` "Episode End")."""

from __future__ import annotations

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
