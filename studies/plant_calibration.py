"""Calibration of the default Bosch ABS for the package's plant, and its robustness checks.

Purpose: the search behind ``configs/abs/bosch.yaml`` (docs/paper.md, "The plant") and the
spread of the reproduction over +-5 % changes of the ABS values and over the physics step.

    python -m studies.plant_calibration search OUT.jsonl --minutes 30 --seed 1 \\
        [--friction curve] [--around OUT_OR_YAML] [--w-find 2] [--adaptive-slip]
    python -m studies.plant_calibration best OUT.jsonl [--n 3]
    python -m studies.plant_calibration ensemble --n 40 --seed 5 [--spread 0.05] [--abs bosch.yaml]
        [--friction curve] [--pedal-apply-time S]
    python -m studies.plant_calibration steps [--abs bosch.yaml] [--friction curve]
        [--pedal-apply-time S]

``search``: random search over the nine timing/threshold values and the speed-estimate margin of
the 8-phase cycle (one parameter set for all three tyre models and all surfaces, as in the paper),
the driver's pressure ramp and the speed-estimate mode; each line of OUT holds the values, the 18
braking distances of Tables 2 and 4 (turn at the default hand-wheel angle) and the objective:
mean |relative difference| to the paper + |mean signed difference| (no systematic bias) + 2 x the
excess beyond +-10 % per cell + 0.5 x the excess beyond +-5 % + ``w_find`` x the shortfall of the
study's findings (stretched string >= 8 % longer in the turn, modified string and contact mass
within 2 % in the turn, straight-line spread < 5 %) + 3 x the shortfall of the Bosch ABS
efficiency (ideal / actual straight distance) below 0.86 dry, 0.89 wet and snow. Half of the
samples are uniform over the space, half within +-15 % of the best so far (or of ``--around``).
``--adaptive-slip``: the speed estimate is the adaptive one and the slip thresholds scale with
the measured deceleration (``slip_decel_ref``, searched over :data:`ADAPTIVE_SLIP_SPACE`).

``ensemble``: N sets, each value of the shipped set times U(1 - spread, 1 + spread): medians and
quartiles of the 18 cells, the findings and the efficiencies. ``steps``: the 18 cells at dt =
1, 2/3, 0.5 and 0.25 ms.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from abs_gym._paths import config_path
from abs_gym.paper import (
    MODELS,
    PAPER_TABLE2,
    PAPER_TABLE4,
    PROFILES,
    SURFACES,
    abs_params,
    friction_scaling_arg,
    study_scenarios,
    study_simulators,
)
from abs_gym.params.abs import BoschAbsParams
from abs_gym.sim.controllers import BoschAbs
from abs_gym.units import G

V0 = 70.0 / 3.6
MU = {"dry": 0.85, "wet": 0.5, "snow": 0.25}
IDEAL = {su: V0 * V0 / (2.0 * mu * G) for su, mu in MU.items()}
EFF_TARGET = {"dry": 0.86, "wet": 0.89, "snow": 0.89}
SPACE = {  # uniform ranges of the search
    "decel_a": (60.0, 260.0),
    "accel_a": (5.0, 40.0),
    "accel_A": (40.0, 220.0),
    "lambda_1": (0.02, 0.14),
    "t_apply_delay": (0.01, 0.08),
    "t_hold_6": (0.01, 0.06),
    "t_pulse": (0.002, 0.008),
    "t_pause": (0.01, 0.06),
    "slip_guard": (0.04, 0.35),
    "vref_margin": (0.3, 3.0),
}
ADAPTIVE_SLIP_SPACE = {"slip_decel_ref": (2.0, 9.0)}  # [m/s^2], with --adaptive-slip
TIMINGS = ("t_apply_delay", "t_hold_6", "t_pulse", "t_pause")


def distances(params: BoschAbsParams, sims: dict, scens: dict) -> dict:
    """``{"straight/model/surface": m, "turn/...": m}``: the 18 cells of Tables 2 and 4."""
    ctrl = BoschAbs(params)
    return {
        f"{sc}/{mo}/{su}": sims[su, mo].run(scen, mo, su, ctrl).metrics["braking_distance_m"]
        for sc, scen in scens.items()
        for su in SURFACES
        for mo in MODELS
    }


def summary(d: dict) -> dict:
    """Relative differences, counts within +-5/10 %, findings and efficiencies of 18 cells."""
    rel = {}
    for sc, paper in (("straight", PAPER_TABLE2), ("turn", PAPER_TABLE4)):
        for mo in MODELS:
            for j, su in enumerate(SURFACES):
                rel[f"{sc}/{mo}/{su}"] = d[f"{sc}/{mo}/{su}"] / paper[mo][j] - 1.0
    r = np.array(list(rel.values()))
    ss_margin, ms_cm, spread, eff = {}, {}, {}, {}
    for su in SURFACES:
        ss, ms, cm = (d[f"turn/{mo}/{su}"] for mo in MODELS)
        ss_margin[su] = ss / max(ms, cm) - 1.0
        ms_cm[su] = ms / cm - 1.0
        st = [d[f"straight/{mo}/{su}"] for mo in MODELS]
        spread[su] = max(st) / min(st) - 1.0
        eff[su] = float(np.mean([IDEAL[su] / x for x in st]))
    return {
        "rel": rel,
        "within5": int(np.sum(np.abs(r) <= 0.05)),
        "within10": int(np.sum(np.abs(r) <= 0.10)),
        "mean_rel": float(np.mean(r)),
        "mean_abs_rel": float(np.mean(np.abs(r))),
        "ss_margin": ss_margin,
        "ms_vs_cm": ms_cm,
        "straight_spread": spread,
        "efficiency": eff,
    }


def objective(d: dict, w_find: float = 2.0) -> float:
    s = summary(d)
    r = np.array(list(s["rel"].values()))
    ex10 = float(np.sum(np.maximum(np.abs(r) - 0.10, 0.0)))
    ex5 = float(np.sum(np.maximum(np.abs(r) - 0.05, 0.0)))
    find = sum(
        max(0.0, 0.08 - s["ss_margin"][su])
        + max(0.0, abs(s["ms_vs_cm"][su]) - 0.02)
        + max(0.0, s["straight_spread"][su] - 0.05)
        for su in SURFACES
    )
    eff = sum(max(0.0, EFF_TARGET[su] - s["efficiency"][su]) for su in SURFACES)
    return float(s["mean_abs_rel"] + abs(s["mean_rel"]) + 2 * ex10 + 0.5 * ex5 + w_find * find
                 + 3 * eff)  # fmt: skip


def _setup(friction: str | None = None, dt: float | None = None, ramp: float | None = None):
    st = dict(PROFILES["default"])
    if ramp is not None:
        st["pedal_apply_time_s"] = ramp
    sims = study_simulators(friction or st["friction_scaling"], st["ms_sigma_star"],
                            dt or st["dt"])  # fmt: skip
    return st, sims


def _params(base: BoschAbsParams, over: dict, adaptive: bool) -> BoschAbsParams:
    over = dict(over)
    over["accel_A"] = max(over["accel_A"], 1.2 * over["accel_a"])
    for k in TIMINGS:
        over[k] = max(over[k], base.ecu_period)
    return dataclasses.replace(base, slip_guard_phase_4=False, vref_adaptive=adaptive, **over)


def _space(adaptive_slip: bool) -> dict:
    return {**SPACE, **ADAPTIVE_SLIP_SPACE} if adaptive_slip else SPACE


def _centre(spec: str | None, adaptive_slip: bool = False):
    if spec is None:
        return None
    p = Path(spec)
    if p.suffix == ".jsonl":
        rows = [json.loads(line) for line in p.read_text().splitlines() if line.strip()]
        b = min(rows, key=lambda r: r["objective"])
        over, ramp, ad = dict(b["over"]), b["pedal_apply_time_s"], b["vref_adaptive"]
    else:
        a = abs_params(spec)
        over, ramp, ad = {k: getattr(a, k) for k in _space(adaptive_slip)}, None, a.vref_adaptive
    if adaptive_slip and not over.get("slip_decel_ref"):
        over["slip_decel_ref"] = float(np.mean(ADAPTIVE_SLIP_SPACE["slip_decel_ref"]))
    return over, ramp, ad or adaptive_slip


def search(args) -> None:
    rng = np.random.default_rng(args.seed)
    st, sims = _setup(args.friction)
    base = BoschAbsParams.from_yaml(config_path("abs", "bosch.yaml"))
    space = _space(args.adaptive_slip)
    best = _centre(args.around, args.adaptive_slip)
    best_obj = np.inf
    ramps = (0.05, 0.1, 0.15)
    t0 = time.time()
    with open(args.out, "a") as fh:
        while time.time() - t0 < 60.0 * args.minutes:
            if best is None or rng.random() < 0.5:
                over = {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in space.items()}
                ta = float(rng.choice(ramps))
                ad = bool(rng.random() < 0.5)
            else:
                over = {k: float(v * rng.uniform(0.85, 1.15)) for k, v in best[0].items()}
                ta = best[1] if best[1] is not None and rng.random() < 0.8 else float(
                    rng.choice(ramps))  # fmt: skip
                ad = best[2] if rng.random() < 0.9 else not best[2]
            ad = ad or args.adaptive_slip  # the deceleration-scaled slip thresholds need it
            try:
                p = _params(base, over, ad)
            except Exception as exc:  # noqa: BLE001 - an invalid sample is skipped
                print("skipped:", exc)
                continue
            scens = study_scenarios(st["turn_hand_wheel_deg"], ta)
            d = distances(p, sims, scens)
            obj = objective(d, args.w_find)
            row = {"over": over, "pedal_apply_time_s": ta, "vref_adaptive": ad,
                   "friction_scaling": args.friction or st["friction_scaling"], "objective": obj,
                   "d": d}  # fmt: skip
            fh.write(json.dumps(row) + "\n")
            fh.flush()
            if obj < best_obj:
                best_obj, best = obj, (over, ta, ad)
                print(f"{obj:.4f}", ta, ad, {k: round(v, 4) for k, v in over.items()}, flush=True)


def _print(tag: str, d: dict) -> None:
    s = summary(d)
    print(tag)
    for sc in ("straight", "turn"):
        for mo in MODELS:
            cells = " ".join(
                f"{d[f'{sc}/{mo}/{su}']:7.2f} ({100 * s['rel'][f'{sc}/{mo}/{su}']:+5.1f} %)"
                for su in SURFACES
            )
            print(f"  {sc:8s} {mo:17s} {cells}")
    print(f"  within 5 %: {s['within5']}/18, within 10 %: {s['within10']}/18, mean "
          f"{100 * s['mean_rel']:+.1f} %, mean |.| {100 * s['mean_abs_rel']:.1f} %")  # fmt: skip
    for k in ("ss_margin", "ms_vs_cm", "straight_spread", "efficiency"):
        fmt = "{:.3f}" if k == "efficiency" else "{:+.1%}"
        print(f"  {k}: " + ", ".join(f"{su} " + fmt.format(s[k][su]) for su in SURFACES))


def best(args) -> None:
    rows = []
    for out in args.out:
        rows += [json.loads(line) for line in Path(out).read_text().splitlines() if line.strip()]
    n_all = len(rows)
    if args.min_margin is not None:
        rows = [r for r in rows if min(summary(r["d"])["ss_margin"].values()) >= args.min_margin]
        print(f"{len(rows)} of {n_all} sets with a stretched-string turn margin >= "
              f"{args.min_margin:.1%} on every surface")  # fmt: skip
    rows.sort(key=lambda r: r["objective"])
    for r in rows[: args.n]:
        print(json.dumps({k: r[k] for k in ("over", "pedal_apply_time_s", "vref_adaptive")}))
        _print(f"objective {r['objective']:.4f}", r["d"])
    if args.yaml and rows:
        write_yaml(rows[0], Path(args.yaml), " ".join(Path(o).name for o in args.out))
        print("wrote", args.yaml)


def write_yaml(row: dict, path: Path, source: str) -> None:
    """The search point ``row`` as a BoschAbsParams YAML: SI values under the field names (the
    loader takes them without a unit suffix), the searched values rounded to 4 significant
    digits, every other value configs/abs/bosch.yaml's exactly."""
    base = abs_params("bosch.yaml")
    p = _params(base, row["over"], row["vref_adaptive"])
    lines = [
        f"# Search point of `python -m studies.plant_calibration` ({source}), friction scaling",
        f"# {row['friction_scaling']!r}, pedal ramp {row['pedal_apply_time_s']} s, objective "
        f"{row['objective']:.4f}; SI units; every key not searched is configs/abs/bosch.yaml's.",
    ]
    for fld in dataclasses.fields(BoschAbsParams):
        v = getattr(p, fld.name)
        if isinstance(v, bool):
            text = "true" if v else "false"
        elif isinstance(v, str):
            text = v
        else:
            text = repr(float(f"{v:.4g}") if fld.name in row["over"] else float(v))
        lines.append(f"{fld.name}: {text}")
    path.write_text("\n".join(lines) + "\n")
    BoschAbsParams.from_yaml(path)  # reads back (ConfigError otherwise)


def ensemble(args) -> None:
    rng = np.random.default_rng(args.seed)
    st, sims = _setup(args.friction, ramp=args.pedal_apply_time)
    scens = study_scenarios(st["turn_hand_wheel_deg"], st["pedal_apply_time_s"])
    base = abs_params(args.abs)
    keys = list(_space(base.slip_decel_ref > 0.0))
    sums = []
    for _ in range(args.n):
        over = {k: getattr(base, k) * float(rng.uniform(1 - args.spread, 1 + args.spread))
                for k in keys}  # fmt: skip
        p = dataclasses.replace(base, **over)
        if p.accel_A <= p.accel_a:
            continue
        sums.append(summary(distances(p, sims, scens)))
    print(f"{len(sums)} sets within +-{100 * args.spread:g} % of {args.abs}")
    q = lambda xs: "median {:+.1%} [{:+.1%}, {:+.1%}]".format(*np.percentile(xs, [50, 25, 75]))  # noqa: E731
    for k in ("ss_margin", "ms_vs_cm", "straight_spread"):
        for su in SURFACES:
            print(f"  {k} {su}: {q([s[k][su] for s in sums])}")
    for su in SURFACES:
        e = [s["efficiency"][su] for s in sums]
        print(f"  efficiency {su}: median {np.median(e):.3f} [{np.percentile(e, 25):.3f}, "
              f"{np.percentile(e, 75):.3f}], min {np.min(e):.3f}")  # fmt: skip
    w5 = [s["within5"] for s in sums]
    w10 = [s["within10"] for s in sums]
    print(f"  cells within 5 %: median {np.median(w5):g} (min {min(w5)}), within 10 %: median "
          f"{np.median(w10):g} (min {min(w10)})")  # fmt: skip
    print(f"  mean signed difference: {q([s['mean_rel'] for s in sums])}")


def steps(args) -> None:
    base = abs_params(args.abs)
    for dt in (1e-3, 2e-3 / 3, 5e-4, 2.5e-4):
        st, sims = _setup(args.friction, dt, args.pedal_apply_time)
        scens = study_scenarios(st["turn_hand_wheel_deg"], st["pedal_apply_time_s"])
        _print(f"dt = {dt * 1e3:.3g} ms", distances(base, sims, scens))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("search")
    a.add_argument("out")
    a.add_argument("--minutes", type=float, default=30.0)
    a.add_argument("--seed", type=int, default=1)
    a.add_argument("--friction", type=friction_scaling_arg, default=None)
    a.add_argument("--around", default=None, help="a search's OUT.jsonl or an ABS YAML")
    a.add_argument("--w-find", type=float, default=2.0)
    a.add_argument("--adaptive-slip", action="store_true")
    b = sub.add_parser("best")
    b.add_argument("out", nargs="+")
    b.add_argument("--n", type=int, default=1)
    b.add_argument("--min-margin", type=float, default=None, help="e.g. 0.08")
    b.add_argument("--yaml", default=None, help="write the first set as an ABS YAML")
    e = sub.add_parser("ensemble")
    e.add_argument("--n", type=int, default=40)
    e.add_argument("--seed", type=int, default=5)
    e.add_argument("--spread", type=float, default=0.05)
    e.add_argument("--abs", default="bosch.yaml")
    s = sub.add_parser("steps")
    s.add_argument("--abs", default="bosch.yaml")
    for sp in (e, s):
        sp.add_argument("--friction", type=friction_scaling_arg, default=None)
        sp.add_argument("--pedal-apply-time", type=float, default=None, metavar="S")
    args = ap.parse_args(argv)
    {"search": search, "best": best, "ensemble": ensemble, "steps": steps}[args.cmd](args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
