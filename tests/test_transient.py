"""Transient tyre models (paper section 4): kernels vs the NumPy reference, physics and numerics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from abs_gym.errors import ConfigError
from abs_gym.params.enums import TyreModel
from abs_gym.params.loading import from_mapping, replace
from abs_gym.params.tir import default_tyre
from abs_gym.params.transient import TransientParams, default_transient
from abs_gym.physics import transient as tr
from abs_gym.physics.magic_formula import (
    mf_effective_radius,
    mf_forces,
    mf_relaxation_lengths,
    mf_slip_stiffness,
)
from abs_gym.tyre.rig import run_rig
from tests.reference.transient_np import Model

MODELS = [0, 1, 2]
NAMES = {0: "stretched_string", 1: "modified_string", 2: "contact_mass"}
U70 = 70.0 / 3.6


@pytest.fixture(scope="module")
def tyre():
    return default_tyre()


@pytest.fixture(scope="module")
def trp():
    # the NumPy reference (tests/reference/transient_np.py) closes the modified string's sigma*
    # explicitly; the other closures are tested in tests/test_sigma_star.py
    return replace(default_transient(), sigma_star="explicit")


@pytest.fixture(scope="module")
def pq(tyre, trp):
    return np.ascontiguousarray(tyre.pack()), trp.pack(tyre)


# ---- parameters --------------------------------------------------------------------------------


def test_model_codes_match_enum():
    assert TyreModel.STRETCHED_STRING.code == tr.MODEL_STRETCHED_STRING
    assert TyreModel.MODIFIED_STRING.code == tr.MODEL_MODIFIED_STRING
    assert TyreModel.CONTACT_MASS.code == tr.MODEL_CONTACT_MASS
    assert tr.N_TYRE_STATE == 6


def test_default_pack_layout(tyre, trp):
    q = trp.pack(tyre)
    assert q.dtype == np.float64 and q.shape == (tr.Q_N,)
    kx, ky, cx, cy = trp.carcass(tyre)
    assert q[tr.Q_M_C] == trp.m_c == 1.0
    assert (q[tr.Q_K_CX], q[tr.Q_K_CY], q[tr.Q_C_CX], q[tr.Q_C_CY]) == (kx, ky, cx, cy)
    assert q[tr.Q_SIGMA_C] < 0  # None -> half contact length at the current load
    assert q[tr.Q_EPS_F] == trp.eps_f
    # the sample file has no LONGITUDINAL/LATERAL_STIFFNESS: eqs (15), (18) inverted at FNOMIN
    p = tyre.pack()
    fz0 = tyre.fnomin
    sk, sa = mf_relaxation_lengths(p, fz0, 0.0)
    assert kx == pytest.approx(mf_slip_stiffness(p, fz0) / sk, rel=1e-12)
    assert 1.0e5 < kx < 2.0e5 and 1.0e5 < ky < 2.0e5
    assert cx == pytest.approx(trp.damp_residual * kx)


def test_explicit_carcass_values_win(tyre, trp):
    t2 = replace(trp, k_cx=2.0e5, k_cy=1.5e5, c_cx=100.0, c_cy=0.0, sigma_c=0.05)
    q = t2.pack(tyre)
    assert (q[tr.Q_K_CX], q[tr.Q_K_CY], q[tr.Q_C_CX], q[tr.Q_C_CY]) == (2e5, 1.5e5, 100.0, 0.0)
    assert q[tr.Q_SIGMA_C] == 0.05


@pytest.mark.parametrize(
    "key, value",
    [("m_c", 0.0), ("m_c", -1.0), ("eps_f", 0.0), ("k_cx", -5.0), ("sigma_c", 0.0),
     ("c_cy", -1.0), ("damp_vlow", float("nan")), ("m_c", True)],
)  # fmt: skip
def test_bad_values_name_the_field(key, value):
    with pytest.raises(ConfigError, match=key):
        from_mapping(TransientParams, {key: value})


def test_unknown_key_names_closest():
    with pytest.raises(ConfigError, match="did you mean 'm_c'"):
        from_mapping(TransientParams, {"m_cc": 1.0})


def test_contact_length_matches_mfeval(refdata, pq):
    """a(Fz) = half of MFeval's contact length '2a' for the sample tyre (load sweep)."""
    p, q = pq
    d = np.genfromtxt(
        refdata / "mfeval_outputs" / "mfeval_pac2002_235_60R16_load_sweep.csv",
        delimiter=",",
        names=True,
    )
    a = np.array([tr.contact_half_length(p, q, fz) for fz in d["Fz"]])
    np.testing.assert_allclose(a, d["2a"] / 2, rtol=2e-4)


# ---- kernels vs the NumPy reference -----------------------------------------------------------


def _random_cases(rng, n):
    for i in range(n):
        uw = [0.0, 0.05, 0.5, 3.0, 19.44, 40.0, -5.0][i % 7]
        kap = rng.uniform(-1.0, 0.3)
        vsx = -kap * abs(uw) + (rng.normal(0, 0.5) if uw == 0 else 0.0)
        vw = abs(uw) * math.tan(rng.uniform(-0.2, 0.2)) + (rng.normal(0, 0.2) if uw == 0 else 0.0)
        fz = [4000.0, 1500.0, 6500.0, 0.0][i % 4]
        yield uw, vw, vsx, fz, rng.uniform(-0.03, 0.03), rng.uniform(0.3, 1.2)


@pytest.mark.parametrize("model", MODELS)
def test_rhs_matches_reference(model, tyre, trp, pq):
    p, q = pq
    ref = Model(model, tyre, trp)
    rng = np.random.default_rng(100 + model)
    ds = np.empty(6)
    for uw, vw, vsx, fz, gamma, mu in _random_cases(rng, 40):
        if model == 2:
            s = np.array([rng.normal(0, 3e-3), rng.normal(0, 3e-3), vsx + rng.normal(0, 0.3),
                          vw + rng.normal(0, 0.3), rng.uniform(-0.5, 0.2), rng.uniform(-0.2, 0.2)])  # fmt: skip
        else:
            s = np.array([rng.normal(0, 0.03), rng.normal(0, 0.03), 0, 0, 0, 0])
        f = tr.tyre_rhs(model, s, uw, vw, vsx, fz, gamma, mu, 0.9 * mu, p, q, ds)
        kt = tr.transient_slips(model, s, uw, vw, vsx, fz, gamma, mu, 0.9 * mu, p, q)
        ds_ref, f_ref, kt_ref = ref.rhs(s, uw, vw, vsx, fz, gamma, mu, 0.9 * mu)
        np.testing.assert_allclose(ds, ds_ref, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(f, f_ref, rtol=1e-7, atol=1e-6)
        np.testing.assert_allclose(kt, kt_ref, rtol=1e-7, atol=1e-12)
        assert np.all(np.isfinite(ds))


def _slip_step_inputs(uw, n, dt, kap=-0.08, alpha=0.04, t_step=0.005, fz=4000.0):
    t = np.arange(n) * dt
    on = t >= t_step
    inputs = np.zeros((n, 4))
    inputs[:, 0] = uw
    inputs[:, 1] = np.where(on, abs(uw) * math.tan(alpha), 0.0)
    inputs[:, 2] = np.where(on, -kap * abs(uw), 0.0)
    inputs[:, 3] = fz
    return inputs


def _kernel_run(model, p, q, inputs, dt, s0=None):
    s = np.zeros(6) if s0 is None else np.array(s0, dtype=float)
    out = np.zeros((inputs.shape[0] + 1, 3))
    ds = np.empty(6)
    out[0] = tr.tyre_rhs(model, s, *inputs[0][:3], inputs[0][3], 0.0, 1.0, 1.0, p, q, ds)
    for k, (uw, vw, vsx, fz) in enumerate(inputs):
        out[k + 1] = tr.tyre_step(model, s, uw, vw, vsx, fz, 0.0, 1.0, 1.0, p, q, dt)
    return out, s


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("uw", [U70, 0.5])
def test_step_matches_reference_rk4(model, uw, tyre, trp, pq):
    """tyre_step at dt = 1 ms against the reference RK4 at 0.1 ms (inputs held per 1 ms step)."""
    p, q = pq
    dt = 1.0e-3
    inputs = _slip_step_inputs(uw, 30, dt)
    f_k, s_k = _kernel_run(model, p, q, inputs, dt)
    states, f_r = Model(model, tyre, trp).integrate(np.zeros(6), inputs, dt, substeps=10)
    err = np.abs(f_k[:, :2] - f_r[:, :2]).max()
    peak = np.abs(f_r[:, :2]).max()
    if model == 0:  # exact exponential integration
        assert err < 1e-6 * peak, err
    elif model == 1:
        # exponential Euler at 1 ms: within 1.5 % of the peak, or 0.2 % of Fz where the force is
        # still small
        assert err < max(1.5e-2 * peak, 2e-3 * 4000.0), (err, peak)
    else:
        # ROS2 at 1 ms, a slip step (the hardest input: in the vehicle the slip is continuous):
        # within 4 % of the peak, or 0.2 % of Fz where the force is still small (0.5 m/s: the
        # contact mass's ~170 Hz mode on the contact 'spring' C_Fkappa/sigma_c is damped by the
        # L-stable scheme instead of resolved). The carcass damper's rate c/m_c (598 1/s with the
        # default 0.0045 s x k and m_c = 1 kg; 266 1/s with -v1's 0.002 s) is resolved by less
        # than two steps, so the error sits in the milliseconds after the step: at 70 km/h
        # 3.6 % at 1 ms, 2.3 % at 0.5 ms, 1.1 % at 0.25 ms (0.002 s: 1.3 / 0.8 / 0.4 %); the
        # vehicle's open-loop peak force moves by <= 0.35 % from 1 to 0.5 ms (docs/convergence.md).
        assert err < max(4e-2 * peak, 2e-3 * 4000.0), (err, peak)
        if uw > 1.0:  # and it converges: halving the step cuts the error by a third or more
            inputs2 = _slip_step_inputs(uw, 60, dt / 2)
            f_k2, _ = _kernel_run(model, p, q, inputs2, dt / 2)
            _, f_r2 = Model(model, tyre, trp).integrate(np.zeros(6), inputs2, dt / 2, substeps=10)
            assert np.abs(f_k2[:, :2] - f_r2[:, :2]).max() < 0.7 * err


# ---- physics ----------------------------------------------------------------------------------


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize(
    "kappa, alpha, mu",
    [(-0.05, 0.0, 1.0), (-0.6, 0.0, 1.0), (0.0, 0.05, 1.0), (0.0, -0.15, 1.0),
     (-0.1, 0.06, 1.0), (-1.0, 0.1, 1.0), (-0.08, 0.03, 0.3)],
)  # fmt: skip
def test_constant_slip_converges_to_steady_state(model, kappa, alpha, mu, tyre):
    res = run_rig(NAMES[model], 1.0, 1e-3, uw=U70, kappa=kappa, vw=U70 * math.tan(alpha),
                  fz=4000.0, mu=mu)  # fmt: skip
    for f, fs in ((res.fx, res.fx_steady), (res.fy, res.fy_steady), (res.mz, res.mz_steady)):
        assert f[-1] == pytest.approx(fs[-1], rel=2e-5, abs=1e-3)
    assert res.kappa_transient[-1] == pytest.approx(kappa, abs=1e-6)
    assert res.alpha_transient[-1] == pytest.approx(alpha, abs=1e-6)


def _fit_time_constant(t, y, t0):
    """tau of y = y_inf + (y0 - y_inf) exp(-(t - t0)/tau), by a log-linear fit over 0.1..0.95."""
    m = t > t0
    y0 = np.interp(t0, t, y)
    frac = (y[m] - y0) / (y[-1] - y0)
    sel = (frac > 0.1) & (frac < 0.95)
    slope = np.polyfit(t[m][sel] - t0, np.log(1.0 - frac[sel]), 1)[0]
    return -1.0 / slope


@pytest.mark.parametrize("uw", [5.0, U70, 40.0])
def test_stretched_string_step_is_first_order(uw, tyre):
    """Slip step: kappa' (and Fx in the linear range) first order with tau = sigma/|U_w|."""
    fz = 4000.0
    sk, sa = mf_relaxation_lengths(tyre.pack(), fz, 0.0)
    t_end = 12 * sk / uw
    t0 = 0.1 * t_end
    res = run_rig("stretched_string", t_end, 1e-4, uw=uw, fz=fz,
                  kappa=lambda t: np.where(t >= t0, -0.01, 0.0),
                  vw=lambda t: np.where(t >= t0, uw * math.tan(0.005), 0.0))  # fmt: skip
    tau_k = _fit_time_constant(res.t, res.kappa_transient, t0)
    tau_a = _fit_time_constant(res.t, np.tan(res.alpha_transient), t0)
    tau_f = _fit_time_constant(res.t, res.fx, t0)
    assert tau_k == pytest.approx(sk / uw, rel=2e-3)
    assert tau_a == pytest.approx(sa / uw, rel=2e-3)
    assert tau_f == pytest.approx(sk / uw, rel=2e-2)  # small slip: nearly linear force


def test_modified_string_lag_shortens_with_slip(tyre):
    fz = 4000.0
    sk, _ = mf_relaxation_lengths(tyre.pack(), fz, 0.0)
    taus = {}
    for model in ("stretched_string", "modified_string"):
        for kap in (-0.01, -0.1, -0.3, -1.0):
            res = run_rig(model, 0.4, 1e-4, uw=U70, fz=fz,
                          kappa=lambda t, k=kap: np.where(t >= 0.05, k, 0.0))  # fmt: skip
            taus[model, kap] = _fit_time_constant(res.t, res.kappa_transient, 0.05)
    ss = [taus["stretched_string", k] for k in (-0.01, -0.1, -0.3, -1.0)]
    ms = [taus["modified_string", k] for k in (-0.01, -0.1, -0.3, -1.0)]
    np.testing.assert_allclose(ss, sk / U70, rtol=3e-3)  # the string: independent of slip
    assert ms[0] == pytest.approx(sk / U70, rel=0.05)  # small slip: the string's lag
    assert all(a > b for a, b in zip(ms, ms[1:], strict=False)), ms  # lag shortens with slip
    assert ms[-1] < 0.5 * ms[0]


def test_modified_string_lag_shortens_on_low_friction(tyre):
    """Snow-like friction saturates earlier: shorter lag at the same slip (paper sec. 5.1)."""
    taus = []
    for mu in (1.0, 0.3):
        res = run_rig("modified_string", 0.4, 1e-4, uw=U70, fz=4000.0, mu=mu,
                      kappa=lambda t: np.where(t >= 0.05, -0.1, 0.0))  # fmt: skip
        taus.append(_fit_time_constant(res.t, res.kappa_transient, 0.05))
    assert taus[1] < 0.8 * taus[0]


def _linear_standstill_modes(tyre, q, fz, i_w, model):
    """Eigenvalues of the linearised free wheel + tyre at U_w = 0 (wheel spin, tyre states)."""
    p = tyre.pack()
    re = mf_effective_radius(p, fz)
    h = 1e-6
    ck = mf_forces(p, fz, h, 0.0, 0.0, 1.0, 1.0)[0] - mf_forces(p, fz, -h, 0.0, 0.0, 1.0, 1.0)[0]
    ck /= 2 * h
    if model == 2:
        k, c, m = q[tr.Q_K_CX], q[tr.Q_C_CX], q[tr.Q_M_C]
        sc = tr.contact_half_length(p, q, fz)
        # x = [omega, u, V*, kappa'], vsx = -re omega
        a = np.array([
            [-re * re * c / i_w, -re * k / i_w, -re * c / i_w, 0.0],
            [re, 0.0, 1.0, 0.0],
            [-c * re / m, -k / m, -c / m, ck / m],
            [0.0, 0.0, -1.0 / sc, 0.0],
        ])  # fmt: skip
    else:
        sk, _ = mf_relaxation_lengths(p, fz, 0.0)
        cl = q[tr.Q_DAMP_VLOW] * ck / sk
        # x = [omega, u1]: du1/dt = re omega, F = ck (u1 + damp_vlow du1/dt)/sk
        a = np.array([[-re * re * cl / i_w, -re * ck / sk / i_w], [re, 0.0]])
    return np.linalg.eigvals(a)


def _log_decrement(t, y):
    """(frequency [Hz], damping ratio) of an oscillation y(t) decaying to 0, from its peaks."""
    i = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:]) & (y[1:-1] > 0)) + 1
    i = i[:4]
    period = np.mean(np.diff(t[i]))
    delta = np.mean(np.log(y[i][:-1] / y[i][1:]))
    return 1.0 / period, delta / math.sqrt(4 * math.pi**2 + delta**2)


def test_contact_mass_carcass_damping_at_standstill(tyre, pq):
    """Free wheel released at U_w = 0: the wheel-tyre oscillation decays with the damping of the
    carcass (c_cx); frequency and damping ratio match the linearised model's eigenvalues, and it
    is far better damped than the string models' (low-speed damper only)."""
    _, q = pq
    fz, i_w = 4000.0, 1.7
    zetas = {}
    for model in (0, 2):
        res = run_rig(NAMES[model], 0.5, 5e-5, uw=0.0, fz=fz, i_w=i_w, omega0=0.05,
                      brake_torque=0.0)  # fmt: skip
        # the peaks after 20 ms: the contact mass's ~180 Hz contact mode (damping ratio 0.26
        # with the default carcass damping) has decayed by then, so they are the wheel-tyre mode's
        late = res.t > 0.02
        f_meas, z_meas = _log_decrement(res.t[late], res.fx[late])
        lam = _linear_standstill_modes(tyre, q, fz, i_w, model)
        osc = lam[np.abs(lam.imag) > 1.0]
        mode = osc[np.argmin(np.abs(osc.imag))]
        f_pred = abs(mode.imag) / (2 * math.pi)
        z_pred = -mode.real / abs(mode)
        assert f_meas == pytest.approx(f_pred, rel=0.02), (model, f_meas, f_pred)
        assert z_meas == pytest.approx(z_pred, rel=0.1, abs=3e-3), (model, z_meas, z_pred)
        zetas[model] = z_meas
    assert zetas[2] > 1.5 * zetas[0]
    assert zetas[2] > 0.05


def test_contact_mass_force_overshoot_less_than_strings_with_wheel(tyre):
    """Brake torque step on a free wheel at 70 km/h: the contact mass model's rim force rings
    less (carcass damping), as in the paper's Fig. 18."""
    over = {}
    for model in NAMES.values():
        res = run_rig(model, 0.4, 1e-4, uw=U70, fz=4000.0, i_w=1.7,
                      brake_torque=lambda t: np.where(t >= 0.05, 600.0, 0.0))  # fmt: skip
        f = -res.fx
        over[model] = (f.max() - f[-1]) / f[-1]
    assert over["contact_mass"] < over["stretched_string"]
    assert over["stretched_string"] > 0.05  # the wheel-tyre mode rings


def test_contact_mass_insensitive_to_mc(tyre, trp):
    """The rim force response below ~50 Hz hardly depends on the contact mass m_c: after a 50 Hz
    first-order low-pass the responses to a slip step with m_c = 0.5, 1 and 2 kg agree within 2 %
    of the peak (measured 0.7 / 1.0 % with the default carcass damping); unfiltered they differ
    by ~3 % only in the millisecond after the step (the contact mass's own fast response)."""
    dt = 1e-4
    a = dt / (dt + 1.0 / (2.0 * math.pi * 50.0))

    def low_pass(x):
        y = np.zeros_like(x)
        for i in range(1, len(x)):
            y[i] = y[i - 1] + a * (x[i] - y[i - 1])
        return y

    runs = []
    for m_c in (0.5, 1.0, 2.0):
        res = run_rig("contact_mass", 0.15, dt, uw=U70, fz=4000.0,
                      transient=replace(trp, m_c=m_c),
                      kappa=lambda t: np.where(t >= 0.02, -0.05, 0.0))  # fmt: skip
        runs.append(res.fx)
    scale = np.abs(runs[1]).max()
    for j in (0, 2):
        assert np.abs(low_pass(runs[j]) - low_pass(runs[1])).max() < 0.02 * scale
        assert np.abs(runs[j] - runs[1]).max() < 0.04 * scale


@pytest.mark.parametrize("model", MODELS)
def test_standstill_no_spurious_force(model, pq):
    """U_w = 0, no slip velocity, undeflected: exactly zero force, finite, for 1 s."""
    p, q = pq
    s = np.zeros(6)
    for _ in range(1000):
        f = tr.tyre_step(model, s, 0.0, 0.0, 0.0, 4000.0, 0.0, 1.0, 1.0, p, q, 1e-3)
    assert f == (0.0, 0.0, 0.0)
    assert np.all(s == 0.0)
    ds = np.empty(6)
    assert tr.tyre_rhs(model, s, 0.0, 0.0, 0.0, 4000.0, 0.0, 1.0, 1.0, p, q, ds) == (0, 0, 0)
    assert np.all(ds == 0.0)


@pytest.mark.parametrize("model", MODELS)
def test_standstill_keeps_static_force(model):
    """Decelerate to standstill at constant slip: the deflection, and so the static force, stays;
    nothing diverges."""
    res = run_rig(NAMES[model], 3.0, 1e-3, uw=lambda t: np.maximum(10.0 - 10.0 * t, 0.0),
                  kappa=-0.05, vw=lambda t: np.maximum(10.0 - 10.0 * t, 0.0) * 0.02,
                  fz=4000.0)  # fmt: skip
    assert np.all(np.isfinite(res.states))
    stop = res.t >= 1.5
    assert np.ptp(res.fx[stop]) < 1e-6 and np.ptp(res.fy[stop]) < 1e-6
    # the static force: the deflection's part of the force, F(kappa') - F(0) (no rolling offsets)
    assert -4000.0 < res.fx[-1] < -2500.0
    assert res.fy[-1] < -300.0


@pytest.mark.parametrize("model", MODELS)
def test_low_speed_converges_to_static_value(model, tyre, pq):
    """At 0.1 m/s with constant slip the force reaches its steady value (MF with the zero-slip
    offsets faded below v_low) without oscillation or NaN."""
    p, q = pq
    uw, kap, alpha, fz = 0.1, -0.08, 0.04, 4000.0
    sk, _ = mf_relaxation_lengths(p, fz, 0.0)
    res = run_rig(NAMES[model], 15 * sk / uw, 2e-3, uw=uw, kappa=kap,
                  vw=uw * math.tan(alpha), fz=fz)  # fmt: skip
    w = 0.5 * (1 + math.cos(math.pi * uw / q[tr.Q_V_LOW]))
    f = np.array(mf_forces(p, fz, kap, alpha, 0.0, 1.0, 1.0))
    f -= w * np.array(mf_forces(p, fz, 0.0, 0.0, 0.0, 1.0, 1.0))
    assert np.all(np.isfinite(res.states))
    assert res.fx[-1] == pytest.approx(f[0], rel=1e-4)
    assert res.fy[-1] == pytest.approx(f[1], rel=1e-4)
    # no ringing: overshoot beyond the final value below 1 % (combined-slip coupling only)
    assert (res.fx[-1] - res.fx.min()) < 0.01 * abs(res.fx[-1])
    assert (res.fy[-1] - res.fy.min()) < 0.01 * abs(res.fy[-1])


@pytest.mark.parametrize("model", MODELS)
def test_lifted_wheel(model, pq):
    p, q = pq
    s = (
        np.array([0.01, -0.01, 0.3, 0.1, -0.1, 0.05])
        if model == 2
        else np.array([0.01, -0.01, 0, 0, 0, 0.0])
    )
    for _ in range(200):
        f = tr.tyre_step(model, s, U70, 1.0, 2.0, 0.0, 0.0, 1.0, 1.0, p, q, 1e-3)
    assert f == (0.0, 0.0, 0.0)
    assert np.abs(s).max() < 1e-9


@pytest.mark.parametrize("model", MODELS)
def test_tyre_init_is_steady_state(model, pq):
    p, q = pq
    ds = np.empty(6)
    for uw, kap, alpha in ((U70, -0.1, 0.05), (3.0, -0.8, -0.1), (40.0, 0.05, 0.0)):
        s = np.zeros(6)
        vsx, vw = -kap * uw, uw * math.tan(alpha)
        tr.tyre_init(model, s, uw, vw, vsx, 4000.0, 0.0, 1.0, 1.0, p, q)
        f = tr.tyre_rhs(model, s, uw, vw, vsx, 4000.0, 0.0, 1.0, 1.0, p, q, ds)
        w = 0.5 * (1 + math.cos(math.pi * uw / q[tr.Q_V_LOW])) if uw < q[tr.Q_V_LOW] else 0.0
        f_ss = np.array(mf_forces(p, 4000.0, kap, alpha, 0.0, 1.0, 1.0))
        f_ss -= w * np.array(mf_forces(p, 4000.0, 0.0, 0.0, 0.0, 1.0, 1.0))
        np.testing.assert_allclose(f, f_ss, rtol=1e-8, atol=1e-6)
        np.testing.assert_allclose(ds, 0.0, atol=1e-8)


@pytest.mark.parametrize("model", MODELS)
def test_step_converges_when_dt_halved(model, pq):
    """Error against a 1/16 ms solution falls when dt is halved (1 -> 0.5 -> 0.25 ms)."""
    p, q = pq
    t_end = 0.06

    def run(dt):
        n = int(round(t_end / dt))
        inputs = _slip_step_inputs(U70, n, dt, kap=-0.15, alpha=0.08, t_step=0.004)
        out, _ = _kernel_run(model, p, q, inputs, dt)
        return out[:: int(round(1e-3 / dt))]  # on the 1 ms grid

    fine = run(1e-3 / 16)
    errs = [np.abs(run(dt)[:, :2] - fine[:, :2]).max() for dt in (1e-3, 5e-4, 2.5e-4)]
    scale = np.abs(fine[:, :2]).max()
    # the contact mass's carcass damper (c/m_c ~ 600 1/s with the default 0.0045 s x k) is
    # resolved by under two 1 ms steps, so a slip step costs it more (4.8 % here; 2 % with -v1's
    # 0.002 s): see test_step_matches_reference_rk4
    assert errs[0] < (0.06 if model == 2 else 0.02) * scale, errs
    if model == 0:
        assert errs[0] < 1e-6 * scale  # exact for inputs held per step
    else:
        assert errs[1] < 0.6 * errs[0] and errs[2] < 0.6 * errs[1], errs


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("dt", [1e-3, 5e-4])
def test_stable_at_all_speeds_with_wheel(model, dt):
    """ABS-like brake torque cycling on a free wheel at 0..40 m/s: finite, bounded forces."""
    for uw in (0.0, 0.3, 2.0, 10.0, 25.0, 40.0):
        res = run_rig(NAMES[model], 0.6, dt, uw=uw, fz=4000.0, i_w=1.7, vw=0.05 * uw,
                      brake_torque=lambda t: 900.0 * (np.sin(2 * np.pi * 8 * t) > 0))  # fmt: skip
        assert np.all(np.isfinite(res.states)), uw
        assert np.abs(res.fx).max() < 1.6 * 4000.0 * 1.2, uw
        assert np.abs(res.fy).max() < 1.6 * 4000.0 * 1.2, uw


def test_kernels_reject_unknown_model_code(pq):
    p, q = pq
    s = np.zeros(6)
    ds = np.empty(6)
    for bad in (-1, 3):
        with pytest.raises(ValueError, match="model code"):
            tr.tyre_step(bad, s, 10.0, 0.0, 0.0, 4000.0, 0.0, 1.0, 1.0, p, q, 1e-3)
        with pytest.raises(ValueError, match="model code"):
            tr.tyre_rhs(bad, s, 10.0, 0.0, 0.0, 4000.0, 0.0, 1.0, 1.0, p, q, ds)
        with pytest.raises(ValueError, match="model code"):
            tr.tyre_init(bad, s, 10.0, 0.0, 0.0, 4000.0, 0.0, 1.0, 1.0, p, q)


def test_contact_mass_block_solve_is_the_6x6_solve():
    """The ROS2 step's block elimination (``_cm_solve``) against numpy.linalg.solve of
    I - h J with the full 6 x 6 Jacobian of eqs (24)-(29), over random partials and speeds."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        h, sc, auw, m = rng.uniform(1e-4, 3e-3), rng.uniform(2e-3, 0.1), rng.uniform(0, 40), 1.0
        kx, cx, ky, cy = rng.uniform(1e4, 4e5), rng.uniform(0, 500), rng.uniform(1e4, 2e5), 100.0
        jxk, jxa, jyk, jya = rng.normal(0.0, 1e5, 4)
        jac = np.zeros((6, 6))
        jac[0, 2] = jac[1, 3] = 1.0
        jac[2, [0, 2, 4, 5]] = -kx / m, -cx / m, jxk / m, jxa / m
        jac[3, [1, 3, 4, 5]] = -ky / m, -cy / m, jyk / m, jya / m
        jac[4, [2, 4]] = -1.0 / sc, -auw / sc
        jac[5, [3, 5]] = 1.0 / sc, -auw / sc
        b = rng.normal(size=6)
        e, d, hm = h / sc, 1.0 + h * auw / sc, h / m
        c = hm * e / d
        a11, a12 = 1.0 + hm * cx + h * hm * kx + c * jxk, -c * jxa
        a21, a22 = c * jyk, 1.0 + hm * cy + h * hm * ky - c * jya
        z = tr._cm_solve(*b, h, e, d, hm, kx, ky, jxk, jxa, jyk, jya, a11, a12, a21, a22)
        ref = np.linalg.solve(np.eye(6) - h * jac, b)
        np.testing.assert_allclose(z, ref, rtol=1e-8, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("variant", ["pac2002", "mf61"])
def test_analytic_mf_partials_match_differences(tyre, variant):
    """``mf_fx_fy_jac`` (the Jacobian entries of the contact mass and modified string steps):
    the forces are those of ``mf_fx_fy_at`` bit for bit, the four partials agree with central
    differences within 1e-6 of the force scale, with camber, friction scaling, clipped slips."""
    from abs_gym.physics import magic_formula as mf
    from abs_gym.physics.tyre_layout import I_FORMAT

    p = np.ascontiguousarray(tyre.pack(), dtype=np.float64)
    if variant == "mf61":
        p[I_FORMAT] = 1.0
    rng = np.random.default_rng(3)
    h = 1e-6
    for i in range(500):
        fz = rng.uniform(100.0, 9000.0)
        k, a = rng.uniform(-0.05, 0.05, 2) if i % 3 == 0 else rng.uniform(-1.3, 1.3, 2)
        if i % 50 == 7:
            k = 1.7  # clipped: zero partial
        g = rng.uniform(-0.05, 0.05) if i % 2 else 0.0
        ld = mf.mf_load_terms(p, fz, g, rng.uniform(0.3, 1.2), rng.uniform(0.3, 1.2))
        fx, fy, dxk, dxa, dyk, dya = mf.mf_fx_fy_jac(p, ld, k, a)
        assert (fx, fy) == mf.mf_fx_fy_at(p, ld, k, a)
        fk = (np.array(mf.mf_fx_fy_at(p, ld, k + h, a)) - mf.mf_fx_fy_at(p, ld, k - h, a)) / 2 / h
        fa = (np.array(mf.mf_fx_fy_at(p, ld, k, a + h)) - mf.mf_fx_fy_at(p, ld, k, a - h)) / 2 / h
        tol = 1e-6 * fz * 20.0
        if i % 50 == 7:
            assert dxk == 0.0 and dyk == 0.0
            continue
        np.testing.assert_allclose([dxk, dyk, dxa, dya], [*fk, *fa], rtol=1e-5, atol=tol)


def test_carcass_stiffness_from_file_when_given(tyre, trp):
    """A file that gives LONGITUDINAL_STIFFNESS / LATERAL_STIFFNESS is used as written."""
    t2 = tyre.with_overrides(LONGITUDINAL_STIFFNESS=2.5e5, LATERAL_STIFFNESS=1.2e5)
    kx, ky, cx, cy = trp.carcass(t2)
    assert (kx, ky) == (2.5e5, 1.2e5)
    assert (cx, cy) == pytest.approx((trp.damp_residual * 2.5e5, trp.damp_residual * 1.2e5))
