"""Stable-Baselines3 training of brake controllers on the batched abs_gym environment.

The CLI is ``train.py`` at the repository root; this module holds the training loop
(:func:`train`) so that tests and scripts can call it. Its parts: the configuration
(:mod:`agents.config`, YAML in the RL Zoo's hyperparameter style, ``configs/train/``, loaded
strictly), the algorithms and hyperparameters (:mod:`agents.algos`), the learner I/O
(:mod:`agents.policy_io`), the training VecEnv (:mod:`agents.learner_env`), DAgger
(:mod:`agents.dagger`), the callbacks (:mod:`agents.callbacks`) and the run files
(:mod:`agents.run_files`); their public names are re-exported here.

Pipeline (:func:`train`): the batched SB3 VecEnv, wrapped by :func:`make_learner_vec_env`
(the :class:`PolicyIO` observation features / action mapping and the training-only reward
shaping) and VecNormalize; optional DAgger pre-training from the privileged ideal-slip oracle
(:class:`PretrainConfig`, :func:`pretrain_dagger`); then the RL algorithm (PPO, SAC, TD3) with
checkpoints and a periodic evaluation against the Bosch baseline on fixed seeds that keeps the
best model; at the end the score table of the best model vs Bosch and the oracle.

Run folder layout (``--out``, default ``runs/<algo>_<timestamp>``)::

    config.yaml            the resolved configuration of the run (used by --resume)
    tb/                    TensorBoard logs (one run continued by --resume)
    initial/, pretrained/  the untrained model; the model after DAgger pre-training
    checkpoints/           model_<N>_steps.zip + model_vecnormalize_<N>_steps.pkl (SB3
                           CheckpointCallback: weights, optimizer state, timestep counter),
                           policy_io.json, interrupted_<N>_steps/ after Ctrl-C
    best/                  model.zip + vecnormalize.pkl + policy_io.json + eval.json of the best
                           periodic evaluation (summed braking distance / Bosch)
    final/                 the same at the end of training
    eval_history.jsonl     every periodic evaluation
    scores.md / scores.csv / scores.json   the final evaluation (best/ vs Bosch vs oracle)
    summary.json           timesteps, pre-training steps, wall times
"""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
import yaml

from abs_gym.errors import ConfigError
from agents.algos import algo_class, build_hyperparams, make_model
from agents.background import BackgroundEvaluator
from agents.callbacks import BoschEvalCallback, make_callbacks
from agents.config import (
    ALGOS,
    POLICY_ENV_KEYS,
    PRETRAIN_METHODS,
    EnvConfig,
    EvalConfig,
    LearnerConfig,
    PretrainConfig,
    TrainConfig,
    load_train_config,
)
from agents.dagger import pretrain_dagger, teacher_actions
from agents.evaluate import (
    SB3Policy,
    benchmark_suite,
    evaluate_policy,
    load_sb3_policy,
    write_scores,
)
from agents.learner_env import LearnerVecEnv, make_learner_vec_env, make_train_env
from agents.policy_io import (
    ACTION_PARAMS,
    P_BAND,
    P_REF,
    PolicyIO,
    find_policy_io,
    load_policy_io,
)
from agents.run_files import find_vecnormalize, run_folder_of, save_model

__all__ = [
    "ACTION_PARAMS",
    "ALGOS",
    "P_BAND",
    "P_REF",
    "POLICY_ENV_KEYS",
    "PRETRAIN_METHODS",
    "BoschEvalCallback",
    "EnvConfig",
    "EvalConfig",
    "LearnerConfig",
    "LearnerVecEnv",
    "PolicyIO",
    "PretrainConfig",
    "TrainConfig",
    "algo_class",
    "build_hyperparams",
    "load_policy_io",
    "load_train_config",
    "make_callbacks",
    "make_learner_vec_env",
    "make_train_env",
    "pretrain_dagger",
    "run_folder_of",
    "save_model",
    "set_torch_threads",
    "teacher_actions",
    "train",
]


def set_torch_threads(n: int) -> None:
    """torch's CPU threads, set after numba's thread pool is up. numba's OpenMP threading layer
    sets the process's OpenMP thread count (which torch runs on) to numba's own when it starts
    its pool, at the first ``prange`` env step: a count set before that is lost, and the PPO
    update then ran on 2 threads (measured on the 2-core machine: 1.4x the update's wall time
    when idle, far more under load with the pool's threads spinning; docs/training.md,
    "Training time"). Starting the pool first (``numba.get_num_threads``) keeps ``n``."""
    import numba

    numba.get_num_threads()  # starts numba's pool, if not yet started
    torch.set_num_threads(int(n))


def _resume_model(cfg: TrainConfig, run_dir: Path, resume: Path, device: str, log):
    """The VecEnv and the model restored from checkpoint ``resume`` (see :func:`train`)."""
    resume = Path(resume)
    model_file = resume / "model.zip" if resume.is_dir() else resume
    if not model_file.exists():
        raise ConfigError(f"--resume: no checkpoint at {resume}")
    vn = find_vecnormalize(resume)
    if vn is None and (cfg.normalize_obs or cfg.normalize_reward):
        raise ConfigError(f"--resume: no VecNormalize statistics beside {model_file}")
    venv = make_train_env(cfg, run_dir, vecnormalize_path=vn)
    model = algo_class(cfg.algo).load(str(model_file), env=venv, device=device)
    model.tensorboard_log = str(run_dir / "tb")
    log(f"resuming from {model_file} at {int(model.num_timesteps)} steps")
    return venv, model


def _new_model(cfg: TrainConfig, run_dir: Path, device: str, log):
    """A new VecEnv and model (saved as ``initial/``), pre-trained by DAgger if configured
    (saved as ``pretrained/``); returns ``(venv, model, pretrain env steps)``."""
    (run_dir / "config.yaml").write_text(yaml.safe_dump(cfg.to_dict(), sort_keys=False))
    venv = make_train_env(cfg, run_dir)
    model = make_model(
        cfg.algo, cfg.hyperparams, venv, seed=cfg.seed, device=device, tb_log=str(run_dir / "tb")
    )
    save_model(model, run_dir / "initial")
    if cfg.pretrain.method != "oracle":
        return venv, model, 0
    if cfg.env.action_mode not in ("continuous", "pressure_rate"):
        raise ConfigError(
            "--pretrain oracle: the DAgger teacher needs env.action_mode 'pressure_rate' "
            "(configs/train/dagger.yaml)"
        )
    if cfg.pretrain.steps <= 0:
        return venv, model, 0
    tp = time.perf_counter()
    pre_steps = pretrain_dagger(model, venv, cfg.pretrain, log=log)
    log(f"pretraining: {pre_steps} env steps in {time.perf_counter() - tp:.1f} s")
    save_model(model, run_dir / "pretrained")
    return venv, model, pre_steps


def _learn(
    model,
    cfg: TrainConfig,
    run_dir: Path,
    remaining: int,
    resumed: bool,
    progress_bar,
    log,
    evaluator=None,
):
    """``model.learn`` for ``remaining`` steps; Ctrl-C saves ``checkpoints/interrupted_<N>_steps/``.
    Returns whether it was interrupted."""
    if remaining <= 0:
        return False
    try:
        model.learn(
            total_timesteps=remaining,
            callback=make_callbacks(cfg, run_dir, evaluator),
            reset_num_timesteps=not resumed,
            progress_bar=progress_bar,
            tb_log_name=cfg.algo.upper(),
        )
    except KeyboardInterrupt:
        folder = run_dir / "checkpoints" / f"interrupted_{model.num_timesteps}_steps"
        save_model(model, folder)
        log(f"interrupted: checkpoint saved to {folder} (resume with --resume {folder})")
        return True
    return False


#: the final table's baselines and the env options they run with
BASELINES = (("bosch", {"action_mode": "valve"}), ("ideal_slip", {"action_mode": "continuous"}))


def _final_suite(episodes: int):
    return benchmark_suite(episodes=episodes, manoeuvres=("straight", "turn"))


def _final_evaluation(
    model,
    run_dir: Path,
    io: PolicyIO,
    episodes: int,
    summary: dict,
    log,
    baselines=None,
    evaluator=None,
):
    """The best model (else the last) vs Bosch and the oracle on every cell: ``scores.*``.
    ``baselines``: Futures of the baselines' rows (:data:`BASELINES`, computed in the
    background); else they are run here. With an ``evaluator`` the worker process scores every
    other cell of the learned model (the rows are the same, in the suite's order)."""
    suite = _final_suite(episodes)
    best = run_dir / "best"
    if (best / "model.zip").exists():
        learned = load_sb3_policy(best, name="learned")
        summary["evaluated_model"] = str(best)
    else:
        learned = SB3Policy(model, model.get_env(), name="learned", io=io)
        summary["evaluated_model"] = str(run_dir / "final")
    if evaluator is not None and (best / "model.zip").exists():
        half = evaluator.submit(str(best), suite[1::2])
        mine = evaluate_policy(learned, suite[0::2])
        theirs = half.result()
        for r in theirs:
            r["policy"] = "learned"  # the worker names the policy after its folder
        rows = [None] * len(suite)
        rows[0::2], rows[1::2] = mine, theirs
    else:
        rows = evaluate_policy(learned, suite)
    for k, (name, kw) in enumerate(BASELINES):
        rows += baselines[k].result() if baselines else evaluate_policy(name, suite, env_kwargs=kw)
    write_scores(rows, run_dir / "scores")
    log((run_dir / "scores.md").read_text())
    summary["scores"] = str(run_dir / "scores.md")


def train(
    cfg: TrainConfig,
    run_dir: Path,
    *,
    resume: Path | None = None,
    device: str = "cpu",
    progress_bar: bool = True,
    evaluate_at_end: bool = True,
    final_episodes: int = 1,
    torch_threads: int | None = 1,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Train (or resume) and evaluate; returns a summary dict (wall time, paths, scores).

    ``resume``: a checkpoint (``checkpoints/model_<N>_steps.zip`` with its
    ``model_vecnormalize_<N>_steps.pkl``, or a folder with ``model.zip`` + ``vecnormalize.pkl``)
    of the same run: the model (weights, optimizer state, timestep counter) and the
    normalisation statistics are restored, and training continues up to ``total_timesteps``,
    logging into the same TensorBoard run. Ctrl-C (KeyboardInterrupt) saves
    ``checkpoints/interrupted_<N>_steps/`` and returns (``summary["interrupted"]``).
    """
    if torch_threads:
        set_torch_threads(torch_threads)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    pre_steps = 0
    if resume is not None:
        venv, model = _resume_model(cfg, run_dir, resume, device, log)
        done = int(model.num_timesteps)
    else:
        venv, model, pre_steps = _new_model(cfg, run_dir, device, log)
        done = 0
    io = find_policy_io(venv) or cfg.io  # with the training env's action semantics
    (run_dir / "checkpoints").mkdir(exist_ok=True)
    (run_dir / "checkpoints" / "policy_io.json").write_text(json.dumps(io.to_dict()))
    remaining = int(cfg.total_timesteps) - done
    evaluator = BackgroundEvaluator() if cfg.eval.background else None
    baselines = None
    try:
        if evaluator is not None and evaluate_at_end:
            suite = _final_suite(final_episodes)
            baselines = [evaluator.submit(name, suite, kw) for name, kw in BASELINES]
        t_learn = time.perf_counter()
        interrupted = _learn(
            model, cfg, run_dir, remaining, resume is not None, progress_bar, log, evaluator
        )
        t_learn = time.perf_counter() - t_learn
        if not interrupted:
            save_model(model, run_dir / "final")
        summary: dict[str, Any] = {
            "algo": cfg.algo,
            "num_timesteps": int(model.num_timesteps),
            "pretrain_env_steps": int(pre_steps),
            "learn_wall_time_s": t_learn,
            "run_dir": str(run_dir),
            "interrupted": interrupted,
        }
        if evaluate_at_end and not interrupted:
            _final_evaluation(
                model, run_dir, io, final_episodes, summary, log, baselines, evaluator
            )
    finally:
        if evaluator is not None:
            evaluator.close(cancel=True)
        shutil.rmtree(run_dir / "eval_snapshots", ignore_errors=True)
    summary["wall_time_s"] = time.perf_counter() - t0
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    venv.close()
    return summary
