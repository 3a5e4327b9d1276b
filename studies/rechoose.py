"""Choose a finished run's checkpoint again under another validation criterion, and score it.

    python -m studies.rechoose RUN [RUN ...] [--criterion worst_cell] [--episodes 1] [--out f.json]

For each run folder of ``train.py`` (or a sweep trial's ``run/``): every checkpoint in
``checkpoints/`` (model + VecNormalize statistics) is evaluated on the run's own validation
episodes (``eval`` of its ``config.yaml``: seed, surfaces, manoeuvres, speed range, plants:
:func:`agents.validation.validation_suite`; ``--episodes`` per cell overrides
``eval.episodes``) against Bosch on the same episodes; the checkpoint with the
lowest score of ``--criterion`` (:data:`agents.scores.CRITERION_KEYS`: ``total`` = summed distance
learned / Bosch, ``worst_cell`` = the largest per-cell ratio) is then scored on the benchmark's
test episodes (seed 1000, 70 km/h, straight and turn) against Bosch: cells no longer than Bosch,
the worst cell, turn cells with the lateral deviation within 1.1 x Bosch's. No training, so a
criterion can be compared on the very trajectories a sweep produced (docs/results.md, "Seed
robustness of the published recipe").
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from agents.config import EVAL_CRITERIA, load_train_config
from agents.evaluate import benchmark_suite, evaluate_policy, summarise
from agents.policy_io import load_policy_io
from agents.sb3_policy import SB3Policy, load_model, load_vecnormalize
from agents.scores import CRITERION_KEYS, validation_scores
from agents.validation import validation_suite


def _checkpoints(run: Path) -> list[int]:
    ck = run / "checkpoints"
    return sorted(
        int(p.name[len("model_") : -len("_steps.zip")]) for p in ck.glob("model_*_steps.zip")
    )


def _policy(run: Path, n: int, io) -> SB3Policy:
    ck = run / "checkpoints"
    model = load_model(ck / f"model_{n}_steps.zip")
    vn = ck / f"model_vecnormalize_{n}_steps.pkl"
    return SB3Policy(model, load_vecnormalize(vn) if vn.exists() else None, name="learned", io=io)


def test_score(pol: SB3Policy) -> dict:
    """The policy vs Bosch on the 18 test cells (benchmark seed 1000, 70 km/h)."""
    suite = benchmark_suite(episodes=1, manoeuvres=("straight", "turn"))
    got = summarise(evaluate_policy(pol, suite))
    ref = summarise(evaluate_policy("bosch", suite, env_kwargs={"action_mode": "valve"}))
    sc = validation_scores(got, ref)
    lat_ref = {
        (r["tyre_model"], r["surface"]): r["max_lateral_deviation_m"]
        for r in ref
        if r["manoeuvre"] == "turn"
    }
    lat = [
        r["max_lateral_deviation_m"] / lat_ref[(r["tyre_model"], r["surface"])]
        for r in got
        if r["manoeuvre"] == "turn"
    ]
    return {
        "cells_le_bosch": sum(v <= 1.0 for v in sc["cells_vs_bosch"].values()),
        "cells": len(sc["cells_vs_bosch"]),
        "worst_cell_vs_bosch": sc["worst_cell_vs_bosch"],
        "distance_vs_bosch": sc["distance_vs_bosch"],
        "turn_lat_within_1_1": sum(v <= 1.1 for v in lat),
        "turn_lat_worst_vs_bosch": max(lat),
        "cells_vs_bosch": sc["cells_vs_bosch"],
    }


def rechoose(run: Path, criterion: str, episodes: int | None = None) -> dict:
    cfg = load_train_config(run / "config.yaml")
    ev = cfg.eval if episodes is None else dataclasses.replace(cfg.eval, episodes=episodes)
    io = load_policy_io(run / "checkpoints" / "policy_io.json")
    suite = validation_suite(ev, cfg.env)  # its plants and roads too (eval.plants)
    ekw = ev.env_kwargs()
    bosch = summarise(evaluate_policy("bosch", suite, env_kwargs={"action_mode": "valve", **ekw}))
    hist = []
    for n in _checkpoints(run):
        rows = summarise(evaluate_policy(_policy(run, n, io), suite, env_kwargs=ekw))
        sc = validation_scores(rows, bosch, ev.lateral_goal)  # the run's own validation goals
        hist.append({"num_timesteps": n, **sc})
        print(
            f"{run} {n:>7d}: total {sc['distance_vs_bosch']:.3f} "
            f"worst cell {sc['worst_cell_vs_bosch']:.3f}",
            flush=True,
        )
    chosen = min(hist, key=lambda e: e[CRITERION_KEYS[criterion]])
    test = test_score(_policy(run, chosen["num_timesteps"], io))
    print(
        f"{run}: {criterion} -> {chosen['num_timesteps']}: test {test['cells_le_bosch']}/"
        f"{test['cells']} cells <= Bosch, worst {test['worst_cell_vs_bosch']:.3f}, lateral "
        f"within 1.1x in {test['turn_lat_within_1_1']} of 9 turn cells",
        flush=True,
    )
    return {
        "run": str(run),
        "criterion": criterion,
        "history": hist,
        "chosen": chosen,
        "test": test,
    }


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--criterion", choices=EVAL_CRITERIA, default="worst_cell")
    ap.add_argument("--episodes", type=int, default=None, help="validation episodes per cell")
    ap.add_argument("--out", type=Path, default=None, help="JSON of every run's result")
    args = ap.parse_args()
    res = [rechoose(r, args.criterion, args.episodes) for r in args.runs]
    if args.out:
        args.out.write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
