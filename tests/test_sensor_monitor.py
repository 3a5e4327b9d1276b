"""The env ECU's sensor monitor (``sensor_monitor``): a lost or stuck wheel-speed signal is found
and replaced by the axle partner's; a healthy sensor is never rejected (bit-identical episodes)."""

from __future__ import annotations

import numpy as np
import pytest

from abs_gym.envs import kernel as K
from abs_gym.envs.core import BrakingCore
from abs_gym.errors import ConfigError
from abs_gym.physics.state import S_WSS


def _monitor_reference(readings, scale, dv, nsame, vmin):
    """Plain-Python reference of ``kernel._monitor`` over a sequence of readings of one wheel:
    the index of the period the sensor is rejected in (None: never)."""
    last, same = readings[0], 0
    for t, now in enumerate(readings[1:], start=1):
        if (last - now) * scale > dv:
            return t
        if now == last and now * scale > vmin:
            same += 1
            if same >= nsame:
                return t
        else:
            same = 0
        last = now
    return None


@pytest.mark.parametrize(
    "readings",
    [
        [60.0, 59.5, 59.0, 0.0, 0.0],  # a dropout
        [60.0, 59.0, 58.0] + [58.0] * 30,  # stuck
        [60.0 - 0.4 * k for k in range(100)],  # a hard but physical deceleration
        [3.0] * 40,  # a slow wheel reading the same (a tone ring between teeth): not stuck
        [60.0, 50.0],  # a fall of 3.3 m/s in one period
        [60.0, 52.0, 60.0],
    ],
)
def test_monitor_matches_its_reference(readings):
    cst = np.zeros(K.C_N)
    cst[K.C_R_NOM] = 0.3
    cst[K.C_MON] = 1.0
    cst[K.C_MON_DV], cst[K.C_MON_NSAME], cst[K.C_MON_VMIN] = 3.0, 25.0, 5.0
    e = np.zeros(K.E_N)
    e[K.E_WSCALE] = 1.0
    x = np.zeros(200)
    e[K.E_SLAST : K.E_SLAST + 4] = readings[0]
    got = None
    for t, r in enumerate(readings[1:], start=1):
        x[S_WSS : S_WSS + 4] = r
        K._monitor(x, e, cst)
        if got is None and e[K.E_SFLAG] > 0.5:
            got = t
    assert got == _monitor_reference(readings, 0.3, 3.0, 25, 5.0)


def _episode(monitor: bool, **options):
    from abs_gym.envs.braking import AbsBrakingEnv

    env = AbsBrakingEnv(action_mode="slip_target", slip_target_mid=0.1, decision_period=0.01,
                        sensor_monitor=monitor)  # fmt: skip
    o, info = env.reset(seed=3, options=options)
    obs = [o]
    done = False
    while not done:
        o, _, term, trunc, info = env.step(np.zeros(4, dtype=np.float32))
        obs.append(o)
        done = term or trunc
    return np.array(obs), info


@pytest.mark.parametrize(
    "options",
    [
        {"tyre_model": "contact_mass", "surface": "dry", "manoeuvre": "turn"},
        {"tyre_model": "stretched_string", "surface": "snow", "manoeuvre": "straight",
         "road": "C", "sensor": "tone_ring"},
        {"tyre_model": "contact_mass", "surface": "wet", "manoeuvre": "straight",
         "sensor": "tone_ring", "speed": 120 / 3.6},
    ],
)  # fmt: skip
def test_healthy_sensors_are_never_rejected(options):
    off, info_off = _episode(False, **dict(options))
    on, info_on = _episode(True, **dict(options))
    assert info_on["sensors_rejected"] == []
    np.testing.assert_array_equal(on, off)  # bit for bit: the monitor only watches
    assert info_on["braking_distance_m"] == info_off["braking_distance_m"]


@pytest.mark.parametrize(
    "fault, wheel",
    [
        ({"kind": "sensor_dropout", "wheel": "FL", "t_start": 0.3}, "FL"),
        ({"kind": "sensor_stuck", "wheel": "RR", "t_start": 0.5}, "RR"),
    ],
)
def test_a_lost_or_stuck_signal_is_replaced_by_the_axle_partner(fault, wheel):
    opts = {"tyre_model": "contact_mass", "surface": "dry", "manoeuvre": "straight",
            "faults": [fault]}  # fmt: skip
    off, info_off = _episode(False, **dict(opts))
    on, info_on = _episode(True, **dict(opts))
    assert info_on["sensors_rejected"] == [wheel]
    w = ("FL", "FR", "RL", "RR").index(wheel)
    from abs_gym.envs import observation as ob

    # after the detection the rejected wheel reads as its partner
    np.testing.assert_array_equal(on[-5:, ob.O_OMEGA + w], on[-5:, ob.O_OMEGA + (w ^ 1)])
    # a constant slip target: with the partner's signal the stop is shorter than without
    assert info_on["braking_distance_m"] < info_off["braking_distance_m"]


def test_sensor_monitor_must_be_a_bool():
    with pytest.raises(ConfigError, match="sensor_monitor"):
        BrakingCore(1, sensor_monitor="yes")
