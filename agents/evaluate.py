"""Evaluation of brake-control policies on a fixed benchmark suite, and score tables.

    python -m agents.evaluate --policy bosch --episodes 3 --json out/bosch.json
    python -m agents.evaluate --policy agents/pretrained/ppo_default --out out/eval
    python -m agents.evaluate --policy no_abs --tyre-models contact_mass --surfaces dry
    python -m agents.evaluate --suite robust --policy bosch --policy no_abs --episodes 3
    python -m agents.evaluate --suite r13h --policy bosch

A policy is ``bosch`` (the paper's 8-phase ABS acting through the env's action space),
``no_abs`` (full pressure, wheels lock), ``ideal_slip`` (privileged oracle at peak-friction slip)
or the path of an SB3 model (a ``model.zip`` or the folder holding it, with ``vecnormalize.pkl``
beside it when the model was trained on normalised observations), or of an exported ONNX
controller (``.onnx``, :mod:`agents.export`).

``--suite`` (:mod:`abs_gym.envs.suites`): ``paper`` (default) is every tyre model x surface
(dry, wet, snow) x manoeuvre (straight, turn), ``K`` fixed seeds each (seed ``base + k``); with
the env's fixed default speed (the paper's 70 km/h) every seed of a cell is the same episode (no
other randomness once the options are fixed), ``--speed-kmh lo,hi`` draws the initial speed per
seed. ``robust``: those cells on rough roads (ISO 8608 B, C) with the friction 20 % lower or
higher and tone-ring wheel-speed sensors, plus the mu-jump and split-mu runs; each seed a new
road and new sensor noise. ``r13h``: the UN R13-H test runs as episodes, and then the R13-H
criteria of the policy (:func:`abs_gym.sim.r13h.run_r13h` with the policy as ``runner``, when
the installed abs_gym has it). Each episode yields one row (see ``ROW_FIELDS``); ``summarise``
averages the rows of a cell (mean and standard deviation over seeds).

This module runs policies (:func:`evaluate_policy`, :func:`record_episode`) and holds the CLI;
the suite is :mod:`agents.cases`, the tables :mod:`agents.scores`, the plots
:mod:`agents.plots`, the SB3 adapter :mod:`agents.sb3_policy` (all re-exported here).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import registry
from tqdm import tqdm

import abs_gym  # noqa: F401  (registers the env ids)
from abs_gym.envs import PLANT_ID
from abs_gym.envs.core import ACTION_MODES, BrakingCore
from abs_gym.errors import ConfigError
from agents.baselines import BoschAbsPolicy, IdealSlipPolicy, NoAbsPolicy
from agents.cases import MANOEUVRES, SURFACES, TYRE_MODELS, Case, benchmark_suite, suite_cases
from agents.plots import plot_scores, plot_traces
from agents.r13h_policy import r13h_table
from agents.sb3_policy import SB3Policy, load_sb3_policy
from agents.scores import (
    METRICS,
    ROW_FIELDS,
    SCORE_COLUMNS,
    compare_table,
    goal_table,
    score_table,
    summarise,
    write_scores,
)

__all__ = [
    "BUILTIN_POLICIES",
    "MANOEUVRES",
    "METRICS",
    "ROW_FIELDS",
    "SCORE_COLUMNS",
    "SURFACES",
    "TYRE_MODELS",
    "Case",
    "SB3Policy",
    "benchmark_suite",
    "compare_table",
    "evaluate_policy",
    "goal_table",
    "load_sb3_policy",
    "main",
    "plot_scores",
    "plot_traces",
    "record_episode",
    "resolve_policy",
    "run_episode",
    "score_table",
    "suite_cases",
    "summarise",
    "write_scores",
]

BUILTIN_POLICIES = ("bosch", "no_abs", "ideal_slip")
_BUILTIN = {"bosch": BoschAbsPolicy, "no_abs": NoAbsPolicy, "ideal_slip": IdealSlipPolicy}


def resolve_policy(policy: Any):
    """A policy object from a name, a path or an object with ``predict``."""
    if isinstance(policy, str) and policy in BUILTIN_POLICIES:
        return _BUILTIN[policy]()
    if isinstance(policy, (str, Path)):
        p = Path(policy)
        if p.exists() and p.suffix == ".onnx":  # an exported controller (agents.export)
            from agents.export import load_onnx_policy

            return load_onnx_policy(p)
        if p.exists():
            from agents.zoo import load_zoo_policy, zoo_run

            if zoo_run(p) is not None:  # an RL Baselines3 Zoo run folder
                return load_zoo_policy(p)
            return load_sb3_policy(p)
        raise ConfigError(
            f"unknown policy {policy!r}: not one of {', '.join(BUILTIN_POLICIES)} and no such file"
        )
    if hasattr(policy, "predict"):
        return policy
    raise ConfigError(f"cannot use {policy!r} as a policy")


def make_eval_env(pol, env_kwargs: dict | None = None, default_mode: bool = False):
    """The single env for policy ``pol``: its own env kwargs (saved with it), then
    ``env_kwargs``; with ``default_mode`` the policy's ``action_mode`` unless given. Built from
    ``PLANT_ID`` (the current plant, no task defaults registered): an option neither names is
    the env class's default (70 km/h, no shaping), whatever the current id's defaults are
    (by its spec: Gymnasium would warn that a -v2 id is out of date)."""
    kw = dict(getattr(pol, "env_kwargs", None) or {})
    kw.update(env_kwargs or {})
    if default_mode:
        kw.setdefault("action_mode", getattr(pol, "action_mode", "continuous"))
    return gym.make(registry[PLANT_ID], **kw)


# ---- running ------------------------------------------------------------------------------


def run_episode(env, policy, case: Case, on_step=None) -> dict[str, Any]:
    """One episode of ``policy`` on ``case``; returns its score row. ``on_step()``, if given, is
    called after the reset and after every step (to record traces)."""
    obs, info = env.reset(seed=case.seed, options=case.reset_options())
    policy.reset(env)
    if on_step is not None:
        on_step()
    ret, steps = 0.0, 0
    while True:
        action, _ = policy.predict(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        if on_step is not None:
            on_step()
        ret += float(reward)
        steps += 1
        if terminated or truncated:
            break
    row = {
        "policy": getattr(policy, "name", type(policy).__name__),
        "tyre_model": info["tyre_model"],
        "surface": info["surface"] if case.options is None else case.surface,
        "manoeuvre": info["manoeuvre"] if case.options is None else case.manoeuvre,
        "seed": case.seed,
    }
    for m in METRICS:
        row[m] = float(info.get(m, math.nan))
    row["mean_return"] = ret
    row["episode_steps"] = steps
    row["numerical_failure"] = bool(info.get("numerical_failure", False))
    if case.plant is not None:  # an episode on a plant of its own: which plant and road
        row["plant"] = case.plant_name
        row["road"] = str(info.get("road", "flat"))
    return row


def evaluate_policy(
    policy: Any, suite: Iterable[Case], env_kwargs: dict | None = None, progress: bool = False
) -> list[dict]:
    """Run ``policy`` on every case of ``suite``; one row per episode, in the suite's order.

    A case with a ``plant`` (:class:`Case`) runs in an env built with that plant's options on
    top of ``env_kwargs`` (one env per plant, built at its first case); the other cases share
    one env of ``env_kwargs``."""
    pol = resolve_policy(policy)
    envs: dict[str, Any] = {}

    def env_of(case: Case):
        key = "" if case.plant is None else repr(sorted(case.plant.items()))
        if key not in envs:
            envs[key] = make_eval_env(pol, {**(env_kwargs or {}), **(case.plant or {})})
        return envs[key]

    rows = []
    cases = list(suite)
    it = cases
    if progress:
        it = tqdm(cases, desc=f"evaluating {getattr(pol, 'name', 'policy')}", unit="ep")
    try:
        for case in it:
            rows.append(run_episode(env_of(case), pol, case))
    finally:
        for env in envs.values():
            env.close()
    return rows


TRACE_KEYS = ("t", "speed", "wheel_speed", "slip", "pressure", "X", "Y")


def _trace_sample(core: BrakingCore) -> dict[str, Any]:
    """The traced signals of row 0 now (truth, not ECU signals)."""
    b = core.batch
    pos = b.position()[0]
    return {
        "t": b.time()[0],
        "speed": b.speed()[0],
        "wheel_speed": b.wheel_speeds()[0] * b.rolling_radii()[0],
        "slip": b.slips()[0],
        "pressure": b.caliper_pressures()[0],
        "X": pos[0],
        "Y": pos[1],
    }


def record_episode(policy: Any, case: Case, env_kwargs: dict | None = None) -> dict:
    """One episode of ``policy`` with its traces (time from brake application): vehicle
    speed, wheel circumferential speeds, true slips and caliper pressures per wheel, path."""
    pol = resolve_policy(policy)
    env = make_eval_env(pol, env_kwargs, default_mode=True)
    core = env.unwrapped.core
    h: dict[str, list] = {k: [] for k in TRACE_KEYS}

    def rec():
        for k, v in _trace_sample(core).items():
            h[k].append(v)

    try:
        row = run_episode(env, pol, case, on_step=rec)
    finally:
        env.close()
    out = {k: np.asarray(v) for k, v in h.items()}
    out["t"] = out["t"] - out["t"][0]
    out["name"] = getattr(pol, "name", "policy")
    out["braking_distance_m"] = row["braking_distance_m"]
    return out


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--policy", action="append", required=True, help="bosch|no_abs|ideal_slip|PATH (repeatable)"
    )
    ap.add_argument(
        "--suite",
        choices=["paper", "robust", "r13h"],
        default="paper",
        help="the episode suite (abs_gym.envs.suites; default paper: the 18 cells)",
    )
    ap.add_argument("--episodes", type=int, default=3, help="seeds per cell (K)")
    ap.add_argument("--seed", type=int, default=1000, help="first seed of the suite")
    ap.add_argument("--tyre-models", default=",".join(TYRE_MODELS))
    ap.add_argument("--surfaces", default=",".join(SURFACES))
    ap.add_argument("--manoeuvres", default=",".join(MANOEUVRES))
    ap.add_argument(
        "--action-mode",
        choices=list(ACTION_MODES),
        default=None,
        help="env action mode (default: the policy's own, saved with it)",
    )
    ap.add_argument(
        "--baselines",
        action="store_true",
        help="add the bosch and ideal_slip rows beside the policies",
    )
    ap.add_argument(
        "--json", type=Path, default=None, help="write the per-episode rows as JSON here"
    )
    ap.add_argument(
        "--out", type=Path, default=None, help="folder for scores.{md,csv,json} and plots"
    )
    ap.add_argument(
        "--speed-kmh",
        default=None,
        help="initial speed [km/h] or a range 'lo,hi' drawn per seed (default: the paper's "
        "70 km/h; with a fixed speed every seed gives the same episode, so the spread is 0)",
    )
    ap.add_argument(
        "--sensor",
        default=None,
        help="wheel-speed sensors of every episode: ideal | tone_ring (default: the env's, "
        "ideal; R13-H suite: its runs with the ABS)",
    )
    ap.add_argument(
        "--trace",
        default=None,
        help="tyre_model,surface,manoeuvre of the traces plot (default: the suite's first cell)",
    )
    return ap


def _cli_env_kwargs(args, pol) -> dict[str, Any]:
    """The env kwargs of the command line for policy ``pol`` (speed, action mode, sensor)."""
    env_kwargs: dict[str, Any] = {}
    if args.speed_kmh:
        sp = [float(v) / 3.6 for v in args.speed_kmh.split(",")]
        env_kwargs["speed"] = sp[0] if len(sp) == 1 else tuple(sp)
    mode = args.action_mode or (
        None if getattr(pol, "env_kwargs", None) else getattr(pol, "action_mode", None)
    )
    if mode:
        env_kwargs["action_mode"] = mode
    if args.sensor:
        from abs_gym.params.sensors import resolve_sensor

        resolve_sensor(args.sensor)  # an unknown sensor fails here, naming the valid ones
        env_kwargs["sensor"] = args.sensor
    return env_kwargs


def _write_outputs(args, rows: list[dict], suite: list[Case], policies: list[str]) -> None:
    """``--out``: the score files, the bar chart, the traces plot and the goal table."""
    write_scores(rows, args.out / "scores")
    plot_scores(rows, args.out / "scores.png")
    case = suite[0]
    if args.trace:
        t, s, m = args.trace.split(",")
        case = benchmark_suite(1, [t], [s], [m], seed=args.seed)[0]
    names = list(dict.fromkeys([policies[0], "bosch"]))
    traces = [record_episode(p, case) for p in names]
    plot_traces(
        traces,
        args.out / "traces.png",
        f"{case.tyre_model}, {case.surface}, {case.manoeuvre}, seed {case.seed}",
    )
    learned = getattr(resolve_policy(policies[0]), "name", policies[0])
    if learned not in BUILTIN_POLICIES and "bosch" in policies:
        (args.out / "goal.md").write_text(goal_table(rows, learned) + "\n")
    print(f"scores and plots in {args.out}")


def _suite(args) -> list[Case]:
    if args.suite == "paper":
        return benchmark_suite(
            episodes=args.episodes,
            tyre_models=args.tyre_models.split(","),
            surfaces=args.surfaces.split(","),
            manoeuvres=args.manoeuvres.split(","),
            seed=args.seed,
        )
    return suite_cases(
        args.suite,
        episodes=args.episodes,
        seed=args.seed,
        tyre_models=args.tyre_models.split(","),
        surfaces=None if args.suite == "r13h" else args.surfaces.split(","),
        manoeuvres=None if args.suite == "r13h" else args.manoeuvres.split(","),
    )


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    suite = _suite(args)
    policies = list(args.policy)
    if args.baselines:
        policies += [p for p in ("bosch", "ideal_slip") if p not in policies]
    rows: list[dict] = []
    for p in policies:
        pol = resolve_policy(p)
        rows += evaluate_policy(pol, suite, env_kwargs=_cli_env_kwargs(args, pol), progress=True)
    print(score_table(rows))
    if args.suite == "r13h":
        for p in policies:
            pol = resolve_policy(p)
            kw = _cli_env_kwargs(args, pol)
            print(
                r13h_table(
                    pol,
                    args.tyre_models.split(","),
                    lambda pol=pol, kw=kw: make_eval_env(pol, kw, default_mode=True),
                )
            )
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=1))
    if args.out:
        _write_outputs(args, rows, suite, policies)
    return 0


if __name__ == "__main__":
    sys.exit(main())
