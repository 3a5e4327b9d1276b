"""The ``--policy`` arguments of ``python -m agents.benchmark`` as policy groups: builtins,
model paths, named groups of runs, sweep folders (:func:`parse_policy`; the forms are listed
in :mod:`agents.benchmark.run`). Each run carries its training seed."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from abs_gym.errors import ConfigError

BUILTINS = ("bosch", "no_abs", "ideal_slip")
PSEUDO = ("ceiling",)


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
