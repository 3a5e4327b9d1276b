"""Start-up time: ``python -m abs_gym.bench startup [--baseline REF] [--rounds N]``.

Each measurement is a fresh Python process with a fresh, empty numba cache directory
(``NUMBA_CACHE_DIR``), timing in turn: ``import abs_gym``, ``gymnasium.make(ENV_ID)``,
``reset(seed=0)``, the first ``step()``, and then the first ``abs_gym.simulate()`` (a straight
contact-mass stop with the Bosch ABS, which compiles the simulator's own kernel); then a second
process on the now filled cache gives the warm start. Wall and CPU time per phase; the cold
figures are dominated by numba compiling the kernels (single-threaded, so CPU ~ wall on an
otherwise idle machine). With ``--baseline REF`` the git revision REF (exported as for
``kernels --baseline``) and the current tree alternate, round by round.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

PHASES = ("import", "make", "reset", "step", "simulate")

_CHILD = r"""
import json, sys, time
T, P = time.perf_counter, time.process_time
out = {}
kernels = []
phase = ["import"]
from numba.core import event as _ev
class _Kernels(_ev.Listener):
    # one row per compiled specialisation: CPU s from its compile start to its end (its own
    # callees' compiles included), the phase it compiled in, its module.function
    def __init__(self):
        self.open = {}
    def on_start(self, e):
        self.open[id(e.data["dispatcher"]), str(e.data.get("args"))] = P()
    def on_end(self, e):
        d = e.data["dispatcher"]
        t0 = self.open.pop((id(d), str(e.data.get("args"))), None)
        f = getattr(d, "py_func", d)
        name = f"{getattr(f, '__module__', '?')}.{getattr(f, '__qualname__', repr(f))}"
        kernels.append([name, phase[0], P() - t0 if t0 is not None else float("nan")])
_ev.register("numba:compile", _Kernels())
def mark(name, t0, c0):
    out[name] = [T() - t0, P() - c0]
t0, c0 = T(), P()
import gymnasium as gym
import abs_gym
mark("import", t0, c0)
env_id = sys.argv[1]
phase[0] = "make"; t0, c0 = T(), P(); env = gym.make(env_id); mark("make", t0, c0)
phase[0] = "reset"; t0, c0 = T(), P(); env.reset(seed=0); mark("reset", t0, c0)
phase[0] = "step"; t0, c0 = T(), P(); env.step(env.action_space.sample()); mark("step", t0, c0)
phase[0] = "simulate"; t0, c0 = T(), P()
abs_gym.simulate("straight", "contact_mass", "dry", controller="bosch")
mark("simulate", t0, c0)
out["abs_gym"] = abs_gym.__file__
out["kernels"] = kernels
print("STARTUP " + json.dumps(out))
"""


def _run_child(path: Path | None, cache: str, env_id: str) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, ABS_GYM_QUIET_COMPILE="1")
    code = _CHILD if path is None else f"import sys; sys.path.insert(0, {str(path)!r})\n" + _CHILD
    # REF's tree runs in its own folder: a tree whose background compile starts its child with
    # ``python -m`` (before 2026-12-25, eleventh session) imports the package of the working
    # directory there, which was this tree's when run from the repository
    res = subprocess.run(
        [sys.executable, "-c", code, env_id], env=env, capture_output=True, text=True,
        cwd=None if path is None else str(path),
    )  # fmt: skip
    for line in res.stdout.splitlines():
        if line.startswith("STARTUP "):
            return json.loads(line[len("STARTUP ") :])
    raise RuntimeError(f"start-up child failed (rc {res.returncode}):\n{res.stderr[-2000:]}")


def startup(path: Path | None = None, env_id: str | None = None) -> dict:
    """One cold and one warm start (fresh cache directory); ``path``: a tree to import
    ``abs_gym`` from (default: this one). Returns ``{"cold": {...}, "warm": {...}}``, each
    phase ``[wall s, CPU s]``."""
    if env_id is None:
        from abs_gym.envs import ENV_ID

        env_id = ENV_ID
    with tempfile.TemporaryDirectory(prefix="abs_gym-startup-") as cache:
        cold = _run_child(path, cache, env_id)
        warm = _run_child(path, cache, env_id)
    return {"cold": cold, "warm": warm}


def to_first_step(run: dict, cpu: bool = False) -> float:
    """Seconds from the start of the process to the end of the first env step."""
    k = 1 if cpu else 0
    return sum(run[p][k] for p in ("import", "make", "reset", "step"))


def kernel_table(run: dict, top: int = 25) -> str:
    """The ``top`` compiled specialisations of a cold run by CPU time, each with its callees'
    compiles included (so the rows overlap: a caller's row holds its callees'), its phase, and
    the number of specialisations compiled in all."""
    rows = sorted(run.get("kernels", []), key=lambda r: -(r[2] if r[2] == r[2] else 0.0))
    lines = [
        f"{len(rows)} specialisations compiled; the {min(top, len(rows))} longest "
        "(CPU s, each including the compiles of its callees):",
        "",
        "| CPU s | phase | kernel |",
        "|---|---|---|",
    ]
    lines += [f"| {t:.2f} | {ph} | `{name}` |" for name, ph, t in rows[:top]]
    return "\n".join(lines)


def startup_table(results: dict[str, dict]) -> str:
    """Rows per tree: cold and warm phases, wall (CPU) s, and the total to the first step."""
    head = "| tree | start | " + " | ".join(PHASES) + " | to first step |"
    lines = [head, "|" + "---|" * (len(PHASES) + 3)]
    for name, r in results.items():
        for kind in ("cold", "warm"):
            run = r[kind]
            cells = [f"{run[p][0]:.1f} ({run[p][1]:.1f})" for p in PHASES]  # wall (CPU)
            tot = f"**{to_first_step(run):.1f}** ({to_first_step(run, cpu=True):.1f})"
            lines.append(f"| {name} | {kind} | " + " | ".join(cells) + f" | {tot} |")
    return "\n".join(lines)


def compare_startup(ref: str, rounds: int, env_id: str | None = None) -> dict[str, list[dict]]:
    """REF's tree and the current one alternating for ``rounds`` rounds."""
    from abs_gym.bench.compare import export_ref

    ref_path = export_ref(ref)
    out: dict[str, list[dict]] = {ref: [], "current": []}
    for _ in range(rounds):
        out[ref].append(startup(ref_path, env_id))
        out["current"].append(startup(None, env_id))
    return out


def best_of(runs: list[dict]) -> dict:
    """The round with the shortest cold wall time to the first step."""
    return min(runs, key=lambda r: to_first_step(r["cold"]))
