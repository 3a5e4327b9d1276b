"""The benchmark's normalised score: 0 = the Bosch ABS, 1 = the ceiling, per episode.

``normalised_score(d, d_bosch, d_ceiling) = (d_bosch - d) / (d_bosch - d_ceiling)`` with ``d``
the episode's braking distance, ``d_bosch`` the Bosch ABS's on the same cell (same seed) and
``d_ceiling`` the cell's ceiling (:func:`ceiling_distance`: the shortest stop any controller
can reach on the plant, from ``agents.benchmark.ceiling``'s shipped table). Negative: worse than
Bosch; above 1: shorter than the ceiling (then the ceiling's optimiser is not done, and the
benchmark says so).

Undefined (:class:`ScoreUndefined`, a ConfigError; the rows carry NaN and the reason) when the
gap ``d_bosch - d_ceiling`` is below :data:`MIN_GAP_M` (Bosch already at the ceiling: nothing to
normalise by) or negative (a "ceiling" longer than Bosch is not a ceiling), or an input is not a
finite positive distance.

``ceiling_efficiency(d, d_ceiling) = d_ceiling / d``: the headline efficiency (1 = the ceiling;
``agents.scores.ceiling_efficiency`` where the installed package has it, else defined here). It
replaces the env's ``abs_efficiency`` = v0^2/(2 mu g) / d, which is not a bound (rolling
resistance, drag and the load dependence of mu are in the plant: it exceeds 1 on snow) and is
kept in the rows as ``friction_limit_ratio``.
"""

from __future__ import annotations

import math
from typing import Any

from abs_gym.errors import ConfigError

#: below this gap between Bosch and the ceiling [m] the normalised score is undefined
MIN_GAP_M = 0.05
#: a distance this much shorter than the ceiling [m] is reported as beating it
BEAT_TOLERANCE_M = 0.01


class ScoreUndefined(ConfigError):
    """The normalised score of a cell cannot be computed (the message says why)."""


def _distance(name: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
        raise ScoreUndefined(f"{name} must be a finite positive distance [m], got {v!r}")
    return float(v)


def normalised_score(d: float, d_bosch: float, d_ceiling: float) -> float:
    """``(d_bosch - d) / (d_bosch - d_ceiling)``: 0 = Bosch, 1 = the ceiling (module doc)."""
    d_ceiling = _distance("ceiling distance", d_ceiling)
    d_bosch = _distance("Bosch's braking distance", d_bosch)
    d = _distance("braking distance", d)
    gap = d_bosch - d_ceiling
    if gap < 0:
        raise ScoreUndefined(
            f"the ceiling ({d_ceiling:.3f} m) is longer than Bosch's stop ({d_bosch:.3f} m): not "
            "a ceiling (its optimiser is not done)"
        )
    if gap < MIN_GAP_M:
        raise ScoreUndefined(
            f"Bosch ({d_bosch:.3f} m) is within {MIN_GAP_M} m of the ceiling ({d_ceiling:.3f} m): "
            "no gap to normalise by"
        )
    return (d_bosch - d) / gap


def ceiling_efficiency(d: float, d_ceiling: float) -> float:
    """``d_ceiling / d``: 1 = the ceiling's stop, 0.5 = twice its distance
    (``agents.scores.ceiling_efficiency`` where the installed package has it)."""
    d_ceiling = _distance("ceiling distance", d_ceiling)
    d = _distance("braking distance", d)
    try:
        from agents.scores import ceiling_efficiency as shared
    except ImportError:
        return d_ceiling / d
    return float(shared(d, d_ceiling))


def _ceiling_module():
    import importlib

    try:
        ceiling = importlib.import_module("agents.benchmark.ceiling")
    except ModuleNotFoundError as exc:
        if exc.name != "agents.benchmark.ceiling":
            raise
        raise ConfigError(
            "no ceiling table: agents.benchmark.ceiling is not installed (the per-cell ceiling "
            "of the benchmark); the normalised score needs it"
        ) from None
    return ceiling


def ceiling_distance(cell, table=None) -> float:
    """The ceiling distance [m] of ``cell`` (a :class:`~agents.benchmark.splits.BenchCell`),
    from :func:`agents.benchmark.ceiling.ceiling_distance`: its shipped table, or ``table`` (a
    path); ConfigError for a cell it has no ceiling for, or when that module is missing."""
    mod = _ceiling_module()
    if table is None:
        return float(mod.ceiling_distance(cell))
    return float(mod.ceiling_distance(cell, table))


def ceiling_lateral_bound(cell, table=None) -> float:
    """The lateral-deviation bound [m] the cell's ceiling was searched under (Bosch's maximum
    lateral deviation in the cell, at least 5 cm); NaN if its table entry has none."""
    entry = getattr(_ceiling_module(), "ceiling_entry", None)
    if entry is None:
        return math.nan
    return float(entry(cell, table).get("lateral_bound_m", math.nan))


def score_fields(d: float, d_bosch: float, d_ceiling: float) -> dict[str, Any]:
    """The score columns of one episode: ``normalised_score`` (NaN if undefined, with
    ``score_note`` the reason), ``ceiling_efficiency``, ``beats_ceiling``."""
    out: dict[str, Any] = {"score_note": ""}
    if isinstance(d_ceiling, float) and math.isnan(d_ceiling):
        return {"score_note": "no ceiling for this cell", "normalised_score": math.nan,
                "ceiling_efficiency": math.nan, "beats_ceiling": False}  # fmt: skip
    try:
        out["normalised_score"] = normalised_score(d, d_bosch, d_ceiling)
    except ScoreUndefined as exc:
        out["normalised_score"] = math.nan
        out["score_note"] = str(exc)
    try:
        out["ceiling_efficiency"] = ceiling_efficiency(d, d_ceiling)
    except ScoreUndefined:
        out["ceiling_efficiency"] = math.nan
    ok = all(isinstance(v, (int, float)) and math.isfinite(v) for v in (d, d_ceiling))
    out["beats_ceiling"] = bool(ok and d < d_ceiling - BEAT_TOLERANCE_M)
    return out
