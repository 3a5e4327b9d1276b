"""Random search for a Bosch ABS parameter set under the "paper profile" (docs/paper.md).

python scripts/abs_paper_profile.py OUT.jsonl N_SAMPLES SEED [--hw DEG] [--around JSON|YAML ...]
    [--around-spread 0.2] [--robust K] [--w-find W] [--friction curve_file_sigma] [--ms kinematic]
python scripts/abs_paper_profile.py OUT.jsonl N_SAMPLES SEED --ensemble YAML [--spread 0.05]

Profile: friction scaling ``--friction`` (default ``curve_file_sigma``: the force-slip curve
scaled with mu, the file's relaxation lengths; ``curve`` was the first profile's), the modified
string's sigma* at the kinematic slip (``sigma_star="kinematic"``), the turn at ``--hw`` deg
(default 20). One ABS parameter set for every tyre model and surface, as in the paper. Each line
of OUT: the overrides, the 18 braking distances (Tables 2, 4), and the objective: mean |relative
difference| to the paper plus penalties for cells outside +-10 % and for the study's findings
(stretched string >= 8 % longer than the others in the turn, modified string and contact mass
within 2 % in the turn, straight-line spread < 5 %). ``--robust K`` scores each sampled set by the
mean objective of K copies with each value jittered by +-5 % (the line keeps the copies).

``--ensemble YAML``: instead of searching, evaluate N_SAMPLES sets whose nine calibrated values
are those of the YAML file (e.g. configs/abs/bosch_paper.yaml) each multiplied by a uniform
factor in [1 - spread, 1 + spread], and print the medians and quartiles of the distances and of
the findings. The closed loop is not a smooth function of the ABS values (a 1 % change can move a
cell by several per cent), so a finding is stated for such a neighbourhood, not for one set.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math

import numpy as np

from abs_gym.paper import MODELS, PAPER_TABLE2, PAPER_TABLE4, SURFACES, study_simulators
from abs_gym.params.abs import default_bosch_abs
from abs_gym.sim.controllers import BoschAbs
from abs_gym.sim.scenarios import get_scenario

SPACE = {  # uniform ranges
    "decel_a": (60.0, 220.0),
    "accel_a": (5.0, 50.0),
    "accel_A": (50.0, 250.0),
    "lambda_1": (0.04, 0.16),
    "t_apply_delay": (0.01, 0.08),
    "t_hold_6": (0.01, 0.06),
    "t_pulse": (0.002, 0.010),
    "t_pause": (0.015, 0.060),
    "slip_guard": (0.12, 0.35),
}


def profile_sims(hw: float, ms_sigma_star: str = "kinematic", friction: str = "curve_file_sigma"):
    sims = study_simulators(friction, ms_sigma_star)
    sims = {(mo, su): sim for (su, mo), sim in sims.items()}
    turn = get_scenario("turn", hand_wheel=-math.radians(hw))
    return sims, {"straight": "straight", "turn": turn}


def evaluate(over: dict, sims, scens, w_find: float = 2.0) -> dict:
    ctrl = BoschAbs(dataclasses.replace(default_bosch_abs(), **over))
    d = {}
    for sc, scen in scens.items():
        for su in SURFACES:
            for mo in MODELS:
                r = sims[mo, su].run(scen, mo, su, ctrl)
                d[f"{sc}/{mo}/{su}"] = r.metrics["braking_distance_m"]
    rel = []
    excess = 0.0
    for sc, paper in (("straight", PAPER_TABLE2), ("turn", PAPER_TABLE4)):
        for mo in MODELS:
            for j, su in enumerate(SURFACES):
                x = d[f"{sc}/{mo}/{su}"] / paper[mo][j] - 1.0
                rel.append(abs(x))
                excess += max(0.0, abs(x) - 0.10)
    find = 0.0
    for su in SURFACES:
        ss = d[f"turn/stretched_string/{su}"]
        ms = d[f"turn/modified_string/{su}"]
        cm = d[f"turn/contact_mass/{su}"]
        find += max(0.0, 0.08 - (ss / max(ms, cm) - 1.0))
        find += max(0.0, abs(ms / cm - 1.0) - 0.02)
        st = [d[f"straight/{mo}/{su}"] for mo in MODELS]
        find += max(0.0, max(st) / min(st) - 1.05)
    obj = float(np.mean(rel)) + 2.0 * excess + w_find * find
    return {"over": over, "d": d, "mean_rel": float(np.mean(rel)), "excess": excess,
            "findings": find, "obj": obj}  # fmt: skip


def _jitter(values: dict, rng, spread: float) -> dict:
    """``values`` each multiplied by its own factor drawn from U(1 - spread, 1 + spread)."""
    return {k: v * float(rng.uniform(1 - spread, 1 + spread)) for k, v in values.items()}


def _centre(spec: str) -> dict:
    """Overrides from a JSON string or a BoschAbsParams YAML file."""
    from pathlib import Path

    from abs_gym.params.abs import BoschAbsParams

    if spec.lstrip().startswith("{"):
        return json.loads(spec)
    base = BoschAbsParams.from_yaml(Path(spec))
    return {k: getattr(base, k) for k in SPACE}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("n", type=int)
    ap.add_argument("seed", type=int)
    ap.add_argument("--hw", type=float, default=20.0)
    ap.add_argument("--around", default=None, action="append",
                    help="JSON overrides or ABS YAML to sample around (repeatable: in turn)")  # fmt: skip
    ap.add_argument("--around-spread", type=float, default=0.2, help="relative spread of --around")
    ap.add_argument("--robust", type=int, default=0, metavar="K",
                    help="score each set by the mean objective of K copies jittered by +-5 %%")  # fmt: skip
    ap.add_argument("--w-find", type=float, default=2.0, help="weight of the findings penalty")
    ap.add_argument("--ensemble", default=None, metavar="YAML", help="neighbourhood of a config")
    ap.add_argument("--spread", type=float, default=0.05, help="relative spread of --ensemble")
    ap.add_argument("--ms", default="kinematic", help="sigma_star of the modified string")
    ap.add_argument("--friction", default="curve_file_sigma", help="friction scaling of the tyre")
    a = ap.parse_args()
    if a.ensemble:
        return ensemble(a)
    rng = np.random.default_rng(a.seed)
    sims, scens = profile_sims(a.hw, a.ms, a.friction)
    centres = [_centre(c) for c in a.around] if a.around else None
    with open(a.out, "a") as fh:
        for i in range(a.n):
            if centres is None:
                over = {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in SPACE.items()}
            else:
                centre, over = centres[i % len(centres)], {}
                for k, (lo, hi) in SPACE.items():
                    v = centre.get(k, getattr(default_bosch_abs(), k))
                    f = rng.uniform(1 - a.around_spread, 1 + a.around_spread)
                    over[k] = float(np.clip(v * f, lo, hi))
            try:
                if a.robust:
                    copies = [evaluate(_jitter(over, rng, 0.05), sims, scens, a.w_find)
                              for _ in range(a.robust)]  # fmt: skip
                    res = {"over": over, "obj": float(np.mean([c["obj"] for c in copies])),
                           "copies": copies}  # fmt: skip
                else:
                    res = evaluate(over, sims, scens, a.w_find)
            except Exception as e:  # a parameter set the config rejects
                res = {"over": over, "error": str(e), "obj": 1e9}
            fh.write(json.dumps(res) + "\n")
            fh.flush()
            print(f"{res['obj']:.4f}", flush=True)


def ensemble(a) -> None:
    base = _centre(a.ensemble)
    rng = np.random.default_rng(a.seed)
    sims, scens = profile_sims(a.hw, a.ms, a.friction)
    rows = []
    with open(a.out, "w") as fh:
        for _ in range(a.n):
            over = _jitter(base, rng, a.spread)
            res = evaluate(over, sims, scens)
            rows.append(res)
            fh.write(json.dumps(res) + "\n")
            fh.flush()
    summarise(rows)


def summarise(rows) -> None:
    def q(x):
        m, lo, hi = 100 * np.quantile(x, [0.5, 0.25, 0.75])
        return f"median {m:+.1f} % (IQR {lo:+.1f}..{hi:+.1f})"

    print(f"{len(rows)} ABS sets")
    for j, su in enumerate(SURFACES):

        def d(sc, mo, su=su):
            return np.array([r["d"][f"{sc}/{mo}/{su}"] for r in rows])

        ss, ms, cm = (d("turn", m) for m in MODELS)
        margin = ss / np.maximum(ms, cm) - 1.0
        print(
            f"{su}: turn, stretched string vs the longer other: {q(margin)}, "
            f"> 5 % in {np.mean(margin > 0.05):.0%} of the sets"
        )
        print(f"{su}: turn, |modified string / contact mass - 1|: {q(np.abs(ms / cm - 1))}")
        st = np.array([[r["d"][f"straight/{m}/{su}"] for m in MODELS] for r in rows])
        print(f"{su}: straight spread: {q(st.max(1) / st.min(1) - 1)}")
        for sc, paper in (("straight", PAPER_TABLE2), ("turn", PAPER_TABLE4)):
            cells = [f"{m[:1].upper()}{m.split('_')[1][:1].upper()} "
                     f"{np.median(d(sc, m)):.2f} ({np.median(d(sc, m)) / paper[m][j] - 1:+.1%})"
                     for m in MODELS]  # fmt: skip
            print(f"{su}: {sc} median distances: {', '.join(cells)}")
    inside = [sum(abs(r["d"][f"{sc}/{m}/{su}"] / tab[m][j] - 1) <= 0.10
                  for sc, tab in (("straight", PAPER_TABLE2), ("turn", PAPER_TABLE4))
                  for m in MODELS for j, su in enumerate(SURFACES)) for r in rows]  # fmt: skip
    print(
        f"cells within +-10 %: median {np.median(inside):g} of 18 (min {min(inside)}, "
        f"max {max(inside)})"
    )


if __name__ == "__main__":
    main()
