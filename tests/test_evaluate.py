"""agents.evaluate: the benchmark suite, the score tables' schema, the CLI's JSON, the Bosch rows
equal to the closed-loop simulator, and the shipped pretrained policy."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

import abs_gym
from abs_gym.errors import ConfigError
from agents import evaluate as ev

ROOT = Path(__file__).resolve().parents[1]
PRETRAINED = ROOT / "agents" / "pretrained"
REQUIRED = (
    "policy",
    "tyre_model",
    "surface",
    "manoeuvre",
    "braking_distance_m",
    "ideal_distance_m",
    "max_lateral_deviation_m",
    "mean_return",
)


def test_suite_is_the_full_fixed_grid():
    suite = ev.benchmark_suite(episodes=2)
    assert len(suite) == 3 * 3 * 2 * 2
    assert {c.tyre_model for c in suite} == set(ev.TYRE_MODELS)
    assert {c.surface for c in suite} == {"dry", "wet", "snow"}
    assert {c.manoeuvre for c in suite} == {"straight", "turn"}
    assert sorted({c.seed for c in suite}) == [1000, 1001]
    assert suite == ev.benchmark_suite(episodes=2)  # fixed
    with pytest.raises(ConfigError, match="valid"):
        ev.benchmark_suite(surfaces=["ice"])
    with pytest.raises(ConfigError, match="no_abs"):
        ev.resolve_policy("no-abs")


def _fake_rows():
    rows = []
    for pol, d in (("learned", 30.0), ("bosch", 32.0)):
        for man in ("straight", "turn"):
            for seed, dd in ((0, -1.0), (1, 1.0)):
                r = {k: 0.0 for k in ev.ROW_FIELDS}
                r.update(
                    policy=pol,
                    tyre_model="contact_mass",
                    surface="dry",
                    manoeuvre=man,
                    seed=seed,
                    braking_distance_m=d + dd,
                    ideal_distance_m=24.0,
                    friction_limit_ratio=24.0 / (d + dd),
                    final_heading_error_rad=math.radians(2.0),
                    numerical_failure=False,
                )
                rows.append(r)
    return rows


def test_score_table_schema(tmp_path):
    rows = _fake_rows()
    summ = ev.summarise(rows)
    assert len(summ) == 4
    s = next(r for r in summ if r["policy"] == "learned" and r["manoeuvre"] == "straight")
    assert s["braking_distance_m"] == pytest.approx(30.0)
    assert s["braking_distance_m_std"] == pytest.approx(1.0)
    assert s["episodes"] == 2
    table = ev.score_table(rows)
    head = table.splitlines()[0]
    for name, *_ in ev.SCORE_COLUMNS:
        assert name in head
    assert "30.00 ± 1.00" in table
    lines = [ln for ln in table.splitlines()[2:]]
    assert len(lines) == 4
    straight = next(ln for ln in lines if "straight | learned" in ln)
    assert straight.split("|")[8].strip() == "-"  # lateral deviation: turn only
    turn = next(ln for ln in lines if "turn | learned" in ln)
    assert turn.split("|")[9].strip() == "2.0"  # heading error in degrees
    ev.write_scores(rows, tmp_path / "scores")
    data = json.loads((tmp_path / "scores.json").read_text())
    assert len(data) == len(rows) and all(k in data[0] for k in REQUIRED)
    with open(tmp_path / "scores.csv") as f:
        csv_rows = list(csv.DictReader(f))
    assert len(csv_rows) == 4
    for k in (*ev.METRICS, "mean_return"):
        assert k in csv_rows[0] and k + "_std" in csv_rows[0]
    md = (tmp_path / "scores.md").read_text()
    assert "### contact_mass" in md and "### side by side" in md
    ev.plot_scores(rows, tmp_path / "bars.png")
    assert (tmp_path / "bars.png").stat().st_size > 1000


def test_cli_json_rows(tmp_path):
    out = tmp_path / "no_abs.json"
    rc = ev.main(
        [
            "--policy",
            "no_abs",
            "--episodes",
            "1",
            "--tyre-models",
            "stretched_string",
            "--surfaces",
            "dry",
            "--manoeuvres",
            "straight,turn",
            "--json",
            str(out),
        ]
    )
    assert rc == 0
    rows = json.loads(out.read_text())
    assert len(rows) == 2
    for r in rows:
        for k in REQUIRED:
            assert k in r
        assert r["policy"] == "no_abs"
        assert r["braking_distance_m"] > r["ideal_distance_m"] > 0
        assert r["wheel_lock_time_s"] > 0.5  # the wheels lock
    turn = next(r for r in rows if r["manoeuvre"] == "turn")
    assert turn["max_lateral_deviation_m"] > 1.0  # a locked car does not follow the arc


@pytest.mark.parametrize("manoeuvre", ["straight", "turn"])
@pytest.mark.parametrize(
    "tyre_model,surface", [("stretched_string", "dry"), ("contact_mass", "snow")]
)
def test_bosch_rows_equal_the_closed_loop_simulator(tyre_model, surface, manoeuvre):
    """The Bosch baseline through the env (valve mode, ECU observation only) drives the same
    trajectory as ``abs_gym.simulate(..., controller="bosch")``, bit for bit.

    The only difference of the scores is *when* the stop is detected: the env checks
    ``speed < v_stop`` once per control period (2 ms), the simulator's metrics at every 1 ms
    physics step. So the env's stop instant is the simulator's or one physics step later, and
    its distance equals the simulator's trace at that instant exactly (and differs from the
    simulator's metric by less than ``v_stop`` x 1 ms = 0.1 mm).
    """
    row = ev.evaluate_policy(
        "bosch",
        ev.benchmark_suite(1, [tyre_model], [surface], [manoeuvre]),
        env_kwargs={"action_mode": "valve"},
    )[0]
    res = abs_gym.simulate(manoeuvre, tyre_model, surface, controller="bosch")
    m = res.metrics
    # the same run recorded a little beyond its own stop detection (v_stop only ends the loop)
    import dataclasses

    from abs_gym.sim.scenarios import get_scenario

    longer = dataclasses.replace(get_scenario(manoeuvre), v_stop=0.02)
    tr = abs_gym.simulate(longer, tyre_model, surface, controller="bosch").traces
    dt = res.dt
    ib = int(round(res.scenario.t_brake / dt))
    ie = ib + int(round(row["stopping_time_s"] / dt))
    assert tr["distance"][ie] - tr["distance"][ib] == pytest.approx(
        row["braking_distance_m"], rel=1e-12, abs=1e-12
    )
    assert 0 <= row["stopping_time_s"] - m["stopping_time_s"] <= dt + 1e-9
    assert abs(row["braking_distance_m"] - m["braking_distance_m"]) <= 0.1 * dt + 1e-12
    lat = np.abs(ev_lateral(tr, ib, ie))
    assert row["max_lateral_deviation_m"] == pytest.approx(lat.max(), rel=1e-6, abs=1e-9)
    if manoeuvre == "straight":
        assert m["max_lateral_deviation_m"] < 1e-6


def ev_lateral(t, ib, ie):
    """Lateral deviation of the simulator's trace from the path at brake application."""
    from abs_gym.sim.metrics import lateral_deviation, reference_path

    ref = reference_path(t["X"][ib], t["Y"][ib], t["psi"][ib], t["U"][ib], t["r"][ib])
    return lateral_deviation(t["X"][ib : ie + 1], t["Y"][ib : ie + 1], ref)


def _shipped():
    if not PRETRAINED.exists():
        return []
    return sorted(p for p in PRETRAINED.iterdir() if (p / "model.zip").exists())


@pytest.mark.parametrize("folder", _shipped(), ids=lambda p: p.name)
def test_pretrained_policy_loads_and_evaluates(folder):
    for f in ("model.zip", "vecnormalize.pkl", "policy_io.json", "README.md", "config.yaml"):
        assert (folder / f).exists(), f
    size = sum(f.stat().st_size for f in folder.iterdir())
    assert size < 1_000_000
    readme = (folder / "README.md").read_text()
    assert "python train.py" in readme
    pol = ev.load_sb3_policy(folder)
    suite = ev.benchmark_suite(1, ["contact_mass"], ["dry"], ["straight"])
    row = ev.evaluate_policy(pol, suite)[0]  # the env kwargs saved with the policy
    ideal = row["ideal_distance_m"]
    # a trained controller: well short of a locked-wheel stop, no wheel lock
    assert ideal < row["braking_distance_m"] < 1.25 * ideal
    assert row["wheel_lock_time_s"] < 0.05
    assert not row["numerical_failure"]


def test_pretrained_folder_is_shipped():
    assert _shipped(), "agents/pretrained/<name>/ with model.zip is missing"


def test_record_and_plot_traces(tmp_path):
    case = ev.Case("stretched_string", "dry", "straight", 0)
    tr = ev.record_episode("no_abs", case, env_kwargs={"speed": 10.0})
    assert tr["t"][0] == 0.0 and np.all(np.diff(tr["t"]) > 0)
    assert tr["wheel_speed"].shape == (len(tr["t"]), 4)
    assert tr["speed"][-1] < 0.1
    ev.plot_traces([tr, tr], tmp_path / "traces.png", "test")
    assert (tmp_path / "traces.png").stat().st_size > 1000
