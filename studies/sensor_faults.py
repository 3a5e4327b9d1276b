"""The Bosch ABS with real wheel-speed sensors and with faults (the tables of docs/sensors.md).

python -m studies.sensor_faults            # both tables, markdown
python -m studies.sensor_faults --seeds 3  # tone-ring noise seeds 0..2 (mean and spread)
"""

from __future__ import annotations

import argparse

import numpy as np

from abs_gym import simulate
from abs_gym.params.enums import TYRE_MODELS
from abs_gym.params.sensors import SensorParams

MODELS = TYRE_MODELS
SURFACES = ("dry", "wet", "snow")

FAULTS = {
    "FL sensor dropout at 0.3 s": {"kind": "sensor_dropout", "wheel": "FL", "t_start": 0.3},
    "RL sensor stuck at 0.3 s": {"kind": "sensor_stuck", "wheel": "RL", "t_start": 0.3},
    "FL inlet stuck closed": {"kind": "inlet_stuck", "wheel": "FL", "position": "closed"},
    "FL outlet stuck closed": {"kind": "outlet_stuck", "wheel": "FL", "position": "closed"},
    "FL pump at 30 %": {"kind": "pump_weak", "wheel": "FL", "factor": 0.3},
}


def sensor_table(seeds: int) -> str:
    rows = [
        "| manoeuvre, model | surface | ideal [m] | tone ring 48 teeth, edge timing [m] | "
        "no pitch error [m] |",
        "|---|---|---|---|---|",
    ]
    perfect = SensorParams.tone_ring(pitch_error=0.0)
    for scen in ("straight", "turn"):
        for model in MODELS:
            for surf in SURFACES:
                ideal = simulate(scen, model, surf, controller="bosch").metrics
                d = [
                    simulate(
                        scen, model, surf, controller="bosch", sensor="tone_ring", seed=s
                    ).metrics["braking_distance_m"]
                    for s in range(seeds)
                ]
                p = simulate(scen, model, surf, controller="bosch", sensor=perfect).metrics
                spread = f" ± {np.std(d):.2f}" if seeds > 1 else ""
                rows.append(
                    f"| {scen}, {model} | {surf} | {ideal['braking_distance_m']:.2f} | "
                    f"{np.mean(d):.2f}{spread} | {p['braking_distance_m']:.2f} |"
                )
    return "\n".join(rows)


def fault_table() -> str:
    rows = [
        "| fault (straight, contact mass) | dry [m] | wet [m] | snow [m] | sensor rejected / "
        "channels plain |",
        "|---|---|---|---|---|",
    ]
    cases = {"none (Bosch)": None, **FAULTS}
    for name, f in cases.items():
        cells = []
        note = ""
        for surf in SURFACES:
            m = simulate("straight", "contact_mass", surf, controller="bosch", faults=f).metrics
            cells.append(f"{m['braking_distance_m']:.2f}")
            if surf == "dry":
                rej = ",".join(m["abs_sensor_rejected"]) or "-"
                ch = ",".join(m["abs_fallback_channels"]) or "-"
                note = f"{rej} / {ch}"
        rows.append(f"| {name} | {' | '.join(cells)} | {note} |")
    cells = [
        f"{simulate('straight', 'contact_mass', s).metrics['braking_distance_m']:.2f}"
        for s in SURFACES
    ]
    rows.append(f"| no ABS | {' | '.join(cells)} | |")
    return "\n".join(rows)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=1, help="tone-ring noise seeds 0..n-1")
    args = ap.parse_args(argv)
    print(sensor_table(args.seeds))
    print()
    print(fault_table())


if __name__ == "__main__":
    main()
