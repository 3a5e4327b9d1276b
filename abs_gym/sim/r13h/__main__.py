"""``python -m abs_gym.sim.r13h``: the UN R13-H Annex 6 anti-lock tests for the Bosch ABS and no
ABS (abs_gym.sim.r13h; docs/r13h.md).

Prints one table: every criterion of every scenario with its value and PASS/FAIL per controller
(the test surfaces' preconditions, "surface: k_H" ..., met or NOT, first: they do not count),
then each controller's verdict per scenario and the time the whole suite took for it (the
Appendix 2 adhesion sweeps included: the cache is cleared before each controller).

    python -m abs_gym.sim.r13h                          # contact_mass tyre, Bosch and no ABS
    python -m abs_gym.sim.r13h --tyre-model all --json out/r13h.json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

from abs_gym.params.enums import TyreModel
from abs_gym.sim import r13h as R

CONTROLLERS = {"bosch": "bosch", "none": None}


def _fmt(v: float) -> str:
    if not math.isfinite(v):
        return "nan"
    return f"{v:.3f}" if abs(v) < 100 else f"{v:.1f}"


def run(tyre_models, controllers) -> dict:
    out = {}
    for m in tyre_models:
        for cname in controllers:
            R.clear_cache()
            t0 = time.perf_counter()
            res = R.run_suite(m, CONTROLLERS[cname])
            out[(m, cname)] = (res, time.perf_counter() - t0)
    return out


def table(results: dict, tyre_model: str, controllers) -> str:
    lines = []
    head = f"{'scenario':<22} {'criterion':<28} {'limit':>12}"
    for c in controllers:
        head += f" {c:>16}"
    lines.append(f"UN R13-H Annex 6, tyre model {tyre_model}")
    lines.append(head)
    lines.append("-" * len(head))
    first = results[(tyre_model, controllers[0])][0]
    for name in R.R13H_SCENARIOS:
        for k, cr in enumerate(first[name].preconditions):  # the test surfaces' (not counted)
            label = f"surface: {cr.name}"
            row = f"{name if k == 0 else '':<22} {label:<28} {cr.op + ' ' + _fmt(cr.limit):>12}"
            for c in controllers:
                crc = results[(tyre_model, c)][0][name].preconditions[k]
                row += f" {_fmt(crc.value):>10} {'met' if crc.passed else 'NOT':>5}"
            lines.append(row)
        n_pre = len(first[name].preconditions)
        for k, cr in enumerate(first[name].criteria):
            head = name if k == 0 and n_pre == 0 else ""
            row = f"{head:<22} {cr.name:<28} {cr.op + ' ' + _fmt(cr.limit):>12}"
            for c in controllers:
                crc = results[(tyre_model, c)][0][name].criteria[k]
                row += f" {_fmt(crc.value):>10} {'PASS' if crc.passed else 'FAIL':>5}"
            lines.append(row)
        row = f"{'':<22} {'=> scenario':<28} {'':>12}"
        for c in controllers:
            ok = results[(tyre_model, c)][0][name].passed
            row += f" {'':>10} {'PASS' if ok else 'FAIL':>5}"
        lines.append(row)
    lines.append("-" * len(head))
    row = f"{'suite time [s]':<22} {'':<28} {'':>12}"
    for c in controllers:
        row += f" {results[(tyre_model, c)][1]:>16.2f}"
    lines.append(row)
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m abs_gym.sim.r13h", description=__doc__.split("\n")[0]
    )
    ap.add_argument("--tyre-model", default="contact_mass",
                    help="stretched_string, modified_string, contact_mass or all")  # fmt: skip
    ap.add_argument("--controllers", default="bosch,none", help="comma list of: bosch, none")
    ap.add_argument("--json", default=None, help="also write every value to this JSON file")
    a = ap.parse_args(argv)
    models = [m.value for m in TyreModel] if a.tyre_model == "all" else [a.tyre_model]
    models = [TyreModel.parse(m).value for m in models]
    ctrls = [c.strip() for c in a.controllers.split(",") if c.strip()]
    for c in ctrls:
        if c not in CONTROLLERS:
            ap.error(f"unknown controller {c!r}; valid: {', '.join(CONTROLLERS)}")
    results = run(models, ctrls)
    for m in models:
        print(table(results, m, ctrls))
        print()
    if a.json:
        from pathlib import Path

        data = {
            f"{m}/{c}": {
                "suite_time_s": t,
                "scenarios": {
                    n: {
                        "passed": r.passed,
                        "preconditions_met": r.preconditions_met,
                        "metrics": r.metrics,
                    }
                    for n, r in res.items()
                },
            }
            for (m, c), (res, t) in results.items()
        }
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(data, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
