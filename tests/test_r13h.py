"""UN R13-H Annex 6 scenarios (abs_gym.sim.r13h), the lane-keeping driver and the env's R13-H
and road options (docs/r13h.md)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from abs_gym import simulate
from abs_gym.envs.options import OptionSet, parse_options
from abs_gym.errors import ConfigError
from abs_gym.params.road import FrictionMap, RoadProfile
from abs_gym.sim import r13h as R
from abs_gym.sim.driver import DriverParams, LaneKeepingDriver
from abs_gym.sim.scenarios import Scenario
from abs_gym.sim.simulator import Simulator
from abs_gym.units import G

# ---- the measurement helpers against analytic traces ------------------------------------------


def _trace(a=5.0, v0=60 / 3.6, dt=1e-3, t_b=0.5, kappa=None):
    t = np.arange(0.0, 6.0, dt)
    v = np.where(t < t_b, v0, np.maximum(v0 - a * (t - t_b), 0.0))
    tr = {"t": t, "speed": v}
    tr["kappa"] = np.zeros((t.size, 4)) if kappa is None else kappa(t)
    return tr


def test_speed_fall_time_and_braking_rates_are_exact_at_constant_deceleration():
    a = 0.6 * G
    tr = _trace(a)
    t = R.speed_fall_time(tr, 40 / 3.6, 20 / 3.6, 0.5)
    assert t == pytest.approx((20 / 3.6) / a, rel=1e-9)
    assert 0.566 / t == pytest.approx(0.6, rel=1e-3)  # Appendix 2: z = 0.566 / t
    t2 = R.speed_fall_time(tr, 45 / 3.6, 15 / 3.6, 0.5)
    assert 0.849 / t2 == pytest.approx(0.6, rel=1e-3)  # 5.2: z_AL = 0.849 / t
    assert math.isnan(R.speed_fall_time(tr, 90 / 3.6, 20 / 3.6, 0.5))  # never that fast


def test_longest_lock_counts_only_locked_time_at_speed():
    def kappa(t):
        k = np.zeros((t.size, 4))
        k[(t > 1.0) & (t < 1.3), 1] = -1.0  # 0.3 s locked FR at speed
        k[(t > 3.8), 2] = -1.0  # RL locked from 3.8 s: the car is below 15 km/h from ~3.6 s
        return k

    tr = _trace(a=4.0, kappa=kappa)
    assert R.longest_lock(tr) == pytest.approx(0.3, abs=2e-3)
    assert R.longest_lock(tr, wheels=(0, 2, 3)) == 0.0


def test_adhesion_coefficient_formulas_of_appendix_2():
    """k_f, k_r from z_m by Appendix 2's formulas, checked against a hand computation; the
    surface's k lies a little below its peak mu (load transfer lowers the Magic Formula's peak
    on the loaded axle) and above 85 % of it."""
    sim = Simulator()
    ad = R.adhesion_coefficients(sim, "contact_mass", 0.8)
    P, F_f, F_r, h, E = ad["P"], ad["F_f"], ad["F_r"], ad["h"], ad["E"]
    assert F_f + F_r == pytest.approx(P * G, rel=1e-9)
    z = ad["z_f"]
    assert ad["k_f"] == pytest.approx(
        (z * P * G - 0.015 * F_r) / (F_f + h / E * z * P * G), abs=5e-4
    )
    z = ad["z_r"]
    assert ad["k_r"] == pytest.approx(
        (z * P * G - 0.015 * F_f) / (F_r - h / E * z * P * G), abs=5e-4
    )
    for k in (ad["k_f"], ad["k_r"], ad["k"]):
        assert 0.85 * 0.8 < k < 1.0 * 0.8
    low = R.adhesion_coefficients(sim, "contact_mass", 0.3)
    assert 0.85 * 0.3 < low["k"] < 0.3
    ice = R.adhesion_coefficients(sim, "contact_mass", 0.1)  # long runs, lock below 5 bar
    assert 0.85 * 0.1 < ice["k_f"] <= 0.1 and 0.85 * 0.1 < ice["k_r"] <= 0.1
    assert 0.3 < h < sim.vehicle.h_G  # whole-car cg below the sprung mass's


# ---- the scenarios -----------------------------------------------------------------------------


def test_bosch_passes_and_no_abs_fails_the_r13h_suite_in_time(tmp_path, capsys):
    """``python -m abs_gym.sim.r13h``: the table and the JSON; the Bosch ABS passes every test,
    no ABS fails every no-lock criterion; each suite (sweeps included) within 60 s."""
    import json

    from abs_gym.sim.r13h.__main__ import main

    assert main(["--json", str(tmp_path / "r13h.json")]) == 0
    out = capsys.readouterr().out
    assert "split_mu" in out and "steer_first_2s_deg" in out and "suite time" in out
    data = json.loads((tmp_path / "r13h.json").read_text())
    bosch = data["contact_mass/bosch"]
    none = data["contact_mass/none"]
    for d in (bosch, none):
        assert d["suite_time_s"] < 60.0  # the suite's budget for one controller
    for name, res in bosch["scenarios"].items():
        assert res["passed"] is True, (name, res["metrics"])
        assert res["metrics"]["passed"] is True
    for name in ("mu_jump_high_low", "mu_jump_low_high", "split_mu", "no_lock_high_speed"):
        m = none["scenarios"][name]["metrics"]
        assert m["passed"] is False
        assert any(
            k.startswith("longest_lock") and k.endswith("_ok") and not v for k, v in m.items()
        )
    b = {n: r["metrics"] for n, r in bosch["scenarios"].items()}
    n = {k: r["metrics"] for k, r in none["scenarios"].items()}
    # without ABS the locked car spins on split mu; with the Bosch ABS and the driver it does not
    assert n["split_mu"]["yaw_deg"] > 45.0
    assert b["split_mu"]["yaw_deg"] < 15.0
    # the test conditions hold: the ABS cycles before each jump, the jumps come at their speeds
    assert b["mu_jump_high_low"]["abs_cycling_before_jump_40kmh"]
    assert b["mu_jump_high_low"]["abs_cycling_before_jump_high_speed"]
    assert b["mu_jump_low_high"]["abs_cycling_before_jump"]
    assert b["mu_jump_low_high"]["speed_at_jump_kmh"] == pytest.approx(50.0, abs=3.0)
    assert b["mu_jump_high_low"]["speed_at_jump_40kmh_kmh"] == pytest.approx(40.0, abs=4.0)
    assert b["mu_jump_high_low"]["speed_at_jump_high_speed_kmh"] == pytest.approx(120.0, abs=4.0)
    assert b["adhesion_utilisation"]["epsilon_plausible_high"]
    # z_AL with locked wheels (no ABS) is below the ABS's on both surfaces
    for s in ("high", "low"):
        assert n["adhesion_utilisation"][f"z_AL_{s}"] < b["adhesion_utilisation"][f"z_AL_{s}"]


def test_r13h_result_object():
    r = simulate("no_lock_high_speed", "contact_mass", controller="bosch")
    assert isinstance(r, R.R13HResult) and r.passed and "PASSED" in repr(r)
    for c in r.criteria:
        assert r.metrics[c.name] == c.value and r.metrics[f"{c.name}_ok"] == c.passed
        assert c.clause.startswith("Annex 6")
    assert set(r.runs) == {"high_speed_high", "high_speed_low", "40kmh_high", "40kmh_low"}


def test_r13h_scenarios_fix_their_surfaces_and_reject_bad_options():
    with pytest.raises(ConfigError, match="fixes its own surfaces"):
        simulate("split_mu", "contact_mass", "dry", controller="bosch")
    with pytest.raises(ConfigError, match="did you mean 'mu_high'"):
        simulate("split_mu", "contact_mass", controller="bosch", mu_hgh=0.9)
    with pytest.raises(ConfigError, match="mu_low must be below"):
        simulate("split_mu", "contact_mass", controller="bosch", mu_low=0.9)
    with pytest.raises(ConfigError, match="did you mean 'split_mu'"):
        simulate("split_muu", "contact_mass", controller="bosch")
    with pytest.raises(ConfigError, match="needs a surface"):
        simulate("straight", "contact_mass")


def test_mu_override_moves_the_surfaces():
    r = simulate("no_lock_high_speed", "contact_mass", controller="bosch", mu_low=0.2)
    assert r.runs["40kmh_low"].surface.mu == 0.2
    assert r.metrics["stopping_distance_40kmh_low_m"] > 25.0


def test_run_specs_place_the_jump_where_the_abs_has_cycled():
    specs = R.run_specs("mu_jump_high_low")
    scen, fmap = specs["jump_hl_40kmh"]
    assert fmap.kind == "jump" and fmap.mu_a > fmap.mu_b
    assert scen.v0 > 40 / 3.6
    assert fmap.x0 > scen.v0 * R.T_BRAKE
    assert set(R.env_episodes()) >= {"split_mu", "mu_jump_low_high", "no_lock_high_speed/40kmh_low"}


# ---- driver ----------------------------------------------------------------------------------


def test_driver_corrects_a_lane_offset_with_delay_and_rate_limit():
    sim = Simulator()
    p = DriverParams()
    d = LaneKeepingDriver(sim.vehicle.steering_ratio, p, y_ref=-0.5)
    scen = Scenario(
        "cruise", v0=50 / 3.6, t_brake=5.9, steer=((0, 0),), pressure=((0, 0),), t_max=6
    )
    tr = sim.run(scen, "contact_mass", "dry", driver=d, record_every=10).traces
    assert abs(tr["Y"][-1] + 0.5) < 0.05
    assert -tr["Y"].min() - 0.5 < 0.1 * 0.5  # overshoot below 10 % (its tuning rule)
    hw = np.array([h for _, h in d.history])
    assert np.all(np.abs(np.diff(hw)) <= p.rate_max * p.period + 1e-12)
    n_delay = int(round(p.delay / p.period))
    assert np.all(hw[:n_delay] == 0.0) and np.abs(hw[n_delay]) > 0.0


def test_driver_period_must_fit_the_step():
    sim = Simulator()
    d = LaneKeepingDriver(16.0, DriverParams(period=0.0105))
    with pytest.raises(ConfigError, match="driver.period"):
        sim.run("straight", "contact_mass", "dry", driver=d)
    with pytest.raises(ConfigError, match="commands must be"):
        sim.run("straight", "contact_mass", "dry", commands=[1, 1, 0.5, 1])


# ---- env options -----------------------------------------------------------------------------


def test_env_draws_r13h_runs_with_their_own_surfaces():
    env = gym.make("abs_gym/AbsBraking-v2", manoeuvre="mu_jump_high_low,split_mu")
    seen = set()
    for s in range(12):
        _, info = env.reset(seed=s)
        seen.add(info["manoeuvre"])
        if info["manoeuvre"] == "split_mu":
            assert info["surface"].startswith("split") and info["mu"] == pytest.approx(0.55)
            assert info["initial_speed_mps"] == pytest.approx(50 / 3.6)
        else:
            assert info["surface"].startswith("mu jump 0.8->0.3")
    assert seen == {
        "split_mu",
        "mu_jump_high_low/jump_hl_40kmh",
        "mu_jump_high_low/jump_hl_high_speed",
    }
    _, info = env.reset(seed=0, options={"manoeuvre": "no_lock_high_speed/40kmh_low"})
    assert info["mu"] == 0.3 and info["initial_speed_mps"] == pytest.approx(40 / 3.6)


def test_env_surface_accepts_friction_maps_and_road_classes():
    fm = FrictionMap.checkerboard(0.8, 0.4, 3.0, 3.0)
    env = gym.make("abs_gym/AbsBraking-v2", surface=fm, road=["C", "flat"])
    roads = set()
    for s in range(8):
        _, info = env.reset(seed=s)
        assert info["surface"] == fm.name
        roads.add(info["road"])
    assert roads == {"flat", "ISO 8608 C"}
    # the same seed draws the same road
    a = env.unwrapped
    a.reset(seed=5)
    r1 = a.core.choices[0].road
    a.reset(seed=5)
    assert a.core.choices[0].road == r1
    _, info = env.reset(seed=1, options={"road": RoadProfile("D", 3)})
    assert info["road"] == "ISO 8608 D"
    obs, *_ = env.step(env.action_space.sample())
    assert np.all(np.isfinite(obs))


def test_flat_road_episodes_draw_what_they_drew_before():
    """The road option consumes random numbers only when a rough road is possible."""
    o = parse_options("random", "random", "random", None)
    assert o.roads == (None,)
    r1 = np.random.default_rng(3)
    r2 = np.random.default_rng(3)
    o.sample(r1)
    r2.random(4)
    assert r1.random() == r2.random()


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"road": "Q"}, "unknown road 'Q'"),
        ({"road": 7}, "unknown road 7"),
        ({"manoeuvre": "split_muu"}, "did you mean 'split_mu'"),
        ({"surface": [FrictionMap.split(0.8, 0.3), "icy"]}, "unknown surface 'icy'"),
    ],
)
def test_bad_env_options_are_clear(kw, match):
    with pytest.raises(ConfigError, match=match):
        gym.make("abs_gym/AbsBraking-v2", **kw)


def test_option_set_default_road_field():
    o = OptionSet((), None, (0.1, 0.2), ("straight",), None)
    assert o.roads == (None,)


def test_runner_hook_scores_another_controller_on_the_same_runs():
    """``runner=``: the simulator's Bosch through the hook gives the controller's own numbers;
    the agents' Bosch policy acting through the env (valve mode) passes the no-lock test with
    nearly the same stopping distances."""
    sim = Simulator()

    def sim_runner(name, label, scen, fmap, driver):
        return sim.run(scen, "contact_mass", fmap, "bosch", record_every=2, driver=driver).traces

    a = R.run_r13h("split_mu", "contact_mass", controller="bosch")
    b = R.run_r13h("split_mu", "contact_mass", runner=sim_runner)
    for c in a.criteria:
        assert b.metrics[c.name] == pytest.approx(c.value, rel=1e-12, abs=1e-12)
    assert b.controller == "runner"

    # the agents' Bosch policy acting through the env (valve mode), with the product's runner
    # (agents.r13h_policy; its criteria against the simulator's: tests/test_suites.py)
    from agents.evaluate import make_eval_env, resolve_policy
    from agents.r13h_policy import env_runner

    policy = resolve_policy("bosch")
    runner = env_runner(policy, "contact_mass", lambda: make_eval_env(policy, default_mode=True))
    e = R.run_r13h("no_lock_high_speed", "contact_mass", runner=runner)
    ref = R.run_r13h("no_lock_high_speed", "contact_mass", controller="bosch")
    assert e.passed and e.controller == "bosch"
    for lab in ("high_speed_high", "high_speed_low", "40kmh_high", "40kmh_low"):
        key = f"stopping_distance_{lab}_m"
        assert e.metrics[key] == pytest.approx(ref.metrics[key], rel=1e-3)


def test_env_with_roads_and_r13h_runs_passes_check_env_and_is_deterministic():
    from gymnasium.utils.env_checker import check_env

    kw = {"manoeuvre": "split_mu,mu_jump_low_high", "road": "C", "action_mode": "slip_target"}
    env = gym.make("abs_gym/AbsBraking-v2", **kw)
    check_env(env.unwrapped, skip_render_check=True)
    runs = []
    for _ in range(2):
        e = gym.make("abs_gym/AbsBraking-v2", **kw)
        obs, _ = e.reset(seed=11)
        out = [obs]
        for _ in range(30):
            obs, *_ = e.step(np.full(4, 0.2, np.float32))
            out.append(obs)
        runs.append(np.array(out))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_vector_env_rows_with_different_roads():
    venv = gym.make_vec(
        "abs_gym/AbsBraking-v2", num_envs=4, vectorization_mode="vector_entry_point",
        surface=[FrictionMap.split(0.8, 0.3), "wet"], road=["flat", "B"],
        manoeuvre="straight,no_lock_high_speed/40kmh_low",
    )  # fmt: skip
    obs, info = venv.reset(seed=2)
    for _ in range(50):
        obs, r, te, tr, info = venv.step(np.ones((4, 4), np.float32))
    assert np.all(np.isfinite(obs)) and np.all(np.isfinite(r))


def test_runner_traces_are_cut_at_the_scenarios_stop():
    """A runner that goes on to standstill (as an env episode does, to 0.1 m/s) is scored on
    the simulator's window: its traces are cut at the scenario's stop speed."""
    sim = Simulator()

    def long_runner(name, label, scen, fmap, driver):
        long = scen.replace(v_stop=0.01)
        return sim.run(long, "contact_mass", fmap, "bosch", record_every=2, driver=driver).traces

    a = R.run_r13h("split_mu", "contact_mass", controller="bosch")
    c_ = R.run_r13h("split_mu", "contact_mass", runner=long_runner)
    t_a = a.runs["split_mu"].traces["t"][-1]
    assert c_.runs["split_mu"].traces["t"][-1] == pytest.approx(t_a, abs=0.0021)
    for c in a.criteria:
        assert c_.metrics[c.name] == pytest.approx(c.value, rel=1e-3, abs=1e-3), c.name


def test_env_runner_honours_every_override():
    """The env runner runs the scenario and friction map it is given: with ``mu_low=0.2`` the
    low runs stop as the simulator's Bosch does on 0.2 (not on the default 0.3); the test runs'
    sensor and faults reach the env; plant overrides, which the env cannot take, are refused,
    as are run overrides for a runner that cannot take them."""
    from agents.evaluate import make_eval_env, resolve_policy
    from agents.r13h_policy import env_runner

    policy = resolve_policy("bosch")
    env = make_eval_env(policy, default_mode=True)
    runner = env_runner(policy, "contact_mass", lambda: env)
    e = R.run_r13h("no_lock_high_speed", "contact_mass", runner=runner, mu_low=0.2)
    ref = R.run_r13h("no_lock_high_speed", "contact_mass", controller="bosch", mu_low=0.2)
    default = R.run_r13h("no_lock_high_speed", "contact_mass", controller="bosch")
    assert e.passed
    for lab in ("high_speed_low", "40kmh_low", "high_speed_high", "40kmh_high"):
        key = f"stopping_distance_{lab}_m"
        assert e.metrics[key] == pytest.approx(ref.metrics[key], rel=1e-3)
        if lab.endswith("_low"):  # 0.2 instead of 0.3: half as long again
            assert e.metrics[key] > 1.35 * default.metrics[key]
    assert env.unwrapped.core.choices[0].surface.mu == 0.2
    fault = {"kind": "sensor_dropout", "wheel": "RL", "t_start": 0.3}
    R.run_r13h("no_lock_high_speed", "contact_mass", runner=runner, sensor="tone_ring",
               faults=[fault], seed=4)  # fmt: skip
    core = env.unwrapped.core
    assert core.batch.row_sensor(0).kind == "tone_ring"
    assert [f.kind for f in core.batch.faults(0)] == ["sensor_dropout"]
    with pytest.raises(ConfigError, match="brings its own plant.*vehicle"):
        R.run_r13h("split_mu", "contact_mass", runner=runner, vehicle=Simulator().vehicle)

    def plain(name, label, scen, fmap, driver):  # pragma: no cover - never called
        raise AssertionError

    with pytest.raises(ConfigError, match="does not take sensor="):
        R.run_r13h("split_mu", "contact_mass", runner=plain, sensor="tone_ring")


def test_surface_preconditions_are_reported_apart_from_the_verdict():
    r = R.run_r13h("split_mu", "contact_mass", controller="bosch")
    assert [c.name for c in r.preconditions] == ["k_H", "k_H_over_k_L"]
    assert not {"k_H", "k_H_over_k_L"} & {c.name for c in r.criteria}
    assert r.preconditions_met and r.metrics["preconditions_met"] and r.passed
    # surfaces that do not qualify (k_H / k_L = 1.59 < 2): the controller's verdict stands,
    # the result says the test does not test what the regulation means
    low = R.run_r13h("split_mu", "contact_mass", controller="bosch", mu_low=0.5)
    assert low.passed and not low.preconditions_met
    assert low.metrics["k_H_over_k_L"] == pytest.approx(1.59, abs=0.01)
    assert not low.metrics["k_H_over_k_L_ok"] and "NOT meet the preconditions" in repr(low)
    assert R.run_r13h("no_lock_high_speed", "contact_mass", controller="bosch").preconditions == []


def test_each_counted_criterion_fails_for_a_controller_that_should_fail_it():
    """Every criterion that counts in a verdict fails for a controller built to fail it, and the
    Bosch ABS passes them all: no ABS (wheels lock, the split-mu car spins: every lock, steering,
    yaw, lane and boundary criterion, and epsilon on low mu, where the locked wheels' friction
    falls below 0.75 of the peak's), a controller that never applies the brakes (no
    deceleration: epsilon on both surfaces, the recovery after the low-high jump, z_MALS) and
    one that brakes only the left wheels (the car leaves its lane after the low-high jump)."""
    sim = Simulator()

    def valves(cmd, label):
        def run(name, lab, scen, fmap, driver):
            return sim.run(scen, "contact_mass", fmap, None, record_every=2, driver=driver,
                           commands=cmd).traces  # fmt: skip

        run.name = label
        return run

    never = valves([-1.0, -1.0, -1.0, -1.0], "never applies")
    left = valves([1.0, -1.0, 1.0, -1.0], "left wheels only")
    fails_for = {
        ("adhesion_utilisation", "epsilon_high"): never,
        ("adhesion_utilisation", "epsilon_low"): None,
        ("mu_jump_low_high", "decel_recovery_s"): never,
        ("mu_jump_low_high", "lane_margin_m"): left,
        ("split_mu", "z_MALS"): never,
        ("split_mu", "z_MALS_vs_k_L"): never,
    }
    bosch = R.run_suite("contact_mass", "bosch")
    checked = 0
    for name, res in bosch.items():
        results = {}
        for c in res.criteria:
            assert c.passed, (name, c.name)
            who = fails_for.get((name, c.name), None)  # default: no ABS
            if who not in results:
                results[who] = (
                    R.run_r13h(name, "contact_mass", controller=None)
                    if who is None
                    else R.run_r13h(name, "contact_mass", runner=who)
                )
            r = results[who]
            assert not r.metrics[f"{c.name}_ok"], (name, c.name, getattr(who, "name", "no ABS"))
            assert not r.passed and r.preconditions_met
            checked += 1
    assert checked == sum(len(r.criteria) for r in bosch.values()) == 19
