"""The benchmark's ceiling: the shortest stop found for a cell with full knowledge.

    python -m agents.benchmark.ceiling --split test_in --table agents/benchmark/ceiling_table.json
    python -m agents.benchmark.ceiling --split test_in --cells contact_mass/snow/turn \\
        --budget 3000 --starts 2 --table out/ceiling.json
    python -m agents.benchmark.ceiling --split test_out --cells "contact_mass/split_mu" \\
        --table out/ceiling.json

The ceiling of a :class:`~agents.benchmark.splits.BenchCell` is the shortest braking distance
that a schedule of per-wheel slip targets, chosen with full knowledge of the episode (the true
state, the μ map, the whole future: the schedule is optimised on this very episode), reaches on
the plant. It is found by numerical optimisation through the same simulator:

* **Action space**: the env's ``slip_target`` mode with ``slip_source="true"``: every 2 ms an
  inner loop drives each wheel's *true* longitudinal slip to its target through the plant's
  modulator (valves, pump, hydraulic rate limits and every hydraulic fault of the cell stay in
  force; the ECU's wheel-speed sensors do not limit it). The cell's own plant options
  (``env_kwargs``: tyre file, vehicle, sensors, faults) and episode (``options``, ``seed``) are
  those of the benchmark's episodes. The target is updated every 2 ms with a phase lead
  (``lead_s`` x the slip's rate of growth is subtracted), which damps the inner loop's limit
  cycle on the true slip (docs/benchmark_ceiling.md). Targets are capped at ``slip_max`` (0.4:
  no wheel lock unless ``slip_max=1``).
* **Parameterisation**: per wheel, ``knots`` slip-target magnitudes at equally spaced fractions
  of the initial speed (``v / v0`` = 1 ... 0), interpolated linearly in ``v / v0`` (the true
  speed): ``4 x knots`` numbers. The optimiser's coordinates are the logarithms of the targets
  relative to the ideal-slip oracle's target (0.75 x the peak-friction slip of the wheel), so
  0 is the oracle's schedule and one unit of step size is a relative change.
* **Optimiser**: CMA-ES (:mod:`cma`, Hansen 2016) with a fixed seed; each generation's
  candidates are evaluated as the rows of one batched env (``gymnasium.make_vec``), i.e. one
  numba call per 2 ms step for the whole population. When CMA-ES stops early it restarts
  from the best point with half the step; ``starts`` > 1 runs the budget again from the warm
  start with other seeds.
* **Warm start**: the trajectories of the known controllers (Bosch, the ideal-slip oracle, the
  shipped learned policy by default) are replayed: each one's true slip per wheel over
  ``v / v0`` is fitted to the knots (least squares on the hat functions) and evaluated; the
  best of them (and the oracle's schedule) is the start of CMA-ES. The reference controllers'
  (Bosch, oracle, no ABS, the shipped policy) distances are recorded; while one of them is
  shorter after the budget, the search goes on from its best point (up to ``restarts`` more
  budgets), then :func:`compute_ceiling` raises unless ``require_below=False``.
* **Lateral constraint**: a candidate is feasible when it stops without a numerical failure
  and its maximum lateral deviation from the intended path is no larger than Bosch's in the
  same cell (at least :data:`LAT_FLOOR_M`, so that a straight stop on a uniform road, where
  Bosch's is ~0, is not over-constrained by millimetres). CMA-ES minimises ``distance +
  LAT_PENALTY x max(0, lat - bound)``; the reported ceiling is the best *feasible* candidate.

Deterministic: the same cell, configuration and optimiser seed give the same ceiling (the
simulator is deterministic and the rows of a batch are independent).

:func:`load_ceiling_table` / :func:`ceiling_distance` read the shipped table
``ceiling_table.json`` (package data); :func:`ceiling_efficiency` is the ceiling's efficiency
of a controller (ceiling / distance: 1 = the ceiling).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import re
import shlex
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from abs_gym.envs.task import G
from abs_gym.errors import ConfigError
from agents.benchmark.splits import BenchCell, split_cells
from agents.scores import ceiling_efficiency as ceiling_efficiency  # re-exported

TABLE_PATH = Path(__file__).with_name("ceiling_table.json")
#: the shipped learned policy (a warm start, and one of the controllers the ceiling must beat)
PRETRAINED = Path(__file__).resolve().parents[1] / "pretrained" / "ppo_slip_published"
#: the controllers the ceiling is checked against (and warm-started from)
REFERENCE_POLICIES = ("bosch", "ideal_slip", "no_abs", "pretrained")
#: the lateral-deviation bound is Bosch's, but at least this [m] (straight stops on a uniform
#: road: Bosch's is ~1 mm, a 5 cm drift of a straight stop is no loss of stability)
LAT_FLOOR_M = 0.05
#: CMA-ES's penalty per metre of lateral deviation above the bound [m of distance per m]
LAT_PENALTY = 200.0
#: the smallest slip-target magnitude of the search (a wheel can still be left unbraked: the
#: inner loop releases it fully while its slip is above the target)
SLIP_MIN = 0.002
#: the objective of a candidate whose episode failed numerically or did not stop [m]
FAIL_PENALTY = 1.0e4
TABLE_VERSION = 1
CMD = "python -m agents.benchmark.ceiling --split {split} --cells {label} --table {table}"


@dataclasses.dataclass(frozen=True)
class CeilingConfig:
    """The search's settings (module docstring).

    ``knots``: slip-target knots per wheel over v / v0; ``budget``: episodes evaluated by
    CMA-ES (warm starts not counted); ``popsize``: candidates per generation (rows of the
    batched env); ``sigma0``: CMA-ES's initial step (in log units of the slip target);
    ``slip_max``: the largest slip-target magnitude; ``decision_period`` [s]: how often the
    schedule's target is updated (the inner loop runs every 2 ms); ``seed``: the optimiser's
    seed; ``warm_start``: controllers whose trajectories start the search (``bosch``,
    ``ideal_slip``, ``no_abs``, ``pretrained`` or a policy path); ``restarts``: extensions of
    the budget from the best point while a reference controller is still shorter; ``starts``:
    independent runs of the budget from the warm start (other seeds; the best of all
    candidates is the ceiling)."""

    knots: int = 6
    budget: int = 2000
    popsize: int = 24
    sigma0: float = 0.25
    slip_max: float = 0.4
    decision_period: float = 0.002
    slip_gain: float = 20.0
    lead_s: float = 0.01
    seed: int = 0
    warm_start: tuple = ("ideal_slip", "bosch", "pretrained")
    restarts: int = 2
    starts: int = 1

    def __post_init__(self):
        checks = (
            ("knots", self.knots, 2, 40),
            ("budget", self.budget, 0, 10**7),
            ("popsize", self.popsize, 4, 4096),
            ("restarts", self.restarts, 0, 100),
            ("starts", self.starts, 1, 100),
        )
        for name, v, lo, hi in checks:
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
                raise ConfigError(f"ceiling {name} must be an integer in [{lo}, {hi}], got {v!r}")
        for name, v, lo, hi in (
            ("sigma0", self.sigma0, 1e-4, 5.0),
            ("slip_max", self.slip_max, 0.05, 1.0),
            ("decision_period", self.decision_period, 0.002, 0.1),
            ("slip_gain", self.slip_gain, 0.1, 1000.0),
            ("lead_s", self.lead_s, 0.0, 0.5),
        ):
            if not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
                raise ConfigError(f"ceiling {name} must be a number in [{lo}, {hi}], got {v!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            raise ConfigError(f"ceiling seed must be an integer, got {self.seed!r}")

    def env_kwargs(self) -> dict[str, Any]:
        """The action mode of the search (over the cell's own env kwargs)."""
        return {
            "action_mode": "slip_target",
            "slip_source": "true",
            "slip_target_max": float(self.slip_max),
            "slip_target_mid": None,
            "decision_period": float(self.decision_period),
            "slip_gain": float(self.slip_gain),
        }


def _check_cell(cell: Any) -> BenchCell:
    if not isinstance(cell, BenchCell):
        raise ConfigError(f"a ceiling needs a BenchCell, got {type(cell).__name__}: {cell!r}")
    return cell


# ---- evaluating schedules in a batched env -------------------------------------------------


class ScheduleEvaluator:
    """Episodes of one cell under slip-target schedules, ``rows`` at a time (one batched env).

    A schedule is an array ``(4, knots)`` of slip-target magnitudes at the speed fractions
    :attr:`u_knots` (1 ... 0 of v0 in steps, stored ascending: 0 ... 1)."""

    def __init__(self, cell: BenchCell, config: CeilingConfig, rows: int | None = None):
        import gymnasium as gym

        from abs_gym.envs import PLANT_ID

        self.cell = _check_cell(cell)
        self.config = config
        self.rows = int(rows or config.popsize)
        kw = dict(cell.env_kwargs)
        kw.update(config.env_kwargs())
        kw["parallel"] = False  # one core; rows are independent, so results are the same
        self.env = gym.make_vec(PLANT_ID, num_envs=self.rows, **kw)
        self.u_knots = np.linspace(0.0, 1.0, config.knots)
        self.episodes = 0
        self.wall_s = 0.0
        self.cpu_s = 0.0
        # the episode's start (the same in every row): peak slips, initial speed
        self.env.reset(seed=[cell.seed] * self.rows, options=dict(cell.options))
        core = self.env.unwrapped.core
        self.kappa_peak = np.abs(core.kappa_peak[0]).copy()
        self.v0 = float(core.batch.speed()[0])
        self.mu = float(core.batch.mu_peak()[0])

    @property
    def base(self) -> np.ndarray:
        """The oracle's slip targets per wheel (0.75 x the peak-friction slip)."""
        return np.clip(0.75 * self.kappa_peak, 0.01, self.config.slip_max)

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The optimiser's box per coordinate: slip targets from :data:`SLIP_MIN` to
        ``slip_max``."""
        lo = np.repeat(np.log(SLIP_MIN / self.base), self.config.knots)
        hi = np.repeat(np.log(self.config.slip_max / self.base), self.config.knots)
        return lo, hi

    def to_schedule(self, x: np.ndarray) -> np.ndarray:
        """Optimiser coordinates (4 * knots,) -> slip targets (4, knots)."""
        x = np.asarray(x, dtype=float).reshape(4, self.config.knots)
        return np.clip(self.base[:, None] * np.exp(x), SLIP_MIN, self.config.slip_max)

    def to_coords(self, sched: np.ndarray) -> np.ndarray:
        s = np.asarray(sched, dtype=float)
        x = np.log(np.clip(s, SLIP_MIN, self.config.slip_max) / self.base[:, None]).ravel()
        lo, hi = self.bounds
        margin = 1e-6 * (hi - lo)
        return np.clip(x, lo + margin, hi - margin)

    def evaluate(self, schedules: Sequence[np.ndarray]) -> list[dict]:
        """One episode per schedule; a row per schedule: distance, lateral deviation, lock time,
        stopping time, whether it stopped and failed (with the error)."""
        out: list[dict] = []
        for i in range(0, len(schedules), self.rows):
            out += self._batch(schedules[i : i + self.rows])
        return out

    def _batch(self, schedules: Sequence[np.ndarray]) -> list[dict]:
        t0, c0 = time.perf_counter(), time.process_time()
        n = len(schedules)
        sched = np.zeros((self.rows, 4, self.config.knots))
        sched[:n] = np.asarray(schedules, dtype=float)
        sched[n:] = sched[0]  # spare rows repeat the first schedule (ignored)
        env = self.env
        env.reset(seed=[self.cell.seed] * self.rows, options=dict(self.cell.options))
        core = env.unwrapped.core
        smax = self.config.slip_max
        u = self.u_knots
        done = np.zeros(self.rows, dtype=bool)
        res: list[dict | None] = [None] * self.rows
        act = np.zeros((self.rows, 4))
        lead = self.config.lead_s / self.config.decision_period
        m_prev = np.abs(core.batch.slips())
        while not done[:n].all():
            frac = np.clip(core.batch.speed() / self.v0, 0.0, 1.0)
            # piecewise-linear interpolation over u (ascending knots) per row and wheel
            j = np.clip(np.searchsorted(u, frac, side="right") - 1, 0, len(u) - 2)
            w = ((frac - u[j]) / (u[j + 1] - u[j]))[:, None]
            rows = np.arange(self.rows)
            s = sched[rows, :, j] * (1.0 - w) + sched[rows, :, j + 1] * w
            # phase lead: the target falls while the slip grows (lead_s x its rate), which
            # damps the inner loop's limit cycle on the true slip
            m = np.abs(core.batch.slips())
            s -= lead * (m - m_prev)
            m_prev = m
            np.clip(s, 0.0, smax, out=s)
            np.multiply(s, 2.0 / smax, out=act)
            act -= 1.0
            _, _, term, trunc, info = env.step(act)
            fin = (term | trunc) & ~done
            for i in np.nonzero(fin)[0]:
                failed = bool(info["numerical_failure"][i])
                res[i] = {
                    "braking_distance_m": float(info["braking_distance_m"][i]),
                    "max_lateral_deviation_m": float(info["max_lateral_deviation_m"][i]),
                    "wheel_lock_time_s": float(info["wheel_lock_time_s"][i]),
                    "stopping_time_s": float(info["stopping_time_s"][i]),
                    "stopped": bool(info["stopped"][i]),
                    "numerical_failure": failed,
                }
                if failed and "error" in info:
                    res[i]["error"] = str(info["error"][i])
            done |= fin
        self.episodes += n
        self.wall_s += time.perf_counter() - t0
        self.cpu_s += time.process_time() - c0
        return [r for r in res[:n]]  # type: ignore[misc]

    def close(self) -> None:
        self.env.close()


# ---- reference controllers and warm starts -------------------------------------------------


def _resolve(name: str):
    from agents.evaluate import resolve_policy

    if name == "pretrained":
        pol = resolve_policy(str(PRETRAINED))
        pol.name = "pretrained"
        return pol
    return resolve_policy(name)


def reference_runs(cell: BenchCell, names: Sequence[str] = REFERENCE_POLICIES) -> dict[str, dict]:
    """Each controller's episode of the cell as the benchmark runs it
    (:meth:`BenchCell.make_env <agents.benchmark.splits.BenchCell.make_env>`: the cell's env
    kwargs, the controller's own action mode, then :func:`agents.evaluate.run_episode`): ``{name: {"row": score row, "speed": (T,),
    "slip": (T, 4)}}`` with the true speed and slips after every step. ConfigError if an
    episode fails numerically."""
    from agents.evaluate import run_episode

    _check_cell(cell)
    out = {}
    for name in names:
        pol = _resolve(name)
        env = cell.make_env(pol)
        b = env.unwrapped.core.batch
        speed, slip = [], []

        def rec(b=b, speed=speed, slip=slip):
            speed.append(float(b.speed()[0]))
            slip.append(b.slips()[0])

        try:
            row = run_episode(env, pol, cell.case(), on_step=rec)
        finally:
            env.close()
        if row["numerical_failure"]:
            raise ConfigError(f"{cell.key}: the {name} episode failed numerically")
        out[name] = {"row": row, "speed": np.array(speed), "slip": np.array(slip)}
    return out


def fit_schedule(trace: dict, u_knots: np.ndarray, v0: float, slip_max: float) -> np.ndarray:
    """A controller's true slip per wheel over v / v0 fitted to the knots (least squares on
    the piecewise-linear hat functions; the last 2.5 m/s, where the inner loops apply full
    pressure, is left out)."""
    frac = np.asarray(trace["speed"], dtype=float) / v0
    slip = np.abs(np.asarray(trace["slip"], dtype=float))
    keep = (frac > max(0.03, 2.5 / v0)) & (frac <= 1.0)
    frac, slip = frac[keep], slip[keep]
    k = len(u_knots)
    if len(frac) < k:
        return np.full((4, k), 0.1)
    a = np.zeros((len(frac), k))
    j = np.clip(np.searchsorted(u_knots, frac, side="right") - 1, 0, k - 2)
    w = (frac - u_knots[j]) / (u_knots[j + 1] - u_knots[j])
    a[np.arange(len(frac)), j] = 1.0 - w
    a[np.arange(len(frac)), j + 1] = w
    reg = 1e-3 * np.eye(k)  # knots without samples take their neighbours' values
    lap = np.diff(np.eye(k), 2, axis=0) if k > 2 else np.zeros((0, k))
    m = np.vstack([a, 0.3 * lap * math.sqrt(len(frac) / k), reg])
    out = np.zeros((4, k))
    for wh in range(4):
        rhs = np.concatenate(
            [slip[:, wh], np.zeros(len(lap)), np.full(k, 1e-3 * slip[:, wh].mean())]
        )
        out[wh] = np.linalg.lstsq(m, rhs, rcond=None)[0]
    return np.clip(out, 0.005, slip_max)


# ---- the search ----------------------------------------------------------------------------


def _objective(r: dict, lat_bound: float) -> float:
    if r["numerical_failure"] or not r["stopped"] or not math.isfinite(r["braking_distance_m"]):
        return FAIL_PENALTY
    return r["braking_distance_m"] + LAT_PENALTY * max(
        0.0, r["max_lateral_deviation_m"] - lat_bound
    )


def _feasible(r: dict, lat_bound: float) -> bool:
    return (
        not r["numerical_failure"]
        and r["stopped"]
        and math.isfinite(r["braking_distance_m"])
        and r["max_lateral_deviation_m"] <= lat_bound
    )


def compute_ceiling(
    cell: BenchCell,
    config: CeilingConfig | None = None,
    references: Sequence[str] = REFERENCE_POLICIES,
    require_below: bool = True,
    log=None,
) -> dict:
    """The ceiling of ``cell`` (module docstring): returns its table entry.

    ``references``: the controllers whose distance it must not exceed (their rows are in the
    entry); with ``require_below`` a ceiling longer than any of them raises ConfigError (the
    search is not done: give it more budget)."""
    cell = _check_cell(cell)
    config = config or CeilingConfig()
    try:
        import cma
    except ImportError as e:  # pragma: no cover - depends on the install
        raise ConfigError(
            "the ceiling search needs cma (CMA-ES): pip install 'abs_gym[benchmark]'"
        ) from e
    t_wall, t_cpu = time.perf_counter(), time.process_time()
    names = list(dict.fromkeys(["bosch", *references, *config.warm_start]))
    runs_ref = reference_runs(cell, names)
    refs = {k: v["row"] for k, v in runs_ref.items() if k == "bosch" or k in references}
    lat_bound = max(refs["bosch"]["max_lateral_deviation_m"], LAT_FLOOR_M)
    ev = ScheduleEvaluator(cell, config)
    try:
        # warm starts: the oracle's schedule, each controller's trajectory fitted to the knots
        starts = {"oracle_schedule": ev.base[:, None] * np.ones((1, config.knots))}
        for name in config.warm_start:
            starts[f"fit:{name}"] = fit_schedule(runs_ref[name], ev.u_knots, ev.v0, config.slip_max)
        names_w = list(starts)
        rows_w = ev.evaluate([starts[k] for k in names_w])
        warm = {
            k: {"distance_m": r["braking_distance_m"], "lat_m": r["max_lateral_deviation_m"]}
            for k, r in zip(names_w, rows_w, strict=True)
        }
        n_warm = ev.episodes
        best: dict[str, Any] = {"f": math.inf, "row": None, "sched": None}

        def consider(scheds, rows):
            fs = []
            for s, r in zip(scheds, rows, strict=True):
                f = _objective(r, lat_bound)
                fs.append(f)
                if _feasible(r, lat_bound) and (
                    best["row"] is None
                    or r["braking_distance_m"] < best["row"]["braking_distance_m"]
                ):
                    best.update(f=f, row=r, sched=np.array(s))
            return fs

        fw = consider([starts[k] for k in names_w], rows_w)
        x0 = ev.to_coords(starts[names_w[int(np.argmin(fw))]])
        ref_min = min(r["braking_distance_m"] for r in refs.values())
        gens = 0
        runs: list[dict] = []
        # the budget, then (while a reference controller is still shorter) up to `restarts`
        # extensions of the same size; within each, CMA-ES restarts from the best point with
        # half the step when it stops early
        # `starts` independent runs of the budget from the warm start (other seeds), then the
        # extensions
        x_warm = ev.to_coords(best["sched"]) if best["sched"] is not None else x0
        plan = [(0, k) for k in range(config.starts)]
        plan += [(p, 0) for p in range(1, config.restarts + 1)]
        for phase, start in plan:
            if (
                phase > 0
                and best["row"] is not None
                and best["row"]["braking_distance_m"] <= ref_min
            ):
                break
            used = 0
            sigma = config.sigma0 / (1 + phase)
            first = True
            while used + config.popsize <= config.budget:
                if start > 0 and first:
                    x0 = x_warm
                elif best["sched"] is not None:
                    x0 = ev.to_coords(best["sched"])
                first = False
                es = cma.CMAEvolutionStrategy(
                    x0,
                    sigma,
                    {
                        "popsize": config.popsize,
                        "seed": 1 + int(config.seed) * 1009 + len(runs),
                        "verbose": -9,
                        "bounds": [list(ev.bounds[0]), list(ev.bounds[1])],
                        "tolfun": 1e-4,
                        "tolx": 1e-5,
                    },
                )
                n0 = used
                while used + config.popsize <= config.budget and not es.stop():
                    xs = es.ask()
                    scheds = [ev.to_schedule(x) for x in xs]
                    fs = consider(scheds, ev.evaluate(scheds))
                    es.tell(xs, fs)
                    used += len(xs)
                    gens += 1
                    if log and gens % 20 == 0:
                        b = best["row"]["braking_distance_m"] if best["row"] else math.nan
                        log(f"  {cell.key}: generation {gens}, best feasible {b:.3f} m")
                runs.append(
                    {
                        "phase": phase,
                        "start": start,
                        "sigma0": sigma,
                        "evaluations": used - n0,
                        "stop": sorted(es.stop()),
                    }
                )
                sigma /= 2
    finally:
        ev.close()
    if best["row"] is None:
        raise ConfigError(f"{cell.key}: no feasible schedule found (budget {config.budget})")
    row = best["row"]
    entry = {
        "cell": cell.key,
        "split": cell.split,
        "label": cell.label,
        "ceiling_distance_m": row["braking_distance_m"],
        "max_lateral_deviation_m": row["max_lateral_deviation_m"],
        "lateral_bound_m": lat_bound,
        "wheel_lock_time_s": row["wheel_lock_time_s"],
        "stopping_time_s": row["stopping_time_s"],
        "initial_speed_mps": ev.v0,
        "mu_peak": ev.mu,
        "ideal_distance_m": ev.v0**2 / (2.0 * ev.mu * G),
        "schedule": {
            "speed_fraction_knots": [float(v) for v in ev.u_knots],
            "slip_targets": [[float(v) for v in w] for w in best["sched"]],
        },
        "references": {
            k: {
                "braking_distance_m": r["braking_distance_m"],
                "max_lateral_deviation_m": r["max_lateral_deviation_m"],
            }
            for k, r in refs.items()
        },
        "warm_starts": warm,
        "evaluations": ev.episodes,
        "warm_start_evaluations": n_warm,
        "generations": gens,
        "cma_runs": runs,
        "wall_s": round(time.perf_counter() - t_wall, 2),
        "cpu_s": round(time.process_time() - t_cpu, 2),
        "config": dataclasses.asdict(config),
        "env_kwargs": _jsonable({**cell.env_kwargs, **config.env_kwargs()}),
        "options": _jsonable(cell.options),
        "seed": cell.seed,
        "plant_id": _plant_id(),
    }
    entry["config"]["warm_start"] = list(config.warm_start)
    longer = {
        k: r["braking_distance_m"]
        for k, r in refs.items()
        if r["braking_distance_m"] < row["braking_distance_m"]
    }
    entry["below_all_references"] = not longer
    if longer and require_below:
        raise ConfigError(
            f"{cell.key}: the ceiling found ({row['braking_distance_m']:.3f} m, budget "
            f"{config.budget}) is longer than {', '.join(f'{k} {v:.3f} m' for k, v in longer.items())}: "
            "the search is not done (give it more --budget)"
        )
    return entry


def refresh_references(entry: dict, cell: BenchCell | None = None) -> dict:
    """``entry`` with its reference controllers re-run as :func:`reference_runs` runs them now
    (their distances and lateral deviations, the lateral bound from Bosch's), without a new
    search: for a table written before the way the controllers are run changed. Its schedule is
    replayed and must still be feasible under the new bound and no longer than every
    reference, else ConfigError (recompute the entry). Marks it ``references_refreshed``."""
    if cell is None:
        cell = cell_of_key(entry["cell"])
    names = list(entry["references"])
    rows = {k: v["row"] for k, v in reference_runs(cell, names).items()}
    bound = max(rows["bosch"]["max_lateral_deviation_m"], LAT_FLOOR_M)
    r = replay(entry, cell)
    if abs(r["braking_distance_m"] - entry["ceiling_distance_m"]) > 1e-9:
        raise ConfigError(f"{cell.key}: the stored schedule no longer gives the stored distance")
    longer = {k: v["braking_distance_m"] for k, v in rows.items()
              if v["braking_distance_m"] < entry["ceiling_distance_m"]}  # fmt: skip
    if longer or not _feasible(r, bound):
        raise ConfigError(
            f"{cell.key}: with the references run now the stored ceiling is no ceiling "
            f"(shorter: {longer or 'none'}; lateral {r['max_lateral_deviation_m']:.3f} m, "
            f"bound {bound:.3f} m): recompute it"
        )
    out = dict(entry)
    out["references"] = {
        k: {
            "braking_distance_m": v["braking_distance_m"],
            "max_lateral_deviation_m": v["max_lateral_deviation_m"],
        }
        for k, v in rows.items()
    }
    out["lateral_bound_m"] = bound
    out["below_all_references"] = True
    out["references_refreshed"] = True
    return out


def _portable_path(text: str) -> str:
    """A file of the package's configs as ``configs/<folder>/<file>`` (not the machine's
    absolute path of the checkout that computed the table); other strings unchanged."""
    m = re.search(r"(?:^|[\\/])configs[\\/](\w+)[\\/]([^\\/]+)$", text)
    if m and (text.startswith("/") or re.match(r"^[A-Za-z]:", text)):
        return f"configs/{m.group(1)}/{m.group(2)}"
    return text


def _jsonable(obj: Any) -> Any:
    """``obj`` as JSON data (dataclasses as dicts, paths as strings, anything else by repr):
    the table records a cell's options and env kwargs for the reader, the cell itself is
    rebuilt from its key."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, str):
        return _portable_path(obj)
    if isinstance(obj, (int, float, bool)) or obj is None:
        return obj
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return _portable_path(str(obj))
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        try:
            return {"type": type(obj).__name__, **_jsonable(dataclasses.asdict(obj))}
        except TypeError:
            pass
    return repr(obj)


def _plant_id() -> str:
    from abs_gym.envs import PLANT_ID

    return PLANT_ID


def replay(entry: dict, cell: BenchCell | None = None) -> dict:
    """The episode of a table entry's stored schedule (its score row): a check of the entry."""
    if cell is None:
        cell = cell_of_key(entry["cell"])
    cfg = dict(entry["config"])
    cfg["warm_start"] = tuple(cfg.get("warm_start", ()))
    config = CeilingConfig(**cfg)
    sched = np.asarray(entry["schedule"]["slip_targets"], dtype=float)
    if sched.shape != (4, config.knots):
        raise ConfigError(
            f"{entry['cell']}: stored schedule has shape {sched.shape}, expected (4, {config.knots})"
        )
    ev = ScheduleEvaluator(cell, config, rows=1)
    try:
        return ev.evaluate([sched])[0]
    finally:
        ev.close()


# ---- the table -----------------------------------------------------------------------------


def cell_of_key(key: str) -> BenchCell:
    """The BenchCell ``split:label``."""
    if not isinstance(key, str) or ":" not in key:
        raise ConfigError(f"a cell key is 'split:label', got {key!r}")
    split, label = key.split(":", 1)
    for c in split_cells(split):
        if c.label == label:
            return c
    raise ConfigError(f"unknown cell {key!r}: split {split!r} has no cell {label!r}")


def load_ceiling_table(path: str | Path | None = None) -> dict:
    """The ceiling table (``{"version", "cells": {key: entry}}``; default: the shipped one)."""
    p = Path(path) if path is not None else TABLE_PATH
    if not p.exists():
        raise ConfigError(
            f"no ceiling table at {p}: compute it with "
            f"python -m agents.benchmark.ceiling --split test_in --table {p}"
        )
    try:
        data = json.loads(p.read_text())
    except json.JSONDecodeError as e:
        raise ConfigError(f"ceiling table {p} is not valid JSON: {e}") from e
    if not isinstance(data, dict) or not isinstance(data.get("cells"), dict):
        raise ConfigError(f"ceiling table {p} has no 'cells' mapping")
    return data


def ceiling_entry(cell: BenchCell | str, table: dict | str | Path | None = None) -> dict:
    """The table entry of ``cell`` (a BenchCell or its key); ConfigError naming the cell and the
    command that computes it when the table has none."""
    key = cell.key if isinstance(cell, BenchCell) else str(cell)
    data = table if isinstance(table, dict) else load_ceiling_table(table)
    e = data["cells"].get(key)
    if e is None:
        split, _, label = key.partition(":")
        where = "" if not isinstance(table, (str, Path)) else str(table)
        raise ConfigError(
            f"the ceiling table has no entry for cell {key!r}; compute it with "
            + CMD.format(
                split=split or "test_in",
                label=shlex.quote(label or key),
                table=shlex.quote(where or "agents/benchmark/ceiling_table.json"),
            )
        )
    if not e.get("below_all_references", True):
        longer = {
            k: r["braking_distance_m"]
            for k, r in e.get("references", {}).items()
            if r["braking_distance_m"] < e["ceiling_distance_m"]
        }
        raise ConfigError(
            f"the ceiling table's entry for cell {key!r} ({e['ceiling_distance_m']:.3f} m) is "
            f"longer than {', '.join(f'{k} {v:.3f} m' for k, v in longer.items())}: not a "
            "ceiling (its search is not done; recompute it with a larger --budget)"
        )
    return e


def ceiling_distance(cell: BenchCell | str, table: dict | str | Path | None = None) -> float:
    """The ceiling braking distance [m] of ``cell`` from the table (default: the shipped one)."""
    return float(ceiling_entry(cell, table)["ceiling_distance_m"])


def _write_table(path: Path, entries: dict[str, dict]) -> None:
    data = {"version": TABLE_VERSION, "cells": {}}
    if path.exists():
        data = load_ceiling_table(path)
    data["version"] = TABLE_VERSION
    data["cells"].update(entries)
    data["cells"] = dict(sorted(data["cells"].items()))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1) + "\n")
    os.replace(tmp, path)


def table_markdown(table: dict | str | Path | None = None, split: str | None = None) -> str:
    """The table as Markdown: per cell the ceiling, each stored controller's distance with its
    ceiling efficiency (ceiling / distance), the lateral deviation against its bound, cost.
    ``(!)``: an entry that a reference controller beats (written with ``--allow-above``)."""
    data = table if isinstance(table, dict) else load_ceiling_table(table)
    names = (("bosch", "Bosch"), ("ideal_slip", "oracle"), ("pretrained", "shipped policy"),
             ("no_abs", "no ABS"))  # fmt: skip
    lines = [
        "| cell | ceiling m | "
        + " | ".join(f"{t} m (eff.)" for _, t in names)
        + " | ceiling lat. dev. m (bound) | evaluations | wall s | CPU s |",
        "|---|---|" + "---|" * len(names) + "---|---|---|---|",
    ]
    for key, e in data["cells"].items():
        if split is not None and e.get("split") != split:
            continue
        d = e["ceiling_distance_m"]
        parts = []
        for k, _ in names:
            r = e["references"].get(k)
            if r is None:
                parts.append("-")
            else:
                x = r["braking_distance_m"]
                parts.append(f"{x:.2f} ({ceiling_efficiency(x, d):.3f})")
        lines.append(
            f"| {e.get('label', key)} | {d:.2f}{'' if e.get('below_all_references', True) else ' (!)'} | "
            + " | ".join(parts)
            + " | "
            f"{e['max_lateral_deviation_m']:.2f} ({e['lateral_bound_m']:.2f}) | "
            f"{e['evaluations']} | {e['wall_s']:.0f} | {e['cpu_s']:.0f} |"
        )
    return "\n".join(lines)


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--split", required=True, help="the split whose cells to compute")
    ap.add_argument("--cells", nargs="*", default=None, help="labels of the split's cells (all)")
    ap.add_argument("--budget", type=int, default=CeilingConfig.budget, help="CMA-ES episodes")
    ap.add_argument("--seed", type=int, default=0, help="optimiser seed")
    ap.add_argument("--knots", type=int, default=CeilingConfig.knots)
    ap.add_argument("--popsize", type=int, default=CeilingConfig.popsize)
    ap.add_argument(
        "--starts",
        type=int,
        default=CeilingConfig.starts,
        help="independent CMA-ES runs of the budget each (the best is the ceiling)",
    )
    ap.add_argument(
        "--warm-start",
        nargs="*",
        default=list(CeilingConfig.warm_start),
        help="controllers whose trajectories start the search (bosch, ideal_slip, no_abs, "
        "pretrained or a policy path)",
    )
    ap.add_argument(
        "--slip-max",
        type=float,
        default=CeilingConfig.slip_max,
        help="the largest slip-target magnitude (1: the search may lock a wheel)",
    )
    ap.add_argument("--table", type=Path, required=True, help="the table to create / update")
    ap.add_argument(
        "--refresh-references",
        action="store_true",
        help="no search: re-run the table's reference controllers for the cells and check the "
        "stored ceilings against them (refresh_references)",
    )
    ap.add_argument(
        "--allow-above",
        action="store_true",
        help="write an entry even if a reference controller is shorter (marked as such)",
    )
    return ap


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    cells = split_cells(args.split)
    if args.cells:
        labels = {c.label for c in cells}
        bad = [lab for lab in args.cells if lab not in labels]
        if bad:
            raise ConfigError(
                f"split {args.split!r} has no cells {', '.join(bad)}; valid: {', '.join(sorted(labels))}"
            )
        cells = [c for c in cells if c.label in args.cells]
    if args.refresh_references:
        data = load_ceiling_table(args.table)
        for c in cells:
            e = refresh_references(ceiling_entry(c, data), c)
            _write_table(args.table, {c.key: e})
            r = e["references"]
            print(
                f"{c.key}: ceiling {e['ceiling_distance_m']:.2f} m; "
                + ", ".join(f"{k} {v['braking_distance_m']:.2f}" for k, v in r.items())
                + f"; lateral {e['max_lateral_deviation_m']:.3f} (bound {e['lateral_bound_m']:.3f})",
                flush=True,
            )
        return 0
    config = CeilingConfig(
        budget=args.budget,
        seed=args.seed,
        knots=args.knots,
        popsize=args.popsize,
        slip_max=args.slip_max,
        warm_start=tuple(args.warm_start),
        starts=args.starts,
    )
    print(
        "| cell | ceiling m | Bosch m | oracle m | pretrained m | no ABS m | lat. m (bound) "
        "| evaluations | wall s | CPU s |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for c in cells:
        e = compute_ceiling(
            c, config, require_below=not args.allow_above, log=lambda s: print(s, file=sys.stderr)
        )
        _write_table(args.table, {c.key: e})
        r = e["references"]

        def d(k, r=r):
            return f"{r[k]['braking_distance_m']:.2f}" if k in r else "-"

        print(
            f"| {c.key} | {e['ceiling_distance_m']:.2f} | {d('bosch')} | {d('ideal_slip')} "
            f"| {d('pretrained')} | {d('no_abs')} | {e['max_lateral_deviation_m']:.3f} "
            f"({e['lateral_bound_m']:.3f}) | {e['evaluations']} | {e['wall_s']:.1f} "
            f"| {e['cpu_s']:.1f} |",
            flush=True,
        )
    print()
    print(table_markdown(args.table, split=args.split))
    return 0


if __name__ == "__main__":
    sys.exit(main())
