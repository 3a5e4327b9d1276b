"""Residual mode with a zero action against the Bosch ABS baseline (docs/environment.md, the residual mode).

    python -m studies.residual_zero [--modulator valve|rate]

Braking distance [m] of ``BoschAbsPolicy`` in valve mode and of the residual mode with a = 0,
per tyre model x surface x manoeuvre at 70 and 120 km/h (seed 1000), and their ratio.
"""

from __future__ import annotations

import argparse
import warnings

import gymnasium as gym
import numpy as np

from abs_gym.envs import PLANT_ID
from abs_gym.params.enums import TYRE_MODELS
from agents.baselines import BoschAbsPolicy

CELLS = [
    (t, s, m) for t in TYRE_MODELS for s in ("dry", "wet", "snow") for m in ("straight", "turn")
]


def _run(env, policy, opts):
    obs, _ = env.reset(seed=1000, options=opts)
    if policy is not None:
        policy.reset(env)
    zero = np.zeros(env.action_space.shape, np.float32)
    while True:
        a = zero if policy is None else policy.predict(obs)[0]
        obs, _, te, tr, info = env.step(a)
        if te or tr:
            return info["braking_distance_m"]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--modulator", default=None, help="residual_modulator (default: the env's)")
    a = ap.parse_args(argv)
    kw = {} if a.modulator is None else {"residual_modulator": a.modulator}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        valve = gym.make(PLANT_ID, action_mode="valve")
        res = gym.make(PLANT_ID, action_mode="residual", **kw)
    worst = 0.0
    for speed in (70.0, 120.0):
        for t, s, m in CELLS:
            opts = {"tyre_model": t, "surface": s, "manoeuvre": m, "speed": speed / 3.6}
            d_b = _run(valve, BoschAbsPolicy(), opts)
            d_r = _run(res, None, opts)
            worst = max(worst, abs(d_r / d_b - 1))
            print(f"{speed:5.0f} km/h {t}/{s}/{m}: bosch {d_b:.4f} m  residual(0) {d_r:.4f} m  "
                  f"{100 * (d_r / d_b - 1):+.3f} %")  # fmt: skip
    print(f"largest |difference|: {100 * worst:.3f} %")


if __name__ == "__main__":
    main()
