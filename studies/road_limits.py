"""What each ISO 8608 road class does to the car at 3-60 m/s, without the validity check: the
measurement behind docs/road.md, "Validity limits".

Per class and speed, ``--runs`` stops from that speed on that class (each run its own road seed;
straight and turn alternately, Bosch ABS and no ABS alternately, the three tyre models in turn,
mu drawn from 0.05-1.3), with the health bounds of the step (relative to the road) but the
validity check of :mod:`abs_gym.sim.ride` switched off (that is what is measured). Prints per
cell the failed runs and why, the largest share of time a wheel spent off the ground, the largest
tyre deflection (the rim is at 0.154 m), the largest roll angle and the road-holding ratio of
the criterion (sigma of the dynamic tyre load over the static load, the worse axle).

    python -m studies.road_limits                        # A-H, 12 runs per cell (~3 min)
    python -m studies.road_limits --classes EFG --speeds 3,5,10,20 --runs 24
    python -m studies.road_limits --at-limit --runs 24   # each class at its speed limit
"""

from __future__ import annotations

import argparse
import collections
import math
import time

import numpy as np

import abs_gym.sim.simulator as simulator_module
from abs_gym.errors import SimulationError
from abs_gym.params.enums import TYRE_MODELS
from abs_gym.params.road import ISO_CLASSES, RoadProfile
from abs_gym.params.surface import Surface
from abs_gym.physics import state as S
from abs_gym.sim.ride import cross_slope, ride_speed_limit, road_holding_ratio
from abs_gym.sim.scenarios import get_scenario
from abs_gym.sim.simulator import Simulator

MODELS = TYRE_MODELS


def cell(sim, cls: str, v: float, runs: int, rng: np.random.Generator) -> dict:
    fails: collections.Counter = collections.Counter()
    lift, defl, roll = [], [], []
    for k in range(runs):
        man = "straight" if k % 2 == 0 else "turn"
        base = get_scenario(man)
        scen = base.replace(v0=v, t_max=base.t_brake + 20.0)
        mu = float(rng.uniform(0.05, 1.3))
        ctrl = "bosch" if (k // 2) % 2 == 0 else None
        road = RoadProfile(cls, seed=1000 + k)
        try:
            res = sim.run(scen, MODELS[k % 3], Surface.custom(mu), ctrl, keep_states=True,
                          road=road)  # fmt: skip
        except SimulationError as e:
            msg = str(e)
            fails[msg.split(":")[0].split(" at t =")[0][:48]] += 1
            continue
        X = res.states
        lift.append(float((X[:, S.O_FZ : S.O_FZ + 4] <= 0.0).mean(axis=0).max()))
        defl.append(float(X[:, S.O_DEFL : S.O_DEFL + 4].max()))
        roll.append(float(np.abs(X[:, S.S_PHI]).max()))
    return {"fails": fails, "lift": lift, "defl": defl, "roll": roll}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studies.road_limits", description=__doc__)
    ap.add_argument("--classes", default="".join(ISO_CLASSES))
    ap.add_argument("--speeds", default="3,5,10,15,20,25,30,40,50,60")
    ap.add_argument("--runs", type=int, default=12)
    ap.add_argument("--at-limit", action="store_true", help="each class at its speed limit only")
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    simulator_module.check_road_speed = lambda *args, **kw: None  # measure beyond the limits
    sim = Simulator()
    rng = np.random.default_rng(a.seed)
    print(f"{'class':<5} {'v':>5} {'ratio':>6} {'failed':>7} {'lift max':>8} {'defl max':>8} "
          f"{'roll max':>8}  failures")  # fmt: skip
    t0 = time.perf_counter()
    for cls in a.classes:
        prof = RoadProfile(cls)
        tilt, tilt_lim = cross_slope(prof, sim.vehicle)
        v_lim = ride_speed_limit(prof, sim.vehicle)
        print(f"# class {cls}: speed limit {v_lim:.3g} m/s, cross-slope sigma "
              f"{math.degrees(tilt):.1f} deg (limit {math.degrees(tilt_lim):.1f})")  # fmt: skip
        speeds = [min(60.0, v_lim)] if a.at_limit else [float(s) for s in a.speeds.split(",")]
        for v in speeds:
            if v < 1.0:
                continue
            r = cell(sim, cls, v, a.runs, rng)
            ratio = max(road_holding_ratio(prof, sim.vehicle, v))
            n_f = sum(r["fails"].values())

            def mx(xs, scale=1.0, fmt="{:8.3f}"):
                return fmt.format(scale * max(xs)) if xs else f"{'-':>8}"

            print(
                f"{cls:<5} {v:5.1f} {ratio:6.2f} {n_f:>3}/{a.runs:<3} "
                f"{mx(r['lift'], 100.0, '{:7.1f}%')} {mx(r['defl'])} "
                f"{mx(r['roll'], 180 / math.pi, '{:6.0f} d')}  "
                + "; ".join(f"{k} x{n}" for k, n in r["fails"].most_common(3)),
                flush=True,
            )
    print(f"# {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
