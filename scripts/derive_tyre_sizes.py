"""Derive tyre files of other sizes from the default PAC2002 235/60R16.

Writes the benchmark's held-out sizes ``configs/tyre/pac2002_205_60R15.tir`` and
``pac2002_255_40R18.tir`` (the ``test_out`` split of :mod:`agents.benchmark.splits`, kind
``tyre_size``) and the training sizes ``pac2002_185_65R15.tir``, ``pac2002_215_60R16.tir``,
``pac2002_225_45R17.tir`` (the ``train`` split: what the robust recipe,
``configs/train/robust.yaml``, trains on), each with its derivation in the header. Usage: ``python scripts/derive_tyre_sizes.py [--check]`` (``--check``:
fail if a shipped file differs from what this script writes).

Scaling laws (the Magic Formula's own similarity: its p/q/r coefficients are dimensionless, with
the unloaded radius R0 as length scale and the nominal load FNOMIN as force scale; Pacejka,
*Tire and Vehicle Dynamics*, 3rd ed., sec. 4.3.2, "similarity method"):

* geometry from the ISO size designation W/AR R D: ``UNLOADED_RADIUS = D/2 + AR W`` (235/60R16:
  0.2032 + 0.141 = 0.344 m, the file's value), ``WIDTH = W``, ``ASPECT_RATIO = AR``,
  ``RIM_RADIUS`` = the 235/60R16 file's rim-to-bead-seat ratio (0.19 / 0.2032) times D/2,
  ``RIM_WIDTH`` = the ETRTO measuring rim (6.0 J for 205/60R15, 8.5 J for 255/40R18; 6.5 J for
  the default would be 0.165 m, the file has 0.16 m);
* ``FNOMIN`` (and the load range FZMIN/FZMAX) in proportion to the ETRTO load capacity of the
  standard-load version at the same inflation: load index 100 (800 kg) for 235/60R16, 91 (615 kg)
  for 205/60R15, 95 (690 kg) for 255/40R18;
* ``VERTICAL_STIFFNESS`` in proportion to sqrt(W x outer diameter) at the same inflation pressure:
  the pressure term of Rhyne's empirical relation for radial passenger tyres (T. B. Rhyne,
  "Development of a vertical stiffness relationship for belted radial tires", Tire Science and
  Technology 16(4), 1988), its small constant term neglected;
* everything else unchanged: the friction, shape and curvature coefficients (same compound and
  construction), the slip stiffnesses per unit load (PKX*, PKY* with Fz/FNOMIN), the relaxation
  lengths (PTX*, PTY*: sigma in units of R0 at Fz/FNOMIN, so they scale with the radius and the
  nominal load), the effective rolling radius coefficients (BREFF, DREFF, FREFF), rolling
  resistance (QSY*), vertical damping.

These are size variants of one tyre, not measured tyres: what changes is what a tyre size
changes for an ABS (rolling radius, load sensitivity through Fz/FNOMIN, contact length,
relaxation lengths), not the compound.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "configs" / "tyre" / "pac2002_235_60R16.tir"
INCH = 0.0254
#: ETRTO load index -> load capacity [kg] (standard load, the indices used here)
LOAD_INDEX_KG = {88: 560.0, 91: 615.0, 95: 690.0, 100: 800.0}
#: (width [m], aspect ratio, rim diameter [in], load index, measuring rim width [in])
BASE = (0.235, 0.60, 16, 100, 6.5)
SIZES = {
    "205_60R15": (0.205, 0.60, 15, 91, 6.0),
    "255_40R18": (0.255, 0.40, 18, 95, 8.5),
    "185_65R15": (0.185, 0.65, 15, 88, 5.5),
    "215_60R16": (0.215, 0.60, 16, 95, 6.5),
    "225_45R17": (0.225, 0.45, 17, 91, 7.5),
}
#: the benchmark split each size belongs to (agents.benchmark.splits)
SPLIT = {"205_60R15": "test_out", "255_40R18": "test_out",
         "185_65R15": "train", "215_60R16": "train", "225_45R17": "train"}  # fmt: skip


def _radius(w: float, ar: float, d_in: float) -> float:
    return d_in * INCH / 2 + ar * w


def derived_values(size: str) -> dict[str, float]:
    """The entries of the derived file that differ from the 235/60R16 (SI units)."""
    w, ar, d_in, li, rim_w = SIZES[size]
    w0, ar0, d0, li0, _ = BASE
    r0_base = _radius(w0, ar0, d0)
    r0 = _radius(w, ar, d_in)
    load = LOAD_INDEX_KG[li] / LOAD_INDEX_KG[li0]
    kz = math.sqrt((w * 2 * r0) / (w0 * 2 * r0_base))
    return {
        "UNLOADED_RADIUS": round(r0, 4),
        "WIDTH": w,
        "ASPECT_RATIO": ar,
        "RIM_RADIUS": round(0.19 / (d0 * INCH / 2) * d_in * INCH / 2, 4),
        "RIM_WIDTH": round(rim_w * INCH, 4),
        "FNOMIN": round(4850 * load, 1),
        "FZMIN": round(225 * load, 1),
        "FZMAX": round(10125 * load, 1),
        "VERTICAL_STIFFNESS": round(2.1e5 * kz, -2),
    }


def _purpose(size: str) -> list[str]:
    if SPLIT[size] == "test_out":
        return [
            "A size variant of the same tyre for the benchmark's held-out split (test_out, kind",
            "tyre_size; docs/benchmark.md), not a measured tyre. Scaling laws (the script's"
            " docstring):",
        ]
    return [
        "A size variant of the same tyre for the benchmark's train split (what training",
        "recipes may use; docs/benchmark.md), not a measured tyre. Scaling laws (the script's"
        " docstring):",
    ]


def _header(size: str, vals: dict[str, float]) -> str:
    w, ar, d_in, li, rim_w = SIZES[size]
    pretty = f"{round(w * 1000)}/{round(ar * 100)}R{d_in}"
    lines = [
        f"abs_gym benchmark tyre: {pretty}, derived from the default PAC2002 235/60R16",
        "(configs/tyre/pac2002_235_60R16.tir) by scripts/derive_tyre_sizes.py; do not edit by hand.",
        *_purpose(size),
        f"  UNLOADED_RADIUS = D/2 + AR W = {vals['UNLOADED_RADIUS']} m (235/60R16: 0.344 m);",
        f"  RIM_RADIUS = D/2 x (0.19 / 0.2032) = {vals['RIM_RADIUS']} m;"
        f" RIM_WIDTH = the ETRTO measuring rim {rim_w} J = {vals['RIM_WIDTH']} m;",
        f"  FNOMIN, FZMIN, FZMAX x {LOAD_INDEX_KG[li]:.0f} / 800 kg (ETRTO load index {li}"
        " against 100):",
        f"    FNOMIN = {vals['FNOMIN']} N;",
        "  VERTICAL_STIFFNESS x sqrt(W D_outer / (W D_outer)_235/60R16), the pressure term of",
        "    Rhyne (1988, Tire Sci. Technol. 16(4)) at equal inflation:"
        f" {vals['VERTICAL_STIFFNESS']:.0f} N/m;",
        "  all Magic Formula coefficients unchanged (dimensionless, R0 and FNOMIN as scales:",
        "    Pacejka, Tire and Vehicle Dynamics, 3rd ed., sec. 4.3.2), so the relaxation lengths",
        "    (PTX*, PTY*) scale with R0 and the load, the friction and the compound are the same.",
    ]
    return "".join(f"$ {ln}\n" for ln in lines) + "$\n"


def derive(size: str) -> str:
    """The text of the derived file for ``size`` (a key of :data:`SIZES`)."""
    vals = derived_values(size)
    text = SOURCE.read_text()
    body = text[text.index("[MDI_HEADER]") :]
    for key, v in vals.items():
        pat = re.compile(rf"^({key}\s*=\s*)(\S+)(.*)$", re.MULTILINE)
        if not pat.search(body):
            raise SystemExit(f"{SOURCE.name}: no entry {key}")
        body = pat.sub(lambda m, v=v: f"{m.group(1)}{v:g}{m.group(3)}", body, count=1)
    return _header(size, vals) + "\n" + body


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="compare with the shipped files")
    args = ap.parse_args(argv)
    bad = 0
    for size in SIZES:
        path = ROOT / "configs" / "tyre" / f"pac2002_{size}.tir"
        text = derive(size)
        if args.check:
            if not path.exists() or path.read_text() != text:
                print(f"{path.name}: differs from scripts/derive_tyre_sizes.py's output")
                bad += 1
        else:
            path.write_text(text)
            print(f"wrote {path.relative_to(ROOT)}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
