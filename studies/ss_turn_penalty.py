"""Where the stretched string's turn penalty comes from: braking distance per speed band.

    python -m studies.ss_turn_penalty [--surfaces dry wet snow] [--cm-damping S]
        [--friction-scaling curve|peak|curve_file_sigma|curve^K]

For the straight stop and the turn of the study (package defaults otherwise), each model's
distance covered while the car's speed falls through the bands 19.4-16-12-8-5-3-2-0 m/s (from the
brake application on), and the stretched string's excess over the longer of the other two per
band. With the defaults the whole turn penalty sits below 5 m/s, where the stretched string's
wheel-tyre mode turns into a limit cycle, the ABS releases down to a few bar and the car crawls
to the 7 km/h switch-off (docs/paper.md, "What sets the stretched string's turn penalty").
"""

from __future__ import annotations

import argparse

import numpy as np

from abs_gym.paper import (
    MODELS,
    PROFILES,
    SURFACES,
    abs_params,
    friction_scaling_arg,
    study_scenarios,
    study_simulators,
)
from abs_gym.sim.controllers import BoschAbs

BANDS = (np.inf, 16.0, 12.0, 8.0, 5.0, 3.0, 2.0, 0.0)


def band_distances(res, t_brake: float) -> list[float]:
    """Distance [m] covered in each speed band of :data:`BANDS` after ``t_brake``."""
    t = res.traces["t"]
    v = res.traces["speed"]
    x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    out = []
    for hi, lo in zip(BANDS[:-1], BANDS[1:], strict=True):
        idx = np.nonzero((t >= t_brake) & (v <= hi) & (v > lo))[0]
        out.append(float(x[idx[-1]] - x[idx[0]]) if idx.size > 1 else 0.0)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studies.ss_turn_penalty", description=__doc__)
    ap.add_argument("--surfaces", nargs="+", choices=SURFACES, default=list(SURFACES))
    ap.add_argument("--cm-damping", type=float, default=None, metavar="SECONDS")
    ap.add_argument("--friction-scaling", type=friction_scaling_arg, default=None)
    args = ap.parse_args(argv)
    st = PROFILES["default"]
    sims = study_simulators(args.friction_scaling or st["friction_scaling"],
                            st["ms_sigma_star"], st["dt"], args.cm_damping)  # fmt: skip
    scens = study_scenarios(st["turn_hand_wheel_deg"], st["pedal_apply_time_s"])
    ctrl = BoschAbs(abs_params(st["abs_config"]))
    labels = [f"{lo:g}-{hi:g}" if np.isfinite(hi) else f"{lo:g}-" for hi, lo in
              zip(BANDS[:-1], BANDS[1:], strict=True)]  # fmt: skip
    print("speed band [m/s]:", " ".join(f"{b:>7s}" for b in labels), "  total")
    for su in args.surfaces:
        for sc in ("straight", "turn"):
            rows = {}
            for mo in MODELS:
                res = sims[su, mo].run(scens[sc], mo, su, ctrl)
                rows[mo] = band_distances(res, scens[sc].t_brake)
                total = res.metrics["braking_distance_m"]
                cells = " ".join(f"{b:7.2f}" for b in rows[mo])
                print(f"{su:4s} {sc:8s} {mo:17s} {cells}  {total:6.2f}")
            other = np.maximum(rows["modified_string"], rows["contact_mass"])
            ex = np.array(rows["stretched_string"]) - other
            print(f"{su:4s} {sc:8s} {'SS excess':17s} " + " ".join(f"{e:+7.2f}" for e in ex))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
