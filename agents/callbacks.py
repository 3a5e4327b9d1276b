"""SB3 callbacks of :func:`agents.training.train`: checkpoints and the periodic evaluation
against the Bosch baseline that keeps the best model."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback

from agents.config import EvalConfig, TrainConfig
from agents.evaluate import SB3Policy, evaluate_policy, summarise
from agents.policy_io import find_policy_io
from agents.run_files import save_model
from agents.scores import CRITERION_KEYS, entry_score, validation_scores
from agents.validation import episode_pairs, episode_ratios, group_vs_bosch, validation_suite


class BoschEvalCallback(BaseCallback):
    """Every ``eval.freq`` steps: the learned policy (deterministic) and the Bosch baseline
    on the same fixed seeds; logs ``eval/distance_vs_bosch`` (sum of braking distances,
    learned / Bosch), ``eval/friction_limit_ratio``, ``eval/max_lateral_deviation_m``; saves
    ``best/`` when the score of ``eval.criterion`` improves (the total distance ratio, or the
    worst cell's ratio: :func:`validation_scores`; the best value survives ``--resume``).
    Each evaluation appends its per-cell ratios to ``eval_history.jsonl``.

    The validation episodes are :func:`agents.validation.validation_suite`'s (``eval.plants``:
    the default plant, or spread over the training plants and roads); with ``eval.plants:
    train`` each entry (of ``eval_history.jsonl`` and ``best/eval.json``) also holds
    ``plants`` (the option), ``episodes`` (every episode's cell, seed, plant and road with
    the learned and Bosch distances: :func:`agents.validation.episode_pairs`),
    ``plants_vs_bosch`` and ``roads_vs_bosch`` (summed distance ratio per plant and road).

    With an ``evaluator`` (:class:`agents.background.BackgroundEvaluator`, ``eval.background``)
    the model is saved as a snapshot (``eval_snapshots/<N>_steps/``, the files of ``best/``)
    and evaluated in the worker process while training goes on; each result is recorded, in
    order, when it has arrived (the snapshot becomes ``best/`` if it is the best), and at the
    end of training the callback waits for the last. The rows are those of the in-process
    evaluation (the same weights and statistics, the same episodes); the ``eval/*`` values
    reach TensorBoard at the step where they arrived."""

    def __init__(self, cfg: TrainConfig, run_dir: Path, evaluator=None):
        super().__init__()
        self.cfg = cfg
        self.run_dir = Path(run_dir)
        self.best_file = self.run_dir / "best" / "eval.json"
        self.best = float("inf")
        if self.best_file.exists():
            self.best = entry_score(json.loads(self.best_file.read_text()))
        self.suite = validation_suite(cfg.eval, cfg.env)
        self.bosch = None
        self._bosch_episodes: list[dict] = []  # Bosch's per-episode rows (of self.suite)
        self.next_eval = cfg.eval.freq
        self.history: list[dict] = []
        self.evaluator = evaluator
        self._bosch_future = None
        self._pending: list[tuple[int, Path, object]] = []  # (steps, snapshot, Future of rows)

    def _on_training_start(self) -> None:
        f = self.cfg.eval.freq
        self.next_eval = (self.num_timesteps // f + 1) * f
        if self.evaluator is not None and self.bosch is None:
            self._bosch_future = self.evaluator.submit("bosch", self.suite, self._bosch_kwargs())
        if self.num_timesteps == 0 and not self.best_file.exists():
            self._evaluate()  # the starting point (e.g. the pre-trained student) competes

    def _on_step(self) -> bool:
        if self._pending and self._pending[0][2].done():
            self._collect(wait=False)
        if self.num_timesteps < self.next_eval:
            return True
        self.next_eval += self.cfg.eval.freq
        self._evaluate()
        return True

    def _on_training_end(self) -> None:
        if self._pending:
            self._collect(wait=True)
            self.logger.dump(self.num_timesteps)

    def _bosch_kwargs(self) -> dict:
        return {"action_mode": "valve", **self.cfg.eval.env_kwargs()}

    def _bosch_rows(self) -> list[dict]:
        if self.bosch is None:
            if self._bosch_future is not None:
                rows = self._bosch_future.result()
            else:
                rows = evaluate_policy("bosch", self.suite, env_kwargs=self._bosch_kwargs())
            self._bosch_episodes = list(rows)
            self.bosch = summarise(rows)
        return self.bosch

    def _evaluate(self) -> None:
        cfg = self.cfg
        ekw = cfg.eval.env_kwargs()
        n = int(self.num_timesteps)
        if self.evaluator is None:
            self._bosch_rows()
            io = find_policy_io(self.model.get_env()) or cfg.io  # with its action semantics
            pol = SB3Policy(self.model, self.model.get_env(), io=io)
            self._record(n, evaluate_policy(pol, self.suite, env_kwargs=ekw), None)
            return
        snapshot = self.run_dir / "eval_snapshots" / f"{n}_steps"
        save_model(self.model, snapshot)
        self._pending.append((n, snapshot, self.evaluator.submit(str(snapshot), self.suite, ekw)))

    def _collect(self, wait: bool) -> None:
        """Record the finished background evaluations, in order (all of them with ``wait``)."""
        while self._pending and (wait or self._pending[0][2].done()):
            n, snapshot, fut = self._pending.pop(0)
            self._record(n, fut.result(), snapshot)

    def _record(self, n: int, rows: list[dict], snapshot: Path | None) -> None:
        cfg = self.cfg
        episodes = list(rows)
        rows = summarise(rows)
        bosch = self._bosch_rows()
        ratios = episode_ratios(episodes, self._bosch_episodes)
        sc = validation_scores(rows, bosch, cfg.eval.lateral_goal, ratios)
        ratio = sc["distance_vs_bosch"]
        eff = sum(r["friction_limit_ratio"] for r in rows) / len(rows)
        lat = max(r["max_lateral_deviation_m"] for r in rows)
        self.logger.record("eval/distance_vs_bosch", ratio)
        self.logger.record("eval/friction_limit_ratio", eff)
        self.logger.record("eval/max_lateral_deviation_m", lat)
        self.logger.record("eval/worst_cell_vs_bosch", sc["worst_cell_vs_bosch"])
        score = sc[CRITERION_KEYS[cfg.eval.criterion]]
        entry = {
            "num_timesteps": n,
            "distance_vs_bosch": ratio,
            "friction_limit_ratio": eff,
            "worst_cell_vs_bosch": sc["worst_cell_vs_bosch"],
            "criterion": cfg.eval.criterion,
            "score": score,
            "cells_vs_bosch": sc["cells_vs_bosch"],
            "lateral_vs_bosch": sc["lateral_vs_bosch"],
            "cells_missing_goals": sc["cells_missing_goals"],
            "episodes_longer": sc["episodes_longer"],
        }
        if cfg.eval.lateral_goal != EvalConfig.lateral_goal:
            entry["lateral_goal"] = cfg.eval.lateral_goal
        if cfg.eval.plants != "default":
            pairs = episode_pairs(episodes, self._bosch_episodes)
            entry["plants"] = cfg.eval.plants
            entry["plants_vs_bosch"] = group_vs_bosch(pairs, "plant")
            entry["roads_vs_bosch"] = group_vs_bosch(pairs, "road")
            entry["episodes"] = pairs
        self.history.append(entry)
        with open(self.run_dir / "eval_history.jsonl", "a") as f:
            f.write(json.dumps(entry) + "\n")
        if score < self.best:
            self.best = score
            best = self.run_dir / "best"
            if snapshot is None:
                save_model(self.model, best)
            else:
                shutil.rmtree(best, ignore_errors=True)
                shutil.copytree(snapshot, best)
            self.best_file.write_text(json.dumps(entry))
        if snapshot is not None:
            shutil.rmtree(snapshot, ignore_errors=True)


def make_callbacks(cfg: TrainConfig, run_dir: Path, evaluator=None) -> list[BaseCallback]:
    """SB3's CheckpointCallback (every ``checkpoint_freq`` steps, with the VecNormalize
    statistics) and the :class:`BoschEvalCallback` (in the ``evaluator``'s process if given)."""
    ckpt = CheckpointCallback(
        save_freq=max(1, cfg.checkpoint_freq // cfg.n_envs),
        save_path=str(Path(run_dir) / "checkpoints"),
        name_prefix="model",
        save_vecnormalize=True,
    )
    return [ckpt, BoschEvalCallback(cfg, run_dir, evaluator)]
