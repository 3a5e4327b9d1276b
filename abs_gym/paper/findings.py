"""The study's qualitative findings, each with our number and whether it holds.

:func:`findings` reads the tables of :func:`abs_gym.paper.tables.tables` (row dicts) and returns
one row ``{"finding", "value", "holds"}`` per finding, in this order: per surface the turn and
straight distances, Table 3's brake-force pattern, the step test's order, per surface the
low-speed oscillation, per turn run the ABS's steerability and path keeping.
"""

from __future__ import annotations

from abs_gym.paper.reference import MODELS, PAPER_TABLE4, SURFACES


def findings(t: dict, surfaces) -> list:
    """The study's qualitative findings, each with our number and whether it holds."""
    rows = []
    for su in surfaces:
        rows += _distance_findings(t, su)
    rows += _brake_force_findings({r["model"]: r for r in t["table3"]})
    rows += _step_findings({r["model"]: r for r in t["step_test"]})
    for su in surfaces:
        rows += _oscillation_findings(t["low_speed_oscillation"], su)
    for r in t["abs_vs_no_abs"]:
        if r["scenario"] == "turn":
            rows += _abs_findings(r)
    return rows


def _paper_turn_margin(su: str) -> float:
    """The paper's turn penalty of the stretched string on ``su`` (Table 4)."""
    j = SURFACES.index(su)
    others = max(PAPER_TABLE4["modified_string"][j], PAPER_TABLE4["contact_mass"][j])
    return PAPER_TABLE4["stretched_string"][j] / others - 1


def _distance_findings(t: dict, su: str) -> list:
    """Turn: the stretched string brakes longest, the other two agree; straight: all agree."""
    t2 = {r["model"]: r for r in t["table2"]}
    t4 = {r["model"]: r for r in t["table4"]}
    d4 = {mo: t4[mo][f"{su}_m"] for mo in MODELS}
    others = max(d4["modified_string"], d4["contact_mass"])
    margin = d4["stretched_string"] / others - 1.0
    ms_cm = abs(d4["modified_string"] / d4["contact_mass"] - 1.0)
    d2 = [t2[mo][f"{su}_m"] for mo in MODELS]
    spread = max(d2) / min(d2) - 1.0
    return [
        {
            "finding": f"turn {su}: stretched string brakes longest (paper: "
            f"{_paper_turn_margin(su):+.1%})",
            "value": round(margin, 4),
            "holds": bool(margin > 0.02),
        },
        {
            "finding": f"turn {su}: modified string and contact mass within 2 %",
            "value": round(ms_cm, 4),
            "holds": bool(ms_cm < 0.02),
        },
        {
            "finding": f"straight {su}: models within 5 %",
            "value": round(spread, 4),
            "holds": bool(spread < 0.05),
        },
    ]


def _brake_force_findings(t3: dict) -> list:
    """Table 3: outer front > inner front, rears < fronts, the stretched string's lowest fronts."""
    ok_outer = all(t3[mo]["FR_N"] > t3[mo]["FL_N"] for mo in MODELS)
    ok_rear = all(
        max(t3[mo]["RL_N"], t3[mo]["RR_N"]) < min(t3[mo]["FL_N"], t3[mo]["FR_N"]) for mo in MODELS
    )
    rear_gap = min(
        min(t3[mo]["FL_N"], t3[mo]["FR_N"]) - max(t3[mo]["RL_N"], t3[mo]["RR_N"]) for mo in MODELS
    )
    ss_front = t3["stretched_string"]["FL_N"] + t3["stretched_string"]["FR_N"]
    other_front = min(t3[mo]["FL_N"] + t3[mo]["FR_N"] for mo in MODELS[1:])
    return [
        {
            "finding": "Table 3: outer front (FR) > inner front (FL), every model",
            "value": round(min(t3[mo]["FR_N"] - t3[mo]["FL_N"] for mo in MODELS), 1),
            "holds": bool(ok_outer),
        },
        {
            "finding": "Table 3: rears < fronts, every model",
            "value": round(rear_gap, 1),
            "holds": bool(ok_rear),
        },
        {
            "finding": "Table 3: stretched string lowest front brake force (FL + FR)",
            "value": round(ss_front - other_front, 1),
            "holds": bool(ss_front < other_front),
        },
    ]


def _step_findings(st: dict) -> list:
    """The step test: settling time and decay ratio in the order CM < MS < SS."""
    rows = []
    for key, what in (("settling_time_s", "settling time"), ("decay_ratio", "decay ratio")):
        order = st["contact_mass"][key] < st["modified_string"][key] < st["stretched_string"][key]
        rows.append(
            {
                "finding": f"step test: {what} contact mass < modified string < stretched string",
                "value": "SS/MS/CM " + "/".join(f"{st[mo][key]:.3f}" for mo in MODELS),
                "holds": bool(order),
            }
        )
    return rows


def _oscillation_findings(osc: list, su: str) -> list:
    """Straight stop on ``su``: the stretched string oscillates more at low speed."""
    sel = {r["model"]: r for r in osc if r["scenario"] == "straight" and r["surface"] == su}
    if len(sel) < 3:
        return []
    rows = []
    for key, what, fmt, versus in (
        ("pos_slip_excursions_2_5mps", "low-speed positive-slip excursions", "{}", "others"),
        ("max_pos_slip_2_5mps", "largest positive slip at 2-5 m/s", "{:.3f}", "contact mass"),
        ("wheel_speed_fluct_2_5mps", "wheel-speed fluctuation about the vehicle speed at "
         "2-5 m/s (std, m/s)", "{:.3f}", "contact mass"),
    ):  # fmt: skip
        ss = sel["stretched_string"][key]
        if versus == "others":
            ref = max(sel[mo][key] for mo in MODELS[1:])
        else:
            ref = sel["contact_mass"][key]
        rows.append(
            {
                "finding": f"straight {su}: {what}, stretched string > {versus}",
                "value": "SS/MS/CM " + "/".join(fmt.format(sel[mo][key]) for mo in MODELS),
                "holds": bool(ss > ref),
            }
        )
    return rows


def _abs_findings(r: dict) -> list:
    """One turn run: ABS keeps the car steerable and on its path (versus locked wheels)."""
    return [
        {
            "finding": f"turn {r['surface']} {r['model']}: ABS keeps the car steerable "
            "(heading change with ABS larger than without)",
            "value": f"ABS {r['abs_heading_change_deg']} / no ABS {r['no_abs_heading_change_deg']} deg",
            "holds": bool(abs(r["abs_heading_change_deg"]) > abs(r["no_abs_heading_change_deg"])),
        },
        {
            "finding": f"turn {r['surface']} {r['model']}: ABS keeps the car on its path "
            "(max lateral deviation from the brake-point circle with ABS < half of without)",
            "value": f"ABS {r['abs_max_lat_dev_m']} / no ABS {r['no_abs_max_lat_dev_m']} m",
            "holds": bool(r["abs_max_lat_dev_m"] < 0.5 * r["no_abs_max_lat_dev_m"]),
        },
    ]
