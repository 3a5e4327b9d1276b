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
import sys
from pathlib import Path

from abs_gym.errors import ConfigError
from agents.benchmark.ceiling_schedule import (  # noqa: F401  (re-exported)
    SLIP_MIN,
    CeilingConfig,
    ScheduleEvaluator,
    fit_schedule,
)
from agents.benchmark.ceiling_search import (  # noqa: F401  (re-exported)
    FAIL_PENALTY,
    LAT_FLOOR_M,
    LAT_PENALTY,
    PRETRAINED,
    REFERENCE_POLICIES,
    compute_ceiling,
    reference_runs,
    refresh_references,
    replay,
)
from agents.benchmark.ceiling_table import (  # noqa: F401  (re-exported)
    CMD,
    TABLE_PATH,
    TABLE_VERSION,
    _jsonable,
    _portable_path,
    _write_table,
    ceiling_distance,
    ceiling_entry,
    cell_of_key,
    load_ceiling_table,
    table_markdown,
)
from agents.benchmark.splits import split_cells
from agents.scores import ceiling_efficiency as ceiling_efficiency  # re-exported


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
