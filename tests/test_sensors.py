"""Wheel-speed sensors (tone ring), faults and the Bosch ABS's sensor check and fallback."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from abs_gym import simulate
from abs_gym.errors import ConfigError
from abs_gym.params.sensors import (
    FaultSpec,
    SensorParams,
    pack_row,
    parse_faults,
    resolve_sensor,
)
from abs_gym.physics import sensors as ks
from abs_gym.physics import state as S
from abs_gym.physics.integrate import sensors_init, sensors_output
from tests.reference import sensors_np as ref

DT = 1.0e-3
R = 0.334  # [m] the ECU's rolling radius


def _run_sensor(sensor: SensorParams, omega: np.ndarray, rng=None, faults=(), dt=DT):
    """Drive the kernels of one wheel set the way step_one does: per step the edges of each
    wheel (old -> new spin), then the end-of-step output. ``omega`` (n, 4): the spins at
    t = k dt. Returns the readings x[S_WSS] after each step (n - 1, 4) and the qs row."""
    qs = pack_row(sensor, parse_faults(list(faults)), 0.0, rng)
    x = np.zeros(S.N_STATE)
    x[S.S_OMEGA : S.S_OMEGA + 4] = omega[0]
    sensors_init(x, qs, 0.0)
    out = np.empty((len(omega) - 1, 4))
    for k in range(1, len(omega)):
        t0 = x[S.S_T]
        for w in range(4):
            if qs[ks.QS_KIND] == ks.KIND_TONE_RING:
                ss = x[S.S_SENS + w * ks.SN_N : S.S_SENS + (w + 1) * ks.SN_N]
                ks.tone_ring_edges(ss, qs, w, omega[k - 1, w], omega[k, w], t0, dt)
            x[S.S_OMEGA + w] = omega[k, w]
        x[S.S_T] = t0 + dt
        sensors_output(x, qs, dt)
        out[k - 1] = x[S.S_WSS : S.S_WSS + 4]
    return out, qs


# ---- parameters and options ------------------------------------------------------------------


def test_sensor_params_defaults_and_derived_values():
    s = SensorParams.tone_ring()
    assert s.kind == "tone_ring" and s.teeth == 48 and s.method == "edge_timing"
    assert s.pitch == pytest.approx(2 * math.pi / 48)
    assert s.count_resolution == pytest.approx(2 * math.pi / (48 * 2e-3))
    # the env's ECU numbers are the Bosch calibration's (configs/abs/bosch.yaml)
    from abs_gym.params.abs import default_bosch_abs

    b = default_bosch_abs()
    assert (s.ecu_period, s.filter_cutoff) == (b.ecu_period, b.filter_cutoff)
    # the rolling radius is calibrated for the env's tyre (tests/test_ecu_calibration.py)
    assert s.r_nominal is None and SensorParams().r_nominal is None
    assert SensorParams().kind == "ideal"
    assert resolve_sensor("tone_ring") == s and resolve_sensor(None) == SensorParams()


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"kind": "tone-ring"}, "did you mean 'tone_ring'"),
        ({"teeth": 2}, "teeth must be in"),
        ({"teeth": 48.0}, "teeth must be an int"),
        ({"method": "counting"}, "did you mean 'count'"),
        ({"pitch_error": 0.2}, "pitch_error"),
        ({"timeout": 1e-4}, "timeout"),
        ({"filter_cutoff": 200.0}, "too high"),
    ],
)
def test_sensor_params_reject_bad_values(kw, match):
    with pytest.raises(ConfigError, match=match):
        SensorParams(**kw)


def test_resolve_sensor_errors_name_the_problem():
    with pytest.raises(ConfigError, match="did you mean 'tone_ring'"):
        resolve_sensor("tone_rign")
    with pytest.raises(ConfigError, match="closest|did you mean"):
        resolve_sensor({"teeths": 40})
    assert resolve_sensor({"kind": "tone_ring", "teeth": 60}).teeth == 60


@pytest.mark.parametrize(
    "spec, match",
    [
        ({"kind": "sensor_drop"}, "did you mean 'sensor_dropout'"),
        ({"kind": "sensor_dropout", "wheel": "FX"}, "wheel must be"),
        ({"kind": "sensor_dropout", "wheel": 4}, "wheel must be"),
        ({"kind": "inlet_stuck"}, "needs position"),
        ({"kind": "inlet_stuck", "position": "half"}, "needs position"),
        ({"kind": "pump_weak", "factor": 1.5}, r"factor in \[0, 1\)"),
        ({"kind": "pump_weak"}, "factor"),
        ({"kind": "sensor_stuck", "t_start": -1.0}, "t_start"),
        ({"kind": "sensor_stuck", "position": "open"}, "only applies to valve"),
        ({"kind": "sensor_stuck", "whell": 1}, "wheel"),
    ],
)
def test_fault_spec_rejects_bad_values(spec, match):
    with pytest.raises(ConfigError, match=match):
        parse_faults(spec)


def test_two_faults_of_one_component_are_an_error():
    with pytest.raises(ConfigError, match="same component"):
        parse_faults(
            [{"kind": "sensor_dropout", "wheel": "FL"}, {"kind": "sensor_stuck", "wheel": 0}]
        )
    ok = parse_faults([{"kind": "sensor_dropout", "wheel": "FL"}, FaultSpec("sensor_stuck", 1)])
    assert [f.wheel for f in ok] == [0, 1]
    with pytest.raises(ConfigError, match="faults must be"):
        parse_faults("sensor_dropout")


def test_pack_row_layout():
    s = SensorParams.tone_ring(pitch_error=0.01)
    q = pack_row(
        s, parse_faults({"kind": "pump_weak", "wheel": "RR", "factor": 0.3, "t_start": 0.2}), 1.5
    )
    assert q.shape == (ks.QS_N,) and q[ks.QS_KIND] == ks.KIND_TONE_RING
    for w in range(4):
        p = q[ks.QS_PITCH + w * ks.N_TEETH_MAX :][:48]
        assert p.sum() == pytest.approx(2 * math.pi, rel=1e-13)  # the ring closes
        assert 0.001 < np.std(p / s.pitch - 1) < 0.02
    assert q[ks.QS_F_PUMP + 3] == 0.3 and q[ks.QS_F_PUMP_T + 3] == pytest.approx(1.7)
    assert q[ks.QS_F_PUMP + 0] == 1.0 and q[ks.QS_F_PUMP_T + 0] == ks.NEVER
    # the ideal sensor draws nothing from the generator
    g = np.random.default_rng(3)
    pack_row(SensorParams(), (), 0.0, g)
    assert g.random() == np.random.default_rng(3).random()


# ---- the tone ring against the plain-NumPy reference ------------------------------------------


def _speed_history(n, seed):
    """Wheel spins [rad/s] (n, 4): braking with slip bursts, one wheel stopping for a while."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    base = 60.0 - 25.0 * t
    om = np.empty((n, 4))
    for w in range(4):
        om[:, w] = base * (1 - 0.15 * np.clip(np.sin(7 * t + w) + rng.normal(0, 0.01, n), 0, 1))
    om[(t > 0.6) & (t < 0.9), 3] = 0.0  # a locked wheel: the reading decays, then reads 0
    return np.maximum(om, 0.0)


@pytest.mark.parametrize(
    "method, recon", [("edge_timing", "timestamped"), ("edge_timing", "hold"), ("count", "hold")]
)
@pytest.mark.parametrize("pitch_error", [0.0, 0.01])
def test_tone_ring_kernel_matches_reference(method, recon, pitch_error):
    s = SensorParams.tone_ring(method=method, pitch_error=pitch_error, reconstruction=recon)
    om = _speed_history(1500, 1)
    got, qs = _run_sensor(s, om, rng=np.random.default_rng(5))
    T = s.ecu_period
    n_per = int(round(T / DT))
    t_read = np.arange(n_per, len(om), n_per) * DT
    for w in range(4):
        pitches = qs[ks.QS_PITCH + w * ks.N_TEETH_MAX :][: s.teeth]
        phase = qs[ks.QS_PHASE + w]
        edges = ref.edge_times(om[:, w], DT, pitches, phase)
        ang0 = phase * pitches[0]
        t_ref0 = math.floor(-ang0 / om[0, w] / s.timer_resolution) * s.timer_resolution
        want = ref.readings(
            edges,
            t_read,
            s.teeth,
            method,
            T,
            s.timeout,
            s.timer_resolution,
            om[0, w],
            t_ref0,
            recon,
        )
        np.testing.assert_allclose(got[n_per - 1 :: n_per, w], want, rtol=1e-9, atol=1e-9)
        # held between readings
        np.testing.assert_array_equal(
            got[n_per::n_per, w], got[n_per - 1 :: n_per, w][: len(got[n_per::n_per])]
        )


def test_vehicle_trace_matches_reference_readings():
    """End to end: simulate()'s measured speeds are the reference readings of its own spins."""
    s = SensorParams.tone_ring(pitch_error=0.005)
    res = simulate("straight", "contact_mass", "wet", controller="bosch", sensor=s, seed=4)
    tr = res.traces
    om, meas, t = tr["omega"], tr["omega_measured"], tr["t"]
    assert np.allclose(np.diff(t), DT)
    qs = pack_row(s, (), 0.0, np.random.default_rng(4))
    n_per = 2
    t_read = t[n_per::n_per]
    for w in range(4):
        pitches = qs[ks.QS_PITCH + w * ks.N_TEETH_MAX :][: s.teeth]
        phase = qs[ks.QS_PHASE + w]
        edges = ref.edge_times(om[:, w], DT, pitches, phase)
        t_ref0 = math.floor(-phase * pitches[0] / om[0, w] / 1e-6) * 1e-6
        want = ref.readings(edges, t_read, 48, "edge_timing", 2e-3, 0.1, 1e-6, om[0, w], t_ref0)
        np.testing.assert_allclose(meas[n_per::n_per, w], want, rtol=1e-9, atol=1e-9)
    assert res.metrics["sensor"] == "tone_ring" and res.metrics["faults"] == []


# ---- analytic properties -------------------------------------------------------------------------


@pytest.mark.parametrize("teeth", [48, 96])
def test_count_quantisation_matches_one_tooth_per_period(teeth):
    """Counting edges per ECU period T: every reading is a whole multiple of 2 pi/(N T) and its
    error against the true speed stays below that resolution, i.e. 2 pi R/(N T) in peripheral
    speed; the error spans the resolution (it is that, not smaller) and averages out."""
    s = SensorParams.tone_ring(method="count", teeth=teeth, pitch_error=0.0)
    res_om = 2 * math.pi / (teeth * s.ecu_period)
    for v in (8.0, 21.3, 33.3):  # [m/s]
        om = np.full((4001, 4), v / R)
        got, _ = _run_sensor(s, om, rng=np.random.default_rng(0))
        reads = got[1::2]
        n = reads / res_om
        np.testing.assert_allclose(n, np.round(n), atol=1e-9)  # whole teeth per period
        err = (reads - v / R) * R  # peripheral speed error [m/s]
        res_v = 2 * math.pi * R / (teeth * s.ecu_period)
        assert np.abs(err).max() < res_v * (1 + 1e-9)
        assert np.abs(err).max() > 0.5 * res_v
        assert abs(err.mean()) < 0.01 * res_v


def test_edge_timing_is_exact_at_constant_speed_with_a_perfect_ring():
    s = SensorParams.tone_ring(pitch_error=0.0, timer_resolution=0.0)
    om = np.full((2001, 4), 50.0)
    got, _ = _run_sensor(s, om)
    np.testing.assert_allclose(got, 50.0, rtol=1e-10)
    # with a 1 us timer a measurement's error is below d = omega * tick / (time between the
    # edges): "hold" reads the measurement; "timestamped" extrapolates along the slope of two
    # measurements (error <= 2 d / span) over at most span / 2 + T, so <= d (2 + 2 T / span)
    span = 2 * math.pi / 48 / 50.0
    d = 50.0 * 1e-6 / span
    for recon, bound in (("hold", d), ("timestamped", d * (2 + 2 * 2e-3 / span))):
        s = SensorParams.tone_ring(pitch_error=0.0, timer_resolution=1e-6, reconstruction=recon)
        got, _ = _run_sensor(s, om)
        assert np.abs(got - 50.0).max() <= bound * 1.01
        assert np.abs(got - 50.0).max() > 0.0


def test_timestamped_reading_has_no_lag_on_a_speed_ramp():
    """Constant deceleration, perfect ring, exact timer: the mean speed over an edge interval is
    the speed at its mid-time exactly and the slope of two such measurements is the
    deceleration, so the timestamped reading is the true speed at the read time; the held
    reading lags by alpha (span / 2 + time since the newest edge), 1-3 ms at 50 rad/s."""
    t = np.arange(2001) * DT
    om = np.tile((50.0 - 20.0 * t)[:, None], (1, 4))  # 50 -> 10 rad/s at -20 rad/s^2
    true = om[1:]
    s = SensorParams.tone_ring(pitch_error=0.0, timer_resolution=0.0)
    got, _ = _run_sensor(s, om)
    reads = slice(1 + 10, None, 2)  # read instants after the first measurements
    np.testing.assert_allclose(got[reads], true[reads], rtol=0, atol=1e-9)
    got_h, _ = _run_sensor(dataclasses.replace(s, reconstruction="hold"), om)
    lag = (got_h[reads] - true[reads]) / 20.0  # [s]: the held reading is older
    span_max = s.pitch / 10.0  # the longest edge interval (at 10 rad/s)
    assert lag.min() > 0.0 and lag.mean() > 1.0e-3
    assert lag.max() < 1.5 * span_max + s.ecu_period


def test_pitch_errors_ripple_the_reading_by_their_size():
    """One edge per read: the held reading carries each pitch error e_k (std sigma); the
    timestamped one e_k + r (e_k - e_(k-1)), r = (read time - mid-time) / interval ~ 1, i.e.
    sigma sqrt((1 + r)^2 + r^2) ~ 2.2 sigma: the extrapolation passes the ripple on, amplified."""
    sigma = 0.01
    for recon, lo, hi in (("hold", 0.5, 1.5), ("timestamped", 1.5, 2.5)):
        s = SensorParams.tone_ring(pitch_error=sigma, timer_resolution=0.0, reconstruction=recon)
        om = np.full((8001, 4), s.pitch / s.ecu_period)  # one edge per read
        got, _ = _run_sensor(s, om, rng=np.random.default_rng(2))
        rel = got[200::2] / om[0, 0] - 1
        assert lo * sigma < rel.std() < hi * sigma


def test_a_stopping_wheel_reads_an_upper_bound_then_zero():
    s = SensorParams.tone_ring(pitch_error=0.0)
    n = 600
    om = np.zeros((n, 4))
    om[:100] = 20.0  # rolls, then stops dead (in one step) at 0.1 s
    got, _ = _run_sensor(s, om)
    r = got[1::2, 0]
    t = np.arange(2, n, 2) * DT
    after = t > 0.1
    assert np.all(np.diff(r[after]) <= 1e-12)  # falls monotonically ...
    assert np.all(r[(t > 0.25)] == 0.0)  # ... to 0 once no edge for the 100 ms timeout
    assert r[after][0] > 0.0


# ---- faults ------------------------------------------------------------------------------------


def test_sensor_dropout_and_stuck_in_the_reading():
    om = np.tile(np.linspace(60, 10, 1001)[:, None], (1, 4))
    faults = [
        {"kind": "sensor_dropout", "wheel": "FL", "t_start": 0.3},
        {"kind": "sensor_stuck", "wheel": "RR", "t_start": 0.5},
    ]
    for sensor in (SensorParams(), SensorParams.tone_ring(pitch_error=0.0)):
        got, _ = _run_sensor(sensor, om, faults=faults)
        t = np.arange(1, len(om)) * DT
        assert np.all(got[t >= 0.3 + 1e-9, 0] == 0.0) and np.all(got[t < 0.29, 0] > 0)
        held = got[t >= 0.5 + 1e-9, 3]
        assert np.all(held == held[0]) and held[0] == pytest.approx(35.0, abs=0.3)
        np.testing.assert_allclose(got[:, 1], om[1:, 1], atol=1.0)  # FR healthy


def test_ideal_sensor_reads_the_true_spin_bitwise():
    res = simulate("straight", "modified_string", "dry", controller="bosch")
    np.testing.assert_array_equal(res.traces["omega_measured"], res.traces["omega"])
    assert res.metrics["abs_sensor_rejected"] == [] and res.metrics["abs_fallback_channels"] == []


@pytest.mark.parametrize("sensor", ["ideal", "tone_ring"])
@pytest.mark.parametrize("surface", ["dry", "snow"])
def test_no_false_sensor_rejection_on_the_paper_cells(sensor, surface):
    for scen in ("straight", "turn"):
        m = simulate(
            scen, "contact_mass", surface, controller="bosch", sensor=sensor, seed=1
        ).metrics
        assert m["abs_sensor_rejected"] == [], (scen, m)


def test_dropout_is_rejected_and_its_channel_brakes_plainly():
    """FL's sensor drops out 0.3 s into the stop: the check rejects it at once (a rolling wheel
    cannot stop within one ECU period), the FL channel follows the master cylinder (its wheel
    locks on dry asphalt), FR and the rear keep cycling; the run completes and reports it."""
    fault = {"kind": "sensor_dropout", "wheel": "FL", "t_start": 0.3}
    res = simulate("straight", "contact_mass", "dry", controller="bosch", faults=fault)
    m, tr = res.metrics, res.traces
    assert m["abs_sensor_rejected"] == ["FL"] and m["abs_fallback_channels"] == ["FL"]
    assert m["faults"] == [{"kind": "sensor_dropout", "wheel": "FL", "t_start_s": 0.3}]
    t = tr["t"]
    tb = 1.0  # the straight stop's brake application
    after = (t > tb + 0.31) & (tr["speed"] > 1.0)
    assert np.all(tr["cmd"][after, 0] == 1.0)  # plain braking on FL
    assert np.any(tr["cmd"][after, 1] < 1.0)  # FR still modulated
    assert np.all(tr["omega_measured"][t > tb + 0.3 + 1e-9, 0] == 0.0)
    assert tr["omega"][after, 0].min() == 0.0  # the unmodulated FL wheel locks
    healthy = simulate("straight", "contact_mass", "dry", controller="bosch").metrics
    assert (
        healthy["braking_distance_m"]
        < m["braking_distance_m"]
        < 1.3 * healthy["braking_distance_m"]
    )


def test_fallback_all_switches_every_channel():
    from dataclasses import replace

    from abs_gym.params.abs import default_bosch_abs
    from abs_gym.sim.controllers import BoschAbs

    ctl = BoschAbs(replace(default_bosch_abs(), sensor_fallback="all"))
    fault = {"kind": "sensor_dropout", "wheel": "RR", "t_start": 0.2}
    res = simulate("straight", "contact_mass", "wet", controller=ctl, faults=fault)
    assert res.metrics["abs_sensor_rejected"] == ["RR"]
    assert res.metrics["abs_fallback_channels"] == ["FL", "FR", "rear"]


def test_stuck_sensor_is_rejected_once_the_car_has_slowed():
    """RL's reading freezes 0.2 s into the stop; it is rejected when it has not changed for
    plausibility_t_stuck while the other wheels' fastest speed fell by plausibility_dv_stuck."""
    from abs_gym.params.abs import default_bosch_abs
    from abs_gym.physics import abs_bosch as ka

    qp = default_bosch_abs()
    fault = {"kind": "sensor_stuck", "wheel": "RL", "t_start": 0.2}
    sim_res = simulate("straight", "contact_mass", "dry", controller="bosch", faults=fault)
    assert sim_res.metrics["abs_sensor_rejected"] == ["RL"]
    assert sim_res.metrics["abs_fallback_channels"] == ["rear"]
    # when: replay the kernel on the trace's readings
    from abs_gym.sim.simulator import Simulator

    res = Simulator().run(
        "straight", "contact_mass", "dry", "bosch", keep_states=True, faults=fault
    )
    cs = res.states[:, S.S_ABS + ka.CS_SENS_BAD + 2]
    t_rej = res.traces["t"][np.argmax(cs > 0.5)] - 1.0
    # (the stuck-low RL makes the select-low rear channel release, so the car decelerates on
    # the fronts only and the other wheels take longer to fall by dv_stuck)
    assert qp.plausibility_t_stuck + 0.2 <= t_rej < 0.2 + 0.6


def test_bosch_sensor_check_matches_reference_on_faulty_profiles():
    from abs_gym.params.abs import default_bosch_abs
    from abs_gym.physics import abs_bosch as ka
    from tests.reference.abs_np import BoschAbsRef

    qp = default_bosch_abs()
    T = qp.ecu_period
    for kind in ("dropout", "stuck", "zero"):
        rng = np.random.default_rng(1)
        qa = qp.pack()
        cs = np.zeros(ka.ABS_N_STATE)
        ka.bosch_reset(cs, qa)
        r = BoschAbsRef(qp)
        out = np.zeros(4)
        v = 25.0
        hold = None
        for k in range(1500):
            v = max(v - 8.0 * T, 0.0)
            w = np.full(4, v / qp.r_nominal) * (1 - rng.uniform(0, 0.05, 4))
            if k >= 300:
                if kind == "dropout":
                    w[0] = 0.0
                elif kind == "stuck":
                    hold = w[1] if hold is None else hold
                    w[1] = hold
            if kind == "zero" and k >= 300:  # slowly to 0 (a plausible rate), then stays 0
                w[3] = max(w[3] * (1 - (k - 300) / 100), 0.0) if k < 400 else 0.0
            ka.bosch_step(cs, qa, T, w, 100e5, out)
            assert out.tolist() == r.step(w, 100e5), (kind, k)
            assert cs[ka.CS_VVEH] == pytest.approx(r.v_est, rel=1e-12, abs=1e-12)
        bad = [bool(cs[ka.CS_SENS_BAD + i] > 0.5) for i in range(4)]
        assert bad == r.rejected
        assert bad == {"dropout": [1, 0, 0, 0], "stuck": [0, 1, 0, 0], "zero": [0, 0, 0, 1]}[kind]


# ---- actuator faults ----------------------------------------------------------------------------


def test_inlet_stuck_closed_keeps_the_caliper_empty_and_outlet_stuck_closed_never_releases():
    f = {"kind": "inlet_stuck", "wheel": "FR", "position": "closed"}
    tr = simulate("straight", "contact_mass", "dry", faults=f).traces
    assert np.all(tr["p_caliper"][:, 1] == 0.0) and tr["p_caliper"][:, 0].max() > 100e5
    f = {"kind": "outlet_stuck", "wheel": "FL", "position": "closed", "t_start": 0.0}
    res = simulate("straight", "contact_mass", "dry", controller="bosch", faults=f)
    p = res.traces["p_caliper"][:, 0]
    pm = res.traces["p_master"]
    # the caliper can only fall with the master cylinder (check valve), never by a release
    drop = np.diff(p) < -1.0
    assert not np.any(drop & (np.diff(pm) >= 0.0) & (p[1:] < pm[1:] - 1.0))
    assert np.any(res.traces["cmd"][:, 0] == -1.0)  # the ABS did command releases
    assert res.metrics["faults"][0]["position"] == "closed"


def test_weak_pump_releases_at_the_factor_times_the_rate():
    """Outlet orifice: d sqrt(p)/dt = -k_r f / 2 exactly (abs_gym.physics.brakes)."""
    from dataclasses import replace

    from abs_gym.params.brakes import default_brakes
    from abs_gym.physics.brakes import MOD_N_STATE, MOD_P, modulator_init, modulator_step_faulty

    b = replace(default_brakes(), tau_continuous=0.0)  # continuous mode without its lag
    qb = b.pack()
    for mode in (0, 1):
        for f in (1.0, 0.3, 0.0):
            ms = np.zeros(MOD_N_STATE)
            modulator_init(ms, 100e5)
            # open the outlet (valve mode: after its delay) and release for 20 ms
            t = 0.0
            p_open = None
            while t < 0.03:
                modulator_step_faulty(ms, qb, 0, -1.0, mode, 100e5, 1e-4, -1.0, -1.0, f)
                t += 1e-4
                if p_open is None and (mode == 1 or t >= b.t_outlet_open + b.t_inlet_close):
                    p_open, t_open = ms[MOD_P], t
            want = max(math.sqrt(p_open) - 0.5 * b.k_release * f * (t - t_open), 0.0) ** 2
            assert ms[MOD_P] == pytest.approx(want, rel=1e-6, abs=1.0), (mode, f)


@pytest.mark.parametrize("mode", [0, 1])
def test_stuck_valves_in_the_modulator(mode):
    from abs_gym.params.brakes import default_brakes
    from abs_gym.physics.brakes import (
        MOD_N_STATE,
        modulator_init,
        modulator_step,
        modulator_step_faulty,
    )

    qb = default_brakes().pack()
    ms = np.zeros(MOD_N_STATE)
    modulator_init(ms, 0.0)
    for _ in range(300):  # inlet stuck open: apply commands still fill; release is fought
        p = modulator_step_faulty(ms, qb, 0, 1.0, mode, 100e5, 1e-3, 1.0, -1.0, 1.0)
    assert p == pytest.approx(100e5, rel=1e-6)
    for _ in range(100):  # a hold command cannot hold: the stuck inlet keeps it at the master
        p = modulator_step_faulty(ms, qb, 0, 0.0, mode, 120e5, 1e-3, 1.0, -1.0, 1.0)
    assert p == pytest.approx(120e5, rel=1e-3)
    ms2 = np.zeros(MOD_N_STATE)
    modulator_init(ms2, 50e5)
    ms3 = ms2.copy()
    for _ in range(50):  # no fault: the faulty step is the healthy one, bit for bit
        a = modulator_step_faulty(ms2, qb, 1, -1.0, mode, 80e5, 1e-3, -1.0, -1.0, 1.0)
        b = modulator_step(ms3, qb, 1, -1.0, mode, 80e5, 1e-3)
        assert a == b
    np.testing.assert_array_equal(ms2, ms3)


def test_simulate_options_errors_name_the_problem():
    with pytest.raises(ConfigError, match="did you mean 'tone_ring'"):
        simulate("straight", "contact_mass", "dry", sensor="tonering")
    with pytest.raises(ConfigError, match="did you mean 'pump_weak'"):
        simulate("straight", "contact_mass", "dry", faults={"kind": "pump", "factor": 0.5})
    with pytest.raises(ConfigError, match="not a whole multiple"):
        simulate(
            "straight", "contact_mass", "dry", sensor=SensorParams.tone_ring(ecu_period=2.5e-3)
        )
    with pytest.raises(ConfigError, match="sensor"):
        simulate("straight", "contact_mass", "dry", sensr="ideal")


def test_r13h_runs_take_the_sensor_and_faults():
    """The R13-H test runs with the tone ring and with a failed sensor: the healthy car passes
    the no-lock test with the real sensor; with FL's sensor dead its channel brakes plainly and
    the FL wheel locks, so the no-lock criteria fail (the run still completes)."""
    ok = simulate("no_lock_high_speed", "contact_mass", controller="bosch", sensor="tone_ring")
    assert ok.passed
    fault = {"kind": "sensor_dropout", "wheel": "FL", "t_start": 0.3}
    bad = simulate("no_lock_high_speed", "contact_mass", controller="bosch", faults=fault)
    assert not bad.passed
    assert all(not c.passed for c in bad.criteria if c.name.startswith("longest_lock"))
    with pytest.raises(ConfigError, match="did you mean 'sensor'"):
        simulate("no_lock_high_speed", "contact_mass", controller="bosch", sensr="tone_ring")
