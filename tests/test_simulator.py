"""simulate() API, scenarios, numerical health, batch == loop, determinism, convergence."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from abs_gym.errors import ConfigError, SimulationError
from abs_gym.params.enums import TYRE_MODELS
from abs_gym.physics import state as S
from abs_gym.physics.body import PV_IW
from abs_gym.physics.integrate import interp_program, step_one
from abs_gym.sim.api import simulate
from abs_gym.sim.batch import VehicleBatch
from abs_gym.sim.controllers import BoschAbs
from abs_gym.sim.scenarios import TURN_HAND_WHEEL_DEG, get_scenario
from abs_gym.sim.simulator import Simulator

REQUIRED_METRICS = (
    "braking_distance_m",
    "stopping_time_s",
    "mean_decel_mps2",
    "max_lateral_deviation_m",
    "final_heading_rad",
    "avg_brake_force_FL_N",
    "avg_brake_force_FR_N",
    "avg_brake_force_RL_N",
    "avg_brake_force_RR_N",
)


@pytest.fixture(scope="module")
def straight_cm():
    return simulate("straight", "contact_mass", "dry")


def test_result_metrics_and_traces(straight_cm):
    r = straight_cm
    for k in REQUIRED_METRICS:
        assert k in r.metrics and math.isfinite(r.metrics[k]), k
    assert r.metrics["stopped"]
    n = len(r.traces["t"])
    for k in (
        "omega",
        "wheel_speed",
        "kappa",
        "kappa_t",
        "alpha_t",
        "fx",
        "fy",
        "fz",
        "p_caliper",
        "cmd",
    ):
        assert r.traces[k].shape == (n, 4), k
    for k in ("X", "Y", "U", "V", "r", "psi", "p_master", "ax", "ay", "speed", "distance"):
        assert r.traces[k].shape == (n,), k
    assert np.all(np.diff(r.traces["t"]) > 0)
    # the braking distance is the path length from the brake application to standstill
    t, d = r.traces["t"], r.traces["distance"]
    ib = np.searchsorted(t, 1.0 - 1e-12)
    assert r.metrics["braking_distance_m"] == pytest.approx(d[-1] - d[ib])
    assert r.traces["speed"][-1] < 0.1
    # stopping time and mean deceleration are consistent
    m = r.metrics
    assert m["mean_decel_mps2"] == pytest.approx(
        (m["speed_at_brake_mps"] - r.traces["speed"][-1]) / m["stopping_time_s"]
    )
    assert 3.0 < m["mean_decel_mps2"] < 9.81
    # locked front wheels: the average brake force equals the sliding force
    assert m["avg_brake_force_FL_N"] == pytest.approx(m["avg_brake_force_FR_N"], rel=1e-6)
    assert m["avg_brake_force_FL_N"] > m["avg_brake_force_RL_N"] > 0


def test_transient_slip_traces_follow_the_kinematic_slip(straight_cm):
    tr = straight_cm.traces
    t = tr["t"]
    j = np.searchsorted(t, 2.5)  # wheels locked, well after the transient
    np.testing.assert_allclose(tr["kappa"][j], -1.0, atol=1e-9)
    np.testing.assert_allclose(tr["kappa_t"][j], -1.0, atol=1e-3)


def test_bad_inputs_raise_config_errors():
    with pytest.raises(ConfigError, match="straight"):
        simulate("straigt", "contact_mass", "dry")
    with pytest.raises(ConfigError, match="contact_mass"):
        simulate("straight", "contact_mas", "dry")
    with pytest.raises(ConfigError, match="surface"):
        simulate("straight", "contact_mass", "gravel")
    with pytest.raises(ConfigError, match="controller"):
        simulate("straight", "contact_mass", "dry", controller="pid")
    with pytest.raises(ConfigError, match="t_brake"):
        simulate("straight", "contact_mass", "dry", t_brak=2.0)
    with pytest.raises(ConfigError, match="dt"):
        simulate("straight", "contact_mass", "dry", dt=0.1)


def test_scenarios_follow_section_5():
    s = get_scenario("straight")
    assert s.v0 == pytest.approx(70 / 3.6) and s.t_brake == 1.0
    assert s.hand_wheel(5.0) == 0.0
    t = get_scenario("turn")
    assert t.hand_wheel(0.2) == 0.0
    assert t.hand_wheel(0.4) == pytest.approx(-math.radians(TURN_HAND_WHEEL_DEG))
    assert TURN_HAND_WHEEL_DEG == 20.0  # docs/paper.md, "The plant" (the paper prints 90)
    assert t.t_brake == pytest.approx(1.2)
    sp = get_scenario("step_pressure")
    assert sp.v0 == pytest.approx(34 / 3.6)
    pt, pv = sp.pressure_program()
    assert interp_program(pt, pv, 0.49) == 0.0 and interp_program(pt, pv, 1.2) > 0
    # a pulse above the new level at the start of each step from 1.5 s
    assert interp_program(pt, pv, 1.52) > interp_program(pt, pv, 1.7) > interp_program(pt, pv, 1.4)


def test_open_loop_manoeuvres_run(straight_cm):
    turn = simulate("turn", "modified_string", "dry")
    assert turn.metrics["stopped"]
    assert turn.traces["Y"][-1] < -1.0  # a left turn goes to negative Y (SAE)
    assert turn.metrics["final_heading_rad"] < 0
    step = simulate("step_pressure", "stretched_string", "dry")
    assert np.all(step.traces["kappa"][step.traces["speed"] > 3.0] > -0.2)  # no lock
    wet = simulate("straight", "contact_mass", "wet")
    assert wet.metrics["braking_distance_m"] > straight_cm.metrics["braking_distance_m"]


def test_closed_loop_runs_the_bosch_kernel():
    a = simulate("straight", "contact_mass", "dry", controller="bosch")
    b = simulate("straight", "contact_mass", "dry", controller=BoschAbs())
    np.testing.assert_array_equal(a.traces["X"], b.traces["X"])
    cmd = a.traces["cmd"]
    assert np.any(cmd == -1.0) and np.any(cmd == 0.0)  # the ECU releases and holds
    assert a.controller == "bosch"
    assert np.min(a.traces["p_caliper"][a.traces["t"] > 1.3]) < 0.9 * 120e5


def test_nan_is_detected_and_named():
    sim = Simulator()
    sim.pv[PV_IW] = np.nan
    with pytest.raises(
        SimulationError, match=r"state '.+' became non-finite \(nan\) at t = 0\.0010 s"
    ):
        sim.run("straight", "contact_mass", "dry")


def test_runaway_is_detected_and_named():
    sim = Simulator()
    stiff = dataclasses.replace(sim.vehicle, tyre_vertical_stiffness=3.0e8)
    # the unstable tyre spring (its period below the step) throws the wheel through its stop
    with pytest.raises(
        SimulationError, match=r"(ran away|non-finite|went through its (bump|rebound) stop).* t = "
    ):
        Simulator(vehicle=stiff, dt=2e-3).run("straight", "stretched_string", "dry")


def test_determinism():
    a = simulate("turn", "contact_mass", "wet", controller="bosch")
    b = simulate("turn", "contact_mass", "wet", controller="bosch")
    for k in a.traces:
        np.testing.assert_array_equal(a.traces[k], b.traces[k], err_msg=k)


def test_batch_equals_loop_bitwise():
    b = VehicleBatch(4)
    b.configure(0, "straight", "contact_mass", "dry")
    b.configure(1, "turn", "stretched_string", "wet")
    b.configure(2, "turn", "modified_string", "dry", abs_on=True)
    b.configure(3, "step_pressure", "contact_mass", "snow", cmd_mode=1)
    b.reset()
    np.testing.assert_allclose(b.time(), [1.0, 1.2, 1.2, 0.5])
    np.testing.assert_allclose(b.lateral_deviation(), 0.0, atol=1e-9)
    X0 = b.X.copy()
    rng = np.random.default_rng(0)
    cmds = [rng.choice([-1.0, 0.0, 1.0], size=(4, 4)) for _ in range(30)]
    for c in cmds:
        c[3] = rng.uniform(-1, 1, 4)
        b.step(c, p_master=np.full(4, 90e5), n_sub=3)
    # the loop: step_one row by row, step by step, from the same start
    sim = b.sim
    for i in range(4):
        x = X0[i].copy()
        for c in cmds:
            for _ in range(3):
                bad = step_one(
                    x,
                    b.RS[i],
                    sim.pv,
                    sim.p,
                    sim.q,
                    sim.qb,
                    b.qa,
                    b.ROAD[i],
                    b.QS[i],
                    c[i],
                    90e5,
                    interp_program(b.ST[i], b.SV[i], x[S.S_T] + 0.5 * b.dt),
                    b.dt,
                    False,
                )
                assert bad == -1
        np.testing.assert_array_equal(x, b.X[i])
    assert b.wheel_speeds().shape == (4, 4) and b.position().shape == (4, 2)
    assert np.all(b.braking_distance() > 0)
    assert b.mu_peak() == pytest.approx([0.85, 0.5, 0.85, 0.25])


def test_batch_reset_matches_simulate_lead_in():
    """A reset row is the scenario's state at t_brake: the same as simulate's trace there."""
    b = VehicleBatch(1)
    b.configure(0, "turn", "contact_mass", "dry")
    b.reset()
    res = simulate("turn", "contact_mass", "dry")
    j = int(np.searchsorted(res.traces["t"], 1.2 - 1e-9))
    assert res.traces["t"][j] == pytest.approx(1.2)
    assert b.position()[0] == pytest.approx([res.traces["X"][j], res.traces["Y"][j]], abs=1e-9)
    assert b.heading()[0] == pytest.approx(res.traces["psi"][j], abs=1e-12)


@pytest.mark.parametrize("model", ["contact_mass"])
def test_convergence_of_the_step(model):
    """Halving dt changes the braking distance < 0.5 % and the peak wheel force < 1 %."""
    a = simulate("straight", model, "dry", dt=1e-3).metrics
    b = simulate("straight", model, "dry", dt=5e-4).metrics
    assert a["braking_distance_m"] == pytest.approx(b["braking_distance_m"], rel=0.005)
    assert a["peak_wheel_force_N"] == pytest.approx(b["peak_wheel_force_N"], rel=0.01)


def test_parallel_batch_equals_serial_batch_bitwise():
    from abs_gym.physics.integrate import step_batch, step_batch_serial

    b = VehicleBatch(9)
    for i in range(9):
        b.configure(
            i,
            ("straight", "turn", "step_pressure")[i % 3],
            TYRE_MODELS[i // 3],
            "wet",
            abs_on=(i % 2 == 0),
        )
    b.reset()
    X2 = b.X.copy()
    sim = b.sim
    cmd = np.tile([1.0, 0.0, -1.0, 1.0], (9, 1))
    pm = np.full(9, 80e5)
    bad1 = np.zeros(9, np.int64)
    bad2 = np.zeros(9, np.int64)
    step_batch(
        b.X,
        b.RS,
        sim.pv,
        sim.p,
        sim.q,
        sim.qb,
        b.qa,
        b.ROAD,
        b.QS,
        b.ST,
        b.SV,
        b.PT,
        b.PVV,
        cmd,
        pm,
        b.dt,
        200,
        bad1,
    )
    step_batch_serial(
        X2,
        b.RS,
        sim.pv,
        sim.p,
        sim.q,
        sim.qb,
        b.qa,
        b.ROAD,
        b.QS,
        b.ST,
        b.SV,
        b.PT,
        b.PVV,
        cmd,
        pm,
        b.dt,
        200,
        bad2,
    )
    np.testing.assert_array_equal(b.X, X2)
    assert np.all(bad1 == -1) and np.all(bad2 == -1)


def test_ecu_period_must_be_a_multiple_of_dt():
    with pytest.raises(ConfigError, match="ECU period"):
        simulate("straight", "contact_mass", "dry", controller="bosch", dt=7e-4)


def test_parameter_overrides_by_object_and_path(sample_tir):
    from abs_gym._paths import config_path
    from abs_gym.params.vehicle import default_vehicle

    heavy = dataclasses.replace(default_vehicle(), sprung_mass=1200.0)
    a = simulate("straight", "stretched_string", "dry", vehicle=heavy, tyre=sample_tir)
    b = simulate(
        "straight",
        "stretched_string",
        "dry",
        vehicle=config_path("vehicle", "bmw320i.yaml"),
        v0=15.0,
    )
    assert a.metrics["stopped"] and b.metrics["stopped"]
    assert b.metrics["speed_at_brake_mps"] == pytest.approx(15.0, abs=0.05)
    with pytest.raises(ConfigError, match="vehicle"):
        simulate("straight", "stretched_string", "dry", vehicle=3)


@pytest.mark.slow
@pytest.mark.parametrize("surface", ["dry", "wet", "snow"])
@pytest.mark.parametrize("model", ["stretched_string", "modified_string", "contact_mass"])
@pytest.mark.parametrize("scenario", ["straight", "turn"])
def test_convergence_all_models_slow(scenario, model, surface):
    a = simulate(scenario, model, surface, dt=1e-3).metrics
    b = simulate(scenario, model, surface, dt=5e-4).metrics
    assert a["braking_distance_m"] == pytest.approx(b["braking_distance_m"], rel=0.005)
    # the peak-force criterion is the straight-line one; in the turn the peak sits at the
    # lock-up instant of the outer front wheel (a stick event inside a step), converging at
    # first order: 2 % allowed there (docs/convergence.md); so does the contact mass's lock-up
    # overshoot on snow with the "curve" friction scaling (852 / 867 / 879 / 884 N at dt = 1 /
    # 0.5 / 0.25 / 0.125 ms, the distance within 0.01 %)
    tol = (
        0.01
        if scenario == "straight" and not (model, surface) == ("contact_mass", "snow")
        else 0.02
    )
    assert a["peak_wheel_force_N"] == pytest.approx(b["peak_wheel_force_N"], rel=tol)


def test_lateral_deviation_geometry():
    from abs_gym.sim.metrics import lateral_deviation, reference_path

    # straight reference along +X: a point 1 m to the right (Y = +1) deviates +1
    ref = reference_path(0.0, 0.0, 0.0, 20.0, 0.0)
    assert lateral_deviation([5.0], [1.0], ref)[0] == pytest.approx(1.0)
    # left turn (r < 0) of radius 50 m from the origin heading +X: centre at (0, -50)
    ref = reference_path(0.0, 0.0, 0.0, 20.0, -20.0 / 50.0)
    ang = np.linspace(0, 2.5, 20)
    X, Y = 50 * np.sin(ang), -50 + 50 * np.cos(ang)
    np.testing.assert_allclose(lateral_deviation(X, Y, ref), 0.0, atol=1e-9)
    # outside the left turn = to the right of the path: positive
    assert lateral_deviation([0.0], [1.0], ref)[0] == pytest.approx(1.0)
    # right turn: inside (to the right) positive
    ref = reference_path(0.0, 0.0, 0.0, 20.0, 20.0 / 50.0)
    assert lateral_deviation([0.0], [1.0], ref)[0] == pytest.approx(1.0)


def test_batch_follows_programmes_and_continuous_commands():
    b = VehicleBatch(2)
    b.configure(0, "straight", "contact_mass", "dry", cmd_mode=1)
    b.configure(1, "straight", "contact_mass", "dry", cmd_mode=1)
    b.reset()
    cmd = np.array([[1.0] * 4, [0.25] * 4])
    for _ in range(40):
        b.step(cmd, p_master=None, n_sub=5)  # the scenario's pressure programme (120 bar)
    p = b.caliper_pressures()
    assert np.all(b.master_pressure() == pytest.approx(120e5))
    assert np.all(p[1] < p[0])  # a quarter of the rate builds more slowly
    with pytest.raises(ConfigError, match="cmd"):
        b.step(np.ones((3, 4)))
    with pytest.raises(ConfigError, match="p_master"):
        b.step(np.ones((2, 4)), p_master=-1.0)


def test_keep_states_returns_the_recorded_rows():
    sim = Simulator()
    r0 = sim.run("straight", "contact_mass", "dry", BoschAbs())
    r1 = sim.run("straight", "contact_mass", "dry", BoschAbs(), keep_states=True)
    assert r0.states is None
    assert r1.states.shape == (len(r1.traces["t"]), S.N_STATE)
    np.testing.assert_array_equal(r1.states[:, S.S_OMEGA : S.S_OMEGA + 4], r1.traces["omega"])
    for k in r0.traces:
        np.testing.assert_array_equal(r0.traces[k], r1.traces[k])
    assert r0.metrics == r1.metrics
