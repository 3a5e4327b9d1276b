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
import json
import math
import re
import shlex
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from abs_gym.errors import ConfigError
from agents.benchmark import score as S
from agents.benchmark.goals import goals_markdown
from agents.benchmark.splits import BenchCell, parse_splits, split_cells

BUILTINS = ("bosch", "no_abs", "ideal_slip")
PSEUDO = ("ceiling",)
ROW_KEYS = (
    "policy", "run", "training_seed", "split", "cell", "kind", "seed",
    "braking_distance_m", "ceiling_distance_m", "bosch_distance_m", "normalised_score",
    "score_note", "ceiling_efficiency", "friction_limit_ratio", "lateral_deviation_m",
    "final_heading_error_rad", "wheel_lock_time_s", "stopping_time_s", "beats_ceiling",
    "ceiling_lateral_bound_m", "shorter_but_wider", "numerical_failure",
)  # fmt: skip


@dataclass
class Run:
    """One run of a policy group: ``spec`` (a builtin name or a model path), its training
    seed (None: unknown or deterministic) and a label."""

    spec: str
    seed: Any
    label: str


@dataclass
class Group:
    name: str
    runs: list[Run]


def _is_model(p: Path) -> bool:
    if p.is_file():
        return p.suffix == ".zip"
    if (p / "model.zip").exists():
        return True
    from agents.zoo import zoo_run

    return zoo_run(p) is not None


def _training_seed(model: Path):
    folder = model if model.is_dir() else model.parent
    for f in (folder, folder.parent):
        cfg = f / "config.yaml"
        if cfg.exists():
            try:
                data = yaml.safe_load(cfg.read_text()) or {}
            except yaml.YAMLError:
                continue
            if isinstance(data, dict) and "seed" in data:
                return data["seed"]
    return None


_RAY_CHECKPOINT = re.compile(r"checkpoint_\d+")


def _runs_of(path: Path, checkpoint: str) -> list[Run]:
    if not path.exists():
        raise ConfigError(
            f"unknown policy {str(path)!r}: not one of {', '.join(BUILTINS + PSEUDO)} and no "
            "such file or folder"
        )
    if _is_model(path):
        return [Run(str(path), _training_seed(path), str(path))]
    found = sorted(
        p.parent
        for p in path.glob(f"**/{checkpoint}/model.zip")
        # a Ray Tune trial also keeps copies of its run folder in checkpoint_NNNNNN/: one run
        if not any(_RAY_CHECKPOINT.fullmatch(part) for part in p.relative_to(path).parts)
    )
    if not found:
        raise ConfigError(
            f"no policy in {str(path)!r}: no model.zip there and no run folder below it with "
            f"{checkpoint}/model.zip"
        )
    return [Run(str(p), _training_seed(p), str(p)) for p in found]


def _group_name(path: Path) -> str:
    p = path.parent if path.is_file() else path
    if p.name in ("final", "best", "checkpoints") and p.parent.name:
        p = p.parent
    return p.name


def parse_policy(spec: str, checkpoint: str = "final") -> Group:
    """A ``--policy`` argument -> a :class:`Group` (module docstring)."""
    spec = spec.strip()
    if not spec:
        raise ConfigError("empty --policy")
    if spec in BUILTINS or spec in PSEUDO:
        return Group(spec, [Run(spec, None, spec)])
    name, sep, rest = spec.partition("=")
    if sep:
        name = name.strip()
        if not name or name in BUILTINS or name in PSEUDO:
            raise ConfigError(f"--policy {spec!r}: the group needs a name other than a builtin's")
        paths = [p.strip() for p in rest.split(",") if p.strip()]
        if not paths:
            raise ConfigError(f"--policy {spec!r}: no path after '{name}='")
        return _checked(Group(name, [r for p in paths for r in _runs_of(Path(p), checkpoint)]))
    return _checked(Group(_group_name(Path(spec)), _runs_of(Path(spec), checkpoint)))


def _checked(g: Group) -> Group:
    labels = [str(Path(r.label).resolve()) for r in g.runs]
    dup = sorted({x for x in labels if labels.count(x) > 1})
    if dup:
        raise ConfigError(f"policy group {g.name!r} lists a run twice: {', '.join(dup)}")
    return g


def parse_policies(specs: list[str], checkpoint: str = "final") -> list[Group]:
    """The groups of the ``--policy`` arguments, Bosch and the ceiling added (first)."""
    groups = [parse_policy(s, checkpoint) for s in specs]
    names = [g.name for g in groups]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ConfigError(f"policy group(s) named twice: {', '.join(sorted(dup))}")
    for base in ("ceiling", "bosch"):
        if base not in names:
            groups.insert(0, Group(base, [Run(base, None, base)]))
    order = {"bosch": 0, "ceiling": 1}
    return sorted(groups, key=lambda g: order.get(g.name, 2))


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


# ---- outputs ------------------------------------------------------------------------------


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
            lines += [
                "| policy | runs | cells | IQM [95 % CI] | mean [95 % CI] | P(better than Bosch) "
                "[95 % CI] | note |",
                "|---|---|---|---|---|---|---|",
            ]
            defined = [s for s in stats[split] if s.tasks]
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
            if any(s.profile for s in stats[split]):
                lines += ["", f"Performance profiles: `profiles_{split}.png`.", ""]
            else:
                lines.append("")
        else:
            lines += [f"Statistics skipped: {stats_note}", ""]
        lines += goals_markdown(rows, split)
        groups = list(dict.fromkeys(r["policy"] for r in srows))
        cells = list(dict.fromkeys(r["cell"] for r in srows))
        lines += [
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
        lines.append("")
    return "\n".join(lines)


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
