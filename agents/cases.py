"""The fixed benchmark suites: ``K`` seeds of every cell.

* :func:`benchmark_suite`: the paper's cells, every tyre model x surface x manoeuvre (the
  ``paper`` suite). With the env's fixed default speed (the paper's 70 km/h) every seed of a
  cell is the same episode (no other randomness once the options are fixed); an env ``speed``
  range draws the initial speed per seed.
* :func:`suite_cases`: any named suite of :mod:`abs_gym.envs.suites` (``paper``, ``robust``,
  ``r13h``); a case then carries its cell's reset options (rough road, tone-ring sensor,
  scaled friction, R13-H run), and its ``surface`` / ``manoeuvre`` are the cell's labels in the
  score tables. In the ``robust`` suite each seed is a new road profile and new tone-ring noise.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from abs_gym.errors import ConfigError
from abs_gym.params.enums import TYRE_MODELS

SURFACES = ("dry", "wet", "snow")
MANOEUVRES = ("straight", "turn")


@dataclasses.dataclass(frozen=True)
class Case:
    """One episode of a suite. ``options``: the reset options (None: tyre model, surface and
    manoeuvre as given); with options, ``surface`` / ``manoeuvre`` are labels for the tables.
    ``plant``: the env constructor options of the episode's plant
    (:data:`abs_gym.envs.mixture.PLANT_KEYS`: tyre file, vehicle, sensor, ...; None: the
    evaluation env's own plant), named ``plant_name`` in the score rows (the validation
    episodes on the training plants: :mod:`agents.validation`)."""

    tyre_model: str
    surface: str
    manoeuvre: str
    seed: int
    options: dict | None = dataclasses.field(default=None, compare=False, hash=False)
    plant: dict | None = dataclasses.field(default=None, compare=False, hash=False)
    plant_name: str = ""

    def reset_options(self) -> dict:
        if self.options is not None:
            return dict(self.options)
        return {"tyre_model": self.tyre_model, "surface": self.surface, "manoeuvre": self.manoeuvre}


def benchmark_suite(
    episodes: int = 3,
    tyre_models: Sequence[str] = TYRE_MODELS,
    surfaces: Sequence[str] = SURFACES,
    manoeuvres: Sequence[str] = MANOEUVRES,
    seed: int = 1000,
) -> list[Case]:
    """The fixed benchmark: each tyre model x surface x manoeuvre, ``episodes`` seeds each."""
    if episodes <= 0:
        raise ConfigError("episodes must be positive")
    for name, vals, valid in (
        ("tyre model", tyre_models, TYRE_MODELS),
        ("surface", surfaces, SURFACES),
        ("manoeuvre", manoeuvres, MANOEUVRES),
    ):
        for v in vals:
            if v not in valid:
                raise ConfigError(f"unknown {name} {v!r}; valid: {', '.join(valid)}")
    return [
        Case(t, s, m, seed + k)
        for t in tyre_models
        for s in surfaces
        for m in manoeuvres
        for k in range(episodes)
    ]


def _labels(cell) -> tuple[str, str]:
    """(surface, manoeuvre) labels of a suite cell for the score tables."""
    o = cell.options
    surf = o.get("surface")
    name = surf if isinstance(surf, str) or surf is None else surf.name
    if "road" in o:
        name = f"{name} road {o['road']}"
    man = o["manoeuvre"]
    if name is None:  # an R13-H run brings its own friction map
        name = "R13-H" + (" tone ring" if o.get("sensor") == "tone_ring" else "")
    elif o.get("sensor") == "tone_ring":
        name = f"{name}, tone ring"
    return name, man


def suite_cases(
    name: str,
    episodes: int = 3,
    seed: int = 1000,
    tyre_models: Sequence[str] = TYRE_MODELS,
    surfaces: Sequence[str] | None = None,
    manoeuvres: Sequence[str] | None = None,
) -> list[Case]:
    """The cases of suite ``name`` (:mod:`abs_gym.envs.suites`), ``episodes`` seeds per cell
    (seed ``seed + k``)."""
    from abs_gym.envs.suites import suite_cells

    if episodes <= 0:
        raise ConfigError("episodes must be positive")
    kw = {}
    if name != "r13h":
        if surfaces is not None:
            kw["surfaces"] = tuple(surfaces)
        if manoeuvres is not None:
            kw["manoeuvres"] = tuple(manoeuvres)
    out = []
    for cell in suite_cells(name, tuple(tyre_models), **kw):
        surf, man = _labels(cell)
        for k in range(episodes):
            out.append(Case(cell.tyre_model, surf, man, seed + k, dict(cell.options)))
    return out
