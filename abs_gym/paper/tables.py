"""The study's result tables (lists of row dicts, keys = CSV columns) and their files."""

from __future__ import annotations

import csv
import math
from pathlib import Path

from abs_gym.paper.findings import findings
from abs_gym.paper.metrics import low_speed_oscillation, step_decay
from abs_gym.paper.reference import (
    MODELS,
    PAPER_TABLE2,
    PAPER_TABLE3,
    PAPER_TABLE4,
    SURFACES,
    WHEELS,
)


def _rel(ours: float, ref: float) -> float:
    return (ours - ref) / ref


def tables(study: dict) -> dict:
    """The result tables as lists of row dicts (keys = CSV columns)."""
    runs = study["runs"]
    surfaces = [s for s in SURFACES if ("straight", MODELS[0], s, True) in runs]
    out: dict = {}
    out["table2"] = _distance_table(runs, surfaces, "straight", PAPER_TABLE2)
    out["table4"] = _distance_table(runs, surfaces, "turn", PAPER_TABLE4)
    out["table3"] = _brake_force_table(runs)
    out["abs_vs_no_abs"] = _abs_vs_no_abs_table(runs, surfaces)
    out["step_test"] = _step_test_table(study)
    out["low_speed_oscillation"] = _low_speed_oscillation_table(runs, surfaces)
    out["findings"] = findings(out, surfaces)
    return out


def _distance_table(runs: dict, surfaces, scen: str, paper: dict) -> list:
    """Table 2 (``straight``) or 4 (``turn``): braking distance with ABS, ours and the paper's."""
    rows = []
    for mo in MODELS:
        row = {"model": mo}
        for su in surfaces:
            j = SURFACES.index(su)
            d = runs[(scen, mo, su, True)].metrics["braking_distance_m"]
            row[f"{su}_m"] = round(d, 2)
            row[f"{su}_paper_m"] = paper[mo][j]
            row[f"{su}_rel"] = round(_rel(d, paper[mo][j]), 4)
        rows.append(row)
    return rows


def _brake_force_table(runs: dict) -> list:
    """Table 3: average brake force per wheel in the dry turn, ours and the paper's."""
    rows = []
    for mo in MODELS:
        m = runs[("turn", mo, "dry", True)].metrics
        f = [m[f"avg_brake_force_{w}_N"] for w in WHEELS]
        tot = sum(f)
        ptot = sum(PAPER_TABLE3[mo])
        row = {"model": mo}
        for w, fw, pw in zip(WHEELS, f, PAPER_TABLE3[mo], strict=True):
            row[f"{w}_N"] = round(fw, 1)
            row[f"{w}_paper_N"] = pw
            row[f"{w}_rel"] = round(_rel(fw, pw), 4)
            row[f"{w}_share"] = round(fw / tot, 4)
            row[f"{w}_paper_share"] = round(pw / ptot, 4)
        rows.append(row)
    return rows


def _abs_vs_no_abs_table(runs: dict, surfaces) -> list:
    """Distance, lateral deviation and heading change with and without ABS."""
    rows = []
    for scen in ("straight", "turn"):
        for su in surfaces:
            for mo in MODELS:
                if (scen, mo, su, False) not in runs:
                    continue
                a = runs[(scen, mo, su, True)].metrics
                n = runs[(scen, mo, su, False)].metrics
                rows.append(
                    {
                        "scenario": scen,
                        "surface": su,
                        "model": mo,
                        "abs_distance_m": round(a["braking_distance_m"], 2),
                        "no_abs_distance_m": round(n["braking_distance_m"], 2),
                        "abs_max_lat_dev_m": round(a["max_lateral_deviation_m"], 2),
                        "no_abs_max_lat_dev_m": round(n["max_lateral_deviation_m"], 2),
                        "abs_heading_change_deg": round(math.degrees(a["heading_change_rad"]), 1),
                        "no_abs_heading_change_deg": round(
                            math.degrees(n["heading_change_rad"]), 1
                        ),
                    }
                )
    return rows


def _step_test_table(study: dict) -> list:
    """The step test: mean settling time and decay ratio per tyre model."""
    st = study["step_setup"]
    t0 = st["t_steps"]
    rows = []
    for mo in MODELS:
        r = study["step"][mo]
        ts, ratio, s_list, _ = step_decay(
            r.traces, st["n_steps"], st["t_pulse"], st["step_period"], t0
        )
        rows.append(
            {
                "model": mo,
                "settling_time_s": round(ts, 4),
                "decay_ratio": round(ratio, 4),
                "steps_evaluated": len(s_list),
            }
        )
    return rows


def _low_speed_oscillation_table(runs: dict, surfaces) -> list:
    """Positive-slip excursions at 2-5 m/s of every ABS run that kept its traces."""
    rows = []
    for scen in ("straight", "turn"):
        for su in surfaces:
            for mo in MODELS:
                res = runs[(scen, mo, su, True)]
                if not res.traces:
                    continue
                osc = low_speed_oscillation(res.traces, res.scenario.t_brake)
                rows.append(
                    {
                        "scenario": scen,
                        "surface": su,
                        "model": mo,
                        "pos_slip_excursions_2_5mps": osc["pos_slip_excursions"],
                        "max_pos_slip_2_5mps": round(osc["max_pos_slip"], 4),
                        "wheel_speed_fluct_2_5mps": round(osc["speed_fluctuation"], 4),
                        "stopping_time_s": round(res.metrics["stopping_time_s"], 3),
                    }
                )
    return rows


# ---- files --------------------------------------------------------------------------------------


def _write_csv(path: Path, rows: list) -> None:
    if not rows:
        return
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def _fmt(v) -> str:
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return f"{v:.4g}" if abs(v) < 1e4 else f"{v:.0f}"
    return str(v)


def _md_table(rows: list, rel_pct: bool = True) -> str:
    if not rows:
        return "(no rows)\n"
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for r in rows:
        cells = []
        for k in keys:
            v = r[k]
            if rel_pct and k.endswith("_rel") and isinstance(v, float):
                cells.append(f"{100 * v:+.1f} %")
            else:
                cells.append(_fmt(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


TITLES = {
    "table2": "Table 2: braking distance, straight line, 70 km/h, ABS [m]",
    "table4": "Table 4: braking distance while cornering, 70 km/h, ABS [m]",
    "table3": "Table 3: average brake force per wheel, cornering, dry, ABS [N] "
    "(time average of -Fx over the braking phase; share = fraction of the four-wheel sum)",
    "abs_vs_no_abs": "ABS versus no ABS (locked wheels)",
    "step_test": "Step-pressure test, 34 km/h, dry, front-left longitudinal force: mean "
    "settling time (10 % band) and decay ratio after each pulse",
    "low_speed_oscillation": "Low-speed oscillation: positive-slip excursions (kappa > +0.01) of "
    "the front wheels at 2-5 m/s",
    "findings": "The study's findings",
}


def write_tables(tabs: dict, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    parts = []
    for name, rows in tabs.items():
        _write_csv(out / f"{name}.csv", rows)
        md = f"### {TITLES.get(name, name)}\n\n" + _md_table(rows)
        (out / f"{name}.md").write_text(md)
        parts.append(md)
    (out / "tables.md").write_text("\n".join(parts))
