"""The benchmark's splits: the cells and their labels, the train distribution, the held-out
cells (docs/benchmark.md)."""

import math
import subprocess
import sys
from pathlib import Path

import pytest

from abs_gym.errors import ConfigError
from abs_gym.params.vehicle import G
from agents.benchmark.splits import (
    DEFAULT_TYRE_FILE,
    SPLITS,
    TEST_OUT_KINDS,
    TEST_OUT_TYRE_FILES,
    TEST_OUT_VEHICLE_FILES,
    TRAIN,
    TRAIN_TYRE_FILES,
    BenchCell,
    TrainDistribution,
    cell_conditions,
    held_out_reasons,
    parse_splits,
    split_cells,
    test_out_cells,
    validation_cells,
)


def test_test_in_is_the_papers_18_cells():
    cells = split_cells("test_in")
    assert len(cells) == 18
    assert len({c.key for c in cells}) == 18
    assert {c.options["tyre_model"] for c in cells} == {
        "stretched_string",
        "modified_string",
        "contact_mass",
    }
    assert all(c.seed == 1000 and c.env_kwargs == {} for c in cells)
    case = cells[0].case()
    assert case.reset_options() == cells[0].options


def test_unknown_split_and_bad_cell_are_refused():
    with pytest.raises(ConfigError, match="unknown split 'tset_in'"):
        split_cells("tset_in")
    with pytest.raises(ConfigError, match="unknown split"):
        BenchCell("validation", "x", "paper", {})
    assert "test_out" in SPLITS


# ---- test_out and train -----------------------------------------------------------------------


ROOT = Path(__file__).resolve().parents[1]


def test_test_out_holds_every_kind_with_fixed_distinct_seeds():
    cells = test_out_cells()
    assert 30 <= len(cells) <= 45
    assert len({c.key for c in cells}) == len(cells)
    assert {c.kind for c in cells} == set(TEST_OUT_KINDS)
    seeds = [c.seed for c in cells] + [c.seed for c in validation_cells()]
    test_in_seeds = {c.seed for c in split_cells("test_in")}
    assert len(set(seeds)) == len(seeds)  # a seed per cell, validation's distinct from test's
    assert not test_in_seeds & set(seeds)
    assert [c.key for c in test_out_cells()] == [c.key for c in cells]  # fixed, not drawn
    conds = [cell_conditions(c) for c in cells]
    assert {d["tyre_file"] for d in conds} == {DEFAULT_TYRE_FILE, *TEST_OUT_TYRE_FILES}
    assert {d["road"] for d in conds if d["road"] != "flat"} == {"C", "D"}
    rough = [d for c, d in zip(cells, conds, strict=True) if c.kind == "rough_road"]
    assert all(d["sensor"] == "tone_ring" for d in rough)
    assert {f["kind"] for d in conds for f in d["faults"]} >= {"sensor_dropout", "sensor_stuck"}


def test_every_test_out_cell_is_outside_train_and_validation_inside():
    for c in test_out_cells():
        assert held_out_reasons(c), c.key
    for c in validation_cells():
        assert held_out_reasons(c) == [], c.key
        TRAIN.check_env_options(c.options)  # a validation cell is a draw train may make


def test_train_never_overlaps_test_out():
    cells = test_out_cells()
    conds = [cell_conditions(c) for c in cells]
    assert not set(TRAIN.tyre_files) & set(TEST_OUT_TYRE_FILES)
    assert not set(TRAIN.vehicle_files) & set(TEST_OUT_VEHICLE_FILES)
    assert not set(TRAIN.kinds) & {c.kind for c in cells}
    for c, d in zip(cells, conds, strict=True):
        if c.kind == "tyre_size":
            assert d["tyre_file"] not in TRAIN.tyre_files
        if c.kind == "vehicle":
            assert d["vehicle_file"] not in TRAIN.vehicle_files
        if c.kind == "mu_speed":  # the mu or the speed lies outside the train ranges
            assert not (all(TRAIN.contains_mu(m) for m in d["mu"])
                        and TRAIN.contains_speed(d["speed_kmh"]))  # fmt: skip
        if c.kind in ("rough_road", "fault", "mu_jump", "split_mu"):
            assert (d["road"] not in TRAIN.roads or d["faults"]
                    or d["manoeuvre"] not in TRAIN.manoeuvres)  # fmt: skip
    # the distribution's own env options are inside it; held-out options are refused by name
    TRAIN.check_env_options(TRAIN.env_options())
    TRAIN.check_env_options(TRAIN.env_options(named_surfaces=True))
    cfg_dir = ROOT / "configs"
    TRAIN.check_env_options(  # a plant mixture of every train tyre file, vehicle and sensor
        {**TRAIN.env_options(), "road": list(TRAIN.roads),
         "plants": [{"tyre": str(cfg_dir / "tyre" / t), "sensor": "tone_ring"}
                    for t in TRAIN.tyre_files]
                   + [{"vehicle": str(cfg_dir / "vehicle" / v)} for v in TRAIN.vehicle_files]}
    )  # fmt: skip
    tyre = str(ROOT / "configs" / "tyre" / TEST_OUT_TYRE_FILES[0])
    base = TRAIN.env_options()
    for bad, match in (
        ({"tyre": tyre}, "tyre"),
        ({"vehicle": str(ROOT / "configs" / "vehicle" / "ford_escort.yaml")}, "vehicle"),
        ({"surface": 0.15}, "mu 0.15"),
        ({"surface": (0.15, 0.9)}, "mu 0.15"),
        ({"speed": 120 / 3.6}, "speed 120"),
        ({"road": "C"}, "road"),
        ({"speed": (30 / 3.6, 60 / 3.6)}, "speed 30"),
        ({"plants": [{}, {"tyre": tyre}]}, "tyre"),
        ({"plants": [{"sensor": "tone_ring"}], "road": ["A", "D"]}, "road 'D'"),
        ({"faults": [{"kind": "pump_weak", "factor": 0.3}]}, "faults"),
        ({"manoeuvre": "split_mu"}, "manoeuvre 'split_mu'"),
        ({"suite": "robust"}, "suite"),
    ):
        with pytest.raises(ConfigError, match=match):
            TRAIN.check_env_options({**base, **bad})
    with pytest.raises(ConfigError, match="outside mu_range"):
        TrainDistribution(mu_range=(0.3, 0.85))  # snow (0.25) must stay inside


def test_parse_splits():
    assert parse_splits("test_in, test_out") == ["test_in", "test_out"]
    with pytest.raises(ConfigError, match="unknown split 'test'"):
        parse_splits("test_in,test")
    with pytest.raises(ConfigError, match="no split"):
        parse_splits("")


def test_derived_tyre_files_follow_the_scaling_laws():
    from abs_gym.params.tir import read_tir
    from abs_gym.tyre.steady import effective_radius

    run = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "derive_tyre_sizes.py"), "--check"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert run.returncode == 0, run.stdout + run.stderr  # shipped files = the script's output
    base = read_tir(ROOT / "configs" / "tyre" / DEFAULT_TYRE_FILE).coefficients
    sizes = (
        (0.205, 0.6, 15, 615),
        (0.255, 0.4, 18, 690),  # held out
        (0.185, 0.65, 15, 560),
        (0.215, 0.6, 16, 690),
        (0.225, 0.45, 17, 615),
    )  # train
    for name, (w, ar, d_in, load_kg) in zip(
        TEST_OUT_TYRE_FILES + TRAIN_TYRE_FILES, sizes, strict=True
    ):
        t = read_tir(ROOT / "configs" / "tyre" / name)
        c = t.coefficients
        r0 = d_in * 0.0254 / 2 + ar * w
        assert c["UNLOADED_RADIUS"] == pytest.approx(r0, abs=1e-4)
        assert c["FNOMIN"] / base["FNOMIN"] == pytest.approx(load_kg / 800, rel=1e-4)
        kz = math.sqrt(w * r0 / (0.235 * 0.344))
        assert c["VERTICAL_STIFFNESS"] / base["VERTICAL_STIFFNESS"] == pytest.approx(kz, rel=1e-3)
        for k in ("PDX1", "PKX1", "PTX1", "PTY1", "QSY1", "BREFF"):
            assert c[k] == base[k]
        # the effective rolling radius lies between the loaded radius (R0 - rho) and
        # R0 - rho/3 at the vertical deflection rho = Fz / Cz (Pacejka 2012, sec. 4.3.2)
        fz = 3700.0 * c["FNOMIN"] / base["FNOMIN"]
        rho = fz / c["VERTICAL_STIFFNESS"]
        assert r0 - rho < float(effective_radius(t, fz)) < r0 - rho / 3
    # the effective radii at the BMW's front static wheel load: the default's 0.334 m (the
    # ECU's r_nominal) and the expected 0.305 m for the 205/60R15
    from abs_gym.params.vehicle import default_vehicle

    fz = float(default_vehicle().static_wheel_loads[0])
    t205 = read_tir(ROOT / "configs" / "tyre" / TEST_OUT_TYRE_FILES[0])
    assert float(effective_radius(t205, fz)) == pytest.approx(0.305, abs=0.001)
    t235 = read_tir(ROOT / "configs" / "tyre" / DEFAULT_TYRE_FILE)
    assert float(effective_radius(t235, fz)) == pytest.approx(0.334, abs=0.001)


def test_second_vehicle_is_the_commonroad_ford_escort():
    from abs_gym.params.vehicle import load_vehicle

    v = load_vehicle(ROOT / "configs" / "vehicle" / "ford_escort.yaml")
    m_total = 1225.8878467253344  # CommonRoad vehicle1 MASS
    assert sum(v.static_wheel_loads) == pytest.approx(m_total * G, rel=1e-6)
    front = v.static_wheel_loads[0] + v.static_wheel_loads[1]
    # front share of the sprung mass b/(a+b) plus the front unsprung masses
    share = (1094.542720290477 * 1.50876 / (0.88392 + 1.50876) + 65.67256321742863) / m_total
    assert front / sum(v.static_wheel_loads) == pytest.approx(share, rel=1e-6)


def _run(policy, cell):
    from agents.evaluate import make_eval_env, resolve_policy, run_episode

    pol = resolve_policy(policy)
    env = make_eval_env(pol, cell.env_kwargs)  # as the benchmark runs it
    try:
        return run_episode(env, pol, cell.case())
    finally:
        env.close()


def _check_row(row, cell):
    d = cell_conditions(cell)
    assert not row["numerical_failure"], cell.key
    v0 = d["speed_kmh"] / 3.6
    # no controller beats the friction limit by much (mu's load dependence gives a few %) and
    # every one stops within the episode (20 s)
    d_min = v0**2 / (2 * max(d["mu"]) * 1.3 * G)
    assert d_min < row["braking_distance_m"] < v0 * 20.0, (cell.key, row["braking_distance_m"])


PUBLISHED = str(ROOT / "agents" / "pretrained" / "ppo_slip_published")


def test_one_cell_of_each_kind_runs_for_bosch():
    seen = set()
    for c in test_out_cells():
        if c.kind in seen:
            continue
        seen.add(c.kind)
        _check_row(_run("bosch", c), c)
    assert seen == set(TEST_OUT_KINDS)


@pytest.mark.slow
@pytest.mark.parametrize("policy", ["bosch", "ideal_slip", PUBLISHED])
def test_every_test_out_cell_runs(policy):
    for c in test_out_cells():
        _check_row(_run(policy, c), c)


@pytest.mark.parametrize("name", ["default", "published", "published_v1", "dagger", "transfer"])
def test_shipped_training_recipes_sample_inside_train(name):
    from agents.config import load_train_config

    cfg = load_train_config(ROOT / "configs" / "train" / f"{name}.yaml")
    TRAIN.check_env_options(cfg.env_kwargs())
    TRAIN.check_env_options({**cfg.env_kwargs(), **cfg.eval.env_kwargs()})  # its validation


def test_tyre_change_cells_keep_the_default_ecu_radius():
    from agents.evaluate import make_eval_env, resolve_policy

    pinned = [c for c in test_out_cells() if "ECU 0.334 m" in c.label]
    assert len(pinned) == 2
    for c in pinned:
        assert cell_conditions(c)["tyre_file"] == TEST_OUT_TYRE_FILES[0]
        env = make_eval_env(resolve_policy("bosch"), c.env_kwargs)
        try:
            assert env.unwrapped.core.task.r_nominal == 0.334
        finally:
            env.close()


def test_cells_are_reproducible_episodes():
    # a rough road with tone rings draws its profile and sensor noise from the reset seed: the
    # same cell gives the same episode, another seed another one
    import dataclasses

    cell = next(c for c in test_out_cells() if c.kind == "rough_road")
    a, b = _run("bosch", cell), _run("bosch", cell)
    assert a == b
    other = _run("bosch", dataclasses.replace(cell, seed=cell.seed + 1))
    assert other["braking_distance_m"] != a["braking_distance_m"]


def test_laden_vehicle_is_the_default_car_plus_its_payload():
    """configs/vehicle/bmw320i_laden.yaml = scripts/derive_vehicle_variants.py's output, and its
    mass, cg and pitch inertia are those of the default car plus the payload's point masses."""
    from abs_gym.params.vehicle import load_vehicle

    run = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "derive_vehicle_variants.py"), "--check"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert run.returncode == 0, run.stdout + run.stderr
    v0 = load_vehicle(ROOT / "configs" / "vehicle" / "bmw320i.yaml")
    v = load_vehicle(ROOT / "configs" / "vehicle" / "bmw320i_laden.yaml")
    payload = ((68.0, 1.25, 0.55), (136.0, 2.05, 0.55), (21.0, 3.20, 0.60))
    m = v0.sprung_mass + sum(p[0] for p in payload)
    assert v.sprung_mass == pytest.approx(m, abs=1e-3)
    assert v.a + v.b == pytest.approx(v0.a + v0.b, abs=1e-5)  # the same wheelbase
    # first moments about the front axle and the ground: the new cg
    x = (v0.sprung_mass * v0.a + sum(pm * px for pm, px, _ in payload)) / m
    h = (v0.sprung_mass * v0.h_G + sum(pm * pz for pm, _, pz in payload)) / m
    assert v.a == pytest.approx(x, abs=1e-5) and v.h_G == pytest.approx(h, abs=1e-5)
    # pitch inertia about the new cg: Steiner for the body and the point masses
    iyy = (v0.Iyy + v0.sprung_mass * ((v0.a - x) ** 2 + (v0.h_G - h) ** 2)
           + sum(pm * ((px - x) ** 2 + (pz - h) ** 2) for pm, px, pz in payload))  # fmt: skip
    assert v.Iyy == pytest.approx(iyy, abs=1e-2)
    assert v.front == v0.front and v.rear == v0.rear  # suspension and unsprung masses unchanged
