"""The ``train`` split: what training recipes may sample (:class:`TrainDistribution`,
:data:`TRAIN`), what puts a cell outside it (:func:`held_out_reasons`) and the fixed
validation cells drawn from it (:func:`validation_cells`). The rule and the splits:
:mod:`agents.benchmark.splits`."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from abs_gym.errors import ConfigError
from abs_gym.params.surface import Surface, load_surface
from agents.benchmark.cell import (
    DEFAULT_TYRE_FILE,
    DEFAULT_VEHICLE_FILE,
    PAPER_SPEED_KMH,
    BenchCell,
    _file_name,
    cell_conditions,
)
from agents.cases import MANOEUVRES, SURFACES, TYRE_MODELS

#: the validation cells' reset seeds: VALIDATION_SEED + i
VALIDATION_SEED = 2000
#: the seed of the generator the validation cells' conditions are drawn with
VALIDATION_DRAW_SEED = 20251
#: number of validation cells
N_VALIDATION = 12
#: the other tyre files and vehicles recipes may train on (size and load variants of the defaults)
TRAIN_TYRE_FILES = ("pac2002_185_65R15.tir", "pac2002_215_60R16.tir", "pac2002_225_45R17.tir")
TRAIN_VEHICLE_FILES = ("bmw320i_laden.yaml",)


# ---- train: what recipes may sample -----------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class TrainDistribution:
    """What a training recipe may sample (the ``train`` split).

    ``tyre_models``, ``manoeuvres``: drawn uniformly; ``mu_range``: the friction coefficients
    (closed range; the named ``surfaces`` lie in it); ``speed_kmh``: the initial speeds (closed
    range); ``tyre_files`` / ``vehicle_files``: the plants (config file names); ``roads``,
    ``sensors``: the road profiles and wheel-speed sensors; ``faults``: whether faults may be
    injected (no). :meth:`env_options` gives the env constructor options of the distribution
    for a training config; :meth:`check_env_options` refuses options outside it."""

    tyre_models: tuple[str, ...] = TYRE_MODELS
    surfaces: tuple[str, ...] = SURFACES
    mu_range: tuple[float, float] = (0.2, 0.95)
    speed_kmh: tuple[float, float] = (40.0, 100.0)
    manoeuvres: tuple[str, ...] = MANOEUVRES
    tyre_files: tuple[str, ...] = (DEFAULT_TYRE_FILE, *TRAIN_TYRE_FILES)
    vehicle_files: tuple[str, ...] = (DEFAULT_VEHICLE_FILE, *TRAIN_VEHICLE_FILES)
    roads: tuple[str, ...] = ("flat", "A", "B")
    sensors: tuple[str, ...] = ("ideal", "tone_ring")
    faults: bool = False
    kinds: tuple[str, ...] = ("paper",)

    def __post_init__(self):
        for s in self.surfaces:
            mu = load_surface(s).mu
            if not self.mu_range[0] <= mu <= self.mu_range[1]:
                raise ConfigError(f"train surface {s!r} (mu {mu}) outside mu_range {self.mu_range}")

    def env_options(self, named_surfaces: bool = False) -> dict[str, Any]:
        """Env constructor options drawing episodes from this distribution: tyre models and
        manoeuvres uniformly, mu uniformly in ``mu_range`` (``named_surfaces``: uniformly from
        the named ``surfaces`` instead), the initial speed uniformly in ``speed_kmh`` [m/s]."""
        return {
            "tyre_model": list(self.tyre_models),
            "surface": list(self.surfaces) if named_surfaces else tuple(self.mu_range),
            "manoeuvre": list(self.manoeuvres),
            "speed": (self.speed_kmh[0] / 3.6, self.speed_kmh[1] / 3.6),
        }

    def check_env_options(self, options: Mapping[str, Any]) -> None:
        """ConfigError naming the option if the env (constructor) options ``options`` of a
        recipe can draw an episode outside this distribution (tyre file, vehicle, surface /
        mu, speed, manoeuvre, road, sensor, faults, suite). ``options["plants"]`` (a plant
        mixture, :class:`abs_gym.envs.mixture.PlantMixtureVecEnv`): every plant is checked
        with the common options."""
        o = dict(options)
        for plant in o.pop("plants", None) or ():  # a mixture: each plant
            self.check_env_options({**o, **dict(plant)})
        if _file_name(o.get("tyre"), DEFAULT_TYRE_FILE) not in self.tyre_files:
            raise ConfigError(f"train: tyre {o['tyre']!r} is not one of {self.tyre_files}")
        if _file_name(o.get("vehicle"), DEFAULT_VEHICLE_FILE) not in self.vehicle_files:
            raise ConfigError(f"train: vehicle {o['vehicle']!r} is not one of {self.vehicle_files}")
        from abs_gym.envs.options import parse_options, parse_roads

        if o.get("suite") is not None:
            raise ConfigError("train: a suite draws from cells outside the train split")
        if o.get("faults"):
            raise ConfigError("train: faults are held out (test_out kind 'fault')")
        sensor = o.get("sensor") or "ideal"
        kind = sensor if isinstance(sensor, str) else getattr(sensor, "kind", "?")
        if kind not in self.sensors:
            raise ConfigError(f"train: sensor {kind!r} is held out; train sensors: {self.sensors}")
        for r in parse_roads(o.get("road")):
            name = "flat" if r is None else r if isinstance(r, str) else "profile"
            if name not in self.roads:
                raise ConfigError(f"train: road {name!r} is held out; train roads: {self.roads}")
        opts = parse_options(
            o.get("tyre_model", "random"),
            o.get("surface", "random"),
            o.get("manoeuvre", "straight"),
            o.get("speed"),
        )
        for m in opts.manoeuvres:
            if m not in self.manoeuvres:
                raise ConfigError(f"train: manoeuvre {m!r} is not one of {self.manoeuvres}")
        mus = [s.mu for s in opts.surfaces] if opts.surfaces is not None else list(opts.mu_range)
        for mu in mus:
            if not self.contains_mu(mu):
                raise ConfigError(f"train: mu {mu:g} outside the train range {self.mu_range}")
        sp = opts.speed_range or (PAPER_SPEED_KMH / 3.6,) * 2
        for v in sp:
            if not self.contains_speed(v * 3.6):
                raise ConfigError(
                    f"train: speed {v * 3.6:.4g} km/h outside the train range {self.speed_kmh}"
                )

    def contains_mu(self, mu: float) -> bool:
        return self.mu_range[0] - 1e-9 <= mu <= self.mu_range[1] + 1e-9

    def contains_speed(self, kmh: float) -> bool:
        return self.speed_kmh[0] - 1e-6 <= kmh <= self.speed_kmh[1] + 1e-6

    def describe(self) -> dict[str, Any]:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in vars(self).items()}


#: the train split's distribution
TRAIN = TrainDistribution()


def held_out_reasons(cell: BenchCell, train: TrainDistribution = TRAIN) -> list[str]:
    """What puts ``cell`` outside ``train`` (empty: ``train`` can draw it)."""
    c = cell_conditions(cell)
    out = [f"kind {cell.kind}"] if cell.kind not in train.kinds else []
    # (condition, what train allows, how the reason names it), in the order of the reasons
    for key, allowed, name in (
        ("tyre_file", train.tyre_files, "tyre file"),
        ("vehicle_file", train.vehicle_files, "vehicle"),
        ("tyre_model", train.tyre_models, "tyre model"),
    ):
        if c[key] not in allowed:
            out.append(f"{name} {c[key]}")
    bad_mu = [m for m in c["mu"] if not train.contains_mu(m)]
    if bad_mu:
        out.append(f"mu {', '.join(f'{m:g}' for m in bad_mu)}")
    if not train.contains_speed(c["speed_kmh"]):
        out.append(f"speed {c['speed_kmh']:g} km/h")
    for key, allowed in (
        ("manoeuvre", train.manoeuvres),
        ("road", train.roads),
        ("sensor", train.sensors),
    ):
        if c[key] not in allowed:
            out.append(f"{key} {c[key]}")
    if c["faults"] and not train.faults:
        out.append("faults")
    return out


def validation_cells(train: TrainDistribution = TRAIN, n: int = N_VALIDATION) -> list[BenchCell]:
    """``n`` fixed cells drawn from ``train`` (generator seed :data:`VALIDATION_DRAW_SEED`;
    mu and speed rounded to 0.01 and 1 km/h), reset seeds ``VALIDATION_SEED + i``: for choosing
    a checkpoint or a shipped policy (never the test cells)."""
    rng = np.random.default_rng(VALIDATION_DRAW_SEED)
    out = []
    for i in range(n):
        u = rng.random(4)
        t = train.tyre_models[min(int(u[0] * len(train.tyre_models)), len(train.tyre_models) - 1)]
        lo, hi = train.mu_range
        mu = round(lo + (hi - lo) * u[1], 2)
        m = train.manoeuvres[min(int(u[2] * len(train.manoeuvres)), len(train.manoeuvres) - 1)]
        vlo, vhi = train.speed_kmh
        kmh = float(round(vlo + (vhi - vlo) * u[3]))
        surf = Surface.custom(mu, name=f"mu {mu:g}")
        out.append(
            BenchCell(
                "train",
                f"validation/{t}/mu {mu:g}/{m}/{kmh:g} km/h",
                "paper",
                {"tyre_model": t, "surface": surf, "manoeuvre": m, "speed": kmh / 3.6},
                seed=VALIDATION_SEED + i,
            )
        )
    return out
