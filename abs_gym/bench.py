"""Throughput benchmark of the 14-DOF simulator: ``python -m abs_gym.bench``.

Prints simulated seconds per wall-clock second ("x real time") and physics steps per second,

* for one vehicle on one thread (``numba.set_num_threads(1)``), per tyre model;
* for batches N = 1, 4, 16, 64, 256 per tyre model, with ``step_batch_serial`` (one thread)
  and with ``step_batch`` (``prange`` on all numba threads). The parallel figures need an
  otherwise idle machine: a busy core stalls every parallel call at its barrier.

Workload: the straight-line manoeuvre reset to its brake application (70 km/h, dry), the
modulators driven as an agent would (commands cycling apply / hold / release every 10 ms
control period of ``n_sub`` = 10 steps), master pressure 100 bar, dt = 1 ms (the default).
Compilation is excluded (one warm-up call); each figure is the best of three runs. Options: ``--quick`` (shorter runs),
``--sim-seconds S`` (simulated time per row for the single-vehicle runs).

``--baseline REF`` compares against another version of the kernels **in one run**: the git
revision ``REF`` (e.g. ``main``, a tag or a commit) is exported with ``git archive`` into a cache
folder outside the repository (its numba cache is kept there between runs), and the items of
:mod:`abs_gym.bench_items` (``Simulator.run`` open loop and with ABS, one ``VehicleBatch`` row,
256 rows on one core, the single env and the VectorEnv at N = 256) run in two worker processes,
one importing REF's ``abs_gym``, one the current one, interleaved item by item for ``--rounds``
rounds; each figure is the best of the rounds, printed with the ratio current / REF and, where
``vehiclemodels`` and SciPy are installed, the ratio to the CommonRoad multi-body model measured
in the same run (``peer``).
"""

from __future__ import annotations

import argparse
import io
import json
import os
import subprocess
import sys
import tarfile
import time
from pathlib import Path

import numba
import numpy as np

from abs_gym.params.enums import TyreModel
from abs_gym.sim.batch import VehicleBatch

N_SUB = 10
REPEATS = 3
DT_BENCH = 1.0e-3  # the default physics step (VehicleBatch default)
BATCHES = (1, 4, 16, 64, 256)


def _run(batch: VehicleBatch, sim_seconds: float) -> float:
    """Wall time to advance every row by ``sim_seconds`` (reset first, rows re-reset on stop)."""
    n = batch.n
    cmds = [np.full((n, 4), c) for c in (1.0, 1.0, 0.0, -1.0)]
    pm = np.full(n, 100e5)
    n_calls = max(1, int(round(sim_seconds / (N_SUB * batch.dt))))
    batch.reset()
    batch.step(cmds[0], pm, 1)  # warm-up: loads/compiles the serial or parallel kernel
    best = float("inf")
    for _ in range(REPEATS):  # best of REPEATS: the machine is shared
        batch.reset()
        t0 = time.perf_counter()
        for k in range(n_calls):
            batch.step(cmds[k % 4], pm, N_SUB)
        best = min(best, time.perf_counter() - t0)
    return best, n_calls * N_SUB * batch.dt


def bench(quick: bool = False, sim_seconds: float | None = None) -> list[dict]:
    rows = []
    n_threads = numba.get_num_threads()
    single_s = sim_seconds if sim_seconds is not None else (2.0 if quick else 10.0)
    for model in TyreModel:
        b = VehicleBatch(1)
        b.configure(0, "straight", model, "dry")
        b.reset()
        b.step(np.ones((1, 4)), np.full(1, 100e5), N_SUB)  # warm-up / compile
        numba.set_num_threads(1)
        try:
            wall, simt = _run(b, single_s)
        finally:
            numba.set_num_threads(n_threads)
        rows.append(dict(model=model.value, n=1, threads=1, wall=wall, sim=simt, kernel="single"))
        for n in BATCHES:
            bn = VehicleBatch(n)
            for i in range(n):
                bn.configure(i, "straight", model, "dry")
            per_row = max(0.2, (0.5 if quick else 2.0) * 16 / max(n, 16))
            for kernel, min_rows in (("serial", n + 1), ("prange", 1)):
                bn.parallel_min_rows = min_rows
                threads = 1 if kernel == "serial" else n_threads
                wall, simt = _run(bn, per_row)
                rows.append(
                    dict(
                        model=model.value,
                        n=n,
                        threads=threads,
                        wall=wall,
                        sim=simt * n,
                        kernel=kernel,
                    )
                )
    return rows


def _repo_root() -> Path:
    return Path(__file__).resolve().parent.parent


def export_ref(ref: str, dest_root: Path | None = None) -> Path:
    """Export the package of git revision ``ref`` (``abs_gym``, ``configs``) into a cache folder
    outside the repository; returns the folder to put first on ``sys.path``."""
    root = _repo_root()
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
    """A process running :mod:`abs_gym.bench_items` with ``path`` first on ``sys.path``."""

    def __init__(self, path: Path):
        env = dict(os.environ)
        env["PYTHONPATH"] = str(path) + os.pathsep + env.get("PYTHONPATH", "")
        script = Path(__file__).resolve().parent / "bench_items.py"
        self.path = path
        self.proc = subprocess.Popen(
            [sys.executable, str(script)],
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
    for m in ("stretched_string", "modified_string", "contact_mass")
]


def compare(ref: str, rounds: int = 5, items=None) -> list[dict]:
    """Interleaved best-of-``rounds`` of every item, REF vs the current tree (module docstring)."""
    items = ITEMS if items is None else items
    base = _Worker(export_ref(ref))
    cur = _Worker(_repo_root())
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


def _print_compare(ref: str, rows: list[dict]) -> None:
    peer = rows[0]["peer"] if rows else None
    print(f"current tree vs {ref} (interleaved, best of the rounds, one numba thread)")
    if peer is not None:
        print(
            f"peer: CommonRoad multi-body model (SciPy RK45, max_step 1 ms): {peer:.2f} x real time"
        )
    print("| item | unit | " + ref + " | current | current / " + ref + " | current / peer |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        pr = ""
        if peer is not None and r["unit"] == "x real time":
            pr = f"{r['cur'] / peer:,.0f}"
        print(
            f"| {r['item']} | {r['unit']} | {r['ref']:,.0f} | {r['cur']:,.0f} | "
            f"{r['speedup']:.2f} | {pr} |"
        )


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short runs (CI)")
    ap.add_argument("--sim-seconds", type=float, default=None)
    ap.add_argument("--baseline", metavar="REF", help="git revision to compare against")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds (--baseline)")
    ap.add_argument("--items", default=None, help="comma-separated item kinds (--baseline)")
    args = ap.parse_args(argv)
    if args.baseline:
        items = ITEMS
        if args.items:
            kinds = set(args.items.split(","))
            items = [it for it in ITEMS if it[0].split("/")[0] in kinds]
        _print_compare(args.baseline, compare(args.baseline, args.rounds, items))
        return
    rows = bench(args.quick, args.sim_seconds)
    print(
        "| tyre model | N | kernel | threads | simulated s | wall s | x real time (all rows) "
        "| x real time per row | physics steps/s |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        rt = r["sim"] / r["wall"]
        steps = r["sim"] / DT_BENCH / r["wall"]
        print(
            f"| {r['model']} | {r['n']} | {r['kernel']} | {r['threads']} | {r['sim']:.1f} | "
            f"{r['wall']:.3f} | {rt:,.0f} | {rt / r['n']:,.0f} | {steps:,.0f} |"
        )


if __name__ == "__main__":
    main()
