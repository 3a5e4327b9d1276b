"""The benchmark's ceiling (agents.benchmark.ceiling): the shipped table against the
controllers it must beat, replay of stored schedules, physics bounds, bad input, the search."""

from __future__ import annotations

import json
import math

import pytest

from abs_gym.errors import ConfigError
from agents.benchmark import ceiling as C
from agents.benchmark.splits import split_cells
from agents.scores import ceiling_efficiency, friction_limit_ratio, metric, summarise

CELLS = {c.key: c for c in split_cells("test_in")}
#: the cells the fast test runs every controller on (one per surface; turns and straights)
FAST_KEYS = (
    "test_in:stretched_string/dry/turn",
    "test_in:contact_mass/wet/straight",
)


@pytest.fixture(scope="module")
def table():
    return C.load_ceiling_table()


def _controller_distances(cell) -> dict[str, dict]:
    runs = C.reference_runs(cell, C.REFERENCE_POLICIES)
    return {k: v["row"] for k, v in runs.items()}


def test_table_has_every_test_in_cell(table):
    for key, cell in CELLS.items():
        e = C.ceiling_entry(cell, table)
        assert e["cell"] == key
        assert e["plant_id"] == "abs_gym/AbsBraking-v2"
        assert e["below_all_references"] is True
        assert e["evaluations"] >= e["config"]["budget"] * 0.9
        assert set(e["references"]) >= {"bosch", "ideal_slip", "no_abs", "pretrained"}
        assert math.isfinite(e["wall_s"]) and e["cpu_s"] > 0


def test_table_physics(table):
    """Each ceiling is shorter than every stored controller's stop, longer than 0.8 x the
    point-mass friction limit v0^2/(2 mu g) on the flat road, and its lateral deviation is
    within its bound (Bosch's, at least 5 cm)."""
    for key in CELLS:
        e = table["cells"][key]
        d = e["ceiling_distance_m"]
        for name, r in e["references"].items():
            assert d <= r["braking_distance_m"], (key, name)
        assert d < e["references"]["bosch"]["braking_distance_m"]
        ideal = e["initial_speed_mps"] ** 2 / (2 * e["mu_peak"] * 9.81)
        assert ideal == pytest.approx(e["ideal_distance_m"], rel=1e-2)
        assert d > 0.8 * ideal, key
        assert e["max_lateral_deviation_m"] <= e["lateral_bound_m"]
        bosch_lat = e["references"]["bosch"]["max_lateral_deviation_m"]
        assert e["lateral_bound_m"] == pytest.approx(max(bosch_lat, C.LAT_FLOOR_M))
        assert e["wheel_lock_time_s"] < 0.1


@pytest.mark.parametrize("key", FAST_KEYS)
def test_ceiling_beats_the_controllers_live(table, key):
    """The controllers run now (Bosch, oracle, no ABS, the shipped policy) are no shorter than
    the table's ceiling, and match the distances stored with it."""
    d = C.ceiling_distance(key, table)
    rows = _controller_distances(CELLS[key])
    for name, row in rows.items():
        assert d <= row["braking_distance_m"], (name, row["braking_distance_m"], d)
        stored = table["cells"][key]["references"][name]["braking_distance_m"]
        assert row["braking_distance_m"] == pytest.approx(stored, abs=1e-6)


def test_refresh_references_of_a_current_entry(table):
    """Re-running the references of an entry computed with the current reference runs changes
    nothing but the mark; a schedule that no longer stops as stored is refused."""
    key = "test_in:modified_string/dry/straight"
    e = table["cells"][key]
    r = C.refresh_references(e)
    assert r["references"] == e["references"]
    assert r["lateral_bound_m"] == e["lateral_bound_m"] and r["references_refreshed"]
    bad = json.loads(json.dumps(e))
    bad["ceiling_distance_m"] += 0.5
    with pytest.raises(ConfigError, match="no longer gives the stored distance"):
        C.refresh_references(bad)


@pytest.mark.slow
def test_ceiling_beats_the_controllers_in_every_test_in_cell(table):
    for key, cell in CELLS.items():
        d = C.ceiling_distance(cell, table)
        for name, row in _controller_distances(cell).items():
            assert d <= row["braking_distance_m"], (key, name, row["braking_distance_m"], d)


def test_every_entry_is_a_ceiling(table):
    """Every entry of the shipped table (test_in and test_out): shorter than each reference
    controller stored with it, within its lateral bound, with a schedule of the right shape."""
    assert len(table["cells"]) >= len(CELLS)
    for key, e in table["cells"].items():
        assert e["below_all_references"] is True, key
        assert set(e["references"]) >= {"bosch", "ideal_slip", "no_abs", "pretrained"}, key
        for name, r in e["references"].items():
            assert e["ceiling_distance_m"] <= r["braking_distance_m"], (key, name)
        assert e["max_lateral_deviation_m"] <= e["lateral_bound_m"], key
        k = e["config"]["knots"]
        assert len(e["schedule"]["slip_targets"]) == 4, key
        assert all(len(w) == k for w in e["schedule"]["slip_targets"]), key
        assert C.ceiling_distance(key, table) == e["ceiling_distance_m"]


@pytest.mark.parametrize(
    "key",
    [
        "test_in:modified_string/dry/straight",
        "test_in:stretched_string/wet/turn",
        "test_out:contact_mass/split_mu",
        "test_out:modified_string/dry/straight/inlet_stuck FR",
    ],
)
def test_replay_reproduces_the_stored_distance(table, key):
    e = table["cells"][key]
    r = C.replay(e)
    assert not r["numerical_failure"] and r["stopped"]
    assert r["braking_distance_m"] == pytest.approx(e["ceiling_distance_m"], abs=1e-9)
    assert r["max_lateral_deviation_m"] == pytest.approx(e["max_lateral_deviation_m"], abs=1e-9)


def test_replay_of_another_schedule_differs(table):
    """The replay really runs the schedule: every target scaled by 0.5 stops longer."""
    e = json.loads(json.dumps(table["cells"]["test_in:modified_string/dry/straight"]))
    e["schedule"]["slip_targets"] = [[0.5 * v for v in w] for w in e["schedule"]["slip_targets"]]
    assert C.replay(e)["braking_distance_m"] > e["ceiling_distance_m"] + 0.2


def test_bad_input(table, tmp_path):
    with pytest.raises(ConfigError, match="unknown cell"):
        C.ceiling_distance(C.cell_of_key("test_in:no_such/dry/straight"))
    with pytest.raises(ConfigError, match="split:label"):
        C.cell_of_key("dry")
    missing = {"version": 1, "cells": {}}
    with pytest.raises(ConfigError, match=r"no entry for cell 'test_in:contact_mass/dry/turn'.*"
                       r"python -m agents.benchmark.ceiling --split test_in --cells "
                       r"contact_mass/dry/turn"):  # fmt: skip
        C.ceiling_distance("test_in:contact_mass/dry/turn", missing)
    above = {"cells": {"test_in:x": {"ceiling_distance_m": 30.0, "below_all_references": False,
                                     "references": {"bosch": {"braking_distance_m": 29.0}}}}}  # fmt: skip
    with pytest.raises(ConfigError, match="longer than bosch 29.000 m: not a ceiling"):
        C.ceiling_distance("test_in:x", above)
    with pytest.raises(ConfigError, match="no ceiling table"):
        C.load_ceiling_table(tmp_path / "none.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    with pytest.raises(ConfigError, match="not valid JSON"):
        C.load_ceiling_table(bad)
    for kw in (
        {"budget": -1},
        {"budget": 1.5},
        {"knots": 1},
        {"popsize": True},
        {"sigma0": math.nan},
    ):
        with pytest.raises(ConfigError, match="ceiling"):
            C.CeilingConfig(**kw)
    with pytest.raises(ConfigError, match="BenchCell"):
        C.compute_ceiling("test_in:contact_mass/dry/turn")
    with pytest.raises(ConfigError, match="no cells nope"):
        C.main(["--split", "test_in", "--cells", "nope", "--table", str(tmp_path / "t.json")])
    with pytest.raises(ConfigError, match="budget"):
        C.main(["--split", "test_in", "--budget", "-5", "--table", str(tmp_path / "t.json")])
    with pytest.raises(
        ConfigError, match="'test_out:tyre 205/60R15/x'.*--cells 'tyre 205/60R15/x'"
    ):
        C.ceiling_distance("test_out:tyre 205/60R15/x", missing)
    with pytest.raises(ConfigError, match="unknown split"):
        C.main(["--split", "validation", "--table", str(tmp_path / "t.json")])


def test_efficiencies():
    assert ceiling_efficiency(30.0, 24.0) == pytest.approx(0.8)
    assert ceiling_efficiency(24.0, 24.0) == 1.0
    for bad in ((0.0, 24.0), (30.0, -1.0), (math.nan, 24.0), ("x", 24.0)):
        with pytest.raises(ConfigError, match="ceiling_efficiency"):
            ceiling_efficiency(*bad)
    assert friction_limit_ratio(25.0, 22.5) == pytest.approx(0.9)
    assert math.isnan(friction_limit_ratio(0.0, 22.5))
    # rows written before the rename (abs_efficiency) are still summarised
    old = {"abs_efficiency": 0.9, "braking_distance_m": 25.0}
    assert metric(old, "friction_limit_ratio") == 0.9
    with pytest.raises(KeyError):
        metric(old, "stopping_time_s")


def test_old_rows_summarise(table):
    row = {
        "policy": "bosch",
        "tyre_model": "contact_mass",
        "surface": "dry",
        "manoeuvre": "straight",
        "braking_distance_m": 25.0,
        "ideal_distance_m": 22.5,
        "abs_efficiency": 0.9,
        "stopping_time_s": 2.6,
        "max_lateral_deviation_m": 0.0,
        "final_heading_error_rad": 0.0,
        "wheel_lock_time_s": 0.0,
        "mean_return": -1.1,
        "numerical_failure": False,
    }
    s = summarise([row])[0]
    assert s["friction_limit_ratio"] == pytest.approx(0.9)


def test_search_improves_over_its_start():
    """A tiny budget (3 generations of 8) on one cell: the result is feasible, shorter than its
    start (the oracle's schedule) and deterministic."""
    pytest.importorskip("cma")
    cell = CELLS["test_in:contact_mass/dry/straight"]
    cfg = C.CeilingConfig(budget=24, popsize=8, warm_start=(), restarts=0, knots=3)
    e = C.compute_ceiling(cell, cfg, references=("bosch",), require_below=False)
    start = e["warm_starts"]["oracle_schedule"]["distance_m"]
    assert e["ceiling_distance_m"] < start
    assert e["evaluations"] == 25 and e["warm_start_evaluations"] == 1
    assert e["max_lateral_deviation_m"] <= e["lateral_bound_m"]
    again = C.compute_ceiling(cell, cfg, references=("bosch",), require_below=False)
    assert again["ceiling_distance_m"] == e["ceiling_distance_m"]
    assert again["schedule"] == e["schedule"]


def test_table_records_no_machine_paths(table):
    """The table's records name the package's config files as configs/<folder>/<file>, not the
    absolute path of the checkout that computed them."""
    text = json.dumps(table)
    assert '"/' not in text and ":\\\\" not in text
    assert C._portable_path("/any/checkout/configs/vehicle/ford_escort.yaml") == (
        "configs/vehicle/ford_escort.yaml"
    )
    assert C._portable_path("dry") == "dry"
