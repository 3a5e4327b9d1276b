"""Train an RL brake controller with Stable-Baselines3 on the batched abs_gym environment.

The command behind ``python train.py`` and ``abs-gym train`` (the same options)::

    python train.py                                   # default config (configs/train/default.yaml)
    python train.py --algo sac --timesteps 300000     # CLI flags override the YAML
    python train.py --resume runs/ppo_x/checkpoints/model_50000_steps.zip --out runs/ppo_x

At the end the trained policy is evaluated against the Bosch baseline and the ideal-slip oracle
on every tyre model x surface x manoeuvre, and the score table is printed. The default config
trains PPO from scratch (no oracle, no demonstrations, ECU observation only) on the env's
slip-target action; ``--pretrain oracle`` runs the older pipeline that first distils the
privileged ideal-slip oracle into the policy (DAgger, configs/train/dagger.yaml). See
agents/training.py (the loop) and agents/config.py (the YAML), docs/training.md. Ctrl-C saves checkpoints/interrupted_<N>_steps/.
"""

from __future__ import annotations

import os

# Idle OpenMP threads sleep instead of spinning. The threads of numba's prange pool, left
# spinning by each env step, took the cores from the PPO update (6-16x its CPU time) and from
# the Python between steps; docs/training.md, "Training time". Set before torch is imported: an
# OpenMP runtime reads it when it loads (set after `import torch` it had no effect, measured).
# An explicit setting in the environment is kept. (`abs-gym` and train.py import this module
# before anything imports torch.)
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from abs_gym._paths import config_path  # noqa: E402
from abs_gym.envs.core import ACTION_MODES  # noqa: E402
from abs_gym.errors import ConfigError  # noqa: E402
from agents.config import ALGOS, load_train_config  # noqa: E402
from agents.run_files import run_folder_of  # noqa: E402
from agents.training import train  # noqa: E402


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--config",
        type=Path,
        default=None,
        help="training YAML (default configs/train/default.yaml)",
    )
    ap.add_argument("--algo", choices=list(ALGOS), default=None)
    ap.add_argument(
        "--timesteps",
        type=int,
        default=None,
        help="RL algorithm steps (the DAgger pre-training of the config adds its own)",
    )
    ap.add_argument("--n-envs", type=int, default=None, help="number of batched envs")
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--action-mode", choices=list(ACTION_MODES), default=None)
    ap.add_argument(
        "--pretrain",
        choices=["none", "oracle"],
        default=None,
        help="none: from scratch (the default config); oracle: DAgger distillation of the "
        "privileged ideal-slip oracle before the RL algorithm (without --config: "
        "configs/train/dagger.yaml)",
    )
    ap.add_argument(
        "--tyre-model",
        default=None,
        help="stretched_string|modified_string|contact_mass|random or a comma list",
    )
    ap.add_argument(
        "--train-tyre",
        dest="tyre_model",
        default=None,
        help="alias of --tyre-model (transfer study)",
    )
    ap.add_argument("--surface", default=None, help="dry|wet|snow|random or a comma list")
    ap.add_argument("--manoeuvre", default=None, help="straight|turn|random or a comma list")
    ap.add_argument(
        "--out", type=Path, default=None, help="run folder (default runs/<algo>_<time>)"
    )
    ap.add_argument(
        "--resume", type=Path, default=None, help="checkpoint .zip or model folder to continue from"
    )
    ap.add_argument("--device", default="cpu", help="torch device (default cpu)")
    ap.add_argument(
        "--threads", type=int, default=1, help="torch CPU threads (default 1; 2-core machine)"
    )
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument(
        "--final-episodes", type=int, default=1, help="episodes per cell in the final evaluation"
    )
    return ap


def parse(argv: list[str] | None = None):
    """Parse the command line: returns ``(args, cfg, run_dir)``; raises ConfigError on a bad
    configuration and SystemExit on bad flags."""
    ap = _parser()
    args = ap.parse_args(argv)
    if args.resume is not None:
        if not args.resume.exists():
            ap.error(f"--resume: no checkpoint at {args.resume}")
        args.out = args.out or run_folder_of(args.resume)
    cfg_file = args.config
    if cfg_file is None and args.resume is not None and (args.out / "config.yaml").exists():
        cfg_file = args.out / "config.yaml"  # the run's own resolved configuration
    if cfg_file is None and args.pretrain == "oracle":
        cfg_file = config_path("train", "dagger.yaml")
    cfg_file = cfg_file or config_path("train", "default.yaml")
    cfg = load_train_config(
        cfg_file,
        algo=args.algo,
        total_timesteps=args.timesteps,
        n_envs=args.n_envs,
        seed=args.seed,
        **{
            "env.action_mode": args.action_mode,
            "env.tyre_model": args.tyre_model,
            "env.surface": args.surface,
            "env.manoeuvre": args.manoeuvre,
            "pretrain.method": args.pretrain,
        },
    )
    run_dir = args.out or Path("runs") / f"{cfg.algo}_{time.strftime('%Y%m%d_%H%M%S')}"
    return args, cfg, run_dir


def main(argv: list[str] | None = None) -> int:
    try:
        args, cfg, run_dir = parse(argv)
    except ConfigError as exc:
        print(f"train: {exc}", file=sys.stderr)
        return 2
    print(
        f"abs_gym training: {cfg.algo.upper()} on {cfg.n_envs} batched envs, {cfg.total_timesteps} steps -> {run_dir}"
    )
    summary = train(
        cfg,
        run_dir,
        resume=args.resume,
        device=args.device,
        progress_bar=not args.no_progress,
        final_episodes=args.final_episodes,
        torch_threads=args.threads,
    )
    print(
        f"wall time {summary['wall_time_s']:.1f} s (learning {summary['learn_wall_time_s']:.1f} s); "
        f"{summary['num_timesteps']} steps; models in {run_dir}"
    )
    return 130 if summary["interrupted"] else 0


if __name__ == "__main__":
    sys.exit(main())
