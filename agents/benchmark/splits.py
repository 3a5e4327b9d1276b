"""The benchmark's splits: named cells with fixed seeds, and what recipes may train on.

A :class:`BenchCell` is one episode: the env's constructor options (plant: tyre file, vehicle,
sensors, ...) on top of a policy's own saved env options, the ``reset(options=...)`` of the
episode and its seed. Every cell is built from :data:`abs_gym.envs.PLANT_ID` (the current
plant with no task defaults), as :func:`agents.evaluate.make_eval_env` builds its envs.

* ``train``: what training recipes may sample, :data:`TRAIN` (a :class:`TrainDistribution`:
  the default tyre file and three more sizes of it (185/65R15, 215/60R16, 225/45R17,
  configs/tyre/, scripts/derive_tyre_sizes.py), the default car and its laden variant
  (configs/vehicle/bmw320i_laden.yaml, scripts/derive_vehicle_variants.py), the three
  transient tyre models, friction mu in [0.2, 0.95] -- the paper's snow, wet and dry and
  anything between --, 40-100 km/h, the straight stop and the 20 deg turn, flat roads and
  ISO 8608 classes A and B, ideal and tone-ring wheel-speed sensors, no faults), and its fixed
  ``validation`` cells drawn from it (:func:`validation_cells`, seeds 2000 + i): choose a
  checkpoint or a shipped policy by these, never by the test cells.
* ``test_in``: the paper's 18 cells (3 tyre models x dry / wet / snow x straight / turn,
  70 km/h, flat road, ideal sensors), seed 1000 (the final table of ``python train.py``).
* ``test_out``: held-out conditions no recipe may train on (:func:`test_out_cells`, 34 cells,
  seeds 3000 + i), one kind each: ``tyre_size`` (the 205/60R15 and 255/40R18 size variants of
  the default tyre, configs/tyre/, scripts/derive_tyre_sizes.py; the ECU calibrated as the
  package calibrates it for the fitted tyre, and two cells with the ECU kept at the default
  tyre's 0.334 m), ``vehicle`` (the Ford Escort,
  configs/vehicle/ford_escort.yaml), ``mu_speed`` (ice mu 0.15, mu 1.1, 30, 110 and 120 km/h),
  ``rough_road`` (ISO 8608 class C and D roads with the tone-ring wheel-speed sensors),
  ``mu_jump`` and ``split_mu`` (the UN R13-H runs), ``fault`` (sensor, valve and pump faults).
  :func:`held_out_reasons` names, per cell, what puts it outside :data:`TRAIN`;
  ``tests/test_benchmark_splits.py`` checks that every ``test_out`` cell has a reason and that
  the train distribution and the validation cells share none of test_out's tyre files,
  vehicles, kinds, mu or speed values.

The rule: a recipe samples from :data:`TRAIN` only (its env options inside
:meth:`TrainDistribution.check_env_options`), and chooses by the validation cells; the
``test_in`` and ``test_out`` cells only score the result.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from abs_gym.errors import ConfigError
from abs_gym.params.surface import Surface, load_surface
from agents.cases import MANOEUVRES, SURFACES, TYRE_MODELS, Case

SPLITS = ("train", "test_in", "test_out")
#: the reset seed of the test_in cells (that of ``python train.py``'s final table)
TEST_IN_SEED = 1000
#: the validation cells' reset seeds: VALIDATION_SEED + i
VALIDATION_SEED = 2000
#: the seed of the generator the validation cells' conditions are drawn with
VALIDATION_DRAW_SEED = 20251
#: number of validation cells
N_VALIDATION = 12
#: the test_out cells' reset seeds: TEST_OUT_SEED + i (i: the cell's index in the split)
TEST_OUT_SEED = 3000

#: the default tyre and car (abs_gym's defaults): the only ones recipes may train on
DEFAULT_TYRE_FILE = "pac2002_235_60R16.tir"
DEFAULT_VEHICLE_FILE = "bmw320i.yaml"
#: the other tyre files and vehicles recipes may train on (size and load variants of the defaults)
TRAIN_TYRE_FILES = ("pac2002_185_65R15.tir", "pac2002_215_60R16.tir", "pac2002_225_45R17.tir")
TRAIN_VEHICLE_FILES = ("bmw320i_laden.yaml",)
#: held-out tyre files (configs/tyre/, scripts/derive_tyre_sizes.py) and vehicles
TEST_OUT_TYRE_FILES = ("pac2002_205_60R15.tir", "pac2002_255_40R18.tir")
TEST_OUT_VEHICLE_FILES = ("ford_escort.yaml",)
#: the kinds of condition of the test_out split (docs/benchmark.md)
TEST_OUT_KINDS = ("tyre_size", "vehicle", "mu_speed", "rough_road", "mu_jump", "split_mu", "fault")
#: the ECU rolling radius [m] of the default tyre, kept in the "tyre change" cells
UNCALIBRATED_R_NOMINAL = 0.334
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


# ---- test_in, test_out ------------------------------------------------------------------------


def test_in_cells() -> list[BenchCell]:
    """The paper's 18 cells at 70 km/h, seed :data:`TEST_IN_SEED`."""
    return [
        BenchCell(
            "test_in",
            f"{t}/{s}/{m}",
            "paper",
            {"tyre_model": t, "surface": s, "manoeuvre": m},
        )
        for t in TYRE_MODELS
        for s in SURFACES
        for m in MANOEUVRES
    ]


test_in_cells.__test__ = False  # not a pytest test (its name starts with "test")

CM, MS, SS = "contact_mass", "modified_string", "stretched_string"


def _tyre_path(name: str) -> str:
    from abs_gym._paths import config_path

    return str(config_path("tyre", name))


def _vehicle_path(name: str) -> str:
    from abs_gym._paths import config_path

    return str(config_path("vehicle", name))


def _test_out_specs() -> list[tuple[str, str, dict, dict]]:
    """(kind, label, reset options, env kwargs) of the test_out cells, in order."""
    specs: list[tuple[str, str, dict, dict]] = []
    # tyre_size: the size variants of the default tyre (ECU calibration unchanged: the
    # package's own, as for every cell)
    for tir, size in zip(TEST_OUT_TYRE_FILES, ("205/60R15", "255/40R18"), strict=True):
        for t, s, m in ((CM, "dry", "straight"), (CM, "wet", "straight"),
                        (SS, "snow", "straight"), (MS, "dry", "turn")):  # fmt: skip
            specs.append(
                (
                    "tyre_size",
                    f"tyre {size}/{t}/{s}/{m}",
                    {"tyre_model": t, "surface": s, "manoeuvre": m},
                    {"tyre": _tyre_path(tir)},
                )
            )
    # vehicle: the Ford Escort (CommonRoad vehicle1) with the default tyre
    for t, s, m in ((CM, "dry", "straight"), (MS, "wet", "straight"),
                    (SS, "snow", "straight"), (CM, "wet", "turn")):  # fmt: skip
        specs.append(
            (
                "vehicle",
                f"ford escort/{t}/{s}/{m}",
                {"tyre_model": t, "surface": s, "manoeuvre": m},
                {"vehicle": _vehicle_path(TEST_OUT_VEHICLE_FILES[0])},
            )
        )
    # mu_speed: friction and initial speeds outside the train ranges
    ice = Surface.custom(0.15, name="ice mu 0.15")
    high = Surface.custom(1.1, name="mu 1.1")
    for t, surf, m, kmh in ((CM, ice, "straight", 50.0), (MS, ice, "turn", 50.0),
                            (CM, high, "straight", 120.0), (SS, high, "turn", 120.0),
                            (CM, "dry", "straight", 30.0), (MS, "wet", "straight", 110.0)):  # fmt: skip
        name = surf if isinstance(surf, str) else surf.name
        specs.append(
            (
                "mu_speed",
                f"{t}/{name}/{m}/{kmh:g} km/h",
                {"tyre_model": t, "surface": surf, "manoeuvre": m, "speed": kmh / 3.6},
                {},
            )
        )
    # rough_road: ISO 8608 roads (a new profile per seed; the seed is fixed) with tone rings
    for t, s, m, road in ((CM, "dry", "straight", "C"), (MS, "wet", "turn", "C"),
                          (SS, "snow", "straight", "C"), (CM, "dry", "straight", "D")):  # fmt: skip
        specs.append(
            (
                "rough_road",
                f"{t}/{s} road {road}, tone ring/{m}",
                {"tyre_model": t, "surface": s, "manoeuvre": m, "road": road,
                 "sensor": "tone_ring"},
                {},
            )
        )  # fmt: skip
    # mu_jump, split_mu: the UN R13-H runs (their own friction maps and speeds)
    for t, run in ((CM, "mu_jump_high_low/jump_hl_40kmh"), (SS, "mu_jump_high_low/jump_hl_high_speed"),
                   (CM, "mu_jump_low_high")):  # fmt: skip
        specs.append(("mu_jump", f"{t}/{run}", {"tyre_model": t, "manoeuvre": run}, {}))
    for t in (CM, MS):
        specs.append(("split_mu", f"{t}/split_mu", {"tyre_model": t, "manoeuvre": "split_mu"}, {}))
    # fault: sensor, valve and pump faults (docs/sensors.md)
    for t, s, fault in (
        (CM, "dry", {"kind": "sensor_dropout", "wheel": "FL", "t_start": 0.3}),
        (CM, "wet", {"kind": "sensor_stuck", "wheel": "RR", "t_start": 0.5}),
        (MS, "dry", {"kind": "inlet_stuck", "wheel": "FR", "position": "closed"}),
        (SS, "wet", {"kind": "outlet_stuck", "wheel": "RL", "position": "closed"}),
        (CM, "snow", {"kind": "pump_weak", "wheel": "FL", "factor": 0.3}),
    ):
        specs.append(
            (
                "fault",
                f"{t}/{s}/straight/{fault['kind']} {fault['wheel']}",
                {"tyre_model": t, "surface": s, "manoeuvre": "straight", "faults": [fault]},
                {},
            )
        )
    # tyre_size, continued (appended, so the seeds above stay): the 205/60R15 with the ECU kept
    # at the default tyre's rolling radius (0.334 m), a tyre change the ECU was not told about,
    # whatever calibration the package applies to the fitted tyre
    from abs_gym.params.sensors import SensorParams

    for s in ("dry", "wet"):
        specs.append(
            (
                "tyre_size",
                f"tyre 205/60R15, ECU 0.334 m/{CM}/{s}/straight",
                {"tyre_model": CM, "surface": s, "manoeuvre": "straight"},
                {"tyre": _tyre_path(TEST_OUT_TYRE_FILES[0]),
                 "sensor": SensorParams(kind="ideal", r_nominal=UNCALIBRATED_R_NOMINAL)},
            )
        )  # fmt: skip
    return specs


def test_out_cells() -> list[BenchCell]:
    """The held-out cells (module docstring), seeds ``TEST_OUT_SEED + i``."""
    return [
        BenchCell("test_out", label, kind, opts, kw, TEST_OUT_SEED + i)
        for i, (kind, label, opts, kw) in enumerate(_test_out_specs())
    ]


test_out_cells.__test__ = False


def split_cells(name: str) -> list[BenchCell]:
    """The cells of split ``name`` (``train``: its validation cells)."""
    if name == "test_in":
        return test_in_cells()
    if name == "test_out":
        return test_out_cells()
    if name == "train":
        return validation_cells()
    raise ConfigError(f"unknown split {name!r}; valid: {', '.join(SPLITS)}")


def parse_splits(value: str | list[str]) -> list[str]:
    """``"test_in,test_out"`` (or a list) -> split names, checked."""
    names = [v.strip() for v in value.split(",")] if isinstance(value, str) else list(value)
    names = [n for n in names if n]
    if not names:
        raise ConfigError(f"no split given; valid: {', '.join(SPLITS)}")
    for n in names:
        if n not in SPLITS:
            raise ConfigError(f"unknown split {n!r}; valid: {', '.join(SPLITS)}")
    return names
