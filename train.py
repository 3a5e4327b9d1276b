#!/usr/bin/env python
"""Train an RL brake controller with Stable-Baselines3 on the batched abs_gym environment.

    python train.py                                   # default config (configs/train/default.yaml)
    python train.py --algo sac --timesteps 300000     # CLI flags override the YAML
    python train.py --resume runs/ppo_x/checkpoints/model_50000_steps.zip --out runs/ppo_x

The same command as ``abs-gym train``: :mod:`agents.train_cli` (``--help`` lists the options).
"""

import sys

from agents.train_cli import main, parse  # noqa: F401  (sets OMP_WAIT_POLICY before torch loads)

if __name__ == "__main__":
    sys.exit(main())
