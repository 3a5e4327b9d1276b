"""``python -m agents.benchmark``: score policies on the benchmark's splits.

    python -m agents.benchmark --policy agents/pretrained/ppo_slip_published --out out/bench
    python -m agents.benchmark --policy ppo=runs/a/seed0,runs/a/seed1,runs/a/seed2 \\
        --policy no_abs --policy ideal_slip --split test_in,test_out --out out/bench
    python -m agents.benchmark --policy sac=runs/sweeps/sac_seeds --out out/bench
    python -m agents.benchmark --policy bosch --split test_out --cells "tyre 205" --out out/t

``--policy`` (repeatable) names one policy group, its runs being its training seeds:

* ``bosch``, ``no_abs``, ``ideal_slip``: the builtins (one deterministic run);
* ``ceiling``: the ceiling pseudo-row (the cell's ceiling distance, score 1);
* ``PATH``: one trained policy (a folder with ``model.zip``, a ``model.zip``, an RL Zoo run);
  the group is named after the folder;
* ``NAME=PATH,PATH,...``: a group of runs (one per training seed) named NAME;
* ``PATH`` or ``NAME=PATH`` of a folder without a model: a sweep's output (or any folder of
  run folders): every ``<run>/final/`` below it (``--checkpoint best``: ``<run>/best/``) is a
  run of the group.

A run's training seed is the ``seed`` of the ``config.yaml`` in its model folder or its run
folder (else unknown). The Bosch ABS always runs (it anchors the score) and so does the ceiling
row. Every episode is :meth:`BenchCell.run <agents.benchmark.splits.BenchCell.run>`: the cell's
env kwargs over the policy's own saved ones, in the policy's own action mode (the Bosch ABS and
no ABS through the valves, as in every table of the package; the oracle through pressure
rates), exactly as ``agents.benchmark.ceiling`` runs the controllers it must beat.

Writes, in ``DIR``:

* ``benchmark.json``: one row per policy run and cell: ``policy``, ``run``, ``training_seed``,
  ``split``, ``cell``, ``kind``, ``seed``, ``braking_distance_m``, ``ceiling_distance_m``,
  ``bosch_distance_m``, ``normalised_score`` (0 = Bosch, 1 = ceiling; NaN with ``score_note``
  where undefined), ``ceiling_efficiency`` (ceiling / distance), ``friction_limit_ratio``
  (v0^2/(2 mu g) / distance, formerly ``abs_efficiency``: not a bound), the lateral deviation,
  heading error, lock time, stopping time, ``beats_ceiling``, ``numerical_failure``;
* ``cells.json``: each cell's conditions (tyre model, tyre file, vehicle, mu, speed,
  manoeuvre, road, sensor, faults, seed);
* ``stats.json`` and ``benchmark.md``: per split, the aggregates with 95 % stratified bootstrap
  CIs, then the per-cell distances and scores;
* ``profiles_<split>.png``: the performance profiles.

Statistics: :mod:`agents.benchmark.stats` (needs ``pip install "abs_gym[benchmark]"``);
without rliable the rows and tables are written and the statistics are skipped, saying so.

The cells: :mod:`agents.benchmark.splits` (``--split``: ``test_in``, ``test_out``, ``train`` =
its validation cells). The ceilings: :func:`agents.benchmark.score.ceiling_distance` (the
shipped table, or ``--ceiling-table PATH``); a cell without one is an error unless
``--missing-ceiling nan`` (then its scores are NaN).
"""

from __future__ import annotations

import argparse
import math
import shlex
import sys
import time
from pathlib import Path
from typing import Any

from abs_gym.errors import ConfigError
from agents.benchmark import score as S
from agents.benchmark.policies import (  # noqa: F401  (re-exported)
    BUILTINS,
    PSEUDO,
    Group,
    Run,
    parse_policies,
    parse_policy,
)
from agents.benchmark.report import markdown, stats_for, write_outputs  # noqa: F401
from agents.benchmark.splits import BenchCell, parse_splits, split_cells

ROW_KEYS = (
    "policy", "run", "training_seed", "split", "cell", "kind", "seed",
    "braking_distance_m", "ceiling_distance_m", "bosch_distance_m", "normalised_score",
    "score_note", "ceiling_efficiency", "friction_limit_ratio", "lateral_deviation_m",
    "final_heading_error_rad", "wheel_lock_time_s", "stopping_time_s", "beats_ceiling",
    "ceiling_lateral_bound_m", "shorter_but_wider", "numerical_failure",
)  # fmt: skip


def select_cells(splits: list[str], cells_filter: str | None) -> list[BenchCell]:
    """The cells of ``splits``; ``cells_filter``: comma-separated substrings of the cell keys
    (``split:label``), a cell kept if it contains any."""
    out = [c for s in splits for c in split_cells(s)]
    if cells_filter:
        subs = [f.strip() for f in cells_filter.split(",") if f.strip()]
        out = [c for c in out if any(f in c.key for f in subs)]
        if not out:
            raise ConfigError(f"--cells {cells_filter!r} matches no cell of {', '.join(splits)}")
    return out


def _episode(pol, cell: BenchCell) -> dict:
    return cell.run(pol)  # as agents.benchmark.ceiling runs its reference controllers


def _row(
    group: str,
    run: Run,
    cell: BenchCell,
    ep: dict | None,
    d_ceil: float,
    d_bosch: float,
    lat_bound: float = math.nan,
):
    row: dict[str, Any] = {
        "policy": group,
        "run": run.label,
        "training_seed": run.seed,
        "split": cell.split,
        "cell": cell.label,
        "kind": cell.kind,
        "seed": cell.seed,
        "ceiling_distance_m": d_ceil,
        "bosch_distance_m": d_bosch,
    }
    if ep is None:  # the ceiling pseudo-row
        d = d_ceil
        row.update(
            friction_limit_ratio=math.nan, lateral_deviation_m=math.nan,
            final_heading_error_rad=math.nan, wheel_lock_time_s=math.nan,
            stopping_time_s=math.nan, numerical_failure=False,
        )  # fmt: skip
    else:
        failed = bool(ep["numerical_failure"])
        d = math.nan if failed else ep["braking_distance_m"]
        row.update(
            friction_limit_ratio=math.nan
            if failed
            else ep.get("friction_limit_ratio", ep.get("abs_efficiency", math.nan)),
            lateral_deviation_m=ep.get("max_lateral_deviation_m", math.nan),
            final_heading_error_rad=ep.get("final_heading_error_rad", math.nan),
            wheel_lock_time_s=ep.get("wheel_lock_time_s", math.nan),
            stopping_time_s=ep.get("stopping_time_s", math.nan),
            numerical_failure=failed,
        )
    row["braking_distance_m"] = d
    row.update(S.score_fields(d, d_bosch, d_ceil))
    # the ceiling is the shortest stop within its lateral bound (Bosch's deviation in the cell,
    # at least 5 cm): shorter and within it, the ceiling's search is not done; shorter but wider
    # than the bound, the episode bought distance with path (listed apart, not a miss)
    row["ceiling_lateral_bound_m"] = lat_bound
    lat = row["lateral_deviation_m"]
    wider = bool(math.isfinite(lat_bound) and math.isfinite(lat) and lat > lat_bound + 1e-9)
    row["shorter_but_wider"] = bool(row["beats_ceiling"] and wider)
    row["beats_ceiling"] = bool(row["beats_ceiling"] and not wider)
    if ep is not None and ep["numerical_failure"]:
        row["score_note"] = "numerical failure of the simulation: no distance"
    return {k: row[k] for k in ROW_KEYS}


def benchmark_rows(
    groups: list[Group],
    cells: list[BenchCell],
    missing_ceiling: str = "error",
    log=print,
    ceiling_table: Path | None = None,
) -> list[dict]:
    """One row per run of every group and cell (module docstring); the ceilings from
    ``ceiling_table`` (a path; None: the shipped table)."""
    from agents.evaluate import resolve_policy

    if missing_ceiling not in ("error", "nan"):
        raise ConfigError(f"missing_ceiling must be 'error' or 'nan', got {missing_ceiling!r}")
    ceilings: dict[str, float] = {}
    bounds: dict[str, float] = {}
    for c in cells:
        try:
            ceilings[c.key] = S.ceiling_distance(c, ceiling_table)
            bounds[c.key] = S.ceiling_lateral_bound(c, ceiling_table)
        except ConfigError as exc:
            if missing_ceiling == "error":
                raise ConfigError(
                    f"no ceiling for cell {c.key!r}: {exc} (--missing-ceiling nan to score "
                    "without it)"
                ) from None
            ceilings[c.key] = math.nan
            bounds[c.key] = math.nan
    bosch = resolve_policy("bosch")
    bosch_eps: dict[str, dict] = {}
    rows: list[dict] = []
    t0 = time.perf_counter()
    for c in cells:
        ep = _episode(bosch, c)
        if ep["numerical_failure"]:
            raise ConfigError(f"cell {c.key!r}: the Bosch ABS's episode failed numerically")
        bosch_eps[c.key] = ep
    log(f"bosch: {len(cells)} cells in {time.perf_counter() - t0:.1f} s")
    for g in groups:
        for run in g.runs:
            t0 = time.perf_counter()
            pol = None if g.name in PSEUDO else resolve_policy(run.spec)
            for c in cells:
                if pol is None:
                    ep = None
                elif run.spec == "bosch":  # the anchor's own episode (deterministic)
                    ep = bosch_eps[c.key]
                else:
                    ep = _episode(pol, c)
                d_b = bosch_eps[c.key]["braking_distance_m"]
                rows.append(_row(g.name, run, c, ep, ceilings[c.key], d_b, bounds[c.key]))
            log(f"{g.name} [{run.label}]: {len(cells)} cells in {time.perf_counter() - t0:.1f} s")
    return rows


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="python -m agents.benchmark",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument(
        "--policy",
        action="append",
        default=[],
        help="bosch | no_abs | ideal_slip | ceiling | PATH | NAME=PATH[,PATH...] (repeatable; "
        "a folder of run folders: each run's final/ model)",
    )
    ap.add_argument(
        "--split", default="test_in,test_out", help="comma-separated: test_in, test_out, train"
    )
    ap.add_argument("--out", type=Path, required=True, help="output folder")
    ap.add_argument(
        "--cells",
        default=None,
        help="only the cells whose key (split:label) contains one of these comma-separated "
        "substrings",
    )
    ap.add_argument(
        "--checkpoint",
        choices=["final", "best"],
        default="final",
        help="the model of each run folder found below a group folder (default final)",
    )
    ap.add_argument(
        "--ceiling-table",
        type=Path,
        default=None,
        help="a ceiling table (python -m agents.benchmark.ceiling --table ...; default: the "
        "shipped one)",
    )
    ap.add_argument(
        "--missing-ceiling",
        choices=["error", "nan"],
        default="error",
        help="a cell without a ceiling: stop with an error (default) or score NaN",
    )
    return ap


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    argv_txt = shlex.join(sys.argv[1:] if argv is None else argv)
    try:
        splits = parse_splits(args.split)
        groups = parse_policies(args.policy, args.checkpoint)
        cells = select_cells(splits, args.cells)
        rows = benchmark_rows(groups, cells, args.missing_ceiling, ceiling_table=args.ceiling_table)
        write_outputs(args.out, rows, splits, f"python -m agents.benchmark {argv_txt}", cells=cells)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"benchmark in {args.out}: {len(rows)} rows, {len(cells)} cells")
    return 0


if __name__ == "__main__":
    sys.exit(main())
