"""The benchmark's normalised score, its statistics and ``python -m agents.benchmark`` (docs/benchmark.md,
items 2 and 4). The ceiling table is a fake here (a stand-in module ``agents.benchmark.ceiling``)
so that these tests do not depend on the ceiling's optimisation."""

import importlib.util
import json
import math
import shutil
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from abs_gym.errors import ConfigError
from abs_gym.params.vehicle import G
from agents.benchmark import score as S
from agents.benchmark import stats
from agents.benchmark.splits import cell_conditions, split_cells

ROOT = Path(__file__).resolve().parents[1]
PUBLISHED = ROOT / "agents" / "pretrained" / "ppo_slip_published"


# ---- the normalised score -------------------------------------------------------------------


def test_score_anchors_and_sign():
    assert S.normalised_score(30.0, 30.0, 25.0) == 0.0  # Bosch
    assert S.normalised_score(25.0, 30.0, 25.0) == 1.0  # the ceiling
    assert S.normalised_score(27.5, 30.0, 25.0) == pytest.approx(0.5)
    assert S.normalised_score(35.0, 30.0, 25.0) == pytest.approx(-1.0)  # worse than Bosch
    assert S.normalised_score(24.0, 30.0, 25.0) == pytest.approx(1.2)  # beats the "ceiling"
    assert S.ceiling_efficiency(50.0, 25.0) == 0.5


def test_score_undefined_cases_say_why():
    with pytest.raises(S.ScoreUndefined, match="no gap to normalise"):
        S.normalised_score(30.0, 30.0, 30.0 - S.MIN_GAP_M / 2)
    with pytest.raises(S.ScoreUndefined, match="longer than Bosch"):
        S.normalised_score(30.0, 30.0, 31.0)
    with pytest.raises(S.ScoreUndefined, match="braking distance"):
        S.normalised_score(math.nan, 30.0, 25.0)
    with pytest.raises(S.ScoreUndefined, match="ceiling distance"):
        S.normalised_score(30.0, 30.0, -1.0)
    f = S.score_fields(30.0, 30.0, 30.0)
    assert math.isnan(f["normalised_score"]) and "no gap" in f["score_note"]
    assert S.score_fields(24.0, 30.0, 25.0)["beats_ceiling"]
    assert not S.score_fields(25.0, 30.0, 25.0)["beats_ceiling"]
    assert issubclass(S.ScoreUndefined, ConfigError)


def test_missing_ceiling_module_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "agents.benchmark.ceiling", None)  # import fails
    with pytest.raises((ConfigError, ImportError)):
        S.ceiling_distance(split_cells("test_in")[0])


# ---- statistics -------------------------------------------------------------------------------

needs_rliable = pytest.mark.skipif(
    importlib.util.find_spec("rliable") is None,
    reason="the statistics need the optional extra abs_gym[benchmark] (rliable)",
)


@needs_rliable
def test_iqm_and_mean_by_hand():
    # 4 runs x 2 tasks; sorted values 0 0 0 1 2 3 10 100: IQM = mean of the middle four
    a = np.array([[0.0, 1.0], [0.0, 2.0], [0.0, 3.0], [10.0, 100.0]])
    assert stats.iqm(a) == pytest.approx((0 + 1 + 2 + 3) / 4)
    assert stats.mean(a) == pytest.approx(116 / 8)
    # 8 runs x 1 task, 1..8: middle four 3 4 5 6
    assert stats.iqm(np.arange(1.0, 9.0)[:, None]) == pytest.approx(4.5)


@needs_rliable
def test_probability_of_improvement_by_hand():
    y = np.zeros((1, 2))
    x = np.array([[1.0, 1.0], [-1.0, 1.0]])  # task 1: half the runs better, task 2: all
    assert stats.probability_of_improvement(x, y) == pytest.approx(0.75)
    assert stats._poi_fast(x, y) == pytest.approx(0.75)
    assert stats.probability_of_improvement(np.zeros((3, 2)), y) == 0.5  # ties
    x2 = np.array([[0.5, -0.2, 0.0], [0.1, 0.3, -1.0], [0.2, 0.0, 2.0]])
    assert stats._poi_fast(x2, np.zeros((1, 3))) == pytest.approx(
        stats.probability_of_improvement(x2, np.zeros((1, 3)))
    )


@needs_rliable
def test_stratified_bootstrap_intervals():
    rng = np.random.default_rng(1)
    a = rng.normal(0.5, 0.2, size=(10, 6))
    point, ci = stats.stratified_bootstrap(a, lambda s: np.array([np.mean(s)]), reps=1000)
    assert point[0] == pytest.approx(a.mean())
    assert ci[0, 0] < point[0] < ci[1, 0]
    # the mean's CI half-width ~ 1.96 sigma / sqrt(runs x tasks) (runs resampled per task)
    assert (ci[1, 0] - ci[0, 0]) / 2 == pytest.approx(1.96 * 0.2 / math.sqrt(60), rel=0.3)
    # tasks are not resampled: identical runs give a zero-width interval, however the tasks differ
    b = np.tile(np.array([[0.0, 1.0, 5.0]]), (5, 1))
    _, ci_b = stats.stratified_bootstrap(b, lambda s: np.array([np.mean(s)]), reps=200)
    assert ci_b[0, 0] == ci_b[1, 0] == pytest.approx(2.0)
    with pytest.raises(ConfigError, match="finite"):
        stats.stratified_bootstrap(np.array([[np.nan]]), np.mean)


@needs_rliable
def test_group_stats_on_synthetic_rows():
    rows = []
    vals = {"s0": [0.2, 0.4, -0.5], "s1": [0.3, 0.6, math.nan], "s2": [0.1, 0.5, 0.2]}
    for run, vs in vals.items():
        for i, v in enumerate(vs):
            rows.append({"policy": "p", "run": run, "split": "test_out", "cell": f"c{i}",
                         "normalised_score": v})  # fmt: skip
    g = stats.group_stats(rows, "p", "test_out", reps=300)
    assert g.runs == 3 and g.tasks == 2 and g.dropped_cells == ["c2"]
    kept = np.array([[0.2, 0.4], [0.3, 0.6], [0.1, 0.5]])
    assert g.mean == pytest.approx(kept.mean())
    assert g.iqm == pytest.approx(stats.iqm(kept))
    assert g.iqm_ci[0] <= g.iqm <= g.iqm_ci[1]
    assert g.p_improve_bosch == 1.0
    assert "fewer than 5" in g.note
    assert len(g.profile) == len(stats.PROFILE_TAUS)
    assert g.profile[0] == 1.0 and g.profile[-1] == 0.0  # every score > -1, none > 1.25


@needs_rliable
def test_profiles_of_more_groups_than_the_default_colour_cycle(tmp_path):
    """A leaderboard has 13 groups; the default colour cycle has ten colours."""
    rows = [
        {"policy": f"p{k}", "run": "r", "split": "test_in", "cell": f"c{i}",
         "normalised_score": 0.1 * k - 0.05 * i}
        for k in range(13) for i in range(3)
    ]  # fmt: skip
    st = [stats.group_stats(rows, f"p{k}", "test_in", reps=50) for k in range(13)]
    colours = stats.profile_colors([g.policy for g in st])
    assert len(set(colours.values())) == 13
    stats.plot_profiles(st, tmp_path / "p.png", title="test_in")
    head = (tmp_path / "p.png").read_bytes()[:26]
    assert head[25] == 3 and (tmp_path / "p.png").stat().st_size > 1000  # a palette PNG


# ---- the command ------------------------------------------------------------------------------


def _fake_ceiling(monkeypatch, skip: str | None = None):
    """A stand-in ceiling table: 0.9 x v0^2/(2 mu g), below every controller's stop."""
    mod = types.ModuleType("agents.benchmark.ceiling")

    def ceiling_distance(cell, table=None):
        if table is not None:
            return json.loads(Path(table).read_text())["cells"][cell.key]["ceiling_distance_m"]
        if skip and skip in cell.key:
            raise ConfigError(f"no ceiling for {cell.key}")
        c = cell_conditions(cell)
        v = c["speed_kmh"] / 3.6
        return 0.9 * v**2 / (2 * max(c["mu"]) * G)

    mod.ceiling_distance = ceiling_distance
    monkeypatch.setitem(sys.modules, "agents.benchmark.ceiling", mod)


def _sweep_folder(tmp_path: Path) -> Path:
    """A sweep-like folder: two run folders with final/ models and their training seeds."""
    root = tmp_path / "sweep"
    for seed in (0, 1):
        run = root / f"trial_{seed}" / "run"
        shutil.copytree(PUBLISHED, run / "final")
        (run / "final" / "config.yaml").unlink()
        (run / "config.yaml").write_text(f"seed: {seed}\n")
    return root


@needs_rliable
def test_command_writes_the_three_outputs(tmp_path, monkeypatch):
    from agents.benchmark.run import main

    _fake_ceiling(monkeypatch)
    out = tmp_path / "out"
    sweep = _sweep_folder(tmp_path)
    rc = main(["--policy", "no_abs", "--policy", "ideal_slip", "--policy", f"ppo={sweep}",
               "--split", "test_in,test_out",
               "--cells", "test_in:contact_mass/dry/straight,ford escort/contact_mass/dry",
               "--out", str(out)])  # fmt: skip
    assert rc == 0
    rows = json.loads((out / "benchmark.json").read_text())
    assert (out / "benchmark.md").exists() and (out / "stats.json").exists()
    described = json.loads((out / "cells.json").read_text())
    assert {d["vehicle_file"] for d in described} == {"bmw320i.yaml", "ford_escort.yaml"}
    assert (out / "profiles_test_in.png").stat().st_size > 1000
    cells = {(r["split"], r["cell"]) for r in rows}
    assert ("test_in", "contact_mass/dry/straight") in cells
    assert any(s == "test_out" for s, _ in cells)
    for r in rows:
        for k in ("policy", "split", "cell", "braking_distance_m", "ceiling_distance_m",
                  "normalised_score", "training_seed", "lateral_deviation_m",
                  "wheel_lock_time_s", "ceiling_efficiency"):  # fmt: skip
            assert k in r
    by = {}
    for r in rows:
        by.setdefault(r["policy"], []).append(r)
    assert set(by) == {"bosch", "ceiling", "no_abs", "ideal_slip", "ppo"}
    for r in by["bosch"]:  # the anchors
        assert r["normalised_score"] == 0.0
        assert r["braking_distance_m"] == r["bosch_distance_m"]
    for r in by["ceiling"]:
        assert r["normalised_score"] == 1.0 and r["ceiling_efficiency"] == 1.0
    for r in by["no_abs"]:  # locked wheels: longer than Bosch
        assert r["normalised_score"] < 0 and r["wheel_lock_time_s"] > 0.5
    assert {r["training_seed"] for r in by["ppo"]} == {0, 1}
    for r in rows:  # the score is the formula of the row's own distances
        d, db, dc = r["braking_distance_m"], r["bosch_distance_m"], r["ceiling_distance_m"]
        assert r["normalised_score"] == pytest.approx((db - d) / (db - dc))
        assert r["ceiling_efficiency"] == pytest.approx(dc / d)
    st = json.loads((out / "stats.json").read_text())
    ppo = next(g for g in st["test_in"] if g["policy"] == "ppo")
    assert ppo["runs"] == 2 and ppo["tasks"] == 1
    md = (out / "benchmark.md").read_text()
    assert "IQM" in md and "| ppo | 2 |" in md


def test_command_bad_input_is_a_clear_error(tmp_path, monkeypatch, capsys):
    from agents.benchmark.run import main

    _fake_ceiling(monkeypatch, skip="contact_mass/dry/straight")
    out = str(tmp_path / "o")
    assert main(["--policy", "bosch", "--split", "test_inn", "--out", out]) == 2
    assert "unknown split 'test_inn'" in capsys.readouterr().err
    assert main(["--policy", "bosh", "--out", out]) == 2
    assert "unknown policy 'bosh'" in capsys.readouterr().err
    assert main(["--policy", "bosch", "--cells", "no such cell", "--out", out]) == 2
    assert "matches no cell" in capsys.readouterr().err
    assert main(["--policy", f"bosch={PUBLISHED}", "--out", out]) == 2
    assert "other than a builtin" in capsys.readouterr().err
    assert main(["--policy", str(tmp_path), "--out", out]) == 2
    assert "no policy in" in capsys.readouterr().err
    rc = main(["--policy", "bosch", "--split", "test_in", "--cells", "contact_mass/dry/straight",
               "--out", out])  # fmt: skip
    assert rc == 2
    assert "no ceiling for cell 'test_in:contact_mass/dry/straight'" in capsys.readouterr().err
    assert not (tmp_path / "o" / "benchmark.json").exists()


def test_help_documents_the_policy_groups(capsys):
    from agents.benchmark.run import main

    with pytest.raises(SystemExit):
        main(["--help"])
    txt = capsys.readouterr().out
    assert "NAME=PATH" in txt and "ceiling" in txt and "test_out" in txt


@needs_rliable
def test_vectorised_bootstrap_matches_the_generic_one():
    from rliable import metrics

    rng = np.random.default_rng(3)
    a = rng.normal(0.3, 0.5, size=(6, 5))
    b = stats.bootstrap_samples(a, reps=300, seed=7)
    _, ci = stats.stratified_bootstrap(a, metrics.aggregate_iqm, reps=300, seed=7)
    assert stats.percentile_interval(stats._iqm_many(b)) == pytest.approx(ci[:, 0])
    y = np.zeros((1, 5))
    _, ci_p = stats.stratified_bootstrap(a, lambda s: stats._poi_fast(s, y), reps=300, seed=7)
    assert stats.percentile_interval(stats._poi_many(b, y)) == pytest.approx(ci_p[:, 0])


def test_command_reads_a_given_ceiling_table(tmp_path, monkeypatch):
    from agents.benchmark.run import main

    _fake_ceiling(monkeypatch)
    key = "test_in:contact_mass/dry/straight"
    table = tmp_path / "ceiling.json"
    table.write_text(json.dumps({"cells": {key: {"ceiling_distance_m": 20.0}}}))
    out = tmp_path / "out"
    rc = main(["--policy", "bosch", "--split", "test_in", "--cells", key,
               "--ceiling-table", str(table), "--out", str(out)])  # fmt: skip
    assert rc == 0
    rows = json.loads((out / "benchmark.json").read_text())
    assert {r["ceiling_distance_m"] for r in rows} == {20.0}


def test_command_without_rliable_writes_rows_and_says_why(tmp_path, monkeypatch, capsys):
    from agents.benchmark.run import main

    _fake_ceiling(monkeypatch)
    monkeypatch.setitem(sys.modules, "rliable", None)  # not installed
    out = tmp_path / "out"
    rc = main(["--policy", "bosch", "--split", "test_in", "--cells",
               "test_in:contact_mass/dry/straight", "--out", str(out)])  # fmt: skip
    assert rc == 0
    assert len(json.loads((out / "benchmark.json").read_text())) == 2  # bosch, ceiling
    assert not (out / "stats.json").exists()
    assert "abs_gym[benchmark]" in (out / "benchmark.md").read_text()
    assert "statistics skipped" in capsys.readouterr().out


def test_a_stop_shorter_than_the_ceiling_but_wider_than_its_bound_is_listed_apart():
    """In a turn the ceiling is the shortest stop within Bosch's lateral deviation: shorter and
    within it is a miss of the search (``beats_ceiling``), shorter but wider is not."""
    from agents.benchmark.run import Run, _row
    from agents.benchmark.splits import split_cells

    cell = next(c for c in split_cells("test_in") if c.label == "contact_mass/snow/turn")
    run = Run("p", 0, "p")
    ep = {"braking_distance_m": 80.0, "max_lateral_deviation_m": 6.0, "numerical_failure": False}
    wide = _row("p", run, cell, ep, 81.0, 93.0, lat_bound=5.1)
    assert wide["shorter_but_wider"] and not wide["beats_ceiling"]
    assert wide["normalised_score"] > 1.0 and wide["ceiling_lateral_bound_m"] == 5.1
    narrow = _row("p", run, cell, dict(ep, max_lateral_deviation_m=5.0), 81.0, 93.0, lat_bound=5.1)
    assert narrow["beats_ceiling"] and not narrow["shorter_but_wider"]
    longer = _row("p", run, cell, dict(ep, braking_distance_m=85.0), 81.0, 93.0, lat_bound=5.1)
    assert not longer["beats_ceiling"] and not longer["shorter_but_wider"]


def test_a_ray_sweep_folder_is_one_run_per_trial(tmp_path):
    """Tune keeps copies of a trial's run folder in checkpoint_NNNNNN/: they are not runs."""
    from agents.benchmark.run import parse_policy

    for trial in ("t0_seed0", "t1_seed1"):
        for where in ("run/best", "checkpoint_000003/best", "checkpoint_000004/run/best"):
            d = tmp_path / trial / where
            d.mkdir(parents=True)
            (d / "model.zip").write_bytes(b"")
    g = parse_policy(f"robust={tmp_path}", checkpoint="best")
    assert [Path(r.spec).relative_to(tmp_path).as_posix() for r in g.runs] == [
        "t0_seed0/run/best",
        "t1_seed1/run/best",
    ]
