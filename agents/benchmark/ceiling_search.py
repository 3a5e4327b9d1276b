"""The ceiling search (:mod:`agents.benchmark.ceiling` describes the method): the reference
controllers' runs, CMA-ES over slip-target schedules (:func:`compute_ceiling`), the check of a
stored entry (:func:`replay`, :func:`refresh_references`)."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from abs_gym.envs.task import G
from abs_gym.errors import ConfigError
from agents.benchmark.ceiling_schedule import (
    CeilingConfig,
    ScheduleEvaluator,
    _check_cell,
    fit_schedule,
)
from agents.benchmark.ceiling_table import _jsonable, cell_of_key
from agents.benchmark.splits import BenchCell

#: the shipped learned policy (a warm start, and one of the controllers the ceiling must beat)
PRETRAINED = Path(__file__).resolve().parents[1] / "pretrained" / "ppo_slip_published"
#: the controllers the ceiling is checked against (and warm-started from)
REFERENCE_POLICIES = ("bosch", "ideal_slip", "no_abs", "pretrained")
#: the lateral-deviation bound is Bosch's, but at least this [m] (straight stops on a uniform
#: road: Bosch's is ~1 mm, a 5 cm drift of a straight stop is no loss of stability)
LAT_FLOOR_M = 0.05
#: CMA-ES's penalty per metre of lateral deviation above the bound [m of distance per m]
LAT_PENALTY = 200.0
#: the objective of a candidate whose episode failed numerically or did not stop [m]
FAIL_PENALTY = 1.0e4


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


class _Best:
    """The best feasible candidate of a search so far (its objective, score row, schedule)."""

    def __init__(self, lat_bound: float):
        self.lat_bound = lat_bound
        self.f = math.inf
        self.row: dict | None = None
        self.sched: np.ndarray | None = None

    def consider(self, scheds, rows) -> list[float]:
        """The candidates' objectives; keeps the shortest feasible one."""
        fs = []
        for s, r in zip(scheds, rows, strict=True):
            f = _objective(r, self.lat_bound)
            fs.append(f)
            if _feasible(r, self.lat_bound) and (
                self.row is None or r["braking_distance_m"] < self.row["braking_distance_m"]
            ):
                self.f, self.row, self.sched = f, r, np.array(s)
        return fs


def _import_cma():
    try:
        import cma
    except ImportError as e:  # pragma: no cover - depends on the install
        raise ConfigError(
            "the ceiling search needs cma (CMA-ES): pip install 'abs_gym[benchmark]'"
        ) from e
    return cma


def _warm_starts(ev: ScheduleEvaluator, config: CeilingConfig, runs_ref: dict, best: _Best):
    """The oracle's schedule and each warm-start controller's trajectory fitted to the knots,
    evaluated: ``({name: {"distance_m", "lat_m"}}, the coordinates of the best start)``."""
    starts = {"oracle_schedule": ev.base[:, None] * np.ones((1, config.knots))}
    for name in config.warm_start:
        starts[f"fit:{name}"] = fit_schedule(runs_ref[name], ev.u_knots, ev.v0, config.slip_max)
    names_w = list(starts)
    rows_w = ev.evaluate([starts[k] for k in names_w])
    warm = {
        k: {"distance_m": r["braking_distance_m"], "lat_m": r["max_lateral_deviation_m"]}
        for k, r in zip(names_w, rows_w, strict=True)
    }
    fw = best.consider([starts[k] for k in names_w], rows_w)
    return warm, ev.to_coords(starts[names_w[int(np.argmin(fw))]])


def _cma_runs(cma, ev, config: CeilingConfig, best: _Best, x0, ref_min: float, log, key: str):
    """The budget, then (while a reference controller is still shorter) up to ``restarts``
    extensions of the same size; within each, CMA-ES restarts from the best point with half
    the step when it stops early. ``starts`` independent runs of the budget from the warm
    start (other seeds) come first, then the extensions. Returns (generations, the runs)."""
    gens = 0
    runs: list[dict] = []
    x_warm = ev.to_coords(best.sched) if best.sched is not None else x0
    plan = [(0, k) for k in range(config.starts)]
    plan += [(p, 0) for p in range(1, config.restarts + 1)]
    for phase, start in plan:
        if phase > 0 and best.row is not None and best.row["braking_distance_m"] <= ref_min:
            break
        used = 0
        sigma = config.sigma0 / (1 + phase)
        first = True
        while used + config.popsize <= config.budget:
            if start > 0 and first:
                x0 = x_warm
            elif best.sched is not None:
                x0 = ev.to_coords(best.sched)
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
                fs = best.consider(scheds, ev.evaluate(scheds))
                es.tell(xs, fs)
                used += len(xs)
                gens += 1
                if log and gens % 20 == 0:
                    b = best.row["braking_distance_m"] if best.row else math.nan
                    log(f"  {key}: generation {gens}, best feasible {b:.3f} m")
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
    return gens, runs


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
    cma = _import_cma()
    t_wall, t_cpu = time.perf_counter(), time.process_time()
    names = list(dict.fromkeys(["bosch", *references, *config.warm_start]))
    runs_ref = reference_runs(cell, names)
    refs = {k: v["row"] for k, v in runs_ref.items() if k == "bosch" or k in references}
    lat_bound = max(refs["bosch"]["max_lateral_deviation_m"], LAT_FLOOR_M)
    ev = ScheduleEvaluator(cell, config)
    best = _Best(lat_bound)
    try:
        warm, x0 = _warm_starts(ev, config, runs_ref, best)
        n_warm = ev.episodes
        ref_min = min(r["braking_distance_m"] for r in refs.values())
        gens, runs = _cma_runs(cma, ev, config, best, x0, ref_min, log, cell.key)
    finally:
        ev.close()
    if best.row is None:
        raise ConfigError(f"{cell.key}: no feasible schedule found (budget {config.budget})")
    entry = _entry(cell, config, ev, best, refs, lat_bound)
    entry.update(warm_starts=warm, evaluations=ev.episodes, warm_start_evaluations=n_warm,
                 generations=gens, cma_runs=runs)  # fmt: skip
    entry.update(_provenance(cell, config, t_wall, t_cpu))
    longer = {
        k: r["braking_distance_m"]
        for k, r in refs.items()
        if r["braking_distance_m"] < best.row["braking_distance_m"]
    }
    entry["below_all_references"] = not longer
    if longer and require_below:
        raise ConfigError(
            f"{cell.key}: the ceiling found ({best.row['braking_distance_m']:.3f} m, budget "
            f"{config.budget}) is longer than {', '.join(f'{k} {v:.3f} m' for k, v in longer.items())}: "
            "the search is not done (give it more --budget)"
        )
    return entry


def _entry(cell, config, ev: ScheduleEvaluator, best: _Best, refs: dict, lat_bound) -> dict:
    """The table entry's result part: the ceiling, its episode, schedule and references."""
    row = best.row
    return {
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
            "slip_targets": [[float(v) for v in w] for w in best.sched],
        },
        "references": {
            k: {
                "braking_distance_m": r["braking_distance_m"],
                "max_lateral_deviation_m": r["max_lateral_deviation_m"],
            }
            for k, r in refs.items()
        },
    }


def _provenance(cell, config: CeilingConfig, t_wall: float, t_cpu: float) -> dict:
    """The table entry's record of how it was computed: cost, settings, the cell's options."""
    cfg = dataclasses.asdict(config)
    cfg["warm_start"] = list(config.warm_start)
    return {
        "wall_s": round(time.perf_counter() - t_wall, 2),
        "cpu_s": round(time.process_time() - t_cpu, 2),
        "config": cfg,
        "env_kwargs": _jsonable({**cell.env_kwargs, **config.env_kwargs()}),
        "options": _jsonable(cell.options),
        "seed": cell.seed,
        "plant_id": _plant_id(),
    }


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
