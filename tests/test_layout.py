"""The layout of the code: modules and functions a reader can hold, and the architecture map
(docs/architecture.md, "Where things are") true to the tree. Read with ast, nothing imported.

* No module of ``abs_gym`` or ``agents`` outside ``abs_gym/physics/`` (numba kernels only) is
  longer than :data:`MODULE_LINES` lines, and no function outside the numba kernels (also of
  ``studies`` and ``scripts``) longer than :data:`FUNCTION_LINES` lines, except the entries of the allow-lists below, each with its
  reason; an entry that no longer needs its exception fails too (the lists only shrink).
* Every module of the two packages is named in the map's table, in the row of its folder, and
  every module the table names exists there.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("abs_gym", "agents")
#: also held to the function size (their modules are measurements: studies/batch_soa.py is a
#: numba prototype of the step, kernels like physics/)
SCRIPTS = ("studies", "scripts")
MODULE_LINES = 500
FUNCTION_LINES = 80
#: decorators of the numba kernels (``numba.njit``, ``abs_gym.physics.jit.njit`` / ``entry``)
KERNEL_DECORATORS = {"njit", "jit", "entry", "vectorize", "guvectorize", "cfunc"}

#: modules over MODULE_LINES lines: path -> why (none left)
LONG_MODULES: dict[str, str] = {}
#: functions over FUNCTION_LINES lines: "path:qualified name" -> why (none left)
LONG_FUNCTIONS: dict[str, str] = {}


def _modules(tops=PACKAGES) -> list[Path]:
    out = []
    for top in tops:
        out += [p for p in (ROOT / top).rglob("*.py") if "__pycache__" not in p.parts]
    return sorted(out)


def _rel(p: Path) -> str:
    return p.relative_to(ROOT).as_posix()


def _is_kernel(node: ast.AST) -> bool:
    for d in getattr(node, "decorator_list", ()):
        f = d.func if isinstance(d, ast.Call) else d
        name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
        if name in KERNEL_DECORATORS:
            return True
    return False


def _functions(tree: ast.AST, prefix: str = ""):
    """(qualified name, lines) of every function and method outside the numba kernels."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            if _is_kernel(node):
                continue
            name = prefix + node.name
            yield name, node.end_lineno - node.lineno + 1
            yield from _functions(node, name + ".")
        elif isinstance(node, ast.ClassDef):
            yield from _functions(node, prefix + node.name + ".")
        else:
            yield from _functions(node, prefix)


def long_modules() -> dict[str, int]:
    out = {}
    for p in _modules():
        if _rel(p).startswith("abs_gym/physics/"):
            continue
        n = len(p.read_text().splitlines())
        if n > MODULE_LINES:
            out[_rel(p)] = n
    return out


def long_functions() -> dict[str, int]:
    out = {}
    for p in _modules(PACKAGES + SCRIPTS):
        if _rel(p).startswith("abs_gym/physics/"):
            continue
        tree = ast.parse(p.read_text(), str(p))
        for name, n in _functions(tree):
            if n > FUNCTION_LINES:
                out[f"{_rel(p)}:{name}"] = n
    return out


def test_the_measures_see_what_they_should():
    """A test of the test: kernels are skipped, methods and nested functions are seen."""
    src = (
        "from numba import njit\n@njit(cache=True)\ndef k():\n" + "    x = 1\n" * 90 + "\n"
        "class C:\n    def m(self):\n" + "        y = 1\n" * 85 + "\n"
    )
    found = dict(_functions(ast.parse(src)))
    assert "k" not in found and found["C.m"] == 86
    kernels = [p for p in _modules() if _rel(p).startswith("abs_gym/physics/")]
    assert any(len(p.read_text().splitlines()) > MODULE_LINES for p in kernels)
    assert not any(_rel(p) in long_modules() for p in kernels)  # the kernels' folder: exempt


def test_no_long_modules_outside_the_allow_list():
    found = long_modules()
    new = {k: v for k, v in found.items() if k not in LONG_MODULES}
    assert not new, f"modules over {MODULE_LINES} lines (split them, or allow-list with why): {new}"
    stale = sorted(set(LONG_MODULES) - set(found))
    assert not stale, f"allow-listed modules no longer over {MODULE_LINES} lines: drop {stale}"


def test_no_long_functions_outside_the_allow_list():
    found = long_functions()
    new = {k: v for k, v in found.items() if k not in LONG_FUNCTIONS}
    assert not new, f"functions over {FUNCTION_LINES} lines (split, or allow-list with why): {new}"
    stale = sorted(set(LONG_FUNCTIONS) - set(found))
    assert not stale, f"allow-listed functions no longer over {FUNCTION_LINES} lines: {stale}"


def test_every_exception_has_a_reason():
    for why in list(LONG_MODULES.values()) + list(LONG_FUNCTIONS.values()):
        assert len(why) > 20


# ---- the architecture map ------------------------------------------------------------------

_ROW = re.compile(r"^\| `((?:abs_gym|agents)(?:/[\w]+)*/)`[^|]*\| (.*) \|\s*$")
_NAME = re.compile(r"`([\w]+\.py|[\w]+/)`")


def map_rows() -> dict[str, set[str]]:
    """{folder: the module file names (and sub-folders ``name/``) its table rows name}."""
    text = (ROOT / "docs" / "architecture.md").read_text()
    rows: dict[str, set[str]] = {}
    for line in text.splitlines():
        m = _ROW.match(line)
        if m:
            rows.setdefault(m.group(1), set()).update(_NAME.findall(m.group(2)))
    return rows


def _tree_names(folder: str, rows: dict[str, set[str]]) -> set[str]:
    """The modules under ``folder`` that its row must name (file names; the modules of a
    sub-package without a row of its own count as the folder's, with the sub-package itself;
    ``__init__.py`` and ``__main__.py`` are the package's, not named)."""
    base = ROOT / folder
    out = set()
    for p in base.rglob("*.py"):
        if "__pycache__" in p.parts or p.name in ("__init__.py", "__main__.py"):
            continue
        sub = p.parent.relative_to(base).parts
        if any(folder + "/".join(sub[: i + 1]) + "/" in rows for i in range(len(sub))):
            continue  # in a sub-package with its own row
        if sub and not (p.parent / "__init__.py").exists():
            continue  # a data folder
        out.add(p.name)
    for d in base.iterdir():
        if d.is_dir() and (d / "__init__.py").exists() and (folder + d.name + "/") not in rows:
            out.add(d.name + "/")
    return out


def test_the_architecture_map_names_every_module():
    rows = map_rows()
    assert "abs_gym/sim/" in rows and "agents/" in rows  # a test of the parser
    packages = {
        _rel(p.parent) + "/"
        for top in PACKAGES
        for p in (ROOT / top).rglob("__init__.py")
        if "__pycache__" not in p.parts
    }
    for pkg in sorted(packages):
        parent_row = any(pkg.startswith(f) and pkg != f for f in rows)
        assert pkg in rows or parent_row, f"docs/architecture.md has no row for {pkg}"
    for folder, names in sorted(rows.items()):
        assert (ROOT / folder).is_dir(), f"docs/architecture.md: no folder {folder}"
        have = _tree_names(folder, rows)
        names = names - {"__init__.py", "__main__.py"}  # the package's own, may be named
        missing = sorted(have - names)
        assert not missing, f"docs/architecture.md, row {folder}: not named {missing}"
        gone = sorted(names - have)
        assert not gone, f"docs/architecture.md, row {folder}: no such modules {gone}"


# ---- the docs ------------------------------------------------------------------------------

DOCS_BYTES = 1_500_000  # docs/ in total: text, tables and compact figures


def test_docs_stay_within_their_size_budget():
    """docs/ is at most 1.5 MB: figures as palette PNGs (abs_gym._png.save_png writes every
    figure of the package and its scripts so), one copy of each file."""
    files = [p for p in (ROOT / "docs").rglob("*") if p.is_file()]
    total = sum(p.stat().st_size for p in files)
    assert total <= DOCS_BYTES, f"docs/ holds {total} bytes (budget {DOCS_BYTES})"
    big_rgba = []
    for p in files:
        if p.suffix == ".png":
            with open(p, "rb") as f:
                head = f.read(26)
            if head[25] != 3:  # IHDR colour type 3 = palette
                big_rgba.append(_rel(p))
    assert not big_rgba, f"full-colour PNGs (save with abs_gym._png.save_png): {big_rgba}"
    seen: dict[bytes, str] = {}
    for p in sorted(files):
        data = p.read_bytes()
        assert data not in seen, f"{_rel(p)} duplicates {seen.get(data)}"
        seen[data] = _rel(p)


def test_save_png_writes_a_palette_png(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from abs_gym._png import COLOURS, save_png

    fig, ax = plt.subplots()
    for k in range(12):
        ax.plot([0, 1], [0, k])
    save_png(fig, tmp_path / "f.png", 60)
    plt.close(fig)
    from PIL import Image

    im = Image.open(tmp_path / "f.png")
    assert im.mode == "P" and len(im.getcolors(256)) <= COLOURS


# ---- no tracker numbers ----------------------------------------------------------------------

_ISSUE = re.compile(
    r"\bissues?[ -]#?\d+|\bthe issue[']s\b", re.I
)  # "issue N", or the issue as a reference
#: files still to be worded without tracker numbers: path -> why they are not yet
ISSUE_REFS_LEFT: dict[str, str] = {}


def test_no_tracker_numbers_in_code_and_docs():
    """Code and docs say what a change was, not which tracker item asked for it."""
    found = set()
    for p in ROOT.rglob("*"):
        if not p.is_file() or p.suffix not in (".py", ".md", ".yaml", ".yml", ".toml", ".tir"):
            continue
        rel = _rel(p)
        parts = p.relative_to(ROOT).parts
        if any(s.startswith(".") for s in parts) or parts[0] == "runs" or "egg-info" in rel:
            continue  # hidden folders (git, caches), training runs, build metadata
        if _ISSUE.search(p.read_text(errors="replace")):
            found.add(rel)
    new = sorted(found - set(ISSUE_REFS_LEFT))
    assert not new, f"tracker references in {new}: say what they mean instead"
    stale = sorted(set(ISSUE_REFS_LEFT) - found)
    assert not stale, f"no tracker numbers left in {stale}: drop them from ISSUE_REFS_LEFT"


_PATH = re.compile(
    r"(?<![\w./-])((?:abs_gym|agents|configs|tests|studies|scripts|docs)/[\w./-]*[\w/])"
)


def test_paths_named_in_the_readme_and_the_map_exist():
    """Every file or folder of the repository that README.md and docs/architecture.md name
    exists (env ids such as ``abs_gym/AbsBraking-v3`` are not paths)."""
    for doc in (ROOT / "README.md", ROOT / "docs" / "architecture.md"):
        missing = sorted(
            {
                s
                for s in _PATH.findall(doc.read_text())
                if "AbsBraking" not in s
                and not (ROOT / s).exists()
                and not (doc.parent / s).exists()
            }
        )
        assert not missing, f"{_rel(doc)} names paths that do not exist: {missing}"
