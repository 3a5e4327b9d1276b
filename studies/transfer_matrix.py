"""Transfer matrix: a controller trained on one tyre model, evaluated on each of the three.

    python -m studies.transfer_matrix --out runs/transfer                 # train 3 runs + table
    python -m studies.transfer_matrix --out runs/transfer --eval-only     # table from the runs

For each tyre model T it runs ``train.py --config CONFIG --train-tyre T --out OUT/T`` (skipped
with ``--eval-only``), then evaluates ``OUT/T/best`` (or ``final``) on every tyre model x the
chosen surfaces x manoeuvres of the benchmark suite, beside the Bosch baseline on the same
episodes. The 3 x 3 table (rows: trained on, columns: evaluated on) gives the mean ABS
efficiency (ideal distance / braking distance) and the braking distance relative to Bosch;
written as ``OUT/transfer.md`` and ``OUT/transfer.json``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from abs_gym.params.enums import TYRE_MODELS
from agents.evaluate import benchmark_suite, evaluate_policy, load_sb3_policy, summarise

ROOT = Path(__file__).resolve().parents[1]  # the repository (train.py, configs/)

TYRES = TYRE_MODELS


def model_folder(run: Path) -> Path:
    for name in ("best", "final"):
        if (run / name / "model.zip").exists():
            return run / name
    raise FileNotFoundError(f"no trained model in {run} (best/ or final/)")


def build_matrix(
    runs: dict[str, Path], surfaces, manoeuvres, episodes: int, seed: int = 1000
) -> dict:
    bosch = {}
    cells = {}
    for ev_tyre in TYRES:
        suite = benchmark_suite(episodes, [ev_tyre], surfaces, manoeuvres, seed=seed)
        b = summarise(evaluate_policy("bosch", suite, env_kwargs={"action_mode": "valve"}))
        bosch[ev_tyre] = b
        for tr_tyre, run in runs.items():
            pol = load_sb3_policy(model_folder(run), name=f"trained_{tr_tyre}")
            rows = summarise(
                evaluate_policy(pol, suite)  # the env kwargs saved with the policy
            )
            eff = sum(r["friction_limit_ratio"] for r in rows) / len(rows)
            ratio = sum(r["braking_distance_m"] for r in rows) / sum(
                r["braking_distance_m"] for r in b
            )
            cells[(tr_tyre, ev_tyre)] = {
                "friction_limit_ratio": eff,
                "distance_vs_bosch": ratio,
                "rows": rows,
            }
    return {"cells": cells, "bosch": bosch}


def matrix_markdown(result: dict, trained: list[str]) -> str:
    cells = result["cells"]
    head = "| trained on \\ evaluated on | " + " | ".join(TYRES) + " |"
    lines = [head, "|---|" + "---|" * len(TYRES)]
    for tr in trained:
        parts = []
        for ev in TYRES:
            c = cells[(tr, ev)]
            parts.append(f"{c['friction_limit_ratio']:.3f} ({c['distance_vs_bosch']:.3f})")
        lines.append(f"| {tr} | " + " | ".join(parts) + " |")
    beff = []
    for ev in TYRES:
        b = result["bosch"][ev]
        beff.append(f"{sum(r['friction_limit_ratio'] for r in b) / len(b):.3f} (1)")
    lines.append("| *Bosch ABS* | " + " | ".join(beff) + " |")
    return (
        "\n".join(lines)
        + "\n\nEach cell: mean friction-limit ratio (ideal distance v0^2/(2 mu g) / braking distance; formerly 'ABS efficiency') over the "
        "surfaces x manoeuvres, and in brackets the summed braking distance relative to the "
        "Bosch baseline on the same episodes (< 1: shorter than Bosch).\n"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--config", type=Path, default=ROOT / "configs" / "train" / "default.yaml")
    ap.add_argument("--out", type=Path, default=Path("runs") / "transfer")
    ap.add_argument("--timesteps", type=int, default=None, help="override total_timesteps")
    ap.add_argument("--eval-only", action="store_true", help="use existing runs in --out")
    ap.add_argument("--episodes", type=int, default=1, help="seeds per cell")
    ap.add_argument("--surfaces", default="dry,wet,snow")
    ap.add_argument("--manoeuvres", default="straight")
    ap.add_argument("--tyres", default=",".join(TYRES), help="trained-on tyre models")
    args = ap.parse_args(argv)
    trained = args.tyres.split(",")
    runs = {}
    for t in trained:
        run = args.out / t
        runs[t] = run
        if not args.eval_only:
            cmd = [
                sys.executable,
                str(ROOT / "train.py"),
                "--config",
                str(args.config),
                "--train-tyre",
                t,
                "--out",
                str(run),
                "--no-progress",
            ]
            if args.timesteps:
                cmd += ["--timesteps", str(args.timesteps)]
            print(" ".join(cmd), flush=True)
            subprocess.run(cmd, check=True, cwd=ROOT)
    result = build_matrix(runs, args.surfaces.split(","), args.manoeuvres.split(","), args.episodes)
    md = matrix_markdown(result, trained)
    print(md)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "transfer.md").write_text(md)
    js = {f"{tr}->{ev}": {k: v for k, v in c.items()} for (tr, ev), c in result["cells"].items()}
    js["bosch"] = result["bosch"]
    (args.out / "transfer.json").write_text(json.dumps(js, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
