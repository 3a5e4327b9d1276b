"""A benchmark cell (:class:`BenchCell`: one episode with its env options and seed) and its
conditions in plain values (:func:`cell_conditions`: tyre model and file, vehicle, mu, speed,
manoeuvre, road, sensor, faults). The splits' cells: :mod:`agents.benchmark.splits`."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from abs_gym.errors import ConfigError
from abs_gym.params.surface import Surface, load_surface
from agents.cases import MANOEUVRES, Case

SPLITS = ("train", "test_in", "test_out")
#: the reset seed of the test_in cells (that of ``python train.py``'s final table)
TEST_IN_SEED = 1000

#: the default tyre and car (abs_gym's defaults): the only ones recipes may train on
DEFAULT_TYRE_FILE = "pac2002_235_60R16.tir"
DEFAULT_VEHICLE_FILE = "bmw320i.yaml"
#: the paper's test speed [km/h] (the env class's default initial speed)
PAPER_SPEED_KMH = 70.0


@dataclasses.dataclass(frozen=True)
class BenchCell:
    """One benchmark episode.

    ``split``: one of :data:`SPLITS`; ``label``: unique in its split (``tyre/surface/manoeuvre``
    for the paper's cells); ``kind``: the kind of condition (``paper``, ``tyre_size``, ...);
    ``options``: the episode's ``reset(options=...)``; ``env_kwargs``: constructor options over
    the policy's own; ``seed``: the reset seed."""

    split: str
    label: str
    kind: str
    options: dict
    env_kwargs: dict = dataclasses.field(default_factory=dict)
    seed: int = TEST_IN_SEED

    def __post_init__(self):
        if self.split not in SPLITS:
            raise ConfigError(f"unknown split {self.split!r}; valid: {', '.join(SPLITS)}")

    @property
    def key(self) -> str:
        """``split:label``, unique over the benchmark."""
        return f"{self.split}:{self.label}"

    def case(self) -> Case:
        """The :class:`agents.suite.Case` of the episode (for :func:`agents.evaluate.run_episode`)."""
        o = self.options
        return Case(o.get("tyre_model"), _surface_label(o), _manoeuvre_label(o), self.seed, dict(o))

    def make_env(self, policy):
        """The env of this cell for ``policy``: :func:`agents.evaluate.make_eval_env` with the
        policy's own saved env options, then the cell's ``env_kwargs``, and the policy's own
        action mode where neither names one (the Bosch ABS and no ABS act through the valves,
        their hardware, as in every table of the package; the oracle through pressure rates).
        The benchmark's episodes and the ceiling's reference controllers all run here."""
        from agents.evaluate import make_eval_env

        return make_eval_env(policy, self.env_kwargs, default_mode=True)

    def run(self, policy) -> dict[str, Any]:
        """One episode of ``policy`` (a resolved policy object) in this cell: its score row
        (:func:`agents.evaluate.run_episode`)."""
        from agents.evaluate import run_episode

        env = self.make_env(policy)
        try:
            return run_episode(env, policy, self.case())
        finally:
            env.close()

    def describe(self) -> dict[str, Any]:
        """Plain, portable description (JSON): the conditions of :func:`cell_conditions`."""
        return {
            "split": self.split,
            "cell": self.label,
            "kind": self.kind,
            "seed": self.seed,
            **cell_conditions(self),
        }


def _surface_label(o: Mapping) -> str | None:
    s = o.get("surface")
    if s is None or isinstance(s, str):
        return s
    if isinstance(s, (int, float)):
        return f"mu {float(s):g}"
    return s.name


def _manoeuvre_label(o: Mapping) -> str | None:
    m = o.get("manoeuvre")
    return m if m is None or isinstance(m, str) else getattr(m, "name", str(m))


# ---- what a cell is: its conditions -----------------------------------------------------------


def _file_name(value: Any, default: str) -> str:
    if value is None:
        return default
    if isinstance(value, (str, Path)):
        return Path(value).name
    src = getattr(value, "source", None)  # a TyreParams read from a file
    return Path(src).name if src else getattr(value, "name", repr(value))


def _mu_values(o: Mapping) -> tuple[float, ...]:
    """The friction coefficients of the episode's surface (a FrictionMap: its regions)."""
    s = o.get("surface")
    if s is None:  # an R13-H run: its own friction map
        from abs_gym.sim.r13h import env_episodes

        fmap = env_episodes()[o["manoeuvre"]][1]
        return tuple(float(m) for m in fmap.regions)
    if isinstance(s, str):
        return (float(load_surface(s).mu),)
    if isinstance(s, (int, float)):
        return (float(s),)
    if isinstance(s, Surface):
        return (float(s.mu),)
    return tuple(float(m) for m in s.regions)


def _speed_kmh(o: Mapping) -> float:
    """The episode's initial speed [km/h] (an R13-H run: its own)."""
    if o.get("speed") is not None:
        return float(o["speed"]) * 3.6
    m = o.get("manoeuvre")
    if m in MANOEUVRES or m is None:
        return PAPER_SPEED_KMH
    from abs_gym.sim.r13h import env_episodes

    return float(env_episodes()[m][0].v0) * 3.6


def cell_conditions(cell: BenchCell) -> dict[str, Any]:
    """The conditions of ``cell``: tyre model, tyre file, vehicle file, mu values, initial
    speed [km/h], manoeuvre, road, sensor, faults (plain values)."""
    o, kw = cell.options, cell.env_kwargs
    faults = o.get("faults") or kw.get("faults") or ()
    if isinstance(faults, Mapping):
        faults = [faults]
    sensor = o.get("sensor", kw.get("sensor")) or "ideal"
    road = o.get("road", kw.get("road")) or "flat"
    return {
        "tyre_model": o.get("tyre_model"),
        "tyre_file": _file_name(kw.get("tyre"), DEFAULT_TYRE_FILE),
        "vehicle_file": _file_name(kw.get("vehicle"), DEFAULT_VEHICLE_FILE),
        "mu": list(_mu_values(o)),
        "speed_kmh": round(_speed_kmh(o), 3),
        "manoeuvre": _manoeuvre_label(o),
        "road": road if isinstance(road, str) else "profile",
        "sensor": sensor if isinstance(sensor, str) else getattr(sensor, "kind", "custom"),
        "faults": [dict(f) if isinstance(f, Mapping) else f.describe() for f in faults],
    }
