#!/usr/bin/env python
"""Copy a training run's best model into agents/pretrained/<name>/ with its README.

    python scripts/ship_policy.py runs/pub_s0 ppo_slip_published --command "python train.py ..." \
        --note docs/results.md

Copies ``best/model.zip``, ``best/vecnormalize.pkl``, ``best/policy_io.json`` (the env kwargs
the policy needs: action mode, decision period, slip scale) and the run's ``config.yaml``, and
writes README.md with the command, the run's summary and the score table (``scores.md``).
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("run", type=Path)
    ap.add_argument("name")
    ap.add_argument("--command", required=True, help="the train.py command that made the run")
    ap.add_argument("--dest", type=Path, default=Path("agents/pretrained"))
    args = ap.parse_args()
    out = args.dest / args.name
    out.mkdir(parents=True, exist_ok=True)
    for f in ("model.zip", "vecnormalize.pkl", "policy_io.json"):
        shutil.copy2(args.run / "best" / f, out / f)
    # the saved model carries the run's TensorBoard folder (a path of the training machine)
    from agents.evaluate import load_sb3_policy

    model = load_sb3_policy(out).model
    model.tensorboard_log = None
    model.save(str(out / "model.zip"))
    shutil.copy2(args.run / "config.yaml", out / "config.yaml")
    summary = json.loads((args.run / "summary.json").read_text())
    best = json.loads((args.run / "best" / "eval.json").read_text())
    io = json.loads((out / "policy_io.json").read_text())
    scores = (args.run / "scores.md").read_text() if (args.run / "scores.md").exists() else ""
    text = f"""# {args.name}

Trained from scratch (no oracle, no demonstrations; the policy sees the ECU observation only) by

    {args.command}

Env kwargs the policy needs (saved in policy_io.json, applied by `agents.evaluate`):
`{json.dumps(io.get("env", {}))}`.
Best periodic evaluation at {best["num_timesteps"]} steps (summed braking distance / Bosch
{best["distance_vs_bosch"]:.3f}); the run: {summary["num_timesteps"]} steps,
{summary["wall_time_s"]:.0f} s wall time including the final evaluation.

Score it:

    python -m agents.evaluate --policy agents/pretrained/{args.name} --baselines --episodes 1

Final evaluation of the run (this model vs Bosch vs the ideal-slip oracle):

{scores}
"""
    (out / "README.md").write_text(text)
    size = sum(f.stat().st_size for f in out.iterdir())
    print(f"{out}: {size / 1024:.0f} kB")


if __name__ == "__main__":
    main()
