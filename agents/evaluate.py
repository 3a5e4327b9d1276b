"""Evaluation of brake-control policies on a fixed benchmark suite, and score tables.

    python -m agents.evaluate --policy bosch --episodes 3 --json out/bosch.json
    python -m agents.evaluate --policy agents/pretrained/ppo_default --out out/eval
    python -m agents.evaluate --policy no_abs --tyre-models contact_mass --surfaces dry

A policy is ``bosch`` (the paper's 8-phase ABS acting through the env's action space),
``no_abs`` (full pressure, wheels lock), ``ideal_slip`` (privileged oracle at peak-friction slip)
or the path of an SB3 model (a ``model.zip`` or the folder holding it, with ``vecnormalize.pkl``
beside it when the model was trained on normalised observations).

The suite is every tyre model x surface (dry, wet, snow) x manoeuvre (straight, turn), ``K``
fixed seeds each (seed ``base + k``); with the env's fixed default speed (the paper's 70 km/h)
every seed of a cell is the same episode (no other randomness once the options are fixed),
``--speed-kmh lo,hi`` draws the initial speed per seed. Each episode yields one row (see
``ROW_FIELDS``);
``summarise`` averages the rows of a cell (mean and standard deviation over seeds).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from abs_gym.envs import ENV_ID
from abs_gym.envs.core import SCORE_METRICS
from abs_gym.errors import ConfigError

TYRE_MODELS = ("stretched_string", "modified_string", "contact_mass")
SURFACES = ("dry", "wet", "snow")
MANOEUVRES = ("straight", "turn")
BUILTIN_POLICIES = ("bosch", "no_abs", "ideal_slip")

#: metrics taken from the env's final ``info`` (see AbsBrakingEnv "Episode End")
METRICS = SCORE_METRICS
ROW_FIELDS = (
    "policy",
    "tyre_model",
    "surface",
    "manoeuvre",
    "seed",
    *METRICS,
    "mean_return",
    "episode_steps",
    "numerical_failure",
)


@dataclasses.dataclass(frozen=True)
class Case:
    tyre_model: str
    surface: str
    manoeuvre: str
    seed: int


def benchmark_suite(
    episodes: int = 3,
    tyre_models: Sequence[str] = TYRE_MODELS,
    surfaces: Sequence[str] = SURFACES,
    manoeuvres: Sequence[str] = MANOEUVRES,
    seed: int = 1000,
) -> list[Case]:
    """The fixed benchmark: each tyre model x surface x manoeuvre, ``episodes`` seeds each."""
    if episodes <= 0:
        raise ConfigError("episodes must be positive")
    for name, vals, valid in (
        ("tyre model", tyre_models, TYRE_MODELS),
        ("surface", surfaces, SURFACES),
        ("manoeuvre", manoeuvres, MANOEUVRES),
    ):
        for v in vals:
            if v not in valid:
                raise ConfigError(f"unknown {name} {v!r}; valid: {', '.join(valid)}")
    return [
        Case(t, s, m, seed + k)
        for t in tyre_models
        for s in surfaces
        for m in manoeuvres
        for k in range(episodes)
    ]


# ---- policies -----------------------------------------------------------------------------


class SB3Policy:
    """Adapter: an SB3 model (+ VecNormalize statistics) acting in a single env."""

    def __init__(self, model, vec_normalize=None, name: str = "learned", io=None):
        from gymnasium import spaces
        from stable_baselines3.common.vec_env import VecNormalize

        from agents.training import PolicyIO

        self.model = model
        self.name = name
        # identity I/O for models trained on the bare env
        self.io = io if io is not None else PolicyIO(slip_features=False, action="rate")
        self.action_mode = "continuous" if isinstance(model.action_space, spaces.Box) else "valve"
        self.vecnorm = None
        self._vhat = None
        if vec_normalize is not None:
            v = vec_normalize
            while v is not None and not isinstance(v, VecNormalize):
                v = getattr(v, "venv", None)
            self.vecnorm = v

    def reset(self, env=None) -> None:
        self._vhat = None  # the PolicyIO speed observer (if any) starts with each episode

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        vhat = None
        if self.io.speed_observer:
            if getattr(self, "_vhat", None) is None:
                self._vhat = self.io.observer_init(obs)
            else:
                self._vhat = self.io.observer_step(self._vhat, obs)
            vhat = self._vhat
        o = self.io.observe(obs, vhat)
        if self.vecnorm is not None and self.vecnorm.norm_obs:
            o = self.vecnorm.normalize_obs(o)
        action, _ = self.model.predict(o, deterministic=deterministic)
        if self.action_mode == "continuous":
            action = self.io.act(action, obs)
        return action, state


def load_sb3_policy(path: str | Path, name: str | None = None) -> SB3Policy:
    """Load an SB3 model zip (or folder with model.zip) and its VecNormalize statistics."""
    from stable_baselines3 import PPO, SAC, TD3

    path = Path(path)
    model_file = path / "model.zip" if path.is_dir() else path
    if not model_file.exists():
        raise ConfigError(f"no SB3 model at {path} (expected a .zip or a folder with model.zip)")
    model = None
    errors = []
    for cls in (PPO, SAC, TD3):
        try:
            model = cls.load(str(model_file), device="cpu")
            break
        except Exception as exc:  # noqa: BLE001 - try the next algorithm
            errors.append(f"{cls.__name__}: {exc}")
    if model is None:
        raise ConfigError(f"cannot load {model_file} as PPO/SAC/TD3: {'; '.join(errors)}")
    vn = model_file.with_name("vecnormalize.pkl")
    vecnorm = None
    if vn.exists():
        import pickle

        with open(vn, "rb") as f:
            vecnorm = pickle.load(f)
        vecnorm.training = False
        vecnorm.norm_reward = False
    from agents.training import load_policy_io

    io = load_policy_io(model_file.with_name("policy_io.json"))
    return SB3Policy(model, vecnorm, name=name or model_file.parent.name, io=io)


def resolve_policy(policy: Any):
    """A policy object from a name, a path or an object with ``predict``."""
    if isinstance(policy, str) and policy in BUILTIN_POLICIES:
        import agents

        return {
            "bosch": agents.BoschAbsPolicy,
            "no_abs": agents.NoAbsPolicy,
            "ideal_slip": agents.IdealSlipPolicy,
        }[policy]()
    if isinstance(policy, (str, Path)):
        p = Path(policy)
        if p.exists():
            return load_sb3_policy(p)
        raise ConfigError(
            f"unknown policy {policy!r}: not one of {', '.join(BUILTIN_POLICIES)} and no such file"
        )
    if hasattr(policy, "predict"):
        return policy
    raise ConfigError(f"cannot use {policy!r} as a policy")


# ---- running ------------------------------------------------------------------------------


def run_episode(env, policy, case: Case, on_step=None) -> dict[str, Any]:
    """One episode of ``policy`` on ``case``; returns its score row. ``on_step()``, if given, is
    called after the reset and after every step (to record traces)."""
    obs, info = env.reset(
        seed=case.seed,
        options={
            "tyre_model": case.tyre_model,
            "surface": case.surface,
            "manoeuvre": case.manoeuvre,
        },
    )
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
        "surface": info["surface"],
        "manoeuvre": info["manoeuvre"],
        "seed": case.seed,
    }
    for m in METRICS:
        row[m] = float(info.get(m, math.nan))
    row["mean_return"] = ret
    row["episode_steps"] = steps
    row["numerical_failure"] = bool(info.get("numerical_failure", False))
    return row


def evaluate_policy(
    policy: Any, suite: Iterable[Case], env_kwargs: dict | None = None, progress: bool = False
) -> list[dict]:
    """Run ``policy`` on every case of ``suite``; one row per episode."""
    import gymnasium as gym

    import abs_gym  # noqa: F401  (registers the env ids)

    pol = resolve_policy(policy)
    env = gym.make(ENV_ID, **(env_kwargs or {}))
    rows = []
    cases = list(suite)
    it = cases
    if progress:
        from tqdm import tqdm

        it = tqdm(cases, desc=f"evaluating {getattr(pol, 'name', 'policy')}", unit="ep")
    try:
        for case in it:
            rows.append(run_episode(env, pol, case))
    finally:
        env.close()
    return rows


def summarise(rows: Sequence[dict]) -> list[dict]:
    """Mean (and ``*_std``) of each metric per policy x tyre model x surface x manoeuvre."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["policy"], r["tyre_model"], r["surface"], r["manoeuvre"]), []).append(
            r
        )
    out = []
    for (pol, tyre, surf, man), rs in groups.items():
        d: dict[str, Any] = {
            "policy": pol,
            "tyre_model": tyre,
            "surface": surf,
            "manoeuvre": man,
            "episodes": len(rs),
        }
        for m in (*METRICS, "mean_return"):
            v = np.array([r[m] for r in rs], dtype=float)
            d[m] = float(np.mean(v))
            d[m + "_std"] = float(np.std(v))
        d["numerical_failures"] = int(sum(r["numerical_failure"] for r in rs))
        out.append(d)
    return out


def compare_table(rows: Sequence[dict]) -> str:
    """Markdown table: one line per tyre model x surface x manoeuvre, policies side by side."""
    summ = summarise(rows)
    policies = list(dict.fromkeys(r["policy"] for r in summ))
    cells = list(dict.fromkeys((r["tyre_model"], r["surface"], r["manoeuvre"]) for r in summ))
    by = {(r["policy"], r["tyre_model"], r["surface"], r["manoeuvre"]): r for r in summ}
    head = (
        "| tyre model | surface | manoeuvre | "
        + " | ".join(f"{p}: distance m (eff.) / lat. dev. m" for p in policies)
        + " |"
    )
    lines = [head, "|" + "---|" * (3 + len(policies))]
    for cell in cells:
        parts = []
        for p in policies:
            r = by.get((p, *cell))
            if r is None:
                parts.append("-")
                continue
            parts.append(
                f"{r['braking_distance_m']:.2f} ± {r['braking_distance_m_std']:.2f} ({r['abs_efficiency']:.3f}) / {r['max_lateral_deviation_m']:.2f}"
            )
        lines.append(f"| {cell[0]} | {cell[1]} | {cell[2]} | " + " | ".join(parts) + " |")
    return "\n".join(lines)


#: columns of the score table (Markdown): (header, summary key, format, turn only)
SCORE_COLUMNS = (
    ("braking distance m", "braking_distance_m", "{:.2f} ± {:.2f}", False),
    ("ABS efficiency", "abs_efficiency", "{:.3f}", False),
    ("stopping time s", "stopping_time_s", "{:.2f}", False),
    ("max lat. dev. m", "max_lateral_deviation_m", "{:.2f}", True),
    ("final heading err. deg", "final_heading_error_rad", "{:.1f}", True),
    ("wheel-lock time s", "wheel_lock_time_s", "{:.3f}", False),
    ("mean return", "mean_return", "{:.3f}", False),
)


def score_table(rows: Sequence[dict], tyre_model: str | None = None) -> str:
    """Markdown score table: one line per cell x policy (policies of a cell adjacent).

    Columns :data:`SCORE_COLUMNS`; the braking distance is the mean ± the standard deviation
    over the seeds; lateral deviation and heading error are given in the turn only.
    """
    summ = [r for r in summarise(rows) if tyre_model is None or r["tyre_model"] == tyre_model]
    policies = list(dict.fromkeys(r["policy"] for r in summ))
    cells = list(dict.fromkeys((r["tyre_model"], r["surface"], r["manoeuvre"]) for r in summ))
    by = {(r["policy"], r["tyre_model"], r["surface"], r["manoeuvre"]): r for r in summ}
    head = "| tyre model | surface | manoeuvre | policy | " + " | ".join(
        c[0] for c in SCORE_COLUMNS
    )
    lines = [head + " |", "|" + "---|" * (4 + len(SCORE_COLUMNS))]
    for cell in cells:
        for p in policies:
            r = by.get((p, *cell))
            if r is None:
                continue
            parts = []
            for _, key, fmt, turn_only in SCORE_COLUMNS:
                if turn_only and cell[2] != "turn":
                    parts.append("-")
                elif key == "braking_distance_m":
                    parts.append(fmt.format(r[key], r[key + "_std"]))
                elif key == "final_heading_error_rad":
                    parts.append(fmt.format(math.degrees(r[key])))
                else:
                    parts.append(fmt.format(r[key]))
            lines.append(f"| {cell[0]} | {cell[1]} | {cell[2]} | {p} | " + " | ".join(parts) + " |")
    return "\n".join(lines)


def goal_table(rows: Sequence[dict], learned: str) -> str:
    """Issue-6 goal check for policy ``learned``: per cell its distance beside Bosch, the
    ideal-slip oracle and no ABS, whether it brakes no longer than Bosch, the turn's lateral
    deviation beside Bosch's, and the share of the Bosch-to-oracle gap it closes."""
    by = {(r["policy"], r["tyre_model"], r["surface"], r["manoeuvre"]): r for r in summarise(rows)}
    head = (
        "| tyre model | surface | manoeuvre | learned m | Bosch m | ideal m | no ABS m "
        "| learned <= Bosch | lat. dev. learned / Bosch m | gap closed |"
    )
    lines = [head, "|" + "---|" * 10]
    cells = list(dict.fromkeys((r["tyre_model"], r["surface"], r["manoeuvre"]) for r in rows))
    for cell in cells:
        get = {p: by.get((p, *cell)) for p in (learned, "bosch", "ideal_slip", "no_abs")}
        if get[learned] is None or get["bosch"] is None:
            continue

        def d(p, get=get):
            return get[p]["braking_distance_m"] if get[p] is not None else math.nan

        ld, bd, idd = d(learned), d("bosch"), d("ideal_slip")
        ok = "yes" if ld <= bd else "**no**"
        if cell[2] == "turn":
            la = get[learned]["max_lateral_deviation_m"]
            lb = get["bosch"]["max_lateral_deviation_m"]
            lat = f"{la:.2f} / {lb:.2f}" + ("" if la <= lb else " **(larger)**")
        else:
            lat = "-"
        if bd - idd > 0.05:
            gap = f"{100 * (bd - ld) / (bd - idd):.0f} %"
        else:
            gap = "(oracle not shorter than Bosch)"
        lines.append(
            f"| {cell[0]} | {cell[1]} | {cell[2]} | {ld:.2f} | {bd:.2f} | {idd:.2f} | "
            f"{d('no_abs'):.2f} | {ok} | {lat} | {gap} |"
        )
    return "\n".join(lines)


def write_scores(rows: Sequence[dict], stem: str | Path) -> None:
    """``stem``.json (per-episode rows), ``stem``.csv (summary per cell x policy), ``stem``.md
    (the score table per tyre model, then the side-by-side distance comparison)."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    stem.with_suffix(".json").write_text(json.dumps(list(rows), indent=1))
    summ = summarise(rows)
    if summ:
        with open(stem.with_suffix(".csv"), "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(summ[0]))
            w.writeheader()
            w.writerows(summ)
    parts = []
    for tm in dict.fromkeys(r["tyre_model"] for r in summ):
        parts.append(f"### {tm}\n\n" + score_table(rows, tm))
    parts.append("### side by side\n\n" + compare_table(rows))
    stem.with_suffix(".md").write_text("\n\n".join(parts) + "\n")


def plot_scores(rows: Sequence[dict], path: str | Path) -> None:
    """Bar chart of braking distance per tyre model x surface (one bar per policy)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    summ = summarise(rows)
    policies = list(dict.fromkeys(r["policy"] for r in summ))
    mans = list(dict.fromkeys(r["manoeuvre"] for r in summ))
    fig, axes = plt.subplots(1, len(mans), figsize=(6 * len(mans), 4), squeeze=False)
    for ax, man in zip(axes[0], mans, strict=True):
        cells = list(
            dict.fromkeys((r["tyre_model"], r["surface"]) for r in summ if r["manoeuvre"] == man)
        )
        x = np.arange(len(cells))
        w = 0.8 / max(1, len(policies))
        for i, p in enumerate(policies):
            vals = [
                next(
                    (
                        r["braking_distance_m"]
                        for r in summ
                        if (r["policy"], r["tyre_model"], r["surface"], r["manoeuvre"])
                        == (p, *c, man)
                    ),
                    np.nan,
                )
                for c in cells
            ]
            ax.bar(x + i * w, vals, w, label=p)
        ax.set_xticks(x + 0.4 - w / 2, [f"{t.split('_')[0]}\n{s}" for t, s in cells], fontsize=7)
        ax.set_ylabel("braking distance [m]")
        ax.set_title(man)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def record_episode(policy: Any, case: Case, env_kwargs: dict | None = None) -> dict:
    """One episode of ``policy`` with its traces (time from brake application): vehicle
    speed, wheel circumferential speeds, true slips and caliper pressures per wheel, path."""
    import gymnasium as gym

    import abs_gym  # noqa: F401
    from abs_gym.physics import state as S

    pol = resolve_policy(policy)
    kw = dict(env_kwargs or {})
    kw.setdefault("action_mode", getattr(pol, "action_mode", "continuous"))
    env = gym.make(ENV_ID, **kw)
    core = env.unwrapped.core
    h: dict[str, list] = {
        k: [] for k in ("t", "speed", "wheel_speed", "slip", "pressure", "X", "Y")
    }

    def rec():
        x = core.batch.X[0]
        h["t"].append(x[S.S_T])
        h["speed"].append(math.hypot(x[S.S_U], x[S.S_V]))
        h["wheel_speed"].append(x[S.S_OMEGA : S.S_OMEGA + 4] * x[S.O_RE : S.O_RE + 4])
        h["slip"].append(x[S.O_KAPPA : S.O_KAPPA + 4].copy())
        h["pressure"].append(x[S.O_PCAL : S.O_PCAL + 4].copy())
        h["X"].append(x[S.S_X])
        h["Y"].append(x[S.S_Y])

    try:
        row = run_episode(env, pol, case, on_step=rec)
    finally:
        env.close()
    out = {k: np.asarray(v) for k, v in h.items()}
    out["t"] = out["t"] - out["t"][0]
    out["name"] = getattr(pol, "name", "policy")
    out["braking_distance_m"] = row["braking_distance_m"]
    return out


def plot_traces(traces: Sequence[dict], path: str | Path, title: str = "") -> None:
    """Speed / wheel speeds, slips and caliper pressures of one episode per policy."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(traces)
    fig, axes = plt.subplots(3, n, figsize=(5.5 * n, 7.5), squeeze=False, sharex="col")
    wheels = ("FL", "FR", "RL", "RR")
    for j, tr in enumerate(traces):
        t = tr["t"]
        ax = axes[0, j]
        ax.plot(t, tr["speed"], "k", lw=1.6, label="vehicle")
        for w in range(4):
            ax.plot(t, tr["wheel_speed"][:, w], lw=0.8, label=wheels[w])
        ax.set_ylabel("speed [m/s]")
        ax.set_title(f"{tr['name']}: {tr['braking_distance_m']:.2f} m")
        ax.legend(fontsize=7)
        ax = axes[1, j]
        for w in range(4):
            ax.plot(t, tr["slip"][:, w], lw=0.8, label=wheels[w])
        ax.set_ylim(-1.05, 0.1)
        ax.set_ylabel("slip kappa [-]")
        ax = axes[2, j]
        for w in range(4):
            ax.plot(t, tr["pressure"][:, w] / 1e5, lw=0.8, label=wheels[w])
        ax.set_ylabel("caliper pressure [bar]")
        ax.set_xlabel("time from brake application [s]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--policy", action="append", required=True, help="bosch|no_abs|ideal_slip|PATH (repeatable)"
    )
    ap.add_argument("--episodes", type=int, default=3, help="seeds per cell (K)")
    ap.add_argument("--seed", type=int, default=1000, help="first seed of the suite")
    ap.add_argument("--tyre-models", default=",".join(TYRE_MODELS))
    ap.add_argument("--surfaces", default=",".join(SURFACES))
    ap.add_argument("--manoeuvres", default=",".join(MANOEUVRES))
    ap.add_argument(
        "--action-mode",
        choices=["valve", "continuous"],
        default=None,
        help="env action mode (default: the policy's own)",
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
        "--trace",
        default=None,
        help="tyre_model,surface,manoeuvre of the traces plot (default: the suite's first cell)",
    )
    args = ap.parse_args(argv)

    suite = benchmark_suite(
        episodes=args.episodes,
        tyre_models=args.tyre_models.split(","),
        surfaces=args.surfaces.split(","),
        manoeuvres=args.manoeuvres.split(","),
        seed=args.seed,
    )
    policies = list(args.policy)
    if args.baselines:
        policies += [p for p in ("bosch", "ideal_slip") if p not in policies]
    rows: list[dict] = []
    for p in policies:
        pol = resolve_policy(p)
        env_kwargs = {}
        if args.speed_kmh:
            sp = [float(v) / 3.6 for v in args.speed_kmh.split(",")]
            env_kwargs["speed"] = sp[0] if len(sp) == 1 else tuple(sp)
        mode = args.action_mode or getattr(pol, "action_mode", None)
        if mode:
            env_kwargs["action_mode"] = mode
        rows += evaluate_policy(pol, suite, env_kwargs=env_kwargs, progress=True)
    print(score_table(rows))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=1))
    if args.out:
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
