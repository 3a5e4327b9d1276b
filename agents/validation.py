"""The validation episodes of a training run: the ``eval`` section of its config.

The checkpoint kept in ``best/`` is the one that scores best on these episodes against the
Bosch ABS on the very same episodes (:func:`agents.scores.validation_scores`). ``eval.plants``
chooses the plants and roads they run on:

* ``"default"`` (the default, the behaviour before the option): every episode on the
  evaluation env's default plant -- the default tyre file and car, ideal wheel-speed sensors,
  a flat road (:func:`agents.cases.benchmark_suite`).
* ``"train"``: the same cells, seeds and speeds, so the same number of episodes (``episodes``
  per cell), spread over the plants and roads the config trains on, and nothing else (never
  the benchmark's held-out conditions): episode ``j`` of the suite (cell ``c``, its ``k``-th
  seed, ``j = c * episodes + k``) runs on training plant ``j mod P`` of ``env.plants`` (the
  ``P`` plants cycled over the episodes of a cell, and on from one cell to the next, so that
  every plant is used once the suite has ``P`` episodes), on a road drawn from
  ``env.extra.road`` (duplicates weigh: ``[flat, flat, A, B]`` is flat half of the time) by a
  generator seeded with ``eval.seed``. The road class is fixed per episode; its profile is the
  env's draw from the episode's seed. A config without ``env.plants`` trains on one plant,
  the plant options of its ``env.extra`` (none: the default plant).

The learned policy and the Bosch reference run the same cases (the same plant, road class and
reset seed: the same road profile and tone-ring noise), and each score row names its episode's
``plant`` and ``road``; :func:`episode_pairs` pairs the two policies' rows episode by episode
for the run's ``eval_history.jsonl``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from abs_gym.envs.mixture import PLANT_KEYS, check_plants
from abs_gym.envs.options import parse_roads
from abs_gym.errors import ConfigError
from abs_gym.params.loading import closest
from agents.cases import Case, benchmark_suite

if TYPE_CHECKING:
    from agents.config import EnvConfig, EvalConfig

#: the values of ``eval.plants`` (module docstring)
EVAL_PLANTS = ("default", "train")


def plant_name(plant: Mapping[str, Any]) -> str:
    """A plant's name in the score rows: ``"default"`` for ``{}``, else its options in their
    order, a file by its stem (``"vehicle bmw320i_laden, sensor tone_ring"``)."""
    parts = []
    for k, v in plant.items():
        if isinstance(v, (str, Path)) and str(v).endswith((".tir", ".yaml", ".yml")):
            v = Path(v).stem
        parts.append(f"{k} {v}")
    return ", ".join(parts) or "default"


def train_plants(env: EnvConfig) -> list[dict[str, Any]]:
    """The plants the config trains on, as written: ``env.plants``, or the one plant of the
    plant options in ``env.extra`` (``[{}]``: the default plant)."""
    if env.plants:
        return [dict(p) for p in env.plants]
    return [{k: v for k, v in dict(env.extra).items() if k in PLANT_KEYS}]


def train_roads(env: EnvConfig) -> list[str]:
    """The roads the config trains on (``env.extra.road``: ``"flat"``, an ISO 8608 class
    letter, a comma string or a list of them; default flat), one name each. ConfigError for a
    road that is not one of these (a fixed profile cannot be drawn per validation episode)."""
    value = dict(env.extra).get("road", "flat")
    items = [v.strip() for v in value.split(",")] if isinstance(value, str) else value
    if not isinstance(items, Sequence) or not all(isinstance(v, str) and v for v in items):
        raise ConfigError(
            "eval.plants 'train' draws each validation episode's road from env.extra.road: it "
            f"must be 'flat', an ISO 8608 class letter or a list of them, got {value!r}"
        )
    parse_roads(list(items))  # an unknown class fails here, naming the valid ones
    return [v if v.lower() == "flat" else v.upper() for v in items]


def check_eval_plants(value: Any) -> str:
    """``value`` if it is one of :data:`EVAL_PLANTS`, else a ConfigError naming them."""
    if isinstance(value, str) and value in EVAL_PLANTS:
        return value
    hint = ""
    if isinstance(value, str):
        guess = closest(value, EVAL_PLANTS)
        hint = f" (did you mean {guess!r}?)" if guess else ""
    elif value is False:
        hint = " (YAML reads off / no / false as a boolean: write default)"
    raise ConfigError(f"eval.plants must be one of {', '.join(EVAL_PLANTS)}, got {value!r}{hint}")


def validation_suite(ev: EvalConfig, env: EnvConfig) -> list[Case]:
    """The validation cases of ``eval`` ``ev`` for a run that trains on ``env`` (module
    docstring): ``ev.episodes`` seeds (``ev.seed + k``) of every tyre model x ``ev.surfaces``
    x ``ev.manoeuvres`` cell, on the default plant or, with ``ev.plants == "train"``, on the
    training plants and roads."""
    suite = benchmark_suite(
        episodes=ev.episodes, surfaces=ev.surfaces, manoeuvres=ev.manoeuvres, seed=ev.seed
    )
    if check_eval_plants(ev.plants) == "default":
        return suite
    plants = train_plants(env)
    resolved = check_plants(plants)  # files found from any working directory
    roads = train_roads(env)
    draws = np.random.default_rng(ev.seed).integers(len(roads), size=len(suite))
    out = []
    for j, (case, r) in enumerate(zip(suite, draws, strict=True)):
        p = j % len(plants)
        options = {**case.reset_options(), "road": roads[int(r)]}
        out.append(
            dataclasses.replace(
                case, options=options, plant=resolved[p], plant_name=plant_name(plants[p])
            )
        )
    return out


def episode_key(row: Mapping[str, Any]) -> tuple:
    """One validation episode's identity: its cell, reset seed, plant and road (the last two
    absent on the default plant)."""
    return (
        row["tyre_model"], row["surface"], row["manoeuvre"], row.get("seed"), row.get("plant"),
        row.get("road"),
    )  # fmt: skip


def episode_ratios(rows: Sequence[Mapping], bosch: Sequence[Mapping]) -> list[float]:
    """Each validation episode's braking distance learned / Bosch (in the suite's order).
    ValueError unless the two ran the same episodes (the same cell, seed, plant and road, in the
    same order: :func:`episode_key`)."""
    if [episode_key(r) for r in rows] != [episode_key(b) for b in bosch]:
        raise ValueError("the learned policy's and Bosch's validation episodes differ")
    return [
        r["braking_distance_m"] / b["braking_distance_m"] for r, b in zip(rows, bosch, strict=True)
    ]


def episode_pairs(rows: Sequence[Mapping], bosch: Sequence[Mapping]) -> list[dict[str, Any]]:
    """The learned policy's and Bosch's per-episode rows of one validation suite (in the
    suite's order), side by side: cell, seed, plant, road, both braking distances and their
    ratio, in a turn both lateral deviations. ValueError unless the two ran the same episodes
    (:func:`episode_ratios`)."""
    ratios = episode_ratios(rows, bosch)
    out = []
    for r, b, vs in zip(rows, bosch, ratios, strict=True):
        e = {
            "cell": f"{r['tyre_model']}/{r['surface']}/{r['manoeuvre']}",
            "seed": r["seed"],
            "plant": r["plant"],
            "road": r["road"],
            "distance_m": r["braking_distance_m"],
            "bosch_distance_m": b["braking_distance_m"],
            "vs_bosch": vs,
        }
        if r["manoeuvre"] == "turn":
            e["lateral_m"] = r["max_lateral_deviation_m"]
            e["bosch_lateral_m"] = b["max_lateral_deviation_m"]
        out.append(e)
    return out


def group_vs_bosch(pairs: Sequence[Mapping[str, Any]], by: str) -> dict[str, float]:
    """Summed braking distance learned / Bosch over the :func:`episode_pairs` of each
    ``plant`` or ``road`` (``by``), in the order they first appear."""
    sums: dict[str, list[float]] = {}
    for e in pairs:
        s = sums.setdefault(str(e[by]), [0.0, 0.0])
        s[0] += e["distance_m"]
        s[1] += e["bosch_distance_m"]
    return {k: d / b for k, (d, b) in sums.items()}
