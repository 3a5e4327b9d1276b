"""The import graph of abs_gym and agents: no cycles, no arrow back up (read with ast).

Every ``import`` and ``from ... import`` of a module counts, function-local ones too (a lazy
import hides a cycle, it does not remove it); imports under ``if TYPE_CHECKING:`` do not (they
never run). The layers, lowest first (docs/architecture.md, "Layers"):

    abs_gym.errors, abs_gym.units  <  abs_gym._paths, abs_gym._compile_notice, abs_gym._png  <  physics
        <  params, abs_gym._background  <  sim, tyre  <  envs
        <  abs_gym (the package's public API)  <  paper, bench, other top-level modules
        <  agents

A module may import modules of its own group (``abs_gym.envs.*`` among themselves) and of lower
layers only; two groups of one layer (``sim``, ``tyre``) do not import each other.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("abs_gym", "agents")
RANK = {
    "abs_gym.errors": 0,
    "abs_gym.units": 0,
    "abs_gym._paths": 1,
    "abs_gym._compile_notice": 1,
    "abs_gym._png": 1,
    "abs_gym.physics": 2,
    "abs_gym.params": 3,
    "abs_gym._background": 3,
    "abs_gym.sim": 4,
    "abs_gym.tyre": 4,
    "abs_gym.envs": 5,
    "abs_gym": 6,
}
APP_RANK = 7  # abs_gym.paper, abs_gym.bench and any other top-level module of abs_gym
AGENTS_RANK = 8


def _modules() -> dict[str, Path]:
    mods = {}
    for top in PACKAGES:
        for p in (ROOT / top).rglob("*.py"):
            parts = list(p.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            mods[".".join(parts)] = p
    return mods


MODULES = _modules()


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    """ids of the nodes under ``if TYPE_CHECKING:`` blocks."""
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If):
            t = node.test
            name = t.id if isinstance(t, ast.Name) else getattr(t, "attr", None)
            if name == "TYPE_CHECKING":
                for sub in node.body:
                    skip.update(id(n) for n in ast.walk(sub))
    return skip


def _target(name: str, is_pkg: bool, node: ast.ImportFrom) -> str | None:
    if not node.level:
        return node.module
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(name: str) -> set[str]:
    """The modules of abs_gym/agents that module ``name`` imports."""
    path = MODULES[name]
    tree = ast.parse(path.read_text(), str(path))
    skip = _type_checking_nodes(tree)
    out = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] in PACKAGES)
        elif isinstance(node, ast.ImportFrom):
            m = _target(name, path.name == "__init__.py", node)
            if not m or m.split(".")[0] not in PACKAGES:
                continue
            for a in node.names:
                sub = f"{m}.{a.name}"
                out.add(sub if sub in MODULES else m)
    return out


GRAPH = {name: imports_of(name) for name in MODULES}


def group(name: str) -> str:
    """``abs_gym.<sub>`` (or ``abs_gym`` for the package itself), ``agents`` for all agents."""
    parts = name.split(".")
    if parts[0] == "agents":
        return "agents"
    return ".".join(parts[:2])


def rank(g: str) -> int:
    if g == "agents":
        return AGENTS_RANK
    return RANK.get(g, APP_RANK)


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), and self-loops."""
    index, low, on, stack, out = {}, {}, set(), [], []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph.get(v, ()):
                out.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_the_graph_is_read():
    """The parser sees the known arrows (a test of the test)."""
    assert "abs_gym.physics.state" in GRAPH["abs_gym.envs.core"]
    assert (
        "agents.policy_io" in GRAPH["agents.evaluate"]
        or "agents.sb3_policy" in GRAPH["agents.evaluate"]
    )
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_cycles():
    cycles = _cycles(GRAPH)
    assert not cycles, "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


def test_no_arrow_back_up():
    bad = []
    for a, targets in GRAPH.items():
        ga = group(a)
        for b in targets:
            gb = group(b)
            if ga != gb and rank(gb) >= rank(ga):
                bad.append(f"{a} -> {b}")
    assert not bad, "imports against the layers: " + ", ".join(sorted(bad))


def test_abs_gym_never_imports_agents():
    bad = [
        f"{a} -> {b}"
        for a, targets in GRAPH.items()
        if a.startswith("abs_gym")
        for b in targets
        if b.startswith("agents")
    ]
    assert not bad, bad
