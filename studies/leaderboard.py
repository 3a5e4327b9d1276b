"""The leaderboard's tables from one ``python -m agents.benchmark`` output folder.

    python -m studies.leaderboard out/leaderboard            # the full table (docs/benchmark.md)
    python -m studies.leaderboard out/leaderboard --short    # the README's

Per policy group and split: the runs (training seeds), IQM and mean normalised score with their
95 % stratified bootstrap CIs and the probability of improvement over Bosch (from the folder's
``stats.json``), the cells no longer than Bosch per run (min-max over the runs, of the split's
cells), the turn cells of ``test_in`` whose lateral deviation is within 1.1 x Bosch's (per run,
min-max), and the training wall time per run (each run folder's ``summary.json``; builtins:
none). Nothing is recomputed: the rows are those of ``benchmark.json``.
"""

from __future__ import annotations

import argparse
import json
import math
from collections import defaultdict
from pathlib import Path


def _load(folder: Path):
    rows = json.loads((folder / "benchmark.json").read_text())
    stats = (
        json.loads((folder / "stats.json").read_text()) if (folder / "stats.json").exists() else {}
    )
    return rows, stats


def _wall(run_label: str) -> float | None:
    p = Path(run_label)
    for f in (p, p.parent):
        s = f / "summary.json"
        if s.exists():
            return float(json.loads(s.read_text()).get("wall_time_s", math.nan))
    return None


def _span(values) -> str:
    v = [x for x in values if x is not None]
    if not v:
        return "-"
    lo, hi = min(v), max(v)
    return f"{lo:g}" if lo == hi else f"{lo:g}-{hi:g}"


def group_table(folder: Path) -> list[dict]:
    rows, stats = _load(folder)
    bosch = {(r["split"], r["cell"]): r for r in rows if r["policy"] == "bosch"}
    by = defaultdict(lambda: defaultdict(lambda: defaultdict(list)))  # group -> split -> run
    for r in rows:
        by[r["policy"]][r["split"]][r["run"]].append(r)
    out = []
    for group, splits in by.items():
        for split, runs in splits.items():
            le, lat, walls = [], [], []
            n_cells = None
            for run, rs in runs.items():
                n_cells = len(rs)
                le.append(
                    sum(
                        r["braking_distance_m"]
                        <= bosch[(split, r["cell"])]["braking_distance_m"] + 1e-9
                        for r in rs
                    )
                )
                turns = [
                    r
                    for r in rs
                    if r["cell"].endswith("/turn") and r["lateral_deviation_m"] is not None
                ]
                if split == "test_in" and turns:
                    lat.append(
                        sum(
                            r["lateral_deviation_m"]
                            <= 1.1 * bosch[(split, r["cell"])]["lateral_deviation_m"]
                            for r in turns
                        )
                    )
                walls.append(
                    _wall(run)
                    if group not in ("bosch", "no_abs", "ideal_slip", "ceiling")
                    else None
                )
            st = next((s for s in stats.get(split, []) if s["policy"] == group), None)
            out.append(
                {
                    "policy": group,
                    "split": split,
                    "runs": len(runs),
                    "cells": n_cells,
                    "le_bosch": _span(le),
                    "lateral_ok": _span(lat) if lat else "-",
                    "turn_cells": len(
                        [c for c in runs[next(iter(runs))] if c["cell"].endswith("/turn")]
                    ),
                    "wall_s": _span([round(w) for w in walls if w is not None])
                    if any(walls)
                    else "-",
                    "stats": st,
                }
            )
    return out


def _ci(st: dict | None, key: str) -> str:
    if not st or st.get(key) is None or (isinstance(st[key], float) and math.isnan(st[key])):
        return "-"
    lo, hi = (
        st[f"{key}_ci"]
        if f"{key}_ci" in st
        else st[key.replace("p_improve_bosch", "p_improve") + "_ci"]
    )
    return f"{st[key]:.2f} [{lo:.2f}, {hi:.2f}]"


def markdown(entries: list[dict], short: bool = False) -> str:
    splits = sorted({e["split"] for e in entries}, key=["test_in", "test_out", "train"].index)
    if short:
        head = (
            "| policy | runs | "
            + " | ".join(f"{s}: IQM [95 % CI]" for s in splits)
            + " | training wall s / run |"
        )
        lines = [head, "|" + "---|" * (len(splits) + 3)]
        for g in dict.fromkeys(e["policy"] for e in entries):
            es = {e["split"]: e for e in entries if e["policy"] == g}
            first = next(iter(es.values()))
            cells = [_ci(es[s]["stats"], "iqm") if s in es else "-" for s in splits]
            lines.append(
                f"| {g} | {first['runs']} | " + " | ".join(cells) + f" | {first['wall_s']} |"
            )
        return "\n".join(lines)
    lines = [
        "| policy | split | runs | IQM [95 % CI] | mean [95 % CI] | P(better than Bosch) [95 % CI] "
        "| cells <= Bosch per run | turn cells lateral <= 1.1 x Bosch per run | training wall s / run |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for e in entries:
        lat = f"{e['lateral_ok']} of {e['turn_cells']}" if e["lateral_ok"] != "-" else "-"
        lines.append(
            f"| {e['policy']} | {e['split']} | {e['runs']} | {_ci(e['stats'], 'iqm')} | "
            f"{_ci(e['stats'], 'mean')} | {_ci(e['stats'], 'p_improve_bosch')} | "
            f"{e['le_bosch']} of {e['cells']} | {lat} | {e['wall_s']} |"
        )
    return "\n".join(lines)


#: the one-run policies whose rows a fresh clone must give again (tests/test_leaderboard_rows.py)
DETERMINISTIC = ("bosch", "no_abs", "ideal_slip", "ppo_slip_published", "ppo_slip_robust")
ROW_FIELDS = (
    "policy", "split", "cell", "braking_distance_m", "ceiling_distance_m", "bosch_distance_m",
    "normalised_score", "lateral_deviation_m",
)  # fmt: skip


def deterministic_rows(folder: Path) -> list[dict]:
    """The rows of :data:`DETERMINISTIC` in ``folder/benchmark.json``, :data:`ROW_FIELDS` only
    (NaN scores as null)."""
    rows, _ = _load(folder)
    out = []
    for r in rows:
        if r["policy"] in DETERMINISTIC:
            d = {k: r.get(k) for k in ROW_FIELDS}
            if isinstance(d["normalised_score"], float) and math.isnan(d["normalised_score"]):
                d["normalised_score"] = None
            out.append(d)
    missing = set(DETERMINISTIC) - {r["policy"] for r in out}
    if missing:
        raise SystemExit(f"{folder}: no rows for {sorted(missing)}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m studies.leaderboard", description=__doc__.split("\n\n")[0]
    )
    ap.add_argument("folder", type=Path, help="an output folder of python -m agents.benchmark")
    ap.add_argument("--short", action="store_true", help="the README's table (IQM per split)")
    ap.add_argument(
        "--deterministic-rows",
        type=Path,
        default=None,
        metavar="JSON",
        help="also write the one-run policies' rows to JSON (the leaderboard's reproduction test)",
    )
    args = ap.parse_args(argv)
    if args.deterministic_rows is not None:
        rows = deterministic_rows(args.folder)
        args.deterministic_rows.write_text(json.dumps(rows, indent=0) + "\n")
    print(markdown(group_table(args.folder), short=args.short))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
