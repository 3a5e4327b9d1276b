"""One sweep trial (:func:`run_trial`, a Ray Tune function trainable) and the sweep's
configuration (:class:`SweepConfig`, ``configs/sweep/*.yaml``): see :mod:`agents.sweep`.

Ray is imported inside :func:`run_trial` only; the configuration needs no Ray.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import resource
import shutil
import tempfile
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from abs_gym.errors import ConfigError
from abs_gym.params.loading import from_mapping, read_yaml, unknown_key_message
from agents.scores import cell_means, entry_score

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


def load_trial_config(data: Mapping, folder: Path):
    """Write the trial's raw train config to ``folder/train_config.yaml`` and load it strictly
    with the training entry point's loader."""
    from agents.config import load_train_config

    folder.mkdir(parents=True, exist_ok=True)
    f = folder / "train_config.yaml"
    f.write_text(yaml.safe_dump(dict(data), sort_keys=False))
    return load_train_config(f)


# ---- one trial ------------------------------------------------------------------------------


def _ckpt_steps(folder: Path) -> list[int]:
    out = []
    for p in folder.glob("model_*_steps.zip"):
        try:
            out.append(int(p.name[len("model_") : -len("_steps.zip")]))
        except ValueError:
            continue
    return sorted(out)


def _history(run_dir: Path) -> list[dict]:
    f = run_dir / "eval_history.jsonl"
    if not f.exists():
        return []
    out = []
    for line in f.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:  # a line being written
            break
    return out


def _best(hist: Sequence[dict]) -> dict:
    """The evaluation the run keeps in best/: the first with the lowest ``eval.criterion``
    score."""
    return min(hist, key=entry_score)


def _checkpoint_ready(run_dir: Path, cfg, n: int) -> dict | None:
    """Metrics of checkpoint ``n`` once it and the evaluation due at it are complete on disk
    (the CheckpointCallback writes the model and its VecNormalize statistics, then the Bosch
    evaluation callback appends to eval_history.jsonl and, on improvement, writes best/)."""
    ck = run_dir / "checkpoints"
    if (cfg.normalize_obs or cfg.normalize_reward) and not (
        ck / f"model_vecnormalize_{n}_steps.pkl"
    ).exists():
        return None
    hist = _history(run_dir)
    due = (n // cfg.eval.freq) * cfg.eval.freq
    idx = next((i for i, e in enumerate(hist) if e["num_timesteps"] >= due), None)
    if idx is None:
        return None
    entry = hist[idx]
    prev = min(hist[:idx], key=entry_score, default=None)
    if prev is None or entry_score(entry) < entry_score(prev):
        best = run_dir / "best" / "eval.json"
        try:
            if json.loads(best.read_text())["num_timesteps"] != entry["num_timesteps"]:
                return None
        except (OSError, ValueError, KeyError):
            return None
    return {
        "timesteps": int(n),
        "distance_vs_bosch": float(entry["distance_vs_bosch"]),
        "best_distance_vs_bosch": float(_best(hist[: idx + 1])["distance_vs_bosch"]),
    }


def _pack(run_dir: Path, dest: Path, files: Sequence[str], folders: Sequence[str]) -> Path:
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    for name in files:
        src = run_dir / name
        if src.exists():
            (dest / Path(name).parent).mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)
    for name in folders:
        if (run_dir / name).is_dir():
            shutil.copytree(run_dir / name, dest / name)
    return dest


def _unpack(src: Path, run_dir: Path) -> None:
    for p in src.rglob("*"):
        if p.is_file():
            target = run_dir / p.relative_to(src)
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(p, target)


def final_metrics(rows: Sequence[dict]) -> dict:
    """Test-table metrics of one run's final evaluation rows (scores.json): the learned
    policy's summed braking distance / Bosch's and the cells no longer than Bosch."""
    cells = cell_means(rows)
    learned, bosch = cells.get("learned", {}), cells.get("bosch", {})
    keys = [k for k in learned if k in bosch]
    d_l = sum(learned[k]["braking_distance_m"] for k in keys)
    d_b = sum(bosch[k]["braking_distance_m"] for k in keys)
    return {
        "test_distance_vs_bosch": d_l / d_b if d_b > 0 else math.nan,
        "test_cells_le_bosch": int(
            sum(learned[k]["braking_distance_m"] <= bosch[k]["braking_distance_m"] for k in keys)
        ),
        "test_cells": len(keys),
    }


def run_trial(config: dict, *, base: Mapping, sweep: Mapping) -> None:
    """Tune function trainable: one training run (see the module docstring).

    ``train()`` runs in a worker thread; this thread watches the run folder and reports each
    completed checkpoint (model + VecNormalize + policy_io.json + best/ + eval history) to
    Tune, and the final score table at the end. Restored trials copy the last reported
    checkpoint back into the run folder and continue with ``train(..., resume=...)``."""
    from ray import tune

    from agents.training import train

    sw = from_mapping(SweepConfig, sweep, where="sweep")
    t0, c0 = time.perf_counter(), time.process_time()
    run_dir = Path.cwd() / "run"
    cfg = load_trial_config(trial_train_data(base, sw, config), run_dir)
    resume = None
    loaded = tune.get_checkpoint()
    if loaded is not None:
        with loaded.as_directory() as d:
            _unpack(Path(d), run_dir)
        if (run_dir / "scores.json").exists():  # the final checkpoint: nothing left to do
            state = json.loads((run_dir / "trial_result.json").read_text())
            tune.report(state, checkpoint=loaded)
            return
        steps = _ckpt_steps(run_dir / "checkpoints")
        if steps:
            resume = run_dir / "checkpoints" / f"model_{steps[-1]}_steps.zip"
    outcome: dict[str, Any] = {}

    def work():
        try:
            outcome["summary"] = train(
                cfg,
                run_dir,
                resume=resume,
                progress_bar=False,
                final_episodes=int(sw.final_episodes),
                torch_threads=int(sw.torch_threads),
                # one-line progress messages; the score tables are in the run folder
                log=lambda s: None if "\n" in s else print(s, flush=True),
            )
        except BaseException as exc:  # noqa: BLE001 - re-raised in the trial thread
            outcome["error"] = exc

    worker = threading.Thread(target=work, name="train", daemon=True)
    worker.start()
    done = set(_ckpt_steps(run_dir / "checkpoints")) if resume is not None else set()
    tmp = Path(tempfile.mkdtemp(prefix="abs_gym_ckpt_"))  # outside the synced trial folder
    staged: list[tuple[dict, Path]] = []
    lock = threading.Lock()

    def snapshots():
        """Copy each checkpoint out as soon as it is complete (the run folder moves on while
        Tune consumes a report): model + VecNormalize of step n, the evaluation history up to
        n and best/ as it was at n (a snapshot whose best/ is already newer is dropped)."""
        while True:
            alive = worker.is_alive()
            for n in _ckpt_steps(run_dir / "checkpoints"):
                if n in done:
                    continue
                m = _checkpoint_ready(run_dir, cfg, n)
                if m is None:
                    if alive:
                        break  # wait for this one before later ones
                    done.add(n)
                    continue
                done.add(n)
                files = [
                    f"checkpoints/model_{n}_steps.zip",
                    f"checkpoints/model_vecnormalize_{n}_steps.pkl",
                    "checkpoints/policy_io.json",
                    "config.yaml",
                ]
                ck = _pack(run_dir, tmp / f"ckpt_{n}", files, ["best"])
                hist = [e for e in _history(run_dir) if e["num_timesteps"] <= n]
                (ck / "eval_history.jsonl").write_text("".join(json.dumps(e) + "\n" for e in hist))
                best = ck / "best" / "eval.json"
                if best.exists() and json.loads(best.read_text())["num_timesteps"] > n:
                    shutil.rmtree(ck, ignore_errors=True)
                    continue
                with lock:
                    staged.append((m, ck))
            if not alive:
                return
            time.sleep(0.2)

    snapper = threading.Thread(target=snapshots, name="snapshots", daemon=True)
    snapper.start()
    while True:
        alive = snapper.is_alive()
        with lock:
            batch, staged[:] = list(staged), []
        if batch:  # report the newest; older ones Tune would not keep anyway
            for _, ck in batch[:-1]:
                shutil.rmtree(ck, ignore_errors=True)
            m, ck = batch[-1]
            tune.report(m, checkpoint=tune.Checkpoint.from_directory(str(ck)))
            shutil.rmtree(ck, ignore_errors=True)
        elif not alive:
            break
        else:
            time.sleep(0.5)
    if "error" in outcome:
        raise outcome["error"]
    summary = outcome["summary"]
    if summary.get("interrupted"):
        raise RuntimeError("training was interrupted")
    rows = json.loads((run_dir / "scores.json").read_text())
    hist = _history(run_dir)
    result = {
        "timesteps": int(summary["num_timesteps"]),
        "distance_vs_bosch": float(hist[-1]["distance_vs_bosch"]) if hist else math.nan,
        "best_distance_vs_bosch": float(_best(hist)["distance_vs_bosch"]) if hist else math.nan,
        **final_metrics(rows),
        "cpu_s": time.process_time() - c0,
        "wall_s": time.perf_counter() - t0,
        "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "seed": int(cfg.seed),
        "resumed": resume is not None,
    }
    (run_dir / "trial_result.json").write_text(json.dumps(result, indent=1))
    files = ["scores.json", "scores.md", "scores.csv", "summary.json", "eval_history.jsonl"]
    files += ["config.yaml", "trial_result.json", "train_config.yaml"]
    ck = _pack(run_dir, tmp / "final", files, ["best", "final"])
    tune.report(result, checkpoint=tune.Checkpoint.from_directory(str(ck)))
    shutil.rmtree(tmp, ignore_errors=True)
