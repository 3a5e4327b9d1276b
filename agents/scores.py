"""Score rows of evaluated episodes: per-cell summaries, Markdown tables and the score files.

Each episode yields one row (:data:`ROW_FIELDS`); :func:`summarise` averages the rows of a
cell (mean and standard deviation over seeds).

Efficiencies: :func:`friction_limit_ratio` (v0^2 / (2 mu g) / distance, the row's
``friction_limit_ratio``; old result files call it ``abs_efficiency``, still read) is no bound
(a stop can beat it); :func:`ceiling_efficiency` (the benchmark's ceiling / distance, 1 = the
ceiling) is the benchmark's headline efficiency.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from abs_gym.envs.core import LEGACY_METRICS, SCORE_METRICS
from abs_gym.envs.core import friction_limit_ratio as friction_limit_ratio  # re-exported
from abs_gym.errors import ConfigError
from agents.cases import TYRE_MODELS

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


def metric(row: dict, name: str) -> Any:
    """``row[name]``, or its value under the old name (:data:`LEGACY_METRICS`: result files
    written before the rename hold ``abs_efficiency`` instead of ``friction_limit_ratio``)."""
    if name in row:
        return row[name]
    for old, new in LEGACY_METRICS.items():
        if new == name and old in row:
            return row[old]
    raise KeyError(name)


def ceiling_efficiency(distance: float, ceiling: float) -> float:
    """The ceiling's efficiency of a stop, ``ceiling / distance``: 1 = as short as the
    benchmark's ceiling of the cell (``agents.benchmark.ceiling``), below 1 longer. It replaces
    :func:`friction_limit_ratio` as the headline efficiency. ConfigError unless both are
    positive and finite."""
    try:
        d, c = float(distance), float(ceiling)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"ceiling_efficiency needs numbers, got {distance!r}, {ceiling!r}") from e
    if not (math.isfinite(d) and d > 0 and math.isfinite(c) and c > 0):
        raise ConfigError(
            f"ceiling_efficiency needs positive finite distances, got distance {d!r}, ceiling {c!r}"
        )
    return c / d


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
            v = np.array([metric(r, m) for r in rs], dtype=float)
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
                f"{r['braking_distance_m']:.2f} ± {r['braking_distance_m_std']:.2f} ({r['friction_limit_ratio']:.3f}) / {r['max_lateral_deviation_m']:.2f}"
            )
        lines.append(f"| {cell[0]} | {cell[1]} | {cell[2]} | " + " | ".join(parts) + " |")
    return "\n".join(lines)


#: columns of the score table (Markdown): (header, summary key, format, not in the straight stop)
SCORE_COLUMNS = (
    ("braking distance m", "braking_distance_m", "{:.2f} ± {:.2f}", False),
    ("v²/(2μg) / distance", "friction_limit_ratio", "{:.3f}", False),
    ("stopping time s", "stopping_time_s", "{:.2f}", False),
    ("max lat. dev. m", "max_lateral_deviation_m", "{:.2f}", True),
    ("final heading err. deg", "final_heading_error_rad", "{:.1f}", True),
    ("wheel-lock time s", "wheel_lock_time_s", "{:.3f}", False),
    ("mean return", "mean_return", "{:.3f}", False),
)


def score_table(rows: Sequence[dict], tyre_model: str | None = None) -> str:
    """Markdown score table: one line per cell x policy (policies of a cell adjacent).

    Columns :data:`SCORE_COLUMNS`; the braking distance is the mean ± the standard deviation
    over the seeds; lateral deviation and heading error are given in every manoeuvre but the
    straight stop (the turn, the R13-H runs).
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
                if turn_only and cell[2] == "straight":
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
    """The published goals' check for policy ``learned``: per cell its distance beside Bosch, the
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


# ---- over training seeds -------------------------------------------------------------------

CELL_ORDER = {"surface": ("dry", "wet", "snow"), "manoeuvre": ("straight", "turn")}


def cell_means(rows: Sequence[dict]) -> dict[str, dict[tuple, dict]]:
    """policy -> (tyre model, surface, manoeuvre) -> mean of the episodes of that cell."""
    groups: dict[str, dict[tuple, list[dict]]] = {}
    for r in rows:
        key = (r["tyre_model"], r["surface"], r["manoeuvre"])
        groups.setdefault(r["policy"], {}).setdefault(key, []).append(r)
    out: dict[str, dict[tuple, dict]] = {}
    for pol, cells in groups.items():
        out[pol] = {}
        for key, rs in cells.items():
            out[pol][key] = {
                m: float(sum(float(r[m]) for r in rs) / len(rs))
                for m in ("braking_distance_m", "max_lateral_deviation_m")
            }
    return out


def _sort_cells(keys) -> list[tuple]:
    def k(c):
        return (
            CELL_ORDER["manoeuvre"].index(c[2]) if c[2] in CELL_ORDER["manoeuvre"] else 9,
            TYRE_MODELS.index(c[0]) if c[0] in TYRE_MODELS else 9,
            CELL_ORDER["surface"].index(c[1]) if c[1] in CELL_ORDER["surface"] else 9,
        )

    return sorted(keys, key=k)


def seed_table(runs: Sequence[Sequence[dict]], labels: Sequence[str] | None = None) -> dict:
    """Aggregate the final evaluation rows (scores.json) of several runs (seeds) of one
    configuration: per cell the learned braking distance's mean and sample standard deviation
    over the runs, Bosch's and the oracle's, the ratio, the fraction of the Bosch -> oracle gap
    closed and the turn cells' lateral deviation; plus the published goals' counts. Returns
    ``{"cells": [...], "markdown": str, ...}``."""
    data = [cell_means(r) for r in runs]
    if not data or "bosch" not in data[0] or "learned" not in data[0]:
        raise ValueError("seed_table: each run needs learned and bosch rows")
    cells = _sort_cells(data[0]["bosch"])
    out_cells = [_seed_cell(data, key) for key in cells]
    n_short = sum(c["le_bosch"] for c in out_cells)
    gaps = [c["gap_closed"] for c in out_cells if math.isfinite(c["gap_closed"])]
    turns = [c for c in out_cells if c["manoeuvre"] == "turn"]
    n_turn, n_lat_ok = len(turns), sum(c["lat_ok"] for c in turns)
    per_seed = [
        int(
            sum(
                run["learned"][k]["braking_distance_m"] <= data[0]["bosch"][k]["braking_distance_m"]
                for k in cells
            )
        )
        for run in data
    ]
    lines = _seed_table_lines(out_cells)
    spread = [c["learned_max_m"] - c["learned_min_m"] for c in out_cells]
    lines += [
        "",
        f"seed mean no longer than Bosch: {n_short} of {len(cells)} cells "
        f"(per run: {', '.join(map(str, per_seed))}); "
        f"seed spread (max - min) {min(spread):.2f}-{max(spread):.2f} m; "
        f"turn cells with lateral deviation <= 1.1 x Bosch: {n_lat_ok} of {n_turn}; "
        f"Bosch -> oracle gap closed on average: "
        + (f"{100 * float(np.mean(gaps)):.0f} % over {len(gaps)} cells" if gaps else "-"),
    ]
    if labels:
        lines.insert(0, f"runs: {', '.join(labels)}\n")
    return {
        "cells": out_cells,
        "n_runs": len(data),
        "cells_le_bosch": n_short,
        "per_run_cells_le_bosch": per_seed,
        "turn_lat_ok": n_lat_ok,
        "gap_closed_mean": float(np.mean(gaps)) if gaps else math.nan,
        "markdown": "\n".join(lines),
    }


def _seed_cell(data: list, key: tuple) -> dict:
    """One cell of :func:`seed_table`: the learned distances over the runs against Bosch's and
    the oracle's (of the first run)."""
    d = np.array([run["learned"][key]["braking_distance_m"] for run in data])
    lat = np.array([run["learned"][key]["max_lateral_deviation_m"] for run in data])
    b = data[0]["bosch"][key]
    o = data[0].get("ideal_slip", {}).get(key)
    db = b["braking_distance_m"]
    do = o["braking_distance_m"] if o else math.nan
    short = bool(d.mean() <= db)
    gap = (db - d.mean()) / (db - do) if o and db - do > 0.05 else math.nan
    c = {
        "tyre_model": key[0],
        "surface": key[1],
        "manoeuvre": key[2],
        "learned_mean_m": float(d.mean()),
        "learned_sd_m": float(d.std(ddof=1)) if len(d) > 1 else 0.0,
        "learned_min_m": float(d.min()),
        "learned_max_m": float(d.max()),
        "per_seed_m": [float(x) for x in d],
        "bosch_m": db,
        "oracle_m": do,
        "ratio": float(d.mean() / db),
        "le_bosch": short,
        "gap_closed": gap,
        "lat_learned_m": float(lat.mean()),
        "lat_bosch_m": b["max_lateral_deviation_m"],
    }
    if key[2] == "turn":
        c["lat_ok"] = bool(lat.mean() <= 1.1 * b["max_lateral_deviation_m"])
    return c


def _seed_table_lines(out_cells: list) -> list[str]:
    """The Markdown table of :func:`seed_table`'s cells."""
    lines = [
        "| tyre model | surface | manoeuvre | learned [m] mean ± sd | bosch [m] | oracle [m] "
        "| learned / bosch | gap closed | lat. dev. learned / bosch [m] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c in out_cells:
        gap_s = f"{100 * c['gap_closed']:.0f} %" if math.isfinite(c["gap_closed"]) else "-"
        lat_s = ""
        if c["manoeuvre"] == "turn":
            lat_s = (
                f"{c['lat_learned_m']:.2f} / {c['lat_bosch_m']:.2f}{'' if c['lat_ok'] else ' (!)'}"
            )
        lines.append(
            f"| {c['tyre_model']} | {c['surface']} | {c['manoeuvre']} "
            f"| {c['learned_mean_m']:.2f} ± {c['learned_sd_m']:.2f} | {c['bosch_m']:.2f} "
            f"| {c['oracle_m']:.2f} | {c['ratio']:.3f}{'' if c['le_bosch'] else ' (!)'} "
            f"| {gap_s} | {lat_s} |"
        )
    return lines


#: the key of :func:`validation_scores` that each ``eval.criterion`` ranks by
CRITERION_KEYS = {
    "total": "distance_vs_bosch",
    "worst_cell": "worst_cell_vs_bosch",
    "goals": "goals_score",
    "episode_goals": "episode_goals_score",
}
#: the lateral goal of a turn cell: within this factor of the Bosch ABS's deviation ...
LATERAL_GOAL = 1.1
#: ... or of this deviation [m], whichever is larger (a few cm are no goal to hold; the floor of
#: the training's lateral reference, agents.lateral_reference)
LATERAL_GOAL_FLOOR = 0.25


def validation_scores(
    rows: list[dict],
    bosch: list[dict],
    lateral_goal: float = LATERAL_GOAL,
    episode_ratios: list[float] | None = None,
) -> dict:
    """Learned vs Bosch on the same validation cells (``summarise`` rows, matched by tyre model
    x surface x manoeuvre): ``distance_vs_bosch`` = summed braking distance learned / Bosch,
    ``worst_cell_vs_bosch`` = the largest per-cell ratio, ``cells_vs_bosch`` = every cell's
    ratio (key ``tyre/surface/manoeuvre``), ``lateral_vs_bosch`` = each turn cell's max lateral
    deviation over Bosch's (at least :data:`LATERAL_GOAL_FLOOR`), ``cells_missing_goals`` =
    the cells longer than Bosch plus the turn cells beyond ``lateral_goal`` (default
    :data:`LATERAL_GOAL`; ``eval.lateral_goal``) x its deviation,
    ``goals_score`` = that count + ``distance_vs_bosch`` (criterion ``"goals"``: a checkpoint
    that meets both goals in more cells ranks first, the shorter one among equals).

    With ``episode_ratios`` (every validation episode's distance learned / Bosch on the very
    same episode), also ``episodes_longer`` = the episodes longer than Bosch and
    ``episode_goals_score`` = the turn cells beyond the lateral goal x the episodes per cell +
    ``episodes_longer`` + ``distance_vs_bosch`` (criterion ``"episode_goals"``: each validation
    episode a goal of its own, as each benchmark cell is one episode -- a cell's summed distance
    can hide one episode longer than Bosch behind two shorter ones --; a turn cell's lateral
    goal, on the mean of its episodes' deviations, stands for all of them)."""

    def key(r):
        return f"{r['tyre_model']}/{r['surface']}/{r['manoeuvre']}"

    ref = {key(r): r["braking_distance_m"] for r in bosch}
    got = {key(r): r["braking_distance_m"] for r in rows}
    if set(ref) != set(got) or not ref:
        raise ValueError(
            f"validation cells of the policy and Bosch differ: {sorted(set(ref) ^ set(got))}"
        )
    cells = {k: got[k] / ref[k] for k in ref}
    lat_ref = {key(r): r["max_lateral_deviation_m"] for r in bosch if r["manoeuvre"] == "turn"}
    lat = {
        key(r): r["max_lateral_deviation_m"] / max(lat_ref[key(r)], LATERAL_GOAL_FLOOR)
        for r in rows
        if key(r) in lat_ref
    }
    lat_missed = sum(v > lateral_goal for v in lat.values())
    missed = sum(v > 1.0 for v in cells.values()) + lat_missed
    total = sum(got.values()) / sum(ref.values())
    out = {}
    if episode_ratios is not None:
        longer = sum(not v <= 1.0 for v in episode_ratios)  # a NaN episode misses its goal
        per_cell = len(episode_ratios) / len(cells)  # a turn cell's lateral goal: its episodes'
        out = {
            "episodes_longer": int(longer),
            "episode_goals_score": per_cell * lat_missed + longer + total,
        }
    return out | {
        "distance_vs_bosch": total,
        "worst_cell_vs_bosch": max(cells.values()),
        "cells_vs_bosch": cells,
        "lateral_vs_bosch": lat,
        "cells_missing_goals": int(missed),
        "goals_score": missed + total,
    }


def entry_score(entry: dict) -> float:
    """The ranking value of one ``eval_history.jsonl`` / ``best/eval.json`` entry (entries
    written before ``eval.criterion`` existed rank by ``distance_vs_bosch``)."""
    return float(entry.get("score", entry["distance_vs_bosch"]))
