"""Checks of the ceiling's search (docs/benchmark_ceiling.md, "Method" and "Convergence").

    python -m studies.ceiling_checks lead          # the inner loop with / without phase lead
    python -m studies.ceiling_checks convergence   # budget, optimiser seed, knots on two cells

``lead``: a constant slip target of 0.15 on every wheel (stretched string, dry, straight,
70 km/h) through :class:`agents.benchmark.ceiling.ScheduleEvaluator`, for the inner-loop gains
10 and 20 and the phase leads 0 ... 0.04 s. ``convergence``: the ceiling of two cells with
the shipped table's budget (2 000) and seed (0), another seed, and twice the budget.
"""

from __future__ import annotations

import sys

import numpy as np

from agents.benchmark.ceiling import CeilingConfig, ScheduleEvaluator, compute_ceiling
from agents.benchmark.splits import split_cells

CELLS = {c.label: c for c in split_cells("test_in")}


def lead() -> None:
    cell = CELLS["stretched_string/dry/straight"]
    print("| inner-loop gain | phase lead s | distance m | wheel-lock time s |")
    print("|---|---|---|---|")
    for gain in (10.0, 20.0):
        for lead_s in (0.0, 0.002, 0.005, 0.01, 0.02, 0.04):
            cfg = CeilingConfig(slip_gain=gain, lead_s=lead_s, knots=2)
            ev = ScheduleEvaluator(cell, cfg, rows=1)
            r = ev.evaluate([np.full((4, 2), 0.15)])[0]
            ev.close()
            print(
                f"| {gain:g} | {lead_s:g} | {r['braking_distance_m']:.2f} "
                f"| {r['wheel_lock_time_s']:.3f} |",
                flush=True,
            )


def convergence() -> None:
    runs = [
        {"budget": 2000, "seed": 0},  # the shipped table's setting
        {"budget": 2000, "seed": 1},
        {"budget": 4000, "seed": 0},
    ]
    print("| cell | budget | seed | knots | ceiling m | evaluations | wall s | CPU s |")
    print("|---|---|---|---|---|---|---|---|")
    for label in ("stretched_string/dry/turn", "contact_mass/snow/straight"):
        for kw in runs:
            cfg = CeilingConfig(**kw)
            e = compute_ceiling(CELLS[label], cfg, require_below=False)
            print(
                f"| {label} | {cfg.budget} | {cfg.seed} | {cfg.knots} "
                f"| {e['ceiling_distance_m']:.3f} | {e['evaluations']} | {e['wall_s']:.0f} "
                f"| {e['cpu_s']:.0f} |",
                flush=True,
            )


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "lead"
    {"lead": lead, "convergence": convergence}[what]()
