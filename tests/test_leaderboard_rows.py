"""The leaderboard's deterministic rows (docs/benchmark.md, "Leaderboard"): the builtins and the
shipped policies are one run each, so a fresh clone's ``python -m agents.benchmark`` must give
their published rows again. ``docs/results/leaderboard/deterministic_rows.json`` holds them, as
written from the leaderboard's benchmark output (``python -m studies.leaderboard OUT
--deterministic-rows docs/results/leaderboard/deterministic_rows.json``); these tests re-run some
of its cells (all of them: slow) and check that the README's table is the one of those rows."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
ROWS = ROOT / "docs" / "results" / "leaderboard" / "deterministic_rows.json"
POLICIES = {
    "bosch": "bosch",
    "no_abs": "no_abs",
    "ideal_slip": "ideal_slip",
    "ppo_slip_published": str(ROOT / "agents" / "pretrained" / "ppo_slip_published"),
    "ppo_slip_robust": str(ROOT / "agents" / "pretrained" / "ppo_slip_robust"),
}
#: the distances' tolerance: the builtins repeat to 1e-12, a learned policy's closed loop on a
#: rough road with tone rings to ~2e-5 (a process's compiled round-off, FMA contraction, differs
#: by an ulp with the order its kernels were compiled in; the ABS cycles amplify it). The
#: leaderboard shows two decimals of a score; 1e-4 of a distance is 4 mm of a 40 m stop.
REL = 1e-4
#: one cell of each kind the default suite can afford (the rest: the slow test)
FAST_CELLS = ("test_in:contact_mass/wet/turn", "test_out:ford escort/contact_mass/dry/straight")


@pytest.fixture(scope="module")
def stored():
    rows = json.loads(ROWS.read_text())
    return {(r["policy"], r["split"] + ":" + r["cell"]): r for r in rows}


def _rerun(tmp_path, cells):
    from agents.benchmark.run import main

    out = tmp_path / "out"
    args = []
    for p in POLICIES.values():
        args += ["--policy", p]
    args += ["--split", "test_in,test_out", "--cells", ",".join(cells), "--out", str(out)]
    assert main(args) == 0
    return json.loads((out / "benchmark.json").read_text())


def _check(rows, stored):
    seen = 0
    for r in rows:
        key = (r["policy"], r["split"] + ":" + r["cell"])
        if r["policy"] == "ceiling":
            continue
        ref = stored[key]
        for f in ("braking_distance_m", "lateral_deviation_m", "ceiling_distance_m"):
            assert r[f] == pytest.approx(ref[f], rel=REL, abs=1e-6), (key, f, r[f], ref[f])
        if ref["normalised_score"] is None:
            assert r["normalised_score"] is None or np.isnan(r["normalised_score"])
        else:
            assert r["normalised_score"] == pytest.approx(ref["normalised_score"], abs=1e-3)
        seen += 1
    return seen


def test_the_stored_rows_cover_every_cell_for_each_deterministic_policy(stored):
    from agents.benchmark.splits import split_cells

    keys = {c.key for s in ("test_in", "test_out") for c in split_cells(s)}
    for name in POLICIES:
        assert {k for p, k in stored if p == name} == keys, name


@pytest.mark.parametrize("cell", FAST_CELLS)
def test_a_fresh_run_gives_the_published_rows(tmp_path, stored, cell):
    assert _check(_rerun(tmp_path, [cell]), stored) == len(POLICIES)


@pytest.mark.slow
def test_a_fresh_run_gives_the_published_rows_in_every_cell(tmp_path, stored):
    from agents.benchmark.splits import split_cells

    keys = [c.key for s in ("test_in", "test_out") for c in split_cells(s)]
    assert _check(_rerun(tmp_path, keys), stored) == len(POLICIES) * len(keys)


def _iqm(x):
    x = np.sort(np.asarray(x, float))
    q = len(x) // 4
    return float(np.mean(x[q : len(x) - q]))


def test_the_readme_table_is_the_one_of_the_stored_rows(stored):
    """The README's IQM of each deterministic policy is the IQM of its stored per-cell scores
    (one run: the IQM over the cells; rliable trims the same way, 25 % each side)."""
    text = (ROOT / "README.md").read_text()
    for name in ("no_abs", "ideal_slip", "ppo_slip_published", "ppo_slip_robust"):
        m = re.search(rf"^\| {name} \| 1 \| (-?[\d.]+) \[[^]]*\] \| (-?[\d.]+) \[", text, re.M)
        assert m, f"README leaderboard has no row for {name}"
        for split, shown in zip(("test_in", "test_out"), m.groups(), strict=True):
            s = [
                r["normalised_score"]
                for (p, k), r in stored.items()
                if p == name and k.startswith(split + ":") and r["normalised_score"] is not None
            ]
            assert float(shown) == pytest.approx(_iqm(s), abs=0.006), (name, split)


def test_no_published_row_is_shorter_than_its_ceiling(stored):
    """The ceiling is no longer than any one-run controller in any cell of the leaderboard,
    unless that controller leaves the lateral bound the ceiling was searched under (the
    benchmark's ``shorter_but_wider``; the learned groups' rows: ``beats_ceiling`` in the
    benchmark's own output). One such row: the shipped robust policy in the stretched string's
    high-speed mu jump, 0.9 m shorter than the ceiling and 1.6 m off the straight line."""
    from agents.benchmark.score import ceiling_lateral_bound
    from agents.benchmark.splits import split_cells

    cells = {c.key: c for s in ("test_in", "test_out") for c in split_cells(s)}
    wider = []
    for (p, k), r in stored.items():
        if r["ceiling_distance_m"] > r["braking_distance_m"]:
            assert r["lateral_deviation_m"] > ceiling_lateral_bound(cells[k]), (p, k)
            wider.append((p, k))
    assert wider == [
        ("ppo_slip_robust", "test_out:stretched_string/mu_jump_high_low/jump_hl_high_speed")
    ]
