"""Experiments on the transient tyre parameters in the paper study (docs/paper.md, 'Experiments').

python -m studies.abs_tyre_exp NAME [--ss KEY=VAL ...] [--ms KEY=VAL ...] [--cm KEY=VAL ...]
    [--abs KEY=VAL ...] [--scen straight,turn] [--surf dry,wet,snow]

Runs the ABS stops of Tables 2 and 4 with per-model TransientParams overrides (--ss stretched
string, --ms modified string, --cm contact mass) and Bosch ABS overrides (--abs), and prints the
braking distance, its difference to the paper and the low-speed oscillation measure of
abs_gym.paper (positive-slip excursions at 2-5 m/s, largest positive slip, wheel-speed std).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math

from abs_gym.paper import MODELS, PAPER_TABLE2, PAPER_TABLE4, SURFACES, low_speed_oscillation
from abs_gym.params.abs import default_bosch_abs
from abs_gym.params.transient import default_transient
from abs_gym.sim.controllers import BoschAbs
from abs_gym.sim.scenarios import get_scenario
from abs_gym.sim.simulator import Simulator


def _kv(items):
    out = {}
    for it in items or []:
        k, v = it.split("=")
        try:
            out[k] = None if v == "null" else float(v)
        except ValueError:
            out[k] = v
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("name")
    ap.add_argument("--ss", nargs="*")
    ap.add_argument("--ms", nargs="*")
    ap.add_argument("--cm", nargs="*")
    ap.add_argument("--abs", nargs="*")
    ap.add_argument("--scen", default="straight,turn")
    ap.add_argument("--surf", default="dry,wet,snow")
    ap.add_argument("--models", default=",".join(MODELS))
    ap.add_argument("--hw", type=float, default=None, help="turn: hand-wheel angle [deg], left > 0")
    a = ap.parse_args()
    over = {"stretched_string": _kv(a.ss), "modified_string": _kv(a.ms), "contact_mass": _kv(a.cm)}
    ctrl = BoschAbs(dataclasses.replace(default_bosch_abs(), **_kv(a.abs)))
    base = default_transient()
    res = {}
    for mo in a.models.split(","):
        sim = Simulator(transient=dataclasses.replace(base, **over[mo]))
        for sc in a.scen.split(","):
            paper = PAPER_TABLE2 if sc == "straight" else PAPER_TABLE4
            for su in a.surf.split(","):
                scen = sc
                if sc == "turn" and a.hw is not None:
                    scen = get_scenario("turn", hand_wheel=-math.radians(a.hw))
                r = sim.run(scen, mo, su, ctrl)
                d = r.metrics["braking_distance_m"]
                ref = paper[mo][SURFACES.index(su)]
                osc = low_speed_oscillation(r.traces, r.scenario.t_brake)
                res[f"{sc}/{mo}/{su}"] = d
                print(
                    f"{a.name:14s} {sc:8s} {su:4s} {mo:17s} {d:7.2f} m  {100 * (d / ref - 1):+6.1f} %"
                    f"  exc {osc['pos_slip_excursions']:3d}  kmax {osc['max_pos_slip']:.3f}"
                    f"  std {osc['speed_fluctuation']:.3f}",
                    flush=True,
                )
    for sc in a.scen.split(","):
        for su in a.surf.split(","):
            k = [f"{sc}/{mo}/{su}" for mo in MODELS]
            if all(x in res for x in k):
                ss, ms, cm = (res[x] for x in k)
                print(
                    f"{a.name:14s} {sc:8s} {su:4s} SS vs max(MS,CM) {100 * (ss / max(ms, cm) - 1):+.1f} %"
                    f"  MS vs CM {100 * (ms / cm - 1):+.1f} %"
                )
    print("JSON", json.dumps({"name": a.name, **res}))


if __name__ == "__main__":
    main()
