"""Episode options of the braking env: parsing (strict, errors naming the valid values) and
per-episode sampling from the env's own ``np_random``.

Options: ``tyre_model``, ``surface`` (names, mu values and ranges, a ``Surface`` or a
:class:`~abs_gym.params.road.FrictionMap`, or a list of them), ``manoeuvre`` (``"straight"``,
``"turn"``, the UN R13-H scenarios of :mod:`abs_gym.sim.r13h`, which bring their own friction
map and speed, or one of their runs ``"<scenario>/<run>"``), ``speed``, and ``road`` (the road
profile: ``"flat"``, an ISO 8608 class letter or a list of them -- a fresh seed drawn per
episode --, or a fixed :class:`~abs_gym.params.road.RoadProfile`).

Shared by :class:`~abs_gym.envs.braking.AbsBrakingEnv` and the batched
:class:`~abs_gym.envs.vector.AbsBrakingVectorEnv`, so both draw exactly the same episodes for
the same seed. Each draw consumes the generator in a fixed order (tyre model, surface,
manoeuvre, speed), whatever is fixed, so changing one option does not shift the others; a
rough road draws two more numbers (class, seed) after them, only when a rough road is possible,
so flat-road episodes draw exactly what they drew before the road option existed; a tone-ring
sensor draws one more (the seed of its noise) last, only with a tone ring. Faults are fixed,
not drawn.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from abs_gym.errors import ConfigError
from abs_gym.params.enums import TyreModel
from abs_gym.params.loading import closest
from abs_gym.params.road import ISO_CLASSES, FrictionMap, RoadProfile, road_profile
from abs_gym.params.surface import Surface, load_surface
from abs_gym.sim.scenarios import Scenario

SURFACE_NAMES = ("dry", "wet", "snow")
MANOEUVRES = ("straight", "turn")
RESET_OPTION_KEYS = ("tyre_model", "surface", "manoeuvre", "speed", "road", "faults", "sensor")


def suite_options(base: OptionSet, suite) -> OptionSet:
    """``base`` drawing its episodes from ``suite`` (a name of :mod:`abs_gym.envs.suites` or a
    list of its Cells): each cell's options applied to ``base``."""
    from abs_gym.envs.suites import suite_cells

    cells = suite_cells(suite) if isinstance(suite, str) else list(suite)
    if not cells:
        raise ConfigError("suite has no cells")
    return dataclasses.replace(
        base,
        cells=tuple(dataclasses.replace(override(base, c.options), label=c.label) for c in cells),
    )


def r13h_manoeuvres() -> dict[str, tuple[str, ...]]:
    """{R13-H scenario: its episode labels} (:func:`abs_gym.sim.r13h.env_episode_labels`)."""
    from abs_gym.sim.r13h import env_episode_labels

    return env_episode_labels()


def _names(value: Any) -> list[str] | None:
    if isinstance(value, str):
        return [v.strip() for v in value.split(",") if v.strip()]
    if isinstance(value, Sequence) and all(isinstance(v, (str, TyreModel)) for v in value):
        return [str(v) for v in value]
    return None


def _bad(kind: str, value: Any, valid: Sequence[str]) -> ConfigError:
    guess = closest(str(value), valid) if isinstance(value, str) else None
    hint = f" (did you mean {guess!r}?)" if guess else ""
    return ConfigError(f"unknown {kind} {value!r}{hint}; valid: {', '.join(valid)}")


@dataclasses.dataclass(frozen=True)
class EpisodeChoice:
    """What one episode runs: reported in ``info`` as plain strings / floats."""

    tyre_model: TyreModel
    surface: Surface | FrictionMap
    manoeuvre: Any  # a name of the env's manoeuvres or R13-H runs, or a Scenario
    speed: float | None  # initial speed [m/s]; None = the scenario's own (the paper's 70 km/h)
    road: RoadProfile | None = None  # None: flat
    faults: tuple = ()  # FaultSpecs of the episode (abs_gym.params.sensors)
    sensor: Any = None  # SensorParams of the episode; None = the env's
    noise_seed: int | None = None  # seed of the tone ring's noise draws (phases, pitch errors)
    cell: str = ""  # the suite cell it was drawn from ("" without a suite)


@dataclasses.dataclass(frozen=True)
class OptionSet:
    """The set each option is drawn from (a single value = fixed)."""

    tyre_models: tuple[TyreModel, ...]
    surfaces: tuple[Surface, ...] | None  # None -> mu drawn uniformly from mu_range
    mu_range: tuple[float, float] | None
    manoeuvres: tuple  # names or Scenarios
    speed_range: tuple[float, float] | None  # None: the scenario's own initial speed
    roads: tuple = (None,)  # None (flat), class letters (seed drawn) or RoadProfiles
    faults: tuple = ()  # the episodes' faults (fixed, not drawn)
    sensor: Any = None  # None: the env's sensor; else a SensorParams for these episodes
    sensor_noise: bool = False  # draw a noise seed per episode (a tone-ring sensor)
    cells: tuple = ()  # a suite: one OptionSet per cell, drawn uniformly per episode
    label: str = ""  # the cell's label (an OptionSet of a suite's cell)

    def sample(self, rng: np.random.Generator) -> EpisodeChoice:
        if self.cells:  # a suite: first the cell (one extra draw), then its episode
            k = min(int(rng.random() * len(self.cells)), len(self.cells) - 1)
            return self.cells[k].sample(rng)
        choice = self._sample(rng)
        seed = int(rng.integers(2**63 - 1)) if self.sensor_noise else None
        if self.faults or self.sensor is not None or seed is not None or self.label:
            choice = dataclasses.replace(
                choice, faults=self.faults, sensor=self.sensor, noise_seed=seed, cell=self.label
            )
        return choice

    def _sample(self, rng: np.random.Generator) -> EpisodeChoice:
        u = rng.random(4)  # fixed consumption: tyre, surface, manoeuvre, speed
        tyre = self.tyre_models[min(int(u[0] * len(self.tyre_models)), len(self.tyre_models) - 1)]
        if self.surfaces is not None:
            surface = self.surfaces[min(int(u[1] * len(self.surfaces)), len(self.surfaces) - 1)]
        else:
            lo, hi = self.mu_range
            surface = Surface.custom(lo + (hi - lo) * u[1])
        man = self.manoeuvres[min(int(u[2] * len(self.manoeuvres)), len(self.manoeuvres) - 1)]
        speed = None
        if self.speed_range is not None:
            lo, hi = self.speed_range
            speed = lo + (hi - lo) * u[3]
        road = None
        if self.roads != (None,):
            v = rng.random(2)  # only when a rough road is possible: class, seed
            road = self.roads[min(int(v[0] * len(self.roads)), len(self.roads) - 1)]
            if isinstance(road, str):
                road = RoadProfile(road, seed=int(v[1] * 2**31))
        return EpisodeChoice(tyre, surface, man, speed, road)


def parse_tyre_models(value: Any) -> tuple[TyreModel, ...]:
    valid = [m.value for m in TyreModel] + ["random"]
    if isinstance(value, TyreModel):
        return (value,)
    names = _names(value)
    if not names:
        raise _bad("tyre_model", value, valid)
    if names == ["random"]:
        return tuple(TyreModel)
    out = []
    for n in names:
        try:
            out.append(TyreModel.parse(n))
        except ConfigError:
            raise _bad("tyre_model", n, valid) from None
    return tuple(out)


def parse_surfaces(value: Any) -> tuple[tuple[Surface, ...] | None, tuple[float, float] | None]:
    """A name, 'random', a list of names, a Surface, a FrictionMap, a mu value, a (lo, hi) mu
    range, or a list of names, Surfaces and FrictionMaps."""
    valid = list(SURFACE_NAMES) + [
        "random", "<mu in (0, 1.5]>", "(mu_lo, mu_hi)", "a Surface", "a FrictionMap",
    ]  # fmt: skip
    if isinstance(value, (Surface, FrictionMap)):
        return (value,), None
    if (
        isinstance(value, (tuple, list))
        and value
        and any(isinstance(v, (Surface, FrictionMap)) for v in value)
    ):
        out = []
        for v in value:
            if isinstance(v, (Surface, FrictionMap)):
                out.append(v)
            elif isinstance(v, str) and v in SURFACE_NAMES:
                out.append(load_surface(v))
            else:
                raise _bad("surface", v, valid)
        return tuple(out), None
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return (Surface.custom(float(value)),), None
    if (
        isinstance(value, (tuple, list))
        and len(value) == 2
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    ):
        lo, hi = float(value[0]), float(value[1])
        if not (0.0 < lo <= hi <= 1.5) or not (math.isfinite(lo) and math.isfinite(hi)):
            raise ConfigError(f"surface mu range must satisfy 0 < lo <= hi <= 1.5, got {value!r}")
        return None, (lo, hi)
    names = _names(value)
    if not names:
        raise _bad("surface", value, valid)
    if names == ["random"]:
        names = list(SURFACE_NAMES)
    out = []
    for n in names:
        if n not in SURFACE_NAMES:
            raise _bad("surface", n, valid)
        out.append(load_surface(n))
    return tuple(out), None


def manoeuvre_name(m) -> str:
    """The label of a manoeuvre option: its name, or a Scenario's ``name``."""
    return m.name if isinstance(m, Scenario) else m


def parse_manoeuvres(value: Any) -> tuple:
    """Names of :data:`MANOEUVRES`, "random" (= both), R13-H scenario names (expanded to their
    runs, each an episode with the run's own friction map and speed) and R13-H run labels; or a
    :class:`~abs_gym.sim.scenarios.Scenario` (or a list of them): the episode runs that scenario
    (its speed, steering and pressure programmes; ``speed`` does not apply) on the episode's
    surface, e.g. an R13-H run with other test conditions (``agents.r13h_policy``)."""
    if isinstance(value, Scenario):
        return (value,)
    if isinstance(value, (tuple, list)) and value and all(isinstance(v, Scenario) for v in value):
        return tuple(value)
    r13h = r13h_manoeuvres()
    labels = [lab for labs in r13h.values() for lab in labs]
    valid = list(MANOEUVRES) + ["random"] + list(r13h) + [x for x in labels if x not in r13h]
    valid += ["a Scenario"]
    names = _names(value)
    if not names:
        raise _bad("manoeuvre", value, valid)
    if names == ["random"]:
        return MANOEUVRES
    out: list[str] = []
    for n in names:
        if n in MANOEUVRES or n in labels:
            out.append(n)
        elif n in r13h:
            out.extend(r13h[n])
        else:
            raise _bad("manoeuvre", n, valid)
    return tuple(out)


def parse_roads(value: Any) -> tuple:
    """``None`` / ``"flat"``, an ISO 8608 class letter, a RoadProfile, a mapping of its fields,
    or a list (or comma string) of letters / "flat" / RoadProfiles: the set drawn from per
    episode (a letter gets a fresh seed each episode; a RoadProfile is used as it is)."""
    valid = ["flat", *ISO_CLASSES, "a RoadProfile", "a list of these"]
    items = value
    if value is None or isinstance(value, (RoadProfile, Mapping)):
        items = [value]
    elif isinstance(value, str):
        items = [v.strip() for v in value.split(",") if v.strip()]
    elif not isinstance(value, Sequence):
        raise _bad("road", value, valid)
    out = []
    for v in items:
        if v is None or (isinstance(v, str) and v.lower() == "flat"):
            out.append(None)
        elif isinstance(v, str):
            if v.upper() not in ISO_CLASSES:
                raise _bad("road", v, valid)
            out.append(v.upper())
        elif isinstance(v, (RoadProfile, Mapping)):
            out.append(road_profile(v))
        else:
            raise _bad("road", v, valid)
    if not out:
        raise _bad("road", value, valid)
    return tuple(out)


def parse_speed(value: Any) -> tuple[float, float] | None:
    if value is None:
        return None
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        lo = hi = float(value)
    elif isinstance(value, (tuple, list)) and len(value) == 2:
        lo, hi = float(value[0]), float(value[1])
    else:
        raise ConfigError(f"speed must be a speed in m/s or a (lo, hi) range, got {value!r}")
    if not (math.isfinite(lo) and math.isfinite(hi) and 3.0 <= lo <= hi <= 60.0):
        raise ConfigError(
            f"initial speed range must satisfy 3 <= lo <= hi <= 60 m/s, got {value!r}"
        )
    return lo, hi


def parse_options(
    tyre_model: Any, surface: Any, manoeuvre: Any, speed: Any, road: Any = None
) -> OptionSet:
    surfaces, mu_range = parse_surfaces(surface)
    return OptionSet(
        parse_tyre_models(tyre_model),
        surfaces,
        mu_range,
        parse_manoeuvres(manoeuvre),
        parse_speed(speed),
        parse_roads(road),
    )


def override(base: OptionSet, options: Mapping[str, Any] | None) -> OptionSet:
    """``reset(options=...)``: override some of the constructor's choices for this episode
    (with a suite: in every cell, the cell still drawn)."""
    if not options:
        return base
    if base.cells:
        return dataclasses.replace(base, cells=tuple(override(c, options) for c in base.cells))
    for k in options:
        if k not in RESET_OPTION_KEYS:
            guess = closest(k, RESET_OPTION_KEYS)
            raise ConfigError(
                f"unknown reset option {k!r} (did you mean {guess!r}?); valid: {', '.join(RESET_OPTION_KEYS)}"
            )
    out = base
    if "tyre_model" in options:
        out = dataclasses.replace(out, tyre_models=parse_tyre_models(options["tyre_model"]))
    if "surface" in options:
        s, r = parse_surfaces(options["surface"])
        out = dataclasses.replace(out, surfaces=s, mu_range=r)
    if "manoeuvre" in options:
        out = dataclasses.replace(out, manoeuvres=parse_manoeuvres(options["manoeuvre"]))
    if "speed" in options:
        out = dataclasses.replace(out, speed_range=parse_speed(options["speed"]))
    if "road" in options:
        out = dataclasses.replace(out, roads=parse_roads(options["road"]))
    if "faults" in options:
        from abs_gym.params.sensors import parse_faults

        out = dataclasses.replace(out, faults=parse_faults(options["faults"]))
    if "sensor" in options:
        from abs_gym.params.sensors import resolve_sensor

        sens = resolve_sensor(options["sensor"])
        out = dataclasses.replace(out, sensor=sens, sensor_noise=sens.kind == "tone_ring")
    return out
