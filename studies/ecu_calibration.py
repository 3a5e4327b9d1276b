"""ECU calibration study (docs/sensors.md): braking distances of the Bosch ABS and the shipped
policy for a tyre and an ECU rolling radius.

    python -m studies.ecu_calibration --tyre configs/tyre/pac2002_205_60R15.tir [--r-nominal 0.334] [--adapt]

``--r-nominal`` omitted: the env's own calibration (derived from the tyre); with it, the env's
ECU is set to that radius (``--adapt``: the ECU then adapts it in the lead-in). The Bosch
baseline is ``BoschAbsPolicy()``, which takes the env ECU's radius and correction. Prints one line per
cell (tyre model, surface, manoeuvre) and policy: braking distance [m] and max lateral deviation
[m]. Single process; the 18 paper cells at seed 1000.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from abs_gym.params.enums import TYRE_MODELS
from abs_gym.params.sensors import SensorParams
from agents.baselines import BoschAbsPolicy
from agents.cases import benchmark_suite
from agents.evaluate import evaluate_policy, resolve_policy

SHIPPED = "agents/pretrained/ppo_slip_published"


def run(tyre, r_nominal, surfaces, manoeuvres, tyre_models, policies, extra=None, sensor="ideal"):
    kw = dict(extra or {})
    if tyre is not None:
        kw["tyre"] = tyre
    base = SensorParams.tone_ring() if sensor == "tone_ring" else SensorParams()
    kw["sensor"] = base
    if r_nominal is not None:
        kw["sensor"] = dataclasses.replace(base, r_nominal=r_nominal)
    suite = benchmark_suite(1, tyre_models, surfaces, manoeuvres)
    out = {}
    for name in policies:
        if name == "bosch":  # valve mode, the env ECU's radius (and correction) at each reset
            pol, ekw = BoschAbsPolicy(), {**kw, "action_mode": "valve"}
        else:
            pol, ekw = resolve_policy(SHIPPED), kw
        for row in evaluate_policy(pol, suite, env_kwargs=ekw):
            key = (row["tyre_model"], row["surface"], row["manoeuvre"], name)
            out[key] = (row["braking_distance_m"], row["max_lateral_deviation_m"])
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--tyre", default=None)
    ap.add_argument("--r-nominal", type=float, default=None)
    ap.add_argument("--surfaces", nargs="+", default=["dry", "wet", "snow"])
    ap.add_argument("--manoeuvres", nargs="+", default=["straight", "turn"])
    ap.add_argument("--tyre-models", nargs="+", default=list(TYRE_MODELS))
    ap.add_argument("--policies", nargs="+", default=["bosch", "shipped"])
    ap.add_argument("--adapt", action="store_true", help="radius_adaptation=True")
    ap.add_argument("--sensor", choices=["ideal", "tone_ring"], default="ideal")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    extra = {"radius_adaptation": True} if a.adapt else None
    res = run(
        a.tyre, a.r_nominal, a.surfaces, a.manoeuvres, a.tyre_models, a.policies, extra, a.sensor
    )
    for k, (d, lat) in sorted(res.items()):
        print(f"{'/'.join(k)}: {d:.4f} m  lat {lat:.4f} m")
    print(f"wall {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
