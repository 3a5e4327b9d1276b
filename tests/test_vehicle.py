"""Vehicle parameters and whole-vehicle physics checks against analytic solutions."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import yaml

from abs_gym.errors import ConfigError
from abs_gym.params.loading import from_mapping
from abs_gym.params.sensors import SensorParams
from abs_gym.params.surface import load_surface
from abs_gym.params.vehicle import AxleParams, VehicleParams
from abs_gym.physics import state as S
from abs_gym.physics.integrate import init_state, step_batch
from abs_gym.physics.magic_formula import mf_cornering_stiffness, mf_effective_radius, mf_forces
from abs_gym.physics.road import R_HEADER
from abs_gym.sim.scenarios import PROGRAM_LEN, Scenario, straight
from abs_gym.sim.simulator import Simulator, resolve_controller
from abs_gym.units import G


@pytest.fixture(scope="module")
def sim():
    return Simulator()


@pytest.fixture(scope="module")
def sim_nodrag(sim):
    return Simulator(vehicle=dataclasses.replace(sim.vehicle, drag_area=0.0))


# ---- parameters ----------------------------------------------------------------------------


def test_default_vehicle_is_the_commonroad_bmw(sim):
    vp = sim.vehicle
    assert vp.sprung_mass == pytest.approx(965.7108098804363)
    assert vp.total_mass == pytest.approx(1093.2952334674046, rel=1e-6)  # CommonRoad m
    assert vp.a == pytest.approx(1.1561957064) and vp.b == pytest.approx(1.4227170936)
    assert vp.front.wheel_rate == pytest.approx(24453.137879749014)
    assert vp.tyre_vertical_stiffness == pytest.approx(158294.1398119115)


def test_unknown_key_names_the_closest(sim):
    from abs_gym._paths import config_path

    data = yaml.safe_load(config_path("vehicle", "bmw320i.yaml").read_text())
    data["sprung_mas"] = data.pop("sprung_mass")
    with pytest.raises(ConfigError, match="sprung_mass"):
        from_mapping(VehicleParams, data)
    data = yaml.safe_load(config_path("vehicle", "bmw320i.yaml").read_text())
    data["front"]["wheel_rat"] = 1.0
    with pytest.raises(ConfigError, match="wheel_rate"):
        from_mapping(VehicleParams, data)


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("sprung_mass", -1.0, "sprung_mass"),
        ("rolling_resistance", 0.5, "rolling_resistance"),
        ("Izx", 5000.0, "positive definite"),
        ("ackermann", 2.0, "ackermann"),
        ("y_G", 0.6, "y_G"),
    ],
)
def test_non_physical_values_are_rejected(sim, field, value, match):
    with pytest.raises(ConfigError, match=match):
        dataclasses.replace(sim.vehicle, **{field: value})


def test_axle_validation(sim):
    with pytest.raises(ConfigError, match="motion_ratio"):
        dataclasses.replace(sim.vehicle.front, motion_ratio=0.0)
    with pytest.raises(ConfigError, match="damping_rebound"):
        dataclasses.replace(sim.vehicle.rear, damping_rebound=-5.0)
    assert isinstance(sim.vehicle.front, AxleParams)


# ---- statics -------------------------------------------------------------------------------


def _run_plain(sim, rs, x, n_steps, p_master=0.0, dt=1e-3):
    X = x[None].copy()
    RS = rs[None].copy()
    z = np.zeros((1, PROGRAM_LEN))
    bad = np.zeros(1, np.int64)
    step_batch(
        X,
        RS,
        sim.pv,
        sim.p,
        sim.q,
        sim.qb,
        resolve_controller(None)[1],
        np.zeros((1, R_HEADER)),
        np.ascontiguousarray(SensorParams().pack()[None]),
        z,
        z,
        z,
        z,
        np.ones((1, 4)),
        np.full(1, p_master),
        dt,
        n_steps,
        bad,
    )
    assert bad[0] == -1
    return X[0]


def test_static_wheel_loads_sum_to_weight_and_split_by_axle_distances(sim):
    vp = sim.vehicle
    loads = vp.static_wheel_loads
    assert loads.sum() == pytest.approx(vp.total_mass * G, rel=1e-12)
    L = vp.wheelbase
    a_T = vp.cg_to_front_axle
    assert loads[:2].sum() == pytest.approx(vp.total_mass * G * (L - a_T) / L, rel=1e-12)
    assert loads[2:].sum() == pytest.approx(vp.total_mass * G * a_T / L, rel=1e-12)


@pytest.mark.parametrize("model", ["stretched_string", "modified_string", "contact_mass"])
def test_car_at_rest_stays_at_rest_for_10_s(sim, model):
    scen = Scenario("rest", v0=0.0, t_brake=0.0, steer=((0, 0),), pressure=((0, 0),), t_max=10.0)
    rs = sim.row_settings(scen, model, "dry", False)
    x = np.zeros(S.N_STATE)
    init_state(x, rs, sim.pv, sim.p, sim.q, resolve_controller(None)[1], SensorParams().pack(), 0.0)
    x = _run_plain(sim, rs, x, 10000)
    assert x[S.S_T] == pytest.approx(10.0)
    for k in (S.S_X, S.S_Y, S.S_Z, S.S_PHI, S.S_THETA, S.S_PSI):
        assert abs(x[k]) < 1e-9, S.state_names()[k]
    for k in (S.S_U, S.S_V, S.S_W, S.S_P, S.S_Q, S.S_R):
        assert abs(x[k]) < 1e-9, S.state_names()[k]
    assert np.all(x[S.S_OMEGA : S.S_OMEGA + 4] == 0.0)
    fz = x[S.O_FZ : S.O_FZ + 4]
    assert fz.sum() == pytest.approx(sim.vehicle.total_mass * G, rel=1e-9)
    np.testing.assert_allclose(fz, sim.vehicle.static_wheel_loads, rtol=1e-9)


def test_parked_car_is_held_by_the_brake(sim):
    """A braked car at rest: the brake holds the wheels exactly (no sign chatter)."""
    scen = Scenario("rest", v0=0.0, t_brake=0.0, steer=((0, 0),), pressure=((0, 0),), t_max=2.0)
    rs = sim.row_settings(scen, "contact_mass", "dry", False)
    x = np.zeros(S.N_STATE)
    init_state(x, rs, sim.pv, sim.p, sim.q, resolve_controller(None)[1], SensorParams().pack(), 0.0)
    x = _run_plain(sim, rs, x, 2000, p_master=50e5)
    assert np.all(x[S.S_OMEGA : S.S_OMEGA + 4] == 0.0)
    assert abs(x[S.S_X]) < 1e-9


# ---- dynamics against analytic solutions ------------------------------------------------------


@pytest.mark.parametrize("model", ["stretched_string", "contact_mass"])
def test_coast_down_matches_analytic_solution(sim, model):
    """m_eff dv/dt = -(c v^2 + f_r m_T g), m_eff = m_T + sum I_w / r_e^2: v(t) in closed form."""
    vp = sim.vehicle
    v0, T = 30.0, 30.0
    scen = Scenario("coast", v0=v0, t_brake=0.0, steer=((0, 0),), pressure=((0, 0),), t_max=T)
    tr = sim.run(scen, model, "dry").traces
    re = np.array([mf_effective_radius(sim.p, fz) for fz in vp.static_wheel_loads])
    meff = vp.total_mass + vp.wheel_inertia * np.sum(1 / re**2)
    c = 0.5 * vp.air_density * vp.drag_area
    F0 = vp.rolling_resistance * vp.total_mass * G
    t = tr["t"]
    va = math.sqrt(F0 / c) * np.tan(
        math.atan(v0 * math.sqrt(c / F0)) - math.sqrt(c * F0) * t / meff
    )
    # the speed lost over 30 s (about 9.3 m/s) within 1 %
    assert (v0 - tr["U"][-1]) == pytest.approx(v0 - va[-1], rel=0.01)
    assert np.max(np.abs(tr["U"] - va)) < 0.01 * (v0 - va[-1])


def _locked_decel(sim, surface):
    """Deceleration with four locked wheels: mu_slide from the tyre at kappa = -1 at the
    braking loads (static loads plus the model's load transfer m_s h a / L), fixed point."""
    vp = sim.vehicle
    mx, my = sim.friction(load_surface(surface))
    a = 5.0
    for _ in range(60):
        dF = vp.sprung_mass * vp.h_G * a / vp.wheelbase / 2
        fz = vp.static_wheel_loads + np.array([dF, dF, -dF, -dF])
        a = sum(-mf_forces(sim.p, fz[i], -1.0, 0.0, 0.0, mx[i], my[i])[0] for i in range(4))
        a /= vp.total_mass
    return a


@pytest.mark.parametrize("surface", ["dry", "wet", "snow"])
@pytest.mark.parametrize("model", ["stretched_string", "modified_string", "contact_mass"])
def test_locked_wheel_stop_matches_v2_over_2_mu_g(sim_nodrag, model, surface):
    sim = sim_nodrag
    tr = sim.run(straight(v0=20.0, t_brake=0.5, p_brake=180e5, t_apply=0.02), model, surface).traces
    locked = np.all(tr["omega"] == 0.0, axis=1)
    il = int(np.argmax(locked))
    assert locked[il] and np.all(locked[il:]), "the wheels must lock and stay locked"
    a = _locked_decel(sim, surface)
    v = tr["speed"][il]
    d = tr["distance"][-1] - tr["distance"][il]
    assert d == pytest.approx(v**2 / (2 * a), rel=0.03)
    # the same with mu_slide at the static loads (no load transfer) within 3 % as well
    vp = sim.vehicle
    mx, my = sim.friction(load_surface(surface))
    fz = vp.static_wheel_loads
    mu = sum(-mf_forces(sim.p, fz[i], -1.0, 0.0, 0.0, mx[i], my[i])[0] for i in range(4)) / fz.sum()
    assert d == pytest.approx(v**2 / (2 * mu * G), rel=0.03)


@pytest.mark.parametrize("model", ["stretched_string", "modified_string", "contact_mass"])
def test_symmetric_straight_braking_does_not_drift(sim, model):
    tr = sim.run("straight", model, "dry").traces
    assert np.max(np.abs(tr["Y"])) < 0.05
    assert np.max(np.abs(tr["psi"])) < 1e-3


def _trail(sim, fz):
    """Pneumatic trail -dMz/dFy of the tyre at zero slip [m]."""
    f1 = mf_forces(sim.p, fz, 0.0, 0.01, 0.0, 1.0, 1.0)
    f0 = mf_forces(sim.p, fz, 0.0, -0.01, 0.0, 1.0, 1.0)
    return -(f1[2] - f0[2]) / (f1[1] - f0[1])


@pytest.mark.parametrize(
    "v, hw, with_trail", [(12.0, 0.4, False), (15.0, 0.25, False), (20.0, 0.12, True)]
)
def test_steady_cornering_matches_linear_bicycle(sim, v, hw, with_trail):
    """Yaw rate r = U delta / (L + K U^2), K = m/L (b/C_f - a/C_r), C from the tyre at the
    static loads, at low lateral acceleration (< 0.15 g). The classic model ignores the tyres'
    aligning moments, an understeer term growing with U^2 (-4.9 % at 20 m/s); at the higher
    speed the reference includes them as the pneumatic trail t (force arms a - t_f, b + t_r)."""
    vp = sim.vehicle
    scen = Scenario(
        "ss", v0=v, t_brake=9.0, steer=((0, 0), (0.5, 0), (1.0, hw)), pressure=((0, 0),), t_max=9.5
    )
    tr = sim.run(scen, "contact_mass", "dry").traces
    j = int(np.searchsorted(tr["t"], 8.0))
    L = vp.wheelbase
    a = vp.cg_to_front_axle
    b = L - a
    fz = vp.static_wheel_loads
    if with_trail:
        a, b = a - _trail(sim, fz[0]), b + _trail(sim, fz[2])
    Cf = 2 * abs(mf_cornering_stiffness(sim.p, fz[0], 0.0))
    Cr = 2 * abs(mf_cornering_stiffness(sim.p, fz[2], 0.0))
    K = vp.total_mass / L * (b / Cf - a / Cr)
    U = tr["U"][j]
    r_bicycle = U * (hw / vp.steering_ratio) / (L + K * U**2)
    assert abs(tr["ay"][j]) < 0.15 * G
    assert tr["r"][j] == pytest.approx(r_bicycle, rel=0.05)
    assert abs(tr["r"][j] - tr["r"][j - 500]) < 1e-3 * abs(tr["r"][j])  # steady


@pytest.mark.parametrize("model", ["stretched_string", "contact_mass"])
def test_left_and_right_turns_are_mirror_images(sim, model):
    left = sim.run(
        Scenario(
            "l",
            v0=19.0,
            t_brake=1.2,
            steer=((0, 0), (0.2, 0), (0.4, -1.2)),
            pressure=((0, 0), (1.2, 0), (1.35, 80e5)),
            t_max=8.0,
        ),
        model,
        "dry",
    )
    right = sim.run(
        Scenario(
            "r",
            v0=19.0,
            t_brake=1.2,
            steer=((0, 0), (0.2, 0), (0.4, 1.2)),
            pressure=((0, 0), (1.2, 0), (1.35, 80e5)),
            t_max=8.0,
        ),
        model,
        "dry",
    )
    tl, tr_ = left.traces, right.traces
    n = min(len(tl["t"]), len(tr_["t"]))
    assert np.max(np.abs(tl["Y"])) > 1.0  # it really turned
    np.testing.assert_allclose(tl["X"][:n], tr_["X"][:n], atol=1e-6)
    np.testing.assert_allclose(tl["Y"][:n], -tr_["Y"][:n], atol=1e-6)
    np.testing.assert_allclose(tl["psi"][:n], -tr_["psi"][:n], atol=1e-8)
    np.testing.assert_allclose(tl["omega"][:n, [0, 2]], tr_["omega"][:n, [1, 3]], atol=1e-6)


def test_one_sided_braking_yaws_towards_the_braked_side():
    """Braking only the front-left wheel: the contact-patch force at y < 0 yaws the car left
    (r < 0 in SAE) and it drifts to negative Y; the mirror case yaws right."""
    from abs_gym.sim.batch import VehicleBatch

    b = VehicleBatch(2)
    b.configure(0, "straight", "contact_mass", "dry")
    b.configure(1, "straight", "contact_mass", "dry")
    b.reset()
    cmd = np.array([[1.0, -1.0, -1.0, -1.0], [-1.0, 1.0, -1.0, -1.0]])
    for _ in range(100):
        b.step(cmd, p_master=40e5, n_sub=10)
    p = b.caliper_pressures()
    assert p[0, 0] > 30e5 and np.all(p[0, 1:] == 0.0)
    r = b.yaw_rate()
    assert r[0] < -0.01 and r[1] == pytest.approx(-r[0], rel=1e-9)
    assert b.position()[0, 1] < -0.05 and b.position()[1, 1] == pytest.approx(-b.position()[0, 1])
