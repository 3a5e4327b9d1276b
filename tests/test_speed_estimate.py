"""The env ECU's vehicle-speed estimate with ``free_wheel_reference``: an unbraked wheel that is
not spinning up pulls the estimate down to it (the accelerometer integral misses U' = a_x + V r
when the car yaws and slides, and the estimate then runs away above the car, so every slip
estimate reads too large and the slip loop releases the brakes); off by default (the same
episodes bit for bit)."""

from __future__ import annotations

import numpy as np
import pytest

from abs_gym.envs import kernel as K
from abs_gym.envs.braking import AbsBrakingEnv
from abs_gym.envs.task import TaskParams
from abs_gym.errors import ConfigError
from abs_gym.physics import state as S
from abs_gym.physics.abs_bosch import LPD_INIT, LPD_X, LPD_Y
from abs_gym.units import G

FAULT = [{"kind": "inlet_stuck", "wheel": "FR", "position": "closed"}]
#: slip targets that brake the other three wheels hard (0.16-0.19): with the front-right
#: brake dead the car yaws into a slide (sideslip ~3 m/s) (sideslip 3-4 m/s) within 1.5 s on dry asphalt
SPIN_ACTION = np.array([0.6, 0.8, 0.7, 0.7], dtype=np.float32)


def _env(**kw):
    return AbsBrakingEnv(action_mode="slip_target", slip_target_mid=0.1, decision_period=0.01, **kw)


def _spin_episode(free: bool):
    env = _env(free_wheel_reference=free)
    env.reset(seed=1, options={"tyre_model": "modified_string", "surface": "dry",
                               "manoeuvre": "straight", "faults": FAULT})  # fmt: skip
    core = env.unwrapped.core
    err, side, done, info = [], [], False, {}
    while not done:
        _, _, term, trunc, info = env.step(SPIN_ACTION)
        x, e = core.batch.X[0], core.E[0]
        err.append(e[K.E_VHAT] - x[S.S_U])
        side.append(abs(x[S.S_V]))
        done = term or trunc
    env.close()
    return np.array(err), np.array(side), info


def test_option_packs_its_rate_and_is_off_by_default():
    assert TaskParams().pack()[K.C_OBS_FREE] == 0.0
    cst = TaskParams(free_wheel_reference=True).pack()
    assert cst[K.C_OBS_FREE] == pytest.approx(1.2 * G)
    assert cst[K.C_OBS_FREE_ATOL] == pytest.approx(1.0)
    with pytest.raises(ConfigError, match="free_wheel_reference"):
        TaskParams(free_wheel_reference=1)


def test_a_free_wheel_holds_the_estimate_when_the_car_slides():
    err0, side0, info0 = _spin_episode(False)
    err1, side1, info1 = _spin_episode(True)
    assert min(side0.max(), side1.max()) > 2.0  # the car slides (sideslip velocity > 2 m/s)
    # without: the estimate runs away above the car (5 m/s), the brakes are released and the
    # car rolls on (127 m against 43 m)
    assert err0.max() > 3.0
    # with: the dead front-right wheel (unbraked, rolling) holds the estimate within 0.6 m/s of
    # the car's longitudinal speed U (0.5 m/s at a sideslip of 4.4 m/s: the rolling wheel
    # points along its steer angle, not along the body)
    assert err1.max() < 0.6
    assert info1["braking_distance_m"] < 0.5 * info0["braking_distance_m"]


def _ecu_arrays():
    """Live arrays of one env row just after its brake application: the kernel's inputs."""
    env = _env()
    env.reset(seed=0, options={"tyre_model": "contact_mass", "surface": "wet"})
    core = env.unwrapped.core
    b = core.batch
    return env, b.X[0].copy(), b.RS[0].copy(), b.sim.pv, core.E[0].copy(), core.cst.copy()


def _one_period(x, rs, pv, e, cst):
    e = e.copy()
    K.ecu_update(x, rs, pv, e, cst, np.zeros(4), x[S.S_DIST], np.zeros(K.N_TERMS))
    return e[K.E_VHAT]


@pytest.mark.parametrize("spinning_up", [False, True])
def test_one_period_against_its_formula(spinning_up):
    """The estimate 1 m/s above four unbraked wheels rolling at 15 m/s: in one ECU period it
    takes the accelerometer's step, then falls by min(k (v_w - v), dt a_free) (k = dt obs_gain);
    wheels spinning back up (their filtered acceleration 40 m/s^2, far above the car's) are no
    reference, and the old cap (obs_amax) applies, as without the option."""
    env, x, rs, pv, e, cst = _ecu_arrays()
    try:
        dt = cst[K.C_DT]
        scale = e[K.E_WSCALE] * cst[K.C_R_NOM]
        a_wheel = 40.0 if spinning_up else -2.0  # [m/s^2] at the rim
        x[S.S_R] = 0.0
        x[S.O_PCAL : S.O_PCAL + 4] = 0.0
        x[S.O_AX] = -2.0
        x[S.S_WSS : S.S_WSS + 4] = 15.0 / scale
        for w in range(4):  # each filter in its steady state of the wheel's acceleration
            f = K.E_FILT + w * K.LPD_N_STATE
            e[f + LPD_INIT] = 1.0
            e[f + LPD_X] = (15.0 - a_wheel * dt) / scale
            e[f + LPD_Y] = a_wheel / scale
        e[K.E_VHAT] = e[K.E_VEST] = 16.0
        pred = 16.0 + dt * x[S.O_AX]
        k = min(1.0, dt * cst[K.C_OBS_GAIN])
        cst[K.C_OBS_FREE] = 0.0
        old = _one_period(x, rs, pv, e, cst)
        assert old == pytest.approx(pred + max(k * (15.0 - pred), -dt * cst[K.C_OBS_AMAX]))
        cst[K.C_OBS_FREE], cst[K.C_OBS_FREE_ATOL] = 1.2 * G, 1.0
        new = _one_period(x, rs, pv, e, cst)
        if spinning_up:
            assert new == old
        else:
            assert new == pytest.approx(pred + max(k * (15.0 - pred), -dt * 1.2 * G))
            assert new < old - 0.01
    finally:
        env.close()
