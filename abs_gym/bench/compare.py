"""Comparison with another version of the kernels **in one run** (``--baseline REF``).

The git revision ``REF`` (e.g. ``main``, a tag or a commit) is exported with ``git archive``
into a cache folder outside the repository (its numba cache is kept there between runs), and
the items of :mod:`abs_gym.bench.items` (``Simulator.run`` open loop and with ABS, one
``VehicleBatch`` row, 256 rows on one core, the single env and the VectorEnv at N = 256) run in
two worker processes, one importing REF's ``abs_gym``, one the current one, interleaved item by
item for ``rounds`` rounds; each figure is the best of the rounds, reported with the ratio
current / REF and, where ``vehiclemodels`` and SciPy are installed, the ratio to the CommonRoad
multi-body model measured in the same run (``peer``). :func:`compare_profiles` does the same
for the per-part profile of :mod:`abs_gym.bench.step_profile`.
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import tarfile
from pathlib import Path

from abs_gym.params.enums import TYRE_MODELS


def repo_root() -> Path:
    """The checkout holding this ``abs_gym`` (the current tree of a comparison)."""
    return Path(__file__).resolve().parents[2]


def script_command(script: Path) -> list[str]:
    """The command running ``script`` as ``__main__`` with the working directory (the tree
    under test) first on ``sys.path``, not the script's folder (whose module names would
    shadow others)."""
    code = f"import runpy; runpy.run_path({str(script)!r}, run_name='__main__')"
    return [sys.executable, "-c", code]


def export_ref(ref: str, dest_root: Path | None = None) -> Path:
    """Export the package of git revision ``ref`` (``abs_gym``, ``configs``) into a cache folder
    outside the repository; returns the folder to put first on ``sys.path``."""
    root = repo_root()
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "--verify", f"{ref}^{{commit}}"],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (subprocess.CalledProcessError, FileNotFoundError) as exc:
        raise SystemExit(f"--baseline: cannot resolve git revision {ref!r} in {root}") from exc
    if dest_root is None:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        dest_root = Path(base) / "abs_gym-bench"
    dest = dest_root / sha
    if not (dest / "abs_gym" / "__init__.py").is_file():
        tar = subprocess.run(
            ["git", "archive", "--format=tar", sha, "abs_gym", "configs"],
            cwd=root,
            capture_output=True,
            check=True,
        ).stdout
        dest.mkdir(parents=True, exist_ok=True)
        with tarfile.open(fileobj=io.BytesIO(tar)) as tf:
            try:
                tf.extractall(dest, filter="data")
            except TypeError:  # Python without extraction filters (< 3.10.12)
                tf.extractall(dest)
        # the installed package finds its configs as the data package abs_gym.configs
        link = dest / "abs_gym" / "configs"
        if not link.exists():
            link.symlink_to(dest / "configs", target_is_directory=True)
    return dest


class _Worker:
    """A process running :mod:`abs_gym.bench.items` (as a script of the current tree) with
    ``path`` first on ``sys.path``."""

    def __init__(self, path: Path):
        env = dict(os.environ)
        env["PYTHONPATH"] = str(path) + os.pathsep + env.get("PYTHONPATH", "")
        script = Path(__file__).resolve().parent / "items.py"
        self.path = path
        self.proc = subprocess.Popen(
            script_command(script),
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            cwd=str(path),
            env=env,
        )
        where = self.ask("where")
        if not str(where).startswith(str(path)):
            raise SystemExit(f"the bench worker imported {where}, not the tree in {path}")

    def ask(self, item: str):
        self.proc.stdin.write(item + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise SystemExit(f"the bench worker for {self.path} died on {item!r}")
        out = json.loads(line)
        if "error" in out:
            raise SystemExit(f"bench item {item!r} failed in {self.path}: {out['error']}")
        return out["value"]

    def close(self) -> None:
        try:
            self.proc.stdin.write("quit\n")
            self.proc.stdin.close()
        except OSError:
            pass
        self.proc.wait(timeout=30)


ITEMS = [
    (f"{kind}/{m}", unit)
    for kind, unit in (
        ("sim", "x real time"),
        ("sim_abs", "x real time"),
        ("step", "x real time"),
        ("batch256", "steps/s/core"),
        ("env", "env steps/s"),
        ("venv256", "env steps/s"),
    )
    for m in TYRE_MODELS
]


def compare(ref: str, rounds: int = 5, items=None) -> list[dict]:
    """Interleaved best-of-``rounds`` of every item, REF vs the current tree (module docstring)."""
    items = ITEMS if items is None else items
    base = _Worker(export_ref(ref))
    cur = _Worker(repo_root())
    try:
        best = {(name, side): 0.0 for name, _ in items for side in ("ref", "cur")}
        for name, _ in items:  # warm-up: compile / load the kernels, first env construction
            base.ask(name)
            cur.ask(name)
        peer = cur.ask("peer")
        for _ in range(rounds):
            for name, _ in items:
                for side, w in (("ref", base), ("cur", cur)):
                    best[(name, side)] = max(best[(name, side)], w.ask(name))
            if peer is not None:
                peer = max(peer, cur.ask("peer"))
    finally:
        base.close()
        cur.close()
    rows = []
    for name, unit in items:
        r, c = best[(name, "ref")], best[(name, "cur")]
        rows.append(dict(item=name, unit=unit, ref=r, cur=c, speedup=c / r, peer=peer))
    return rows


def baseline_table(ref: str, rows: list[dict]) -> str:
    """The report of :func:`compare` (a Markdown table under two header lines)."""
    peer = rows[0]["peer"] if rows else None
    lines = [f"current tree vs {ref} (interleaved, best of the rounds, one numba thread)"]
    if peer is not None:
        lines.append(
            f"peer: CommonRoad multi-body model (SciPy RK45, max_step 1 ms): {peer:.2f} x real time"
        )
    lines.append("| item | unit | " + ref + " | current | current / " + ref + " | current / peer |")
    lines.append("|---|---|---|---|---|---|")
    for r in rows:
        pr = ""
        if peer is not None and r["unit"] == "x real time":
            pr = f"{r['cur'] / peer:,.0f}"
        lines.append(
            f"| {r['item']} | {r['unit']} | {r['ref']:,.0f} | {r['cur']:,.0f} | "
            f"{r['speedup']:.2f} | {pr} |"
        )
    return "\n".join(lines)


def items_of_kinds(kinds: str | None) -> list[tuple[str, str]]:
    """The :data:`ITEMS` of the comma-separated kinds (``sim,step``; None: all)."""
    if not kinds:
        return list(ITEMS)
    wanted = set(kinds.split(","))
    unknown = wanted - {name.split("/")[0] for name, _ in ITEMS}
    if unknown:
        raise SystemExit(f"--items: unknown item kind(s) {', '.join(sorted(unknown))}")
    return [it for it in ITEMS if it[0].split("/")[0] in wanted]


def _profile_side(path: Path, repeats: int, reps: int) -> dict:
    """The per-part profile of the ``abs_gym`` in ``path`` (a subprocess running the current
    tree's :mod:`abs_gym.bench.step_profile` as a script with ``path`` first on sys.path)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(path) + os.pathsep + env.get("PYTHONPATH", "")
    script = Path(__file__).resolve().parent / "step_profile.py"
    cmd = script_command(script) + ["--json", "--repeats", str(repeats), "--reps", str(reps)]
    res = subprocess.run(cmd, cwd=str(path), env=env, capture_output=True, text=True, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def compare_profiles(ref: str, rounds: int = 3, repeats: int = 5, reps: int = 20) -> dict:
    """The per-part profile (:func:`abs_gym.bench.step_profile.profile`) of REF and of the
    current tree in alternating subprocesses, ``rounds`` times; the best of the rounds per
    part: ``{ref: {model: {part: us}}, "current": {...}}``."""
    sides = {ref: export_ref(ref), "current": repo_root()}
    best: dict = {}
    for _ in range(rounds):
        for name, path in sides.items():
            out = _profile_side(path, repeats, reps)
            if name not in best:
                best[name] = out
                continue
            for m in out:
                for k in out[m]:
                    best[name][m][k] = min(best[name][m][k], out[m][k])
    return best
