"""One sweep trial: :func:`run_trial`, a Ray Tune function trainable (its configuration:
:mod:`agents.sweep_config`; the sweep: :mod:`agents.sweep`).

Ray is imported inside :func:`run_trial` only.
"""

from __future__ import annotations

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

from abs_gym.params.loading import from_mapping
from agents.scores import cell_means, entry_score
from agents.sweep_config import SweepConfig, trial_train_data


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
    loaded = tune.get_checkpoint()
    resume = None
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
    worker = threading.Thread(
        target=_train_into,
        args=(train, outcome, cfg, run_dir, resume, sw),
        name="train",
        daemon=True,
    )
    worker.start()
    done = set(_ckpt_steps(run_dir / "checkpoints")) if resume is not None else set()
    tmp = Path(tempfile.mkdtemp(prefix="abs_gym_ckpt_"))  # outside the synced trial folder
    staged: list[tuple[dict, Path]] = []
    lock = threading.Lock()
    snapper = threading.Thread(
        target=_snapshots,
        args=(worker, run_dir, cfg, done, tmp, staged, lock),
        name="snapshots",
        daemon=True,
    )
    snapper.start()
    _report_snapshots(tune, snapper, staged, lock)
    if "error" in outcome:
        raise outcome["error"]
    summary = outcome["summary"]
    if summary.get("interrupted"):
        raise RuntimeError("training was interrupted")
    result = _trial_result(run_dir, summary, cfg, resume, t0, c0)
    (run_dir / "trial_result.json").write_text(json.dumps(result, indent=1))
    files = ["scores.json", "scores.md", "scores.csv", "summary.json", "eval_history.jsonl"]
    files += ["config.yaml", "trial_result.json", "train_config.yaml"]
    ck = _pack(run_dir, tmp / "final", files, ["best", "final"])
    tune.report(result, checkpoint=tune.Checkpoint.from_directory(str(ck)))
    shutil.rmtree(tmp, ignore_errors=True)


def _train_into(train, outcome: dict, cfg, run_dir: Path, resume, sw: SweepConfig) -> None:
    """The worker thread: ``train()`` the trial; its summary (or its error, re-raised in the
    trial thread) goes into ``outcome``."""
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


def _snapshots(worker, run_dir: Path, cfg, done: set, tmp: Path, staged: list, lock) -> None:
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


def _report_snapshots(tune, snapper, staged: list, lock) -> None:
    """Report the staged checkpoints to Tune until the snapshot thread has ended."""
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


def _trial_result(run_dir: Path, summary: dict, cfg, resume, t0: float, c0: float) -> dict:
    """The trial's final metrics: its training, its test table, its costs."""
    rows = json.loads((run_dir / "scores.json").read_text())
    hist = _history(run_dir)
    return {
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
