"""Coordinate search over the Bosch ABS parameters from a start point (calibration aid).

python -m studies.abs_coord OUT.log PASSES [START_JSON] [SCENARIOS, comma separated]; grid below.
"""

from __future__ import annotations

import json
import sys

from studies import abs_sweep as W  # noqa: E402

GRID = dict(W.SPACE)
GRID["vref_max_accel"] = [4.905, 10.0, 20.0, 40.0]
GRID["decel_a"] = [80.0, 100.0, 120.0, 150.0, 180.0, 220.0]
GRID["accel_A"] = [40.0, 60.0, 100.0, 150.0]
START = (
    json.loads(sys.argv[3])
    if len(sys.argv) > 3
    else {
        "decel_a": 150.0,
        "accel_a": 5.0,
        "accel_A": 100.0,
        "lambda_1": 0.1,
        "vref_decel": 4.5,
        "t_apply_delay": 0.05,
        "t_hold_6": 0.04,
        "t_pulse": 0.008,
        "t_pause": 0.024,
        "slip_guard": 0.3,
        "vref_max_accel": 4.905,
    }
)

if __name__ == "__main__":
    out, passes = sys.argv[1], int(sys.argv[2])
    scen = tuple(sys.argv[4].split(",")) if len(sys.argv) > 4 else ("straight",)
    cur = dict(START)
    best = W.score(W.evaluate(cur, scen))
    with open(out, "a") as f:
        f.write(f"start {best:.4f} {cur}\n")
        for _ in range(passes):
            for k, vals in GRID.items():
                for v in vals:
                    if v == cur.get(k):
                        continue
                    trial = dict(cur, **{k: v})
                    if trial["accel_A"] <= trial["accel_a"]:
                        continue
                    res = W.evaluate(trial, scen)
                    s = W.score(res)
                    ds = " ".join(f"{r['d']:.1f}" for r in res.values())
                    f.write(f"{k}={v} {s:.4f} | {ds}\n")
                    f.flush()
                    if s < best:
                        best, cur = s, trial
                        f.write(f"BEST {best:.4f} {json.dumps(cur)}\n")
                        f.flush()
        f.write(f"final {best:.4f} {json.dumps(cur)}\n")
