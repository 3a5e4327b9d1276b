"""The benchmark's goals per run: cells no longer than the Bosch ABS, turn cells within 1.1 x its
lateral deviation, and the run's IQM normalised score (the per-seed table of docs/robust.md).

A run is one trained policy (one training seed); the builtins (Bosch, ceiling, no ABS, the
oracle) are not listed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from agents.scores import LATERAL_GOAL, LATERAL_GOAL_FLOOR

#: the policy groups that are no trained runs
BUILTINS = ("bosch", "ceiling", "no_abs", "ideal_slip")


def _iqm(values: Sequence[float]) -> float:
    v = sorted(x for x in values if not math.isnan(x))
    if not v:
        return math.nan
    q = len(v) // 4
    mid = v[q : len(v) - q]
    return sum(mid) / len(mid)


def run_goals(rows: Sequence[dict], split: str) -> list[dict]:
    """One dict per (policy, run) of ``split``: ``cells``, ``no_longer`` (cells with a distance
    no longer than Bosch's), ``turns``, ``lateral_ok`` (turn cells -- the manoeuvre ``turn`` --
    within :data:`LATERAL_GOAL` x Bosch's max lateral deviation, at least
    :data:`LATERAL_GOAL_FLOOR` m), ``lateral_max`` (the largest ratio), ``longer`` (the cells
    longer than Bosch), ``iqm`` (the run's IQM normalised score over the split's cells)."""
    srows = [r for r in rows if r["split"] == split]
    bosch = {r["cell"]: r for r in srows if r["policy"] == "bosch"}
    out: dict[tuple, dict] = {}
    for r in srows:
        if r["policy"] in BUILTINS or r["cell"] not in bosch:
            continue
        b = bosch[r["cell"]]
        d = out.setdefault(
            (r["policy"], r["run"]),
            {"policy": r["policy"], "run": r["run"], "training_seed": r.get("training_seed"),
             "cells": 0, "no_longer": 0, "turns": 0, "lateral_ok": 0, "lateral_max": 0.0,
             "longer": [], "scores": []},
        )  # fmt: skip
        d["cells"] += 1
        if r["braking_distance_m"] <= b["braking_distance_m"]:
            d["no_longer"] += 1
        else:
            d["longer"].append(r["cell"])
        d["scores"].append(r["normalised_score"])
        if r["cell"].endswith("/turn"):
            ratio = r["lateral_deviation_m"] / max(b["lateral_deviation_m"], LATERAL_GOAL_FLOOR)
            d["turns"] += 1
            d["lateral_ok"] += ratio <= LATERAL_GOAL
            d["lateral_max"] = max(d["lateral_max"], ratio)
    res = []
    for d in out.values():
        d["iqm"] = _iqm([float(s) for s in d.pop("scores")])
        res.append(d)
    return res


def goals_markdown(rows: Sequence[dict], split: str) -> list[str]:
    """The per-run goals table of ``split`` as markdown lines (empty without trained runs)."""
    runs = run_goals(rows, split)
    if not runs:
        return []
    lines = [
        "Goals per run (training seed): cells no longer than Bosch; turn cells with a lateral "
        f"deviation within {LATERAL_GOAL:g} x Bosch's (largest ratio); IQM normalised score:",
        "",
        "| policy | seed | cells <= Bosch | turns within lateral (max ratio) | IQM | longer than "
        "Bosch |",
        "|---|---|---|---|---|---|",
    ]
    for d in runs:
        turns = f"{d['lateral_ok']}/{d['turns']} ({d['lateral_max']:.2f})" if d["turns"] else "-"
        longer = ", ".join(d["longer"]) if d["longer"] else "-"
        lines.append(
            f"| {d['policy']} | {d['training_seed']} | {d['no_longer']}/{d['cells']} | {turns} | "
            f"{d['iqm']:.2f} | {longer} |"
        )
    return [*lines, ""]
