"""Derive the load variant of the default car that the robust training recipe trains on.

Writes ``configs/vehicle/bmw320i_laden.yaml``: the default BMW 320i (configs/vehicle/bmw320i.yaml)
with three passengers and their luggage on board, a car of the benchmark's ``train`` split
(agents.benchmark.splits; the held-out second vehicle, the Ford Escort, stays in ``test_out``).
Usage: ``python scripts/derive_vehicle_variants.py [--check]`` (``--check``: fail if the shipped
file differs from what this script writes).

The payload, point masses on the sprung mass (ISO 2416: 68 kg per occupant and 7 kg of luggage
each; positions from the front axle, heights above ground, typical of a D-segment saloon):

* front passenger 68 kg, 1.25 m behind the front axle, 0.55 m high;
* two rear passengers 2 x 68 kg, 2.05 m behind the front axle, 0.55 m high;
* luggage 3 x 7 kg, 3.20 m behind the front axle (in the boot, behind the rear axle), 0.60 m high.

What changes (everything else, the suspension and the tyres included, is the default car's):

* ``sprung_mass``: + 225 kg;
* ``a``, ``b``: the cg moves back; the body-frame origin O follows it (it sits at the cg's
  longitudinal position, params/vehicle.py), so ``a`` grows and ``b`` shrinks by the shift;
* ``h_G``: the mass-weighted height;
* ``Ixx``, ``Iyy``, ``Izz``: the default's inertias moved to the new cg (parallel axes) plus the
  point masses' about it (lateral offsets neglected in ``Ixx`` and ``Izz``: the passengers sit
  0.35-0.4 m either side of the centre line, which adds about 30 kg m^2 to both; kept out so that
  the variant stays a payload at the centre line, as the laden test of UN R13-H assumes).
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "configs" / "vehicle" / "bmw320i.yaml"
TARGET = ROOT / "configs" / "vehicle" / "bmw320i_laden.yaml"
#: the payload: (mass [kg], distance behind the front axle [m], height above ground [m])
PAYLOAD = (
    (68.0, 1.25, 0.55),  # front passenger
    (136.0, 2.05, 0.55),  # two rear passengers
    (21.0, 3.20, 0.60),  # luggage
)


def derived_values() -> dict[str, float]:
    """The entries of the laden car that differ from the default (SI units)."""
    d = yaml.safe_load(SOURCE.read_text())
    m0, a0, h0 = d["sprung_mass"], d["a"], d["h_G"]
    m = m0 + sum(p[0] for p in PAYLOAD)
    # longitudinal position from the front axle (positive rearwards) and height of the new cg
    x = (m0 * a0 + sum(pm * px for pm, px, _ in PAYLOAD)) / m
    h = (m0 * h0 + sum(pm * pz for pm, _, pz in PAYLOAD)) / m
    dx, dh = x - a0, h - h0
    ixx = d["Ixx"] + m0 * dh**2 + sum(pm * (pz - h) ** 2 for pm, _, pz in PAYLOAD)
    iyy = (
        d["Iyy"]
        + m0 * (dx**2 + dh**2)
        + sum(pm * ((px - x) ** 2 + (pz - h) ** 2) for pm, px, pz in PAYLOAD)
    )
    izz = d["Izz"] + m0 * dx**2 + sum(pm * (px - x) ** 2 for pm, px, _ in PAYLOAD)
    return {
        "sprung_mass": round(m, 4),
        "a": round(x, 6),
        "b": round(d["a"] + d["b"] - x, 6),
        "h_G": round(h, 6),
        "Ixx": round(ixx, 3),
        "Iyy": round(iyy, 3),
        "Izz": round(izz, 3),
    }


def derive() -> str:
    """The text of the laden car's file."""
    vals = derived_values()
    body = SOURCE.read_text()
    body = re.sub(r"^name: .*$", "name: BMW 320i laden (default + 3 passengers, luggage)", body,
                  count=1, flags=re.MULTILINE)  # fmt: skip
    for key, v in vals.items():
        pat = re.compile(rf"^({key}:\s*)(\S+)(.*)$", re.MULTILINE)
        if not pat.search(body):
            raise SystemExit(f"{SOURCE.name}: no entry {key}")
        body = pat.sub(lambda mt, v=v: f"{mt.group(1)}{v!r}{mt.group(3)}", body, count=1)
    payload = ", ".join(f"{pm:g} kg at {px:g} m / {pz:g} m" for pm, px, pz in PAYLOAD)
    head = (
        "# abs_gym training vehicle: the default BMW 320i laden, derived from configs/vehicle/\n"
        "# bmw320i.yaml by scripts/derive_vehicle_variants.py; do not edit by hand. Payload\n"
        f"# (mass at distance behind the front axle / height): {payload} (ISO 2416 occupants).\n"
        "# Changed: " + ", ".join(f"{k} = {v:g}" for k, v in vals.items()) + ".\n"
        "# The comments below are the default car's (their values are the default car's where\n"
        "# this header names a change).\n#\n"
    )
    return head + body


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="compare with the shipped file")
    args = ap.parse_args(argv)
    text = derive()
    if args.check:
        if not TARGET.exists() or TARGET.read_text() != text:
            print(f"{TARGET.name}: differs from scripts/derive_vehicle_variants.py's output")
            return 1
        return 0
    TARGET.write_text(text)
    print(f"wrote {TARGET.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
