"""Sweeps of training runs on Ray Tune: seeds, hyperparameter grids, Optuna search, training sets.

    python -m agents.sweep --config configs/sweep/seeds.yaml --out runs/sweeps
    python -m agents.sweep --config configs/sweep/seeds.yaml --out runs/sweeps --resume
    python -m agents.sweep --config configs/sweep/seeds.yaml --out runs/sweeps --address auto
    python -m agents.sweep --config configs/sweep/seeds.yaml --out runs/sweeps --aggregate-only

Needs the optional extra ``pip install -e ".[ray]"`` (Ray Tune and Optuna). Every trial is one
training run of ``train.py`` (:func:`agents.training.train` on the configuration
:func:`agents.training.load_train_config` loads), in its own Tune trial folder
``<out>/<name>/<trial>/run/`` with the run folder's usual content (config.yaml, checkpoints/,
best/, final/, scores.md/csv/json, summary.json). Each checkpoint the run writes is reported to
Tune together with the latest periodic evaluation (validation episodes), so an interrupted sweep
continues every unfinished trial from its last checkpoint (``--resume``: Tune's
``Tuner.restore``). At the end the final score tables of all trials are aggregated into one
table per variant (a variant = one configuration, i.e. everything but the seed): braking
distance per tyre model x surface x manoeuvre, mean ± standard deviation over the seeds, next to
Bosch and the ideal-slip oracle (``<out>/<name>/summary.md``, ``.csv``, ``.json``, ``.png``).

By default the command starts a local Ray with the machine's cores (``--num-cpus``); with
``--address auto`` (a running cluster this node belongs to) or ``--address ray://host:10001``
(Ray Client) the same sweep runs on a cluster; ``--out`` may then be shared storage
(NFS path or a ``s3://``/``gs://`` URI: Tune's ``storage_path``). Scaling: docs/scaling.md.

The sweep YAML (``configs/sweep/``), loaded strictly like every config of the package::

    name: seeds                          # experiment folder under --out
    train_config: train/published.yaml   # a path, or relative to the package's configs/
    overrides: {env.extra.parallel: false}   # dotted keys of the train config, every trial
    seeds: [0, 1, 2]                     # training seeds (grid; with a search: repeats)
    grid: {hyperparams.ppo.learning_rate: [1.0e-4, 3.0e-4]}   # cross product (grid search)
    train_sets:                          # named training sets (tyre model / surface / ...)
      - {name: cm_dry, env.tyre_model: contact_mass, env.surface: dry}
    search:                              # Optuna via Ray Tune's OptunaSearch (no grid then)
      metric: best_distance_vs_bosch     # reported by every trial (validation episodes)
      mode: min
      num_samples: 8                     # configurations (each run once per seed)
      space: {hyperparams.ppo.learning_rate: {loguniform: [1.0e-4, 1.0e-3]}}
    resources_per_trial: {cpu: 1}        # Tune resources of one trial
    max_concurrent_trials: null
    final_episodes: 1                    # episodes per cell of each run's final table

The training seeds of a sweep are its ``seeds``; the final table of every run is on the
benchmark's test episodes (seed 1000, :func:`agents.evaluate.benchmark_suite`) and the periodic
evaluation that picks ``best/`` and feeds the search on validation episodes (``eval.seed`` of the
train config, 10000 by default): three disjoint sets of seeds.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import os
import shutil
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from abs_gym._png import save_png
from abs_gym.errors import ConfigError
from abs_gym.params.loading import read_yaml
from agents.scores import seed_table
from agents.sweep_config import (
    DISTRIBUTIONS,
    SEARCH_ALGORITHMS,
    TRIAL_METRICS,
    SearchConfig,
    SweepConfig,
    load_sweep_config,
    set_dotted,
    train_config_file,
    trial_seed,
    trial_train_data,
)
from agents.sweep_trial import load_trial_config, run_trial

__all__ = [
    "DISTRIBUTIONS",
    "SEARCH_ALGORITHMS",
    "TRIAL_METRICS",
    "SearchConfig",
    "SweepConfig",
    "aggregate",
    "load_sweep_config",
    "main",
    "run_trial",
    "seed_table",
    "set_dotted",
    "train_config_file",
    "trial_seed",
    "trial_train_data",
    "validate",
]

_INSTALL_HINT = 'Ray Tune is not installed: pip install -e ".[ray]" (docs/scaling.md)'


def _example_params(sweep: SweepConfig) -> list[dict]:
    """Parameter sets that touch every value of the sweep (for validation before launch)."""
    out: list[dict] = [{"seed": s} for s in sweep.seeds]
    for ts in sweep.train_sets:
        out.append({"seed": sweep.seeds[0], "train_set": ts["name"]})
    for k, vals in sweep.grid.items():
        out += [{"seed": sweep.seeds[0], k: v} for v in vals]
    if sweep.search is not None:
        for k, spec in sweep.search.space.items():
            ((kind, args),) = spec.items()
            vals = list(args) if kind == "choice" else [args[0], args[1]]
            if kind == "randint":
                vals = [int(args[0]), int(args[1]) - 1]
            out += [{"seed": sweep.seeds[0], k: v} for v in vals]
    return out


def validate(sweep: SweepConfig, base: Mapping, scratch: Path) -> None:
    """Build every train config the sweep can produce once (strict loader): a misspelt key or
    a bad value fails here, before any trial starts."""
    from agents.algos import build_hyperparams

    for params in _example_params(sweep):
        try:
            cfg = load_trial_config(trial_train_data(base, sweep, params), scratch)
            build_hyperparams(cfg.algo, cfg.hyperparams)  # keys checked against SB3's constructor
        except ConfigError as exc:
            raise ConfigError(f"sweep value {params}: {exc}") from exc
    shutil.rmtree(scratch, ignore_errors=True)


# ---- aggregation ----------------------------------------------------------------------------


def variant_of(params: Mapping[str, Any]) -> str:
    """A readable label of a trial's configuration without the seed."""
    items = [(k, v) for k, v in sorted(params.items()) if k not in ("seed", "__trial_index__")]
    if not items:
        return "base"
    return ", ".join(f"{k}={_fmt(v)}" for k, v in items)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def aggregate(trials: Sequence[dict], out: Path, title: str = "") -> dict:
    """One table per variant over its seeds (see :func:`seed_table`), written to
    ``out/summary.{md,json,csv}`` and ``out/summary.png``. ``trials``: dicts with ``params``
    (the Tune config), ``seed``, ``rows`` (scores.json) and ``metrics`` (the last report)."""
    out.mkdir(parents=True, exist_ok=True)
    groups: dict[str, list[dict]] = {}
    for t in trials:
        groups.setdefault(variant_of(t["params"]), []).append(t)
    parts = [f"# {title}\n" if title else ""]
    result: dict[str, Any] = {"variants": {}}
    csv_rows = []
    for label, ts in groups.items():
        ts = sorted(ts, key=lambda t: t["seed"])
        tab = seed_table([t["rows"] for t in ts])
        seeds = [t["seed"] for t in ts]
        cost = _costs([t["metrics"] for t in ts])
        parts.append(
            f"## {label}\n\ntraining seeds {', '.join(map(str, seeds))} ({len(ts)} runs); "
            f"test episodes: benchmark seed 1000 at 70 km/h; {cost['text']}\n\n{tab['markdown']}\n"
        )
        tab.pop("markdown")
        result["variants"][label] = {"seeds": seeds, "costs": cost, **tab}
        for c in tab["cells"]:
            csv_rows.append({"variant": label, **{k: v for k, v in c.items() if k != "per_seed_m"}})
    (out / "summary.md").write_text("\n".join(parts))
    (out / "summary.json").write_text(json.dumps(result, indent=1))
    if csv_rows:
        import csv

        with open(out / "summary.csv", "w", newline="") as f:
            names = list(dict.fromkeys(k for r in csv_rows for k in r))
            w = csv.DictWriter(f, fieldnames=names)
            w.writeheader()
            w.writerows(csv_rows)
    plot_summary(result, out / "summary.png", title)
    return result


def _costs(metrics: Sequence[Mapping]) -> dict:
    vals = {k: [float(m[k]) for m in metrics if k in m] for k in ("cpu_s", "wall_s", "maxrss_mb")}
    d = {k: (min(v), max(v)) for k, v in vals.items() if v}
    text = ""
    if len(d) == 3:
        text = (
            f"per trial wall {d['wall_s'][0]:.0f}-{d['wall_s'][1]:.0f} s, "
            f"CPU {d['cpu_s'][0]:.0f}-{d['cpu_s'][1]:.0f} s, "
            f"peak RSS {d['maxrss_mb'][0]:.0f}-{d['maxrss_mb'][1]:.0f} MB"
        )
    return {"range": d, "text": text}


def plot_summary(result: Mapping, path: Path, title: str = "") -> None:
    """Learned / Bosch braking distance per cell, seed mean with min-max bars, one series
    per variant; the oracle / Bosch as grey crosses."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    variants = result["variants"]
    if not variants:
        return
    fig, ax = plt.subplots(figsize=(11, 4))
    first = next(iter(variants.values()))["cells"]
    x = np.arange(len(first))
    w = 0.8 / len(variants)
    for i, (label, v) in enumerate(variants.items()):
        cells = v["cells"]
        b = np.array([c["bosch_m"] for c in cells])
        mean = np.array([c["learned_mean_m"] for c in cells]) / b
        lo = mean - np.array([c["learned_min_m"] for c in cells]) / b
        hi = np.array([c["learned_max_m"] for c in cells]) / b - mean
        ax.errorbar(
            x + (i - (len(variants) - 1) / 2) * w,
            mean,
            yerr=[lo, hi],
            fmt="o",
            ms=4,
            capsize=2,
            label=f"{label} ({v['n_runs']} seeds)",
        )
    ob = np.array([c["oracle_m"] / c["bosch_m"] for c in first])
    ax.plot(x, ob, "x", color="grey", label="ideal-slip oracle")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(
        x,
        [f"{c['tyre_model'].split('_')[0]}\n{c['surface']}\n{c['manoeuvre']}" for c in first],
        fontsize=7,
    )
    ax.set_ylabel("braking distance / Bosch")
    ax.set_title(title or "sweep")
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_png(fig, path, 110)
    plt.close(fig)


def collect(result_grid) -> list[dict]:
    """Trials of a Tune ResultGrid with their final score tables (from the final checkpoint)."""
    trials = []
    for res in result_grid:
        if res.error is not None or res.checkpoint is None:
            continue
        with res.checkpoint.as_directory() as d:
            f = Path(d) / "scores.json"
            if not f.exists():
                continue
            rows = json.loads(f.read_text())
        params = {k: v for k, v in res.config.items() if not k.startswith("_")}
        trials.append(
            {
                "params": params,
                "seed": _seed_of(res.config, res.metrics),
                "rows": rows,
                "metrics": dict(res.metrics or {}),
                "path": str(res.path),
            }
        )
    return trials


def _seed_of(config: Mapping, metrics: Mapping | None) -> int:
    if metrics and "seed" in metrics:
        return int(metrics["seed"])
    return int(config.get("seed", config.get("__trial_index__", 0)))


# ---- driver ---------------------------------------------------------------------------------


def param_space(sweep: SweepConfig) -> dict:
    from ray import tune

    if sweep.search is not None:
        space = {}
        for k, spec in sweep.search.space.items():
            ((kind, args),) = spec.items()
            if kind == "choice":
                space[k] = tune.choice(list(args))
            elif kind == "randint":
                space[k] = tune.randint(int(args[0]), int(args[1]))
            else:
                space[k] = getattr(tune, kind)(float(args[0]), float(args[1]))
        if len(sweep.train_sets) == 1:
            space["train_set"] = sweep.train_sets[0]["name"]
        return space
    space: dict[str, Any] = {"seed": tune.grid_search(list(sweep.seeds))}
    if sweep.train_sets:
        space["train_set"] = tune.grid_search([t["name"] for t in sweep.train_sets])
    for k, vals in sweep.grid.items():
        space[k] = tune.grid_search(list(vals))
    return space


def _trial_dirname(trial, seeds: Sequence[int] = ()) -> str:
    """``<trial id>_seed<S>[_<variant>]``; with a search the seed comes from the repeat index."""
    cfg = trial.config
    label = variant_of({k: v for k, v in cfg.items() if k != "__trial_index__"})
    if "seed" in cfg:
        seed = cfg["seed"]
    else:
        seed = seeds[int(cfg.get("__trial_index__", 0)) % len(seeds)] if seeds else ""
    safe = "".join(ch if ch.isalnum() or ch in "-_.=" else "_" for ch in label)[:60]
    return (
        f"{trial.trial_id}_seed{seed}_{safe}" if label != "base" else f"{trial.trial_id}_seed{seed}"
    )


def build_tuner(sweep: SweepConfig, base: Mapping, storage: str, resume: bool):
    from ray import tune

    # run_trial lives in agents.sweep_trial, an importable module: cloudpickle ships it by
    # reference (a function of ``python -m agents.sweep``'s ``__main__`` would go by value)
    trainable = tune.with_parameters(run_trial, base=dict(base), sweep=_sweep_mapping(sweep))
    res = {k: float(v) for k, v in sweep.resources_per_trial.items()}
    trainable = tune.with_resources(trainable, res)
    exp_dir = _join(storage, sweep.name)
    if resume:
        return tune.Tuner.restore(exp_dir, trainable, resume_unfinished=True, resume_errored=True)
    search_alg = None
    num_samples = 1
    metric = mode = None
    if sweep.search is not None:
        from ray.tune.search import Repeater
        from ray.tune.search.optuna import OptunaSearch

        metric, mode = sweep.search.metric, sweep.search.mode
        search_alg = OptunaSearch(metric=metric, mode=mode, seed=int(sweep.search.seed))
        if len(sweep.seeds) > 1:
            search_alg = Repeater(search_alg, repeat=len(sweep.seeds), set_index=True)
        num_samples = int(sweep.search.num_samples) * len(sweep.seeds)
    tune_config = tune.TuneConfig(
        metric=metric,
        mode=mode,
        search_alg=search_alg,
        num_samples=num_samples,
        max_concurrent_trials=sweep.max_concurrent_trials,
        trial_dirname_creator=functools.partial(_trial_dirname, seeds=tuple(sweep.seeds)),
        reuse_actors=False,
    )
    run_config = tune.RunConfig(
        name=sweep.name,
        storage_path=storage,
        checkpoint_config=tune.CheckpointConfig(num_to_keep=int(sweep.keep_checkpoints)),
        sync_config=tune.SyncConfig(sync_artifacts=True),
        failure_config=tune.FailureConfig(max_failures=0),
        verbose=1,
    )
    space = param_space(sweep)
    if sweep.search is not None and len(sweep.seeds) == 1:
        space["seed"] = int(sweep.seeds[0])
    return tune.Tuner(trainable, param_space=space, tune_config=tune_config, run_config=run_config)


def _sweep_mapping(sweep: SweepConfig) -> dict:
    d = dataclasses.asdict(sweep)
    if sweep.search is not None:
        d["search"] = dataclasses.asdict(sweep.search)
    d["seeds"] = list(sweep.seeds)
    d["train_sets"] = [dict(t) for t in sweep.train_sets]
    return d


def _join(storage: str, name: str) -> str:
    return storage.rstrip("/") + "/" + name if "://" in storage else str(Path(storage) / name)


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(
        prog="python -m agents.sweep",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--config", type=Path, required=True, help="sweep YAML (configs/sweep/)")
    ap.add_argument(
        "--out",
        default="runs/sweeps",
        help="Tune storage_path: a folder (or an s3:// / gs:// URI on a cluster); the sweep "
        "goes to OUT/<name>/",
    )
    ap.add_argument(
        "--address",
        default=None,
        help="Ray cluster: 'auto' (this node is part of a running cluster) or ray://host:10001 "
        "(default: start a local Ray with --num-cpus)",
    )
    ap.add_argument(
        "--num-cpus", type=int, default=None, help="CPUs of the local Ray (default: all cores)"
    )
    ap.add_argument(
        "--resume",
        action="store_true",
        help="continue an interrupted sweep in OUT/<name> (Tune restore: unfinished and "
        "errored trials continue from their last checkpoint)",
    )
    ap.add_argument(
        "--aggregate-only",
        action="store_true",
        help="do not train: aggregate the finished trials of OUT/<name> into the summary",
    )
    ap.add_argument(
        "--summary-dir",
        type=Path,
        default=None,
        help="where summary.md/json/csv/png go (default OUT/<name>; ./<name> for a URI --out)",
    )
    return ap.parse_args(argv)


def run(args: argparse.Namespace) -> dict:
    sweep = load_sweep_config(args.config)
    base = read_yaml(train_config_file(sweep, args.config))
    storage = args.out if "://" in str(args.out) else str(Path(args.out).resolve())
    exp_dir = _join(storage, sweep.name)
    summary_dir = args.summary_dir or (Path(sweep.name) if "://" in storage else Path(exp_dir))
    try:
        import ray
        from ray import tune
    except ImportError as exc:
        raise ConfigError(_INSTALL_HINT) from exc
    local = "://" not in storage
    if not args.resume and not args.aggregate_only and local and Path(exp_dir).exists():
        raise ConfigError(
            f"{exp_dir} exists: --resume continues it, --aggregate-only summarises it, "
            "or choose another --out"
        )
    if not args.aggregate_only:
        import tempfile

        with tempfile.TemporaryDirectory(prefix="abs_gym_sweep_") as scratch:
            validate(sweep, base, Path(scratch))
    if args.address:
        ray.init(address=args.address, log_to_driver=True)
    else:
        ray.init(
            num_cpus=args.num_cpus or os.cpu_count(),
            include_dashboard=False,
            object_store_memory=256 * 1024 * 1024,
        )
    try:
        if args.aggregate_only or args.resume:
            if not tune.Tuner.can_restore(exp_dir):
                raise ConfigError(f"no Tune experiment to restore at {exp_dir}")
        tuner = build_tuner(sweep, base, storage, resume=args.resume or args.aggregate_only)
        if args.aggregate_only:
            grid = tuner.get_results()
        else:
            print(
                f"sweep {sweep.name}: {sweep.n_trials} trials ({sweep.n_variants} variants x "
                f"{len(sweep.seeds)} seeds), resources per trial {dict(sweep.resources_per_trial)} "
                f"-> {exp_dir}",
                flush=True,
            )
            grid = tuner.fit()
        trials = collect(grid)
        errors = [r for r in grid if r.error is not None]
        n_all = len(grid)
    finally:
        ray.shutdown()
    result = aggregate(trials, Path(summary_dir), title=f"sweep {sweep.name}")
    result["n_trials_done"] = len(trials)
    result["n_trials_errored"] = len(errors)
    result["n_trials_unfinished"] = n_all - len(trials) - len(errors)
    print((Path(summary_dir) / "summary.md").read_text())
    print(
        f"{len(trials)} trials done, {len(errors)} errored, {result['n_trials_unfinished']} "
        f"unfinished; summary in {summary_dir}"
    )
    if result["n_trials_unfinished"] or errors:
        print(
            f"continue with: python -m agents.sweep --config {args.config} --out {args.out} --resume"
        )
    return result


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    try:
        result = run(args)
    except ConfigError as exc:
        print(f"agents.sweep: {exc}", file=sys.stderr)
        return 2
    return 1 if result["n_trials_errored"] or result["n_trials_unfinished"] else 0


if __name__ == "__main__":
    sys.exit(main())
