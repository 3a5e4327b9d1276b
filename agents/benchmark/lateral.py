"""Measure the lateral reference table of the training's lateral-excess term
(:class:`agents.lateral_reference.LateralReference`): the Bosch ABS's max lateral deviation in
the 20 deg turn on the default plant, contact-mass model, one episode per grid point.

``python -m agents.benchmark.lateral`` prints the YAML block of ``configs/train/robust.yaml``'s
``learner.lateral_reference`` (about 15 s).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from agents.lateral_reference import LateralReference

#: the grid of the shipped table
DEFAULT_MU = (0.2, 0.3, 0.45, 0.6, 0.8, 0.95)
DEFAULT_KMH = (40.0, 55.0, 70.0, 90.0)
#: the reset seed of the reference episodes
SEED = 5


def bosch_deviation(mu: float, kmh: float, tyre_model: str = "contact_mass") -> float:
    """The Bosch ABS's max lateral deviation [m] in the 20 deg turn on the default plant."""
    from abs_gym.params.surface import Surface
    from agents.benchmark.splits import BenchCell
    from agents.evaluate import resolve_policy

    opts = {"tyre_model": tyre_model, "surface": Surface.custom(mu), "manoeuvre": "turn",
            "speed": kmh / 3.6}  # fmt: skip
    row = BenchCell("train", f"mu {mu:g}/{kmh:g} km/h", "paper", opts, seed=SEED).run(
        resolve_policy("bosch")
    )
    return float(row["max_lateral_deviation_m"])


def measure(
    mu: Sequence[float] = DEFAULT_MU, kmh: Sequence[float] = DEFAULT_KMH
) -> LateralReference:
    """The table, measured: one Bosch episode per grid point."""
    m = tuple(tuple(round(bosch_deviation(a, v), 4) for v in kmh) for a in mu)
    return LateralReference(tuple(mu), tuple(kmh), m)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="print the lateral reference table as YAML")
    ap.parse_args(argv)
    ref = measure()
    print("lateral_reference:   # python -m agents.benchmark.lateral")
    print(f"  mu: {list(ref.mu)}")
    print(f"  kmh: {list(ref.kmh)}")
    print("  m:")
    for row in ref.m:
        print(f"    - {list(row)}")
    print(f"  floor: {ref.floor}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
