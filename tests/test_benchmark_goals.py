"""The per-run goals of the benchmark report and the validation criterion "goals"."""

from __future__ import annotations

import math

import pytest

from agents.benchmark.goals import goals_markdown, run_goals
from agents.scores import LATERAL_GOAL_FLOOR, validation_scores


def _row(policy, run, cell, d, lat, score=0.5, split="test_in"):
    return {"policy": policy, "run": run, "training_seed": run, "split": split, "cell": cell,
            "braking_distance_m": d, "lateral_deviation_m": lat, "normalised_score": score}  # fmt: skip


def test_run_goals_counts_cells_and_lateral_ratios():
    rows = [
        _row("bosch", 0, "a/dry/straight", 26.0, 0.0, 0.0),
        _row("bosch", 0, "a/dry/turn", 27.0, 0.4, 0.0),
        _row("bosch", 0, "a/snow/turn", 93.0, 5.0, 0.0),
        _row("p", 0, "a/dry/straight", 25.0, 0.1, 0.6),
        _row("p", 0, "a/dry/turn", 27.5, 0.43, -0.2),  # longer; lateral 1.075 x: ok
        _row("p", 0, "a/snow/turn", 90.0, 5.6, 0.4),  # lateral 1.12 x: missed
        _row("p", 1, "a/dry/straight", 25.0, 0.1, 0.7),
        _row("p", 1, "a/dry/turn", 26.0, 0.2, 0.5),
        _row("p", 1, "a/snow/turn", 90.0, 5.0, 0.6),
    ]
    got = {d["run"]: d for d in run_goals(rows, "test_in")}
    assert got[0]["no_longer"] == 2 and got[0]["longer"] == ["a/dry/turn"]
    assert got[0]["turns"] == 2 and got[0]["lateral_ok"] == 1
    assert got[0]["lateral_max"] == pytest.approx(5.6 / 5.0)
    assert got[1]["no_longer"] == 3 and got[1]["lateral_ok"] == 2
    assert got[1]["iqm"] == pytest.approx(0.6)  # IQM of three scores: the middle one
    text = "\n".join(goals_markdown(rows, "test_in"))
    assert "| p | 0 | 2/3 | 1/2 (1.12) |" in text and "bosch |" not in text.split("|---|")[1]
    assert goals_markdown(rows, "test_out") == []


def test_validation_goals_criterion():
    def summ(pol, cells):
        return [{"policy": pol, "tyre_model": "cm", "surface": s, "manoeuvre": m,
                 "braking_distance_m": d, "max_lateral_deviation_m": lat}
                for (s, m), (d, lat) in cells.items()]  # fmt: skip

    bosch = summ("bosch", {("dry", "straight"): (26.0, 0.0), ("dry", "turn"): (27.0, 0.1),
                           ("snow", "turn"): (93.0, 5.0)})  # fmt: skip
    good = summ("p", {("dry", "straight"): (25.0, 0.0), ("dry", "turn"): (26.0, 0.27),
                      ("snow", "turn"): (90.0, 5.4)})  # fmt: skip
    sc = validation_scores(good, bosch)
    # the dry turn's 0.27 m is within 1.1 x the floor (0.25 m), not 2.7 x Bosch's 0.1 m
    assert sc["lateral_vs_bosch"]["cm/dry/turn"] == pytest.approx(0.27 / LATERAL_GOAL_FLOOR)
    assert sc["cells_missing_goals"] == 0
    assert sc["goals_score"] == pytest.approx(sc["distance_vs_bosch"])
    bad = summ("p", {("dry", "straight"): (26.5, 0.0), ("dry", "turn"): (26.0, 0.2),
                     ("snow", "turn"): (80.0, 6.0)})  # fmt: skip
    sb = validation_scores(bad, bosch)
    assert sb["cells_missing_goals"] == 2  # one longer, one wider
    assert sb["goals_score"] > sc["goals_score"] and not math.isnan(sb["goals_score"])
