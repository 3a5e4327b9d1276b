"""The benchmark's outputs: the statistics per split, ``benchmark.md`` (aggregates, the
goals, the per-cell table, notes) and the files ``python -m agents.benchmark`` writes
(:func:`write_outputs`)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from abs_gym.errors import ConfigError
from agents.benchmark.goals import goals_markdown


def _fmt(v, nd=2) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return "n/a" if math.isnan(v) else f"{v:.{nd}f}"
    return str(v)


def _ci(v, ci) -> str:
    return f"{_fmt(v)} [{_fmt(ci[0])}, {_fmt(ci[1])}]"


def stats_for(rows: list[dict], splits: list[str]):
    """Per split: the :class:`~agents.benchmark.stats.GroupStats` of every group, or the reason
    there are none (rliable missing)."""
    from agents.benchmark import stats as ST

    out: dict[str, list] = {}
    try:
        ST._rliable_metrics()
    except ConfigError as exc:
        return None, str(exc)
    for split in splits:
        groups = list(dict.fromkeys(r["policy"] for r in rows if r["split"] == split))
        out[split] = []
        for g in groups:
            try:
                out[split].append(ST.group_stats(rows, g, split))
            except ConfigError as exc:  # no cell with a defined score
                out[split].append(ST.empty_stats(g, split, str(exc)))
    return out, ""


def markdown(rows: list[dict], splits: list[str], stats, stats_note: str, command: str) -> str:
    """``benchmark.md``: per split the aggregates (or why there are none), the goals, the
    per-cell distances and scores, and the notes."""
    lines = [
        "# Benchmark",
        "",
        f"Command: `{command}`",
        "",
        "Normalised score per episode: 0 = the Bosch ABS, 1 = the cell's ceiling (negative: "
        "worse than Bosch); efficiency = ceiling distance / distance (docs/benchmark.md).",
        "",
    ]
    for split in splits:
        srows = [r for r in rows if r["split"] == split]
        lines += [f"## {split}", ""]
        if stats is not None:
            lines += _stats_lines(stats[split], split)
        else:
            lines += [f"Statistics skipped: {stats_note}", ""]
        lines += goals_markdown(rows, split)
        lines += _cell_lines(srows)
        lines += _note_lines(srows)
        lines.append("")
    return "\n".join(lines)


def _stats_lines(stats: list, split: str) -> list[str]:
    """The aggregates of one split's groups with their CIs (and the profiles' file)."""
    lines = [
        "| policy | runs | cells | IQM [95 % CI] | mean [95 % CI] | P(better than Bosch) "
        "[95 % CI] | note |",
        "|---|---|---|---|---|---|---|",
    ]
    defined = [s for s in stats if s.tasks]
    if not defined:
        lines[-2:] = ["Statistics: no cell with a defined normalised score."]
    for s in defined:
        note = s.note
        if s.dropped_cells:
            note = (note + "; " if note else "") + (
                f"{len(s.dropped_cells)} cell(s) without a defined score left out"
            )
        lines.append(
            f"| {s.policy} | {s.runs} | {s.tasks} | {_ci(s.iqm, s.iqm_ci)} | "
            f"{_ci(s.mean, s.mean_ci)} | {_ci(s.p_improve_bosch, s.p_improve_ci)} | "
            f"{note} |"
        )
    if any(s.profile for s in stats):
        lines += ["", f"Performance profiles: `profiles_{split}.png`.", ""]
    else:
        lines.append("")
    return lines


def _cell_lines(srows: list[dict]) -> list[str]:
    """The per-cell table of one split: distance / score per group (means over runs)."""
    groups = list(dict.fromkeys(r["policy"] for r in srows))
    cells = list(dict.fromkeys(r["cell"] for r in srows))
    lines = [
        "Braking distance [m] (mean over runs) / normalised score (mean over runs):",
        "",
        "| cell | kind | " + " | ".join(groups) + " |",
        "|---|---|" + "---|" * len(groups),
    ]
    for c in cells:
        kind = next(r["kind"] for r in srows if r["cell"] == c)
        cols = []
        for g in groups:
            rs = [r for r in srows if r["cell"] == c and r["policy"] == g]
            d = _nanmean([r["braking_distance_m"] for r in rs])
            s = _nanmean([r["normalised_score"] for r in rs])
            cols.append(f"{_fmt(d)} / {_fmt(s)}")
        lines.append(f"| {c} | {kind} | " + " | ".join(cols) + " |")
    return lines


def _note_lines(srows: list[dict]) -> list[str]:
    """One split's notes: undefined scores, stops shorter than the ceiling (within and beyond
    its lateral bound)."""
    lines: list[str] = []
    notes: dict[str, list[str]] = {}
    for r in srows:
        if r["score_note"] and r["policy"] != "ceiling":
            cs = notes.setdefault(r["score_note"], [])
            if r["cell"] not in cs:
                cs.append(r["cell"])
    beat = sorted({(r["policy"], r["cell"]) for r in srows if r["beats_ceiling"]})
    if notes:
        lines += ["", "Undefined scores:", ""]
        for n, cs in notes.items():
            where = ", ".join(cs) if len(cs) <= 4 else f"{len(cs)} cells"
            lines.append(f"* {where}: {n}")
    if beat:
        lines += ["", "**Shorter than the ceiling** (its optimiser is not done there):", ""]
        lines += [f"* {p} on {c}" for p, c in beat]
    wide = sorted({(r["policy"], r["cell"]) for r in srows if r["shorter_but_wider"]})
    if wide:
        lines += [
            "",
            "Shorter than the ceiling but wider than its lateral bound (Bosch's deviation):",
            "",
        ]
        lines += [f"* {p} on {c}" for p, c in wide]
    return lines


def _nanmean(vals) -> float:
    v = [x for x in vals if isinstance(x, (int, float)) and not math.isnan(x)]
    return sum(v) / len(v) if v else math.nan


def _json_safe(obj):
    if isinstance(obj, float) and math.isnan(obj):
        return None
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    return obj


def write_outputs(out: Path, rows, splits, command: str, log=print, cells=None) -> None:
    """``benchmark.json``, ``cells.json`` (with ``cells``: their conditions), ``stats.json``,
    ``benchmark.md``, ``profiles_<split>.png``."""
    from agents.benchmark import stats as ST

    out.mkdir(parents=True, exist_ok=True)
    splits = [s for s in splits if any(r["split"] == s for r in rows)]
    (out / "benchmark.json").write_text(json.dumps(_json_safe(rows), indent=1) + "\n")
    if cells is not None:
        (out / "cells.json").write_text(json.dumps([c.describe() for c in cells], indent=1) + "\n")
    stats, note = stats_for(rows, splits)
    if stats is not None:
        (out / "stats.json").write_text(
            json.dumps(_json_safe({s: [g.to_dict() for g in v] for s, v in stats.items()}),
                       indent=1) + "\n"
        )  # fmt: skip
        for split, st in stats.items():
            if any(g.profile for g in st):
                ST.plot_profiles(st, out / f"profiles_{split}.png", title=f"{split}")
    else:
        log(f"statistics skipped: {note}")
    (out / "benchmark.md").write_text(markdown(rows, splits, stats, note, command))
