"""Random search over the Bosch ABS parameters (calibration aid for configs/abs/bosch.yaml).

python -m studies.abs_sweep OUT.jsonl N_SAMPLES SEED [scenario ...]
Each line of OUT: the overrides, and per (scenario, model, surface) the braking distance,
locked time above 3 m/s and the low-speed slip sign changes. Paper values in PAPER.
"""

from __future__ import annotations

import dataclasses
import json
import sys

import numpy as np

from abs_gym.params.abs import default_bosch_abs  # noqa: E402
from abs_gym.params.enums import TYRE_MODELS
from abs_gym.sim.controllers import BoschAbs  # noqa: E402
from abs_gym.sim.scenarios import get_scenario  # noqa: E402
from studies import abs_diag as D  # noqa: E402

MODELS = TYRE_MODELS
SURF = ("dry", "wet", "snow")
PAPER = {
    "straight": {
        "stretched_string": (25.82, 41.33, 82.83),
        "modified_string": (25.21, 40.16, 82.46),
        "contact_mass": (25.29, 40.26, 82.27),
    },
    "turn": {
        "stretched_string": (29.44, 49.12, 96.65),
        "modified_string": (25.5, 42.86, 89.01),
        "contact_mass": (25.55, 42.87, 88.87),
    },
}
SPACE = {
    "decel_a": [40.0, 60.0, 80.0, 100.0, 120.0, 150.0],
    "accel_a": [5.0, 10.0, 15.0, 25.0, 40.0],
    "accel_A": [60.0, 100.0, 150.0, 250.0],
    "lambda_1": [0.04, 0.06, 0.08, 0.1, 0.12],
    "vref_decel": [3.0, 4.5, 5.886, 7.5],
    "t_apply_delay": [0.01, 0.02, 0.03, 0.05],
    "t_hold_6": [0.01, 0.02, 0.04],
    "t_pulse": [0.004, 0.006, 0.008],
    "t_pause": [0.01, 0.016, 0.024, 0.03, 0.04],
    "slip_guard": [0.0, 0.1, 0.15, 0.2, 0.3],
}


def evaluate(over, scenarios=("straight",), models=MODELS, surfaces=SURF):
    base = default_bosch_abs()
    ctrl = BoschAbs(dataclasses.replace(base, **over))
    out = {}
    for sc in scenarios:
        tb = get_scenario(sc).t_brake
        for mo in models:
            for su in surfaces:
                tr, m = D.run(sc, mo, su, ctrl)
                ib = np.searchsorted(tr["t"], tb)
                kap = tr["kappa"][ib:]
                sp = tr["speed"][ib:]
                lock = float(((kap < -0.9) & (sp[:, None] > 3.0)).sum() * 1e-3)
                low = sp < 5.0
                sgn = int(max((np.diff(np.sign(kap[low, w])) != 0).sum() for w in range(4)))
                out[f"{sc}/{mo}/{su}"] = dict(
                    d=m["braking_distance_m"],
                    lock=lock,
                    sgn=sgn,
                    lat=m["max_lateral_deviation_m"],
                    F=[m[f"avg_brake_force_{w}_N"] for w in ("FL", "FR", "RL", "RR")],
                )
    return out


def score(res):
    s = 0.0
    for key, v in res.items():
        sc, mo, su = key.split("/")
        ref = PAPER[sc][mo][SURF.index(su)]
        s += abs(v["d"] / ref - 1.0) + 0.2 * v["lock"]
    return s / len(res)


if __name__ == "__main__":
    out, n, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    scen = tuple(sys.argv[4:]) or ("straight",)
    rng = np.random.default_rng(seed)
    with open(out, "a") as f:
        for i in range(n):
            over = {k: float(rng.choice(v)) for k, v in SPACE.items()} if i or seed else {}
            if over.get("accel_A", 1e9) <= over.get("accel_a", 0):
                continue
            res = evaluate(over, scen)
            sc = score(res)
            f.write(json.dumps(dict(over=over, score=sc, res=res)) + "\n")
            f.flush()
            ds = " ".join(f"{v['d']:.1f}" for v in res.values())
            print(f"{i} {sc:.3f} {over} | {ds}", flush=True)
