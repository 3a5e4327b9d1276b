"""The ceiling table (``ceiling_table.json``, package data): reading it, an entry and its
distance per cell, writing entries, the Markdown table, and the JSON records of a cell's
options (:func:`_jsonable`, without machine paths)."""

from __future__ import annotations

import dataclasses
import json
import os
import re
import shlex
from pathlib import Path
from typing import Any

import numpy as np

from abs_gym.errors import ConfigError
from agents.benchmark.splits import BenchCell, split_cells
from agents.scores import ceiling_efficiency

TABLE_PATH = Path(__file__).with_name("ceiling_table.json")
TABLE_VERSION = 1
CMD = "python -m agents.benchmark.ceiling --split {split} --cells {label} --table {table}"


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
