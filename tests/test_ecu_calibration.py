"""The ECU's rolling-radius calibration and its online adaptation (docs/sensors.md).

The smaller tyre is the benchmark's 205/60R15 size variant of the default tyre
(``configs/tyre/pac2002_205_60R15.tir``, ``scripts/derive_tyre_sizes.py``: unloaded radius
0.3135 m instead of 0.344 m, load capacity and vertical stiffness scaled, Magic Formula
coefficients unchanged).
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from abs_gym.envs import PLANT_ID
from abs_gym.envs import kernel as K
from abs_gym.envs.core import ADAPT_MAX
from abs_gym.params.abs import default_bosch_abs
from abs_gym.params.sensors import SensorParams
from abs_gym.params.tir import default_tyre, read_tir
from abs_gym.params.vehicle import default_vehicle
from abs_gym.physics import state as S
from abs_gym.sim.calibration import (
    calibrated_controller,
    calibrated_r_nominal,
    ecu_rolling_radius,
    static_rolling_radius,
)
from abs_gym.sim.simulator import Simulator
from agents.baselines import BoschAbsPolicy

ROOT = Path(__file__).resolve().parents[1]
SMALL = ROOT / "configs" / "tyre" / "pac2002_205_60R15.tir"
SHIPPED = ROOT / "agents" / "pretrained" / "ppo_slip_published"
STRAIGHT_DRY = {"tyre_model": "contact_mass", "surface": "dry", "manoeuvre": "straight"}


def _env(**kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the plant id is "out of date" on purpose
        return gym.make(PLANT_ID, **kw)


def test_default_tyre_keeps_the_calibrated_radius_exactly():
    """Results with the default tyre do not move: 0.334 m bit for bit, on any car."""
    assert calibrated_r_nominal() == default_bosch_abs().r_nominal == 0.334
    assert ecu_rolling_radius(default_tyre(), default_vehicle()) == 0.334
    core = _env().unwrapped.core
    assert core.r_nominal == 0.334 and core.cst[K.C_R_NOM] == 0.334
    np.testing.assert_array_equal(core.batch.qa, default_bosch_abs().pack())


def test_radius_follows_the_effective_rolling_radius_of_the_tyre():
    small, default, car = read_tir(SMALL), default_tyre(), default_vehicle()
    r = ecu_rolling_radius(small, car)
    # the ratio of the PAC2002 effective rolling radii at the static loads (0.3049 / 0.3346)
    ratio = static_rolling_radius(small, car) / static_rolling_radius(default, car)
    assert r == pytest.approx(0.334 * ratio, rel=1e-12)
    # below the unloaded radius by the static deflection (~9 mm for 2.4-2.9 kN)
    assert 0.3135 - 0.012 < r < 0.3135 - 0.008
    # within 0.3 % of the small tyre's own effective radius at the static loads (the default
    # calibration's offset, 0.334 against 0.33464 m)
    assert r == pytest.approx(static_rolling_radius(small, car), rel=3e-3)


def test_env_ecu_and_its_bosch_take_the_tyres_radius_unless_set():
    core = _env(tyre=str(SMALL)).unwrapped.core
    r = ecu_rolling_radius(read_tir(SMALL), default_vehicle())
    assert core.r_nominal == r and core.cst[K.C_R_NOM] == r
    assert core.abs_params.r_nominal == r and core.batch.qa[2] == default_bosch_abs().pack()[2]
    from abs_gym.physics.abs_bosch import QA_R_NOM

    assert core.batch.qa[QA_R_NOM] == r
    # set by the user: kept whatever the tyre
    core = _env(tyre=str(SMALL), sensor=SensorParams(r_nominal=0.32)).unwrapped.core
    assert core.r_nominal == 0.32 and core.batch.qa[QA_R_NOM] == 0.32
    # a given Bosch configuration keeps its own radius; the ECU's observation is the sensor's
    qp = dataclasses.replace(default_bosch_abs(), r_nominal=0.31)
    core = _env(tyre=str(SMALL), abs_params=qp).unwrapped.core
    assert core.r_nominal == r and core.batch.qa[QA_R_NOM] == 0.31


def test_bosch_baseline_uses_the_envs_calibration():
    env = _env(tyre=str(SMALL), action_mode="valve", decision_period=None)
    env.reset(seed=0, options=STRAIGHT_DRY)
    pol = BoschAbsPolicy()
    pol.reset(env)
    assert pol.abs.params.r_nominal == env.unwrapped.core.r_nominal < 0.31
    # the simulator's closed loop too
    sim = Simulator(tyre=str(SMALL))
    assert calibrated_controller("bosch", sim).params.r_nominal == env.unwrapped.core.r_nominal
    assert calibrated_controller("bosch", Simulator()) == "bosch"  # default tyre: unchanged


def _brake_application(**kw):
    env = _env(tyre=str(SMALL), **kw)
    obs, _ = env.reset(seed=0, options=STRAIGHT_DRY)
    core = env.unwrapped.core
    return core, obs, core.batch.X[0]


def test_radius_adaptation_learns_the_fitted_tyre_in_the_lead_in():
    """An ECU left at the big tyre's 0.334 m on the small tyre: without adaptation its fused
    speed estimate is ~10 % high at brake application, with it within 0.3 % of the truth."""
    wrong = SensorParams(r_nominal=0.334)
    core, obs, x = _brake_application(sensor=wrong)
    assert core.wheel_speed_scale[0] == 1.0
    v_true = x[S.S_U]
    v_est = core.E[0, K.E_VHAT]
    assert v_est / v_true - 1 > 0.08
    core, obs, x = _brake_application(sensor=wrong, radius_adaptation=True)
    r = core.rolling_radius[0]
    # the front wheels' free-rolling radius U / omega at brake application (straight: no yaw
    # term); the ECU's is its mean over the lead-in's last 0.5 s of steady cruise
    r_free = x[S.S_U] / x[S.S_WSS]
    assert r == pytest.approx(r_free, rel=1e-6)
    # the window is the same physics steps: the state at brake application is unchanged
    _, _, x_off = _brake_application(sensor=wrong)
    np.testing.assert_array_equal(x, x_off)
    # and that is the tyre's effective rolling radius at its load, within 0.5 %
    assert r == pytest.approx(static_rolling_radius(read_tir(SMALL), default_vehicle()), rel=5e-3)
    assert core.E[0, K.E_VHAT] == pytest.approx(v_true, rel=3e-3)
    # the correction is clipped: a radius off by more than ADAPT_MAX is not learnt in full
    core, _, _ = _brake_application(sensor=SensorParams(r_nominal=0.45), radius_adaptation=True)
    assert core.wheel_speed_scale[0] == pytest.approx(1.0 - ADAPT_MAX)


def test_radius_adaptation_averages_the_tone_ring_noise():
    """With tone-ring sensors (tooth-pitch errors, 1 us timer) one reading at brake application
    scatters the radius by ~0.5 % over seeds; the lead-in's 250 ECU periods bring it below
    0.05 %, within 0.05 % of the ideal sensor's radius."""
    wrong = dict(sensor=SensorParams.tone_ring(r_nominal=0.334), radius_adaptation=True)
    env = _env(tyre=str(SMALL), **wrong)
    r = []
    for seed in range(8):
        env.reset(seed=seed, options=STRAIGHT_DRY)
        r.append(env.unwrapped.core.rolling_radius[0])
    r_ideal = _brake_application(sensor=SensorParams(r_nominal=0.334), radius_adaptation=True)[
        0
    ].rolling_radius[0]
    assert np.std(r) / np.mean(r) < 5e-4
    assert np.mean(r) == pytest.approx(r_ideal, rel=5e-4)


def test_radius_adaptation_is_bitwise_off_by_default():
    """Adaptation off: factor exactly 1, the same trajectory bit for bit as before."""
    a = _env(action_mode="valve")
    b = _env(action_mode="valve", radius_adaptation=False)
    for env in (a, b):
        env.reset(seed=1, options=STRAIGHT_DRY)
    for _ in range(50):
        oa = a.step(np.full(4, 2))[0]
        ob = b.step(np.full(4, 2))[0]
    np.testing.assert_array_equal(oa, ob)
    assert a.unwrapped.core.wheel_speed_scale[0] == 1.0


def _distance(policy, env, surface):
    obs, _ = env.reset(seed=1000, options=STRAIGHT_DRY | {"surface": surface})
    policy.reset(env)
    while True:
        a, _ = policy.predict(obs)
        obs, _, te, tr, info = env.step(a)
        if te or tr:
            return info["braking_distance_m"]


@pytest.mark.parametrize("surface", ["dry", "wet"])
def test_tyre_size_change_moves_the_shipped_policy_no_more_than_the_physics(surface):
    """The case the calibration fixes: the shipped policy on a smaller tyre stopped in 57.3 /
    72.8 m against Bosch's 25.8 / 42.6 m with the uncalibrated ECU. Calibrated, its distance
    moves by no more than the Bosch ABS's does (the physics of the smaller tyre), and it stays
    shorter than Bosch."""
    pytest.importorskip("stable_baselines3")
    from agents.evaluate import resolve_policy

    pol = resolve_policy(str(SHIPPED))
    out = {}
    for label, kw in (
        ("default", {}),
        ("small", {"tyre": str(SMALL)}),
        ("uncalibrated", {"tyre": str(SMALL), "sensor": SensorParams(r_nominal=0.334)}),
        (
            "adapted",
            {
                "tyre": str(SMALL),
                "sensor": SensorParams(r_nominal=0.334),
                "radius_adaptation": True,
            },
        ),
    ):
        env = _env(**pol.env_kwargs, **kw)
        benv = _env(action_mode="valve", **kw)
        out[label] = (_distance(pol, env, surface), _distance(BoschAbsPolicy(), benv, surface))
    (d0, b0), (d1, b1) = out["default"], out["small"]
    assert d1 < b1  # still shorter than Bosch on the small tyre
    assert abs(d1 / d0 - 1) <= max(abs(b1 / b0 - 1), 0.01)
    # the uncalibrated ECU: the failure this calibration fixes (> 1.5 x Bosch)
    assert out["uncalibrated"][0] > 1.5 * b1
    # the adapting ECU recovers the calibrated result within 1 %
    assert out["adapted"][0] == pytest.approx(d1, rel=0.01)


def test_policy_slip_features_use_the_envs_radius():
    """A PolicyIO with slip features computes them as the ECU does: with the env ECU's rolling
    radius of the episode (calibrated for the tyre, adapted if the ECU adapts)."""
    pytest.importorskip("stable_baselines3")
    from agents.sb3_policy import load_sb3_policy

    shipped = load_sb3_policy(SHIPPED)
    io = dataclasses.replace(shipped.io, slip_features=True)
    from agents.sb3_policy import SB3Policy

    pol = SB3Policy(shipped.model, None, name="features", io=io)
    assert pol.io.r_nominal == 0.334
    env = _env(**pol.env_kwargs, tyre=str(SMALL))
    env.reset(seed=0, options=STRAIGHT_DRY)
    pol.reset(env)
    assert pol.io.r_nominal == env.unwrapped.core.r_nominal < 0.31
    env = _env(**pol.env_kwargs, tyre=str(SMALL), sensor=SensorParams(r_nominal=0.334),
               radius_adaptation=True)  # fmt: skip
    env.reset(seed=0, options=STRAIGHT_DRY)
    pol.reset(env)
    assert pol.io.r_nominal == pytest.approx(env.unwrapped.core.rolling_radius[0], rel=1e-15)


def test_the_ecu_radius_compiles_nothing_in_a_warm_process(tmp_path):
    """The effective rolling radius of a tyre the env is given comes from a cached entry kernel:
    a second process on the same cache compiles no kernel of the package (a helper called from
    Python would compile an uncached twin, and print the compile line, in every process), and
    it equals the helper's value at each load."""
    import os
    import subprocess
    import sys

    from abs_gym.physics.magic_formula import mf_effective_radius
    from abs_gym.sim.calibration import _effective_radii

    path = Path(__file__).resolve().parents[1] / "configs" / "tyre" / "pac2002_185_65R15.tir"
    tyre = read_tir(path)
    p = np.ascontiguousarray(tyre.pack(), dtype=np.float64)
    loads = np.array([3000.0, 4200.0, 5100.5])
    np.testing.assert_array_equal(
        _effective_radii(p, loads), [mf_effective_radius(p, float(fz)) for fz in loads]
    )
    script = f"""
import sys
from numba.core import event
seen = []
class L(event.Listener):
    def on_start(self, ev):
        d = ev.data.get("dispatcher") if isinstance(ev.data, dict) else None
        m = getattr(getattr(d, "py_func", None), "__module__", "") or ""
        if m.startswith("abs_gym"):
            seen.append(m)
    def on_end(self, ev):
        pass
event.register("numba:compile", L())
from abs_gym.params.tir import read_tir
from abs_gym.params.vehicle import default_vehicle
from abs_gym.sim.calibration import static_rolling_radius
r = static_rolling_radius(read_tir({str(path)!r}), default_vehicle())
print(len(seen), r.hex())
"""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    runs = [
        subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True)
        for _ in range(2)
    ]
    assert all(r.returncode == 0 for r in runs), runs[-1].stderr
    (n1, r1), (n2, r2) = (r.stdout.split() for r in runs)
    assert int(n1) > 0 and int(n2) == 0 and r1 == r2
