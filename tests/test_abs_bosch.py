"""Bosch-style 8-phase ABS: phase transitions, filter, select-low, deactivation, NaN, reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from abs_gym.errors import ConfigError
from abs_gym.params.abs import BoschAbsParams, default_bosch_abs
from abs_gym.params.loading import from_mapping, replace
from abs_gym.physics import abs_bosch as K
from abs_gym.sim.controllers import BoschAbs
from abs_gym.units import G
from tests.reference.abs_np import BoschAbsRef, LowPassDiffRef


@pytest.fixture(scope="module")
def qp() -> BoschAbsParams:
    """The scripted-cycle tests use the first release's set (configs/abs/bosch_v0.yaml), whose
    thresholds the scripts were written for; the current default is tested in
    test_defaults_and_pack and against the reference (every option)."""
    from abs_gym._paths import config_path

    return BoschAbsParams.from_yaml(config_path("abs", "bosch_v0.yaml"))


# ---- parameters ------------------------------------------------------------------------------------


def test_defaults_and_pack(qp):
    assert qp.duty_cycle == pytest.approx(6 / 46)  # bosch_v0.yaml
    assert qp.slip_guard_phase_4 and not qp.vref_adaptive  # the first release's cycle
    d = default_bosch_abs()
    assert d.ecu_period == pytest.approx(2e-3)
    assert d.filter_cutoff == 15.0
    assert d.v_deactivate == pytest.approx(7 / 3.6)
    assert d.duty_cycle == pytest.approx(3.907 / (3.907 + 24.0))
    assert not d.slip_guard_phase_4 and not d.vref_adaptive and d.slip_decel_ref == 0.0
    q = d.pack()
    assert q[K.QA_GUARD_PHASE_4] == 0.0 and q[K.QA_DECEL_A] == d.decel_a
    q = qp.pack()
    assert q.shape == (K.QA_N,) and q.dtype == np.float64
    assert q[K.QA_DECEL_A] == qp.decel_a and q[K.QA_T_HOLD_2_MAX] == qp.t_hold_2_max


@pytest.mark.parametrize(
    "override, match",
    [
        (dict(accel_A=30.0), "accel_A"),  # below +a
        (dict(v_activate=1.0), "v_activate"),
        (dict(lambda_1=0.0), "lambda_1"),
        (dict(lambda_1=0.7), "lambda_1"),
        (dict(filter_cutoff=200.0), "filter_cutoff"),
        (dict(t_pulse=30.0), "t_pulse"),  # seconds where ms were meant
        (dict(t_pause=1e-4), "t_pause"),  # shorter than one ECU period
        (dict(decel_a=-5.0), "decel_a"),
        (dict(ecu_period=0.5), "ecu_period"),
        (dict(deccel_a=1.0), "did you mean 'decel_a'"),
    ],
)
def test_validation(qp, override, match):
    with pytest.raises(ConfigError, match=match):
        replace(qp, **override)


def test_missing_key():
    with pytest.raises(ConfigError, match="missing"):
        from_mapping(BoschAbsParams, {"decel_a": 100.0})


# ---- the 15 Hz low-pass differentiator -------------------------------------------------------------


def _gain(fc, T, f, n_periods=30):
    s = np.zeros(K.LPD_N_STATE)
    n = int(round(n_periods / (f * T)))
    t = T * np.arange(n)
    x = np.sin(2 * np.pi * f * t)
    y = np.array([K.lpdiff_step(s, xi, T, fc) for xi in x])
    tail = y[n // 2 :]  # steady state
    return (tail.max() - tail.min()) / 2 / (2 * np.pi * f)  # relative to an ideal derivative


def test_filter_cutoff_minus_3db_at_15hz(qp):
    T, fc = qp.ecu_period, qp.filter_cutoff
    freqs = np.linspace(5.0, 40.0, 36)
    gains = np.array([_gain(fc, T, f) for f in freqs])
    assert gains[0] > 0.9  # passes low frequencies as a differentiator
    assert np.all(np.diff(gains) < 0)
    f3 = np.interp(-1 / np.sqrt(2), -gains, freqs)  # where the gain crosses -3 dB
    assert f3 == pytest.approx(15.0, rel=0.03), f3
    assert _gain(fc, T, 15.0) == pytest.approx(1 / np.sqrt(2), rel=0.03)


def test_filter_ramp_gives_exact_slope_and_matches_reference(qp):
    T, fc = qp.ecu_period, qp.filter_cutoff
    s = np.zeros(K.LPD_N_STATE)
    ref = LowPassDiffRef(fc, T)
    rng = np.random.default_rng(1)
    x = np.cumsum(rng.normal(size=500))
    for xi in x:
        assert K.lpdiff_step(s, xi, T, fc) == pytest.approx(ref(xi), rel=1e-12, abs=1e-9)
    s[:] = 0.0
    y = [K.lpdiff_step(s, -20.0 * k * T, T, fc) for k in range(400)]
    assert y[-1] == pytest.approx(-20.0, rel=1e-9)
    b, c = K.lpdiff_coeffs(fc, T)
    assert 0.0 < -c < 1.0  # real positive pole: no ringing


# ---- scripted wheel-speed profiles -----------------------------------------------------------------


class Script:
    """Drives the kernel with wheel speeds: wheels 1-3 follow the car at ``decel``; wheel 0's
    angular acceleration is chosen by ``rule(phase, t_in_phase)``."""

    def __init__(self, qp, v0=25.0, decel=0.6 * G, p_master=120e5):
        self.qp = qp
        self.qa = qp.pack()
        self.cs = np.zeros(K.ABS_N_STATE)
        K.bosch_reset(self.cs, self.qa)
        self.T = qp.ecu_period
        self.v = v0
        self.decel = decel
        self.w = np.full(4, v0 / qp.r_nominal)
        self.pm = p_master
        self.cmd = np.zeros(4)
        self.log = []

    def ch(self, c, slot):
        return self.cs[K.CS_CH + c * K.CH_N + slot]

    def run(self, rule, n, wheel=0, cap=False):
        for _ in range(n):
            ph = int(self.ch(0 if wheel < 2 else 2, K.CH_PHASE))
            tph = self.ch(0 if wheel < 2 else 2, K.CH_T)
            a = rule(ph, tph)
            self.v -= self.decel * self.T
            w_car = self.v / self.qp.r_nominal
            for i in range(4):
                if i != wheel:
                    self.w[i] = w_car
            self.w[wheel] = max(self.w[wheel] + a * self.T, 0.0)
            if cap:  # a braked wheel does not overtake the car
                self.w[wheel] = min(self.w[wheel], w_car)
            K.bosch_step(self.cs, self.qa, self.T, self.w, self.pm, self.cmd)
            self.log.append(
                dict(
                    phase=[int(self.ch(c, K.CH_PHASE)) for c in range(3)],
                    cmd=self.cmd.copy(),
                    alpha=self.cs[K.CS_ALPHA : K.CS_ALPHA + 4].copy(),
                    alpha_sl=self.cs[K.CS_ALPHA_SL],
                    vref=[self.ch(c, K.CH_VREF) for c in range(3)],
                    v_est=self.cs[K.CS_VVEH],
                    w=self.w.copy(),
                    cycles=[int(self.ch(c, K.CH_CYCLES)) for c in range(3)],
                )
            )
        return self


def _cycle_rule(qp):
    """Wheel acceleration that walks the state machine through one full cycle and more."""

    def rule(ph, t):
        if ph == 1:
            return -2.0 * qp.decel_a  # deceleration beyond -a
        if ph == 2:
            return -1.5 * qp.decel_a  # keeps slipping (towards lock) until lambda_1
        if ph == 3:
            return -20.0 if t < 0.02 else 0.5 * qp.accel_A  # re-accelerates after release
        if ph == 4:
            return 3.0 * qp.accel_A  # beyond +A
        if ph == 5:
            return 3.0 * qp.accel_A if t < 0.02 else 0.5 * (qp.accel_a + qp.accel_A)
        if ph == 6:
            return 0.2 * qp.accel_a  # below +a
        if ph == 7:
            return -10.0 if t < 0.1 else -2.0 * qp.decel_a  # pulses, then towards lock again
        return 0.0

    return rule


def _sequence(log, c=0):
    seq = [log[0]["phase"][c]]
    for e in log:
        if e["phase"][c] != seq[-1]:
            seq.append(e["phase"][c])
    return seq


def test_full_cycle_phase_sequence(qp):
    s = Script(qp).run(_cycle_rule(qp), 600)
    seq = _sequence(s.log)
    assert seq[:12] == [1, 2, 3, 4, 5, 6, 7, 3, 4, 5, 6, 7], seq
    assert s.log[-1]["cycles"][0] >= 1
    # the other channels were never disturbed
    assert all(e["phase"][1] == 1 and e["phase"][2] == 1 for e in s.log)


def test_transition_conditions_and_commands(qp):
    s = Script(qp).run(_cycle_rule(qp), 600)
    lam, T = qp.lambda_1, qp.ecu_period
    expected_cmd = {1: 1.0, 2: 0.0, 3: -1.0, 4: 0.0, 5: 1.0, 6: 0.0}
    run = 0  # steps spent in the previous phase before a transition
    for k in range(1, len(s.log)):
        prev, cur = s.log[k - 1]["phase"][0], s.log[k]["phase"][0]
        a = s.log[k]["alpha"][0]
        run = run + 1 if prev == s.log[max(k - 2, 0)]["phase"][0] or k == 1 else 1
        timed_out = lambda t_max: run * T + 1e-9 >= t_max  # noqa: E731,B023
        if cur in expected_cmd:
            assert s.log[k]["cmd"][0] == expected_cmd[cur], (k, cur)
        if prev == cur:
            continue
        if (prev, cur) == (1, 2):
            assert a < -qp.decel_a
            assert s.log[k]["vref"][0] == s.log[k]["v_est"]
        elif (prev, cur) == (2, 3):
            v = qp.r_nominal * s.log[k]["w"][0]
            assert v < (1 - lam) * s.log[k]["vref"][0]
        elif (prev, cur) == (3, 4):
            assert a > 0 and s.log[k - 1]["alpha"][0] <= 0
        elif (prev, cur) == (4, 5):
            assert a > qp.accel_A or timed_out(qp.t_apply_delay)
        elif (prev, cur) == (5, 6):
            assert a <= qp.accel_A
        elif (prev, cur) == (6, 7):
            assert a < qp.accel_a or timed_out(qp.t_hold_6)
        elif (prev, cur) == (7, 3):
            assert a < -qp.decel_a
            assert s.log[k]["cycles"][0] == s.log[k - 1]["cycles"][0] + 1
        else:
            raise AssertionError(f"unexpected transition {prev}->{cur} at step {k}")
    # V_Ref falls at the preset deceleration during phase 2
    k2 = [k for k in range(1, len(s.log)) if s.log[k]["phase"][0] == 2]
    vr = np.array([s.log[k]["vref"][0] for k in k2[:5]])
    np.testing.assert_allclose(np.diff(vr), -qp.vref_decel * T, rtol=1e-9)


def test_phase7_pulse_train(qp):
    s = Script(qp).run(_cycle_rule(qp), 600)
    log = s.log
    k7 = next(k for k in range(len(log)) if log[k]["phase"][0] == 7)
    n_pulse = round(qp.t_pulse / qp.ecu_period)
    n_pause = round(qp.t_pause / qp.ecu_period)
    cmds = []
    for e in log[k7:]:
        if e["phase"][0] != 7:
            break
        cmds.append(e["cmd"][0])
    pattern = ([1.0] * n_pulse + [0.0] * n_pause) * 10
    assert len(cmds) > n_pulse + n_pause
    assert cmds == pattern[: len(cmds)]


def test_phase4_and_phase6_timeouts(qp):
    """Phase 4 lasts exactly the apply delay when +A is never reached, phase 6 exactly its hold
    time when the acceleration stays between +a and +A."""
    base = _cycle_rule(qp)

    def rule(ph, t):
        if ph == 4:
            return 0.3 * qp.accel_A  # positive but below +A: the timer ends phase 4
        if ph == 6:
            return 0.5 * (qp.accel_a + qp.accel_A)  # between +a and +A: the timer ends phase 6
        if ph == 5:
            return 0.5 * (qp.accel_a + qp.accel_A)
        return base(ph, t)

    s = Script(qp).run(rule, 400)
    ph = np.array([e["phase"][0] for e in s.log])

    # the first phase-4 and phase-6 stretches
    def first_len(p):
        k = int(np.argmax(ph == p))
        n = 0
        while k + n < len(ph) and ph[k + n] == p:
            n += 1
        return n

    assert first_len(4) == round(qp.t_apply_delay / qp.ecu_period)
    assert first_len(6) == round(qp.t_hold_6 / qp.ecu_period)
    assert first_len(5) == 1  # entered below +A: leaves at once


def test_phase2_guard_when_slip_threshold_never_reached(qp):
    """-a passed on the stable branch, then the wheel follows the car: the guard ends phase 2."""

    def rule(ph, t):
        if ph == 1:
            return -2.0 * qp.decel_a
        return -0.9 * G / qp.r_nominal  # decelerating like a car braking at 0.9 g

    s = Script(qp, decel=0.9 * G)
    s.run(lambda ph, t: -0.9 * G / qp.r_nominal, 5)  # settle the filter
    s.run(rule, 200)
    seq = _sequence(s.log)
    assert seq[:3] == [1, 2, 7], seq
    n2 = sum(1 for e in s.log if e["phase"][0] == 2)
    assert n2 == round(qp.t_hold_2_max / qp.ecu_period)


@pytest.mark.parametrize("guard", [0.0, 0.2])
def test_slip_guard(qp, guard):
    """In phase 7 a wheel that creeps into deep slip without ever passing -a: the guard releases
    it (7 -> 3, a new cycle); without the guard (the paper's cycle) it stays in phase 7."""
    p = replace(qp, slip_guard=guard)
    base = _cycle_rule(p)
    creep = -0.7 * p.decel_a  # steady deceleration, never beyond -a

    def rule(ph, t):
        return creep if ph == 7 else base(ph, t)

    s = Script(p, decel=0.3 * G).run(rule, 500)
    seq = _sequence(s.log)
    assert seq[:7] == [1, 2, 3, 4, 5, 6, 7], seq
    k7 = next(k for k, e in enumerate(s.log) if e["phase"][0] == 7)
    after = [e["phase"][0] for e in s.log[k7:]]
    if guard == 0.0:
        assert set(after) == {7}
    else:
        k3 = k7 + after.index(3)
        v = qp.r_nominal * s.log[k3]["w"][0]
        assert v < (1 - guard) * s.log[k3]["v_est"]
        assert v >= (1 - guard) * s.log[k3 - 1]["v_est"] - 0.1  # just crossed
        assert s.log[k3]["cycles"][0] == 1


# ---- select-low, deactivation, driver release ------------------------------------------------------


@pytest.mark.parametrize("slipping", [2, 3])
def test_select_low_rear(qp, slipping):
    s = Script(qp).run(_cycle_rule(qp), 400, wheel=slipping)
    seq = _sequence(s.log, c=2)
    assert seq[:8] == [1, 2, 3, 4, 5, 6, 7, 3], seq
    for e in s.log:
        assert e["cmd"][2] == e["cmd"][3]
        assert e["phase"][0] == 1 and e["phase"][1] == 1
    # the rear channel used the lower rear wheel's speed and its filtered derivative
    cs = s.cs
    base = K.CS_CH + K.CH_REAR * K.CH_N
    assert cs[base + K.CH_V] == pytest.approx(qp.r_nominal * min(s.w[2], s.w[3]))
    assert cs[base + K.CH_ALPHA] == cs[K.CS_ALPHA_SL]


def test_select_low_follows_lower_wheel_after_swap(qp):
    """Select-low: the wheel that is slower drives the channel, whichever it is."""
    s = Script(qp)
    s.run(lambda ph, t: 0.0, 10)
    # RL clearly slower than RR but both steady: the channel sees RL's speed
    s.w[2] -= 3.0
    K.bosch_step(s.cs, s.qa, s.T, s.w, s.pm, s.cmd)
    base = K.CS_CH + K.CH_REAR * K.CH_N
    assert s.cs[base + K.CH_V] == pytest.approx(qp.r_nominal * s.w[2])
    s.w[2] += 6.0
    K.bosch_step(s.cs, s.qa, s.T, s.w, s.pm, s.cmd)
    assert s.cs[base + K.CH_V] == pytest.approx(qp.r_nominal * s.w[3])


def test_low_speed_deactivation(qp):
    """Below v_deactivate every channel is off and commands apply (pressure follows the master);
    it is armed again only above v_activate."""
    s = Script(qp, v0=4.0, decel=2.0)
    base = _cycle_rule(qp)
    s.run(lambda ph, t: -2.0 / qp.r_nominal if ph == 0 else base(ph, t), 800, cap=True)
    v = np.array([e["v_est"] for e in s.log])
    ph = np.array([e["phase"] for e in s.log])
    cmd = np.array([e["cmd"] for e in s.log])
    off = v < qp.v_deactivate
    assert off.any() and (~off).any()
    assert np.all(ph[off] == 0) and np.all(cmd[off] == 1.0)
    assert np.all(ph[~off][:, 1] == 1)
    assert set(ph[~off][:, 0].tolist()) > {1}  # channel 0 was cycling when switched off
    # re-arming with hysteresis
    qa = qp.pack()
    cs = np.zeros(K.ABS_N_STATE)
    K.bosch_reset(cs, qa)
    out = np.zeros(4)
    for v_kmh, expect in [(7.5, 0), (7.9, 0), (8.1, 1), (7.5, 1), (6.9, 0), (7.9, 0), (8.5, 1)]:
        w = np.full(4, v_kmh / 3.6 / qp.r_nominal)
        cs[K.CS_INIT] = 0.0  # jump the estimate to the new speed
        K.bosch_step(cs, qa, qp.ecu_period, w, 100e5, out)
        assert cs[K.CS_PHASE_FL] == expect, v_kmh
        assert np.all(out == 1.0)


def test_driver_release_ends_cycle(qp):
    s = Script(qp).run(_cycle_rule(qp), 60)
    assert s.log[-1]["phase"][0] in (2, 3, 4, 5, 6, 7)
    s.pm = 0.5e5
    s.run(_cycle_rule(qp), 3)
    assert s.log[-1]["phase"] == [1, 1, 1]
    assert np.all(s.log[-1]["cmd"] == 1.0)


def test_vehicle_speed_estimate_is_own_and_rate_limited(qp):
    # the fixed slopes; synthetic jumps of all four wheels: the sensor check off
    qp = replace(qp, vref_adaptive=False, plausibility_accel=0.0)
    qa = qp.pack()
    cs = np.zeros(K.ABS_N_STATE)
    K.bosch_reset(cs, qa)
    out = np.zeros(4)
    T = qp.ecu_period
    w = np.full(4, 20.0 / qp.r_nominal)
    K.bosch_step(cs, qa, T, w, 100e5, out)
    assert cs[K.CS_VVEH] == pytest.approx(20.0)
    w[:] = 0.0  # all four wheels lock at once
    for k in range(1, 51):
        K.bosch_step(cs, qa, T, w, 100e5, out)
        assert cs[K.CS_VVEH] == pytest.approx(20.0 - qp.vref_max_decel * T * k)
    w[:] = 30.0 / qp.r_nominal  # a wheel spins up beyond the estimate
    v0 = cs[K.CS_VVEH]
    K.bosch_step(cs, qa, T, w, 100e5, out)
    assert cs[K.CS_VVEH] == pytest.approx(v0 + qp.vref_max_accel * T)


def _estimate_run(p, v0=20.0, decel=0.5 * G, slip_from=0.6, slip_to=0.9, slip=0.2, n=600):
    """The estimate of ``p`` for a car braking at ``decel`` whose four wheels roll in sync with it,
    except in [slip_from, slip_to) s where all four slip by ``slip`` at once (wet/snow)."""
    qa = p.pack()
    cs = np.zeros(K.ABS_N_STATE)
    K.bosch_reset(cs, qa)
    out = np.zeros(4)
    T = p.ecu_period
    est, true = [], []
    for k in range(n):
        t = k * T
        v = max(v0 - decel * t, 0.0)
        s = slip if slip_from <= t < slip_to else 0.0
        w = np.full(4, v * (1.0 - s) / p.r_nominal)
        K.bosch_step(cs, qa, T, w, 100e5, out)
        est.append(cs[K.CS_VVEH])
        true.append(v)
    return np.array(est), np.array(true)


def test_adaptive_estimate_extrapolates_when_all_wheels_slip(qp):
    """All four wheels slip 20 % at once for 0.3 s on a car braking at 0.5 g: the fastest-wheel
    estimate follows them down (error -20 % of the speed), the adaptive one extrapolates at the
    deceleration it measured while the wheels were in sync, within vref_margin x time."""
    fixed = replace(qp, vref_adaptive=False)
    adapt = replace(qp, vref_adaptive=True, vref_margin=2.0)
    T = qp.ecu_period
    ef, vt = _estimate_run(fixed)
    ea, _ = _estimate_run(adapt)
    k = int(round(0.85 / T))  # inside the slip burst
    assert ef[k] < vt[k] - 1.5  # falls at vref_max_decel towards the slipping wheels
    assert 0.0 <= vt[k] - ea[k] <= adapt.vref_margin * (0.85 - 0.6) + 0.05
    # in sync the adaptive estimate is the wheel speed
    k0 = int(round(0.5 / T))
    assert ea[k0] == pytest.approx(vt[k0], rel=1e-9)
    # after the burst the wheels are back in sync and the estimate follows them again
    k1 = int(round(1.0 / T))
    assert ea[k1] == pytest.approx(vt[k1], abs=0.05)


def test_adaptive_estimate_recovers_after_losing_sync(qp):
    """Wheels that stay below the extrapolation longer than vref_t_extrap (a car decelerating
    faster than measured): the estimate falls back to following the fastest wheel."""
    adapt = replace(qp, vref_adaptive=True, vref_margin=0.2, vref_t_extrap=0.2)
    T = qp.ecu_period
    est, vt = _estimate_run(adapt, slip_from=0.5, slip_to=2.0, slip=0.3, n=800)
    k = int(round(1.55 / T))
    assert est[k] == pytest.approx(0.7 * vt[k], rel=1e-6)


@pytest.mark.parametrize("in_phase_4", [True, False])
def test_slip_guard_phase_4_switch(qp, in_phase_4):
    """A wheel that stays deep in slip after the release: with slip_guard_phase_4 the guard
    releases it again during the phase-4 hold; without, phase 4 runs to its end first."""
    p = replace(qp, slip_guard=0.05, slip_guard_phase_4=in_phase_4, vref_adaptive=False,
                t_apply_delay=0.04)  # fmt: skip
    base = _cycle_rule(p)

    def rule(ph, t):
        return 5.0 if ph == 4 else base(ph, t)  # phase 4: the wheel barely re-accelerates

    s = Script(p, decel=0.3 * G).run(rule, 300)
    seq = _sequence(s.log)
    assert seq[:4] == [1, 2, 3, 4], seq
    if in_phase_4:
        assert seq[4] == 3, seq
    else:
        assert seq[4] == 5, seq


# ---- NaN / bad input -------------------------------------------------------------------------------


def test_kernel_nan_input_gives_nan_commands_and_keeps_state(qp):
    qa = qp.pack()
    cs = np.zeros(K.ABS_N_STATE)
    K.bosch_reset(cs, qa)
    out = np.zeros(4)
    w = np.full(4, 50.0)
    K.bosch_step(cs, qa, qp.ecu_period, w, 100e5, out)
    before = cs.copy()
    w[1] = np.nan
    K.bosch_step(cs, qa, qp.ecu_period, w, 100e5, out)
    assert np.all(np.isnan(out))
    np.testing.assert_array_equal(cs, before)
    w[1] = 50.0
    K.bosch_step(cs, qa, qp.ecu_period, w, np.inf, out)
    assert np.all(np.isnan(out))
    K.bosch_step(cs, qa, 0.0, w, 100e5, out)
    assert np.all(np.isnan(out))


def test_wrapper_rejects_bad_input():
    abs_ = BoschAbs()
    with pytest.raises(ValueError, match="non-finite"):
        abs_.step([50.0, np.nan, 50.0, 50.0], 100e5)
    with pytest.raises(ValueError, match="p_master"):
        abs_.step([50.0] * 4, float("nan"))
    with pytest.raises(ValueError, match="shape"):
        abs_.step([50.0] * 3, 100e5)
    with pytest.raises(TypeError):
        BoschAbs(params={"decel_a": 1})


def _random_profile(qp, rng, n=3000):
    """Random-ish wheel speeds: a braking car with bursts of wheel slip and recovery."""
    T = qp.ecu_period
    v = rng.uniform(15, 30)
    w = np.full(4, v / qp.r_nominal)
    out = []
    slip = np.zeros(4)
    for k in range(n):
        v = max(v - rng.uniform(0.3, 1.0) * G * T, 0.0)
        slip += rng.normal(0, 0.02, 4) + np.where(rng.random(4) < 0.01, 0.3, 0.0)
        slip = np.clip(slip * 0.97, -0.05, 1.0)
        w = (v / qp.r_nominal) * (1 - slip) + rng.normal(0, 0.05, 4)
        pm = 120e5 if k < int(0.8 * n) or k > int(0.85 * n) else 0.0
        out.append((np.maximum(w, 0.0), pm))
    return out


def test_no_nan_on_finite_input(qp):
    rng = np.random.default_rng(7)
    abs_ = BoschAbs(qp)
    for w, pm in _random_profile(qp, rng, 2000):
        cmd = abs_.step(w, pm)
        assert np.all(np.isfinite(cmd)) and set(cmd.tolist()) <= {-1.0, 0.0, 1.0}
    assert np.all(np.isfinite(abs_.state))


# ---- reference and wrapper ----------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("variant", ["default", "v0", "legacy", "adaptive"])
def test_kernel_matches_plain_python_reference(qp, seed, variant):
    if variant == "default":
        qp = default_bosch_abs()
    elif variant == "legacy":  # the first release's readings: fixed slopes, guard also in phase 4
        qp = replace(qp, vref_adaptive=False, slip_guard_phase_4=True)
    elif variant == "adaptive":
        qp = replace(qp, vref_adaptive=True, slip_guard_phase_4=False, vref_margin=0.7,
                     vref_t_sync=0.03, vref_t_extrap=0.2, slip_decel_ref=6.0)  # fmt: skip
    rng = np.random.default_rng(seed)
    qa = qp.pack()
    cs = np.zeros(K.ABS_N_STATE)
    K.bosch_reset(cs, qa)
    out = np.zeros(4)
    ref = BoschAbsRef(qp)
    seen = set()
    for k, (w, pm) in enumerate(_random_profile(qp, rng, 2500)):
        K.bosch_step(cs, qa, qp.ecu_period, w, pm, out)
        rc = ref.step(w, pm)
        assert out.tolist() == rc, k
        assert [
            int(cs[K.CS_PHASE_FL]),
            int(cs[K.CS_PHASE_FR]),
            int(cs[K.CS_PHASE_REAR]),
        ] == ref.phases
        np.testing.assert_allclose(cs[K.CS_ALPHA : K.CS_ALPHA + 4], ref.alpha, rtol=1e-9, atol=1e-7)
        assert cs[K.CS_VVEH] == pytest.approx(ref.v_est, rel=1e-12, abs=1e-12)
        seen.update(ref.phases)
    assert seen >= {0, 1, 2, 3, 4}, seen  # the profiles exercise the state machine


def test_wrapper_is_the_kernel(qp):
    """BoschAbs.step runs bosch_step itself: identical commands and state to direct calls."""
    abs_ = BoschAbs(qp)
    assert abs_.params == qp
    assert abs_.period == qp.ecu_period
    np.testing.assert_array_equal(abs_.packed, qp.pack())
    abs_.packed[0] = 1.0  # a copy: the controller's own parameters are unaffected
    assert abs_.packed[0] == qp.decel_a and abs_.packed.flags.writeable
    qa = qp.pack()
    cs = np.zeros(K.ABS_N_STATE)
    K.bosch_reset(cs, qa)
    out = np.zeros(4)
    rng = np.random.default_rng(3)
    for w, pm in _random_profile(qp, rng, 1500):
        K.bosch_step(cs, qa, qp.ecu_period, w, pm, out)
        np.testing.assert_array_equal(abs_.step(w, pm), out)
    np.testing.assert_array_equal(abs_.state, cs)
    assert abs_.phase.tolist() == [
        int(cs[K.CS_PHASE_FL]),
        int(cs[K.CS_PHASE_FR]),
        int(cs[K.CS_PHASE_REAR]),
    ]
    assert abs_.phase_per_wheel.shape == (4,)
    abs_.reset()
    assert abs_.phase.tolist() == [0, 0, 0] and abs_.v_ref == 0.0


def test_from_yaml(tmp_path, qp):
    import yaml

    from abs_gym._paths import config_path

    data = yaml.safe_load(config_path("abs", "bosch_v0.yaml").read_text())
    data["decel_a"] = 80.0
    p = tmp_path / "abs.yaml"
    p.write_text(yaml.safe_dump(data))
    abs_ = BoschAbs.from_yaml(p)
    assert abs_.params.decel_a == 80.0
    assert abs_.params.t_pulse == qp.t_pulse
    data["decel_aa"] = 1.0
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="decel_aa"):
        BoschAbs.from_yaml(p)


# ---- closed loop with the modulator: a quarter car ------------------------------------------------


def _burckhardt(s, surface):
    # Burckhardt (1993) mu-slip curves, as tabulated in Kiencke & Nielsen (refdata/abs)
    c1, c2, c3 = {
        "dry": (1.2801, 23.99, 0.52),
        "wet": (0.857, 33.822, 0.347),
        "snow": (0.1946, 94.129, 0.0646),
    }[surface]
    s = min(abs(s), 1.0)
    return c1 * (1 - math.exp(-c2 * s)) - c3 * s


def _quarter_car(surface, controller, v0=19.4, dt=2e-4, t_end=15.0):
    """Four identical quarter cars (front/rear brake gains) sharing one body; returns
    (stopping distance, locked time above the deactivation speed, cycles)."""
    from abs_gym.params.brakes import default_brakes
    from abs_gym.physics.brakes import MOD_N_STATE, brake_torque, modulator_init, modulator_step

    qb = default_brakes().pack()
    m, iw, r = 1400.0, 1.7, 0.334
    fz = m * G / 4
    v, x, t = v0, 0.0, 0.0
    w = np.full(4, v / r)
    ms = np.zeros((4, MOD_N_STATE))
    for i in range(4):
        modulator_init(ms[i], 0.0)
    cmd = np.ones(4)
    n_ecu = round(controller.period / dt) if controller else 1
    locked = 0.0
    k = 0
    while v > 0.3 and t < t_end:
        pm = min(150e5, 1500e5 * t)
        if controller is not None and k % n_ecu == 0:
            cmd = controller.step(w, pm)
        fx = 0.0
        for i in (0, 2):  # left = right
            p = modulator_step(ms[i], qb, i, cmd[i], 0, pm, dt)
            s = (w[i] * r - v) / max(v, 0.1)
            f = _burckhardt(s, surface) * fz * (1.0 if s < 0 else -1.0)  # opposes the slip
            w[i] = max(w[i] + (f * r - brake_torque(qb, i, p)) / iw * dt, 0.0)
            if w[i] == 0.0 and v > 3.0:
                locked += dt
            fx += 2.0 * f
        w[1], w[3] = w[0], w[2]
        v -= fx / m * dt
        x += v * dt
        t += dt
        k += 1
    return x, locked, (controller.cycles if controller else None)


@pytest.mark.parametrize("surface", ["dry", "wet", pytest.param("snow", marks=pytest.mark.slow)])
def test_closed_loop_quarter_car(qp, surface):
    """Modulator + controller in a loop: no wheel lock above 3 m/s, repeated control cycles, a
    shorter stop than with locked wheels and at least 80 % of the ideal (peak-mu) stop."""
    x_abs, locked, cycles = _quarter_car(surface, BoschAbs(qp))
    x_lock, locked_no_abs, _ = _quarter_car(surface, None)
    assert locked == 0.0
    assert locked_no_abs > 0.5
    assert min(cycles[0], cycles[2]) >= 2
    assert x_abs < x_lock
    mu_peak = max(_burckhardt(s, surface) for s in np.linspace(0.01, 0.5, 500))
    assert 19.4**2 / (2 * G * mu_peak) / x_abs > 0.8, (x_abs, x_lock)
