"""The LFDM 24-DOF vehicle as a speed peer in the same run:
``python -m abs_gym.bench lfdm --lfdm PATH [--rounds N]``.

The speed work (docs/performance.md) compares the part of our physics step outside the tyre forces with the whole step of
the uwsbel low-fidelity-dynamic-models (LFDM) 24-DOF vehicle (TMeasy tyres, half-implicit Euler
at 1 ms). LFDM is not a dependency and is never vendored: build its
``paper/paper_results/timingTest`` yourself outside this repository (its CMake Release settings)
and pass the executable's path. Its benchmark solves 10 s at 1 ms (10 000 steps) 100 times and
prints ``24 DoF model mean time: T seconds``; per step that is ``T / 10 000``.

:func:`compare_outside` alternates our per-part profile (:func:`abs_gym.bench.profile`, CPU time)
and one LFDM run, ``rounds`` times, and keeps the best (smallest) figure of each, so both see
the same machine state. "Outside the tyre forces" = whole step - ``tyre_step x4`` of the profile.
LFDM's figure is wall-clock (its own timer); on an idle core the two agree.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

LFDM_STEPS = 10_000  # timingTest: 10 s simulated at dt = 1 ms
_PATTERN = re.compile(r"24 DoF model mean time:\s*([0-9.eE+-]+)\s*seconds")


def parse_timing(text: str) -> float:
    """Microseconds per step of LFDM's 24-DOF model from ``timingTest``'s output."""
    m = _PATTERN.search(text)
    if m is None:
        raise RuntimeError(
            "no '24 DoF model mean time: T seconds' line in the LFDM benchmark's output: "
            + (text.strip().splitlines() or ["(empty)"])[-1][:200]
        )
    t = float(m.group(1))
    if not t > 0.0:
        raise RuntimeError(f"LFDM reported a mean time of {t} s")
    return t / LFDM_STEPS * 1e6


def lfdm_us_per_step(binary: str | Path, timeout: float = 900.0) -> float:
    """Run LFDM's ``timingTest`` once (from its own directory: it opens its data files by
    relative paths) and return its 24-DOF microseconds per step."""
    exe = Path(binary).expanduser().resolve()
    if not exe.is_file():
        raise FileNotFoundError(
            f"LFDM benchmark not found: {exe} (build paper/paper_results/timingTest of "
            "uwsbel/low-fidelity-dynamic-models outside this repository; docs/performance.md)"
        )
    res = subprocess.run(
        [str(exe)], cwd=exe.parent, capture_output=True, text=True, timeout=timeout, check=False
    )
    if res.returncode != 0:
        raise RuntimeError(
            f"LFDM benchmark {exe} exited with {res.returncode}: {res.stderr.strip()[-300:]}"
        )
    return parse_timing(res.stdout)


def compare_outside(binary, rounds: int = 3, repeats: int = 5, reps: int = 20) -> dict:
    """``{"lfdm_us": float, "profiles": {model: {"whole step", "tyre_step x4", "outside the
    tyre forces"}}}``: best of ``rounds`` alternating runs of our profile and LFDM."""
    from abs_gym.bench.step_profile import profile

    if rounds < 1:
        raise ValueError(f"rounds must be >= 1, got {rounds}")
    lfdm = float("inf")
    best: dict = {}
    for _ in range(rounds):
        prof = profile(repeats, reps)
        for model, parts in prof.items():
            b = best.setdefault(model, {"whole step": float("inf"), "tyre_step x4": float("inf")})
            b["whole step"] = min(b["whole step"], parts["whole step"])
            b["tyre_step x4"] = min(b["tyre_step x4"], parts["tyre_step x4"])
        lfdm = min(lfdm, lfdm_us_per_step(binary))
    for b in best.values():
        b["outside the tyre forces"] = b["whole step"] - b["tyre_step x4"]
    return {"lfdm_us": lfdm, "profiles": best}


def outside_table(out: dict) -> str:
    """Markdown table of :func:`compare_outside`: our parts and the ratio to LFDM's step."""
    lf = out["lfdm_us"]
    lines = [
        "| tyre model | whole step [us] | tyre_step x4 [us] | outside the tyre forces [us] "
        "| outside / LFDM 24-DOF step |",
        "|---|---|---|---|---|",
    ]
    for model, b in out["profiles"].items():
        lines.append(
            f"| {model} | {b['whole step']:.3f} | {b['tyre_step x4']:.3f} | "
            f"{b['outside the tyre forces']:.3f} | {b['outside the tyre forces'] / lf:.2f}x |"
        )
    lines.append(f"\nLFDM 24-DOF whole step: {lf:.3f} us (best of the rounds, same run)")
    return "\n".join(lines)
