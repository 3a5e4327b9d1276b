"""The configuration of a sweep (:class:`SweepConfig`, ``configs/sweep/*.yaml``) and of its
trials' training runs (:func:`trial_train_data`): see :mod:`agents.sweep`. No Ray needed."""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from abs_gym.errors import ConfigError
from abs_gym.params.loading import from_mapping, read_yaml, unknown_key_message

SEARCH_ALGORITHMS = ("optuna",)
DISTRIBUTIONS = ("uniform", "loguniform", "randint", "choice")
#: metrics a trial reports (``best_distance_vs_bosch`` etc. at every checkpoint, ``test_*``
#: and the costs once at the end)
TRIAL_METRICS = (
    "timesteps",
    "distance_vs_bosch",
    "best_distance_vs_bosch",
    "test_distance_vs_bosch",
    "test_cells_le_bosch",
    "test_cells",
    "cpu_s",
    "wall_s",
    "maxrss_mb",
)
_RESERVED = ("seed", "train_set", "__trial_index__")


# ---- configuration --------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SearchConfig:
    """A search over ``space`` with Optuna (Ray Tune's ``OptunaSearch``, TPE sampler)."""

    metric: str = "best_distance_vs_bosch"
    mode: str = "min"
    num_samples: int = 8
    space: Mapping = dataclasses.field(default_factory=dict)
    algorithm: str = "optuna"
    seed: int = 0  # of the Optuna sampler

    def __post_init__(self):
        if self.algorithm not in SEARCH_ALGORITHMS:
            raise ConfigError(
                unknown_key_message(self.algorithm, SEARCH_ALGORITHMS, "search.algorithm")
            )
        if self.mode not in ("min", "max"):
            raise ConfigError(f"search.mode must be 'min' or 'max', got {self.mode!r}")
        if self.metric not in TRIAL_METRICS:
            raise ConfigError(unknown_key_message(self.metric, TRIAL_METRICS, "search.metric"))
        if int(self.num_samples) < 1:
            raise ConfigError("search.num_samples must be >= 1")
        if not self.space:
            raise ConfigError("search.space is empty: give at least one dotted key")
        for key, spec in self.space.items():
            _check_distribution(key, spec)


def _check_distribution(key: str, spec: Any) -> None:
    where = f"search.space.{key}"
    if not isinstance(spec, Mapping) or len(spec) != 1:
        raise ConfigError(
            f"{where}: give one of {', '.join(DISTRIBUTIONS)}, e.g. {{uniform: [lo, hi]}}"
        )
    ((kind, args),) = spec.items()
    if kind not in DISTRIBUTIONS:
        raise ConfigError(unknown_key_message(kind, DISTRIBUTIONS, where))
    if kind == "choice":
        if not isinstance(args, (list, tuple)) or not args:
            raise ConfigError(f"{where}: choice needs a non-empty list")
        return
    if not (isinstance(args, (list, tuple)) and len(args) == 2 and args[0] < args[1]):
        raise ConfigError(f"{where}: {kind} needs [lo, hi] with lo < hi, got {args!r}")
    if kind == "loguniform" and not args[0] > 0:
        raise ConfigError(f"{where}: loguniform needs lo > 0, got {args[0]!r}")


@dataclasses.dataclass(frozen=True)
class SweepConfig:
    name: str
    train_config: str = "train/default.yaml"
    overrides: Mapping = dataclasses.field(default_factory=dict)
    seeds: tuple = (0,)
    grid: Mapping = dataclasses.field(default_factory=dict)
    train_sets: tuple = ()
    search: Mapping | None = None
    resources_per_trial: Mapping = dataclasses.field(default_factory=lambda: {"cpu": 1})
    max_concurrent_trials: int | None = None
    final_episodes: int = 1
    keep_checkpoints: int = 2
    torch_threads: int = 1

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name or "/" in self.name:
            raise ConfigError(f"name must be a folder name, got {self.name!r}")
        seeds = list(self.seeds)
        if not seeds or not all(isinstance(s, int) for s in seeds) or len(set(seeds)) != len(seeds):
            raise ConfigError(f"seeds must be distinct integers, got {self.seeds!r}")
        for key, vals in self.grid.items():
            if key in _RESERVED:
                raise ConfigError(f"grid.{key}: use the sweep's 'seeds' / 'train_sets'")
            if not isinstance(vals, (list, tuple)) or not vals:
                raise ConfigError(f"grid.{key}: give a non-empty list of values")
        names = []
        for i, ts in enumerate(self.train_sets):
            if not isinstance(ts, Mapping) or not isinstance(ts.get("name"), str):
                raise ConfigError(f"train_sets[{i}]: a mapping with a 'name' and dotted keys")
            names.append(ts["name"])
        if len(set(names)) != len(names):
            raise ConfigError(f"train_sets: names must be distinct, got {names}")
        if self.search is not None:
            object.__setattr__(
                self, "search", from_mapping(SearchConfig, self.search, where="search")
            )
            if self.grid or len(self.train_sets) > 1:
                raise ConfigError(
                    "search: a search algorithm cannot be combined with a grid or several "
                    "train_sets (put the values into search.space as a choice)"
                )
        bad = set(self.resources_per_trial) - {"cpu", "gpu", "memory"}
        if bad:
            raise ConfigError(
                unknown_key_message(sorted(bad)[0], ("cpu", "gpu", "memory"), "resources_per_trial")
            )
        if not float(self.resources_per_trial.get("cpu", 1)) > 0:
            raise ConfigError("resources_per_trial.cpu must be positive")
        if self.max_concurrent_trials is not None and int(self.max_concurrent_trials) < 1:
            raise ConfigError("max_concurrent_trials must be >= 1 or null")
        if int(self.final_episodes) < 1 or int(self.keep_checkpoints) < 1:
            raise ConfigError("final_episodes and keep_checkpoints must be >= 1")

    @property
    def n_variants(self) -> int:
        if self.search is not None:
            return int(self.search.num_samples)
        n = max(1, len(self.train_sets))
        for vals in self.grid.values():
            n *= len(vals)
        return n

    @property
    def n_trials(self) -> int:
        return self.n_variants * len(self.seeds)


def load_sweep_config(path: str | Path) -> SweepConfig:
    """Read a sweep YAML strictly (unknown keys name the closest valid key)."""
    data = read_yaml(path)
    return from_mapping(SweepConfig, data, where=str(path))


def train_config_file(sweep: SweepConfig, sweep_file: str | Path | None = None) -> Path:
    """The train YAML of a sweep: as given (absolute, relative to the working directory or to
    the sweep file's folder), else relative to the package's configs/ folder."""
    from abs_gym._paths import config_dir

    p = Path(sweep.train_config)
    candidates = [p]
    if sweep_file is not None and not p.is_absolute():
        candidates.append(Path(sweep_file).parent / p)
    candidates.append(config_dir() / p)
    for c in candidates:
        if c.is_file():
            return c.resolve()
    raise ConfigError(
        f"train_config {sweep.train_config!r} not found (tried {', '.join(map(str, candidates))})"
    )


def set_dotted(data: dict, key: str, value: Any) -> None:
    """``data["a"]["b"] = value`` for ``key = "a.b"`` (missing levels are created: the strict
    train-config loader then rejects a misspelt key, naming the closest valid one)."""
    parts = key.split(".")
    d = data
    for p in parts[:-1]:
        nxt = d.get(p)
        if nxt is None:
            nxt = d[p] = {}
        elif not isinstance(nxt, dict):
            raise ConfigError(f"{key}: {p!r} is not a mapping in the train config")
        d = nxt
    d[parts[-1]] = copy.deepcopy(value)


def trial_train_data(base: Mapping, sweep: SweepConfig, params: Mapping[str, Any]) -> dict:
    """The raw train-config mapping of one trial: ``base`` + sweep overrides + the trial's
    training set + its grid/search values + its seed."""
    data = copy.deepcopy(dict(base))
    for k, v in sweep.overrides.items():
        set_dotted(data, k, v)
    ts_name = params.get("train_set")
    if ts_name is not None:
        ts = next((t for t in sweep.train_sets if t["name"] == ts_name), None)
        if ts is None:
            raise ConfigError(f"unknown train set {ts_name!r}")
        for k, v in ts.items():
            if k != "name":
                set_dotted(data, k, v)
    for k, v in params.items():
        if k not in _RESERVED:
            set_dotted(data, k, v)
    data["seed"] = int(trial_seed(sweep, params))
    # a trial is one core's work, and its checkpoint reports follow the evaluations in step
    # (the same rows as a background evaluation: agents.background)
    set_dotted(data, "eval.background", False)
    return data


def trial_seed(sweep: SweepConfig, params: Mapping[str, Any]) -> int:
    if "seed" in params:
        return int(params["seed"])
    return int(sweep.seeds[int(params.get("__trial_index__", 0)) % len(sweep.seeds)])
