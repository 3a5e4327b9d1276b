"""The single-wheel tyre test rig: inputs, validation, consistency and the bandwidth figures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from abs_gym.errors import ConfigError
from abs_gym.params.enums import TYRE_MODELS
from abs_gym.params.surface import friction_scale, load_surface
from abs_gym.params.tir import default_tyre
from abs_gym.physics.magic_formula import mf_effective_radius, mf_forces
from abs_gym.tyre.rig import (
    RigResult,
    run_rig,
    slip_frequency_response,
    torque_frequency_response,
)

U70 = 70.0 / 3.6
MODELS = TYRE_MODELS


def test_unknown_model_names_valid_ones():
    with pytest.raises(ConfigError, match="stretched_string.*modified_string.*contact_mass"):
        run_rig("brush", 0.1, 1e-3, uw=10.0, kappa=0.0, fz=4000.0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(uw=float("nan"), kappa=0.0), "uw"),
        (dict(uw=10.0, kappa=lambda t: np.where(t > 0.05, np.nan, 0.0)), "kappa.*t = 0.05"),
        (dict(uw=10.0, omega=np.zeros(5)), "omega.*length 101"),
        (dict(uw=10.0), "exactly one of"),
        (dict(uw=10.0, kappa=0.0, omega=30.0), "exactly one of"),
        (dict(uw=10.0, kappa=0.0, fz=-1.0), "fz"),
        (dict(uw=10.0, kappa=0.0, fz=float("inf")), "fz"),
        (dict(uw=10.0, brake_torque=-5.0), "brake_torque"),
        (dict(uw=10.0, kappa=0.0, gamma=float("nan")), "gamma"),
        (dict(uw=10.0, kappa=0.0, init="hot"), "init"),
    ],
)
def test_bad_inputs_raise_value_error(kwargs, match):
    kwargs.setdefault("fz", 4000.0)
    with pytest.raises(ValueError, match=match):
        run_rig("stretched_string", 0.1, 1e-3, **kwargs)


@pytest.mark.parametrize("t_end, dt", [(0.0, 1e-3), (0.1, 0.0), (0.1, 1.0), (float("nan"), 1e-3)])
def test_bad_time_grid(t_end, dt):
    with pytest.raises(ValueError):
        run_rig("contact_mass", t_end, dt, uw=10.0, kappa=0.0, fz=4000.0)


def test_result_shapes_and_fields():
    res = run_rig("contact_mass", 0.1, 1e-3, uw=10.0, kappa=-0.05, fz=4000.0)
    assert isinstance(res, RigResult)
    n = 101
    for name in ("t", "uw", "vw", "omega", "vsx", "kappa", "alpha", "kappa_transient",
                 "alpha_transient", "u", "v", "fx", "fy", "mz", "fx_steady", "fy_steady",
                 "mz_steady"):  # fmt: skip
        arr = getattr(res, name)
        assert arr.shape == (n,) and arr.dtype == np.float64, name
    assert res.states.shape == (n, 6)
    assert res.t[-1] == pytest.approx(0.1)
    np.testing.assert_allclose(res.kappa, -0.05)


def test_constant_callable_array_inputs_agree():
    t = np.arange(201) * 1e-3
    a = run_rig("modified_string", 0.2, 1e-3, uw=15.0, kappa=-0.1, vw=0.5, fz=4000.0)
    b = run_rig("modified_string", 0.2, 1e-3, uw=lambda t: 15.0 + 0 * t, kappa=lambda t: -0.1,
                vw=np.full(201, 0.5), fz=4000.0)  # fmt: skip
    c = run_rig("modified_string", 0.2, 1e-3, uw=np.full_like(t, 15.0),
                kappa=lambda tt: -0.1 if tt >= 0 else 0.0, vw=0.5, fz=4000.0)  # fmt: skip
    np.testing.assert_array_equal(a.fx, b.fx)
    np.testing.assert_array_equal(a.fx, c.fx)
    np.testing.assert_array_equal(a.fy, c.fy)


def test_omega_and_kappa_inputs_agree():
    p = default_tyre().pack()
    re = mf_effective_radius(p, 4000.0)
    kap = -0.07
    omega = 15.0 * (1 + kap) / re  # vsx = uw - re omega = -kappa uw
    a = run_rig("contact_mass", 0.2, 1e-3, uw=15.0, kappa=kap, fz=4000.0)
    b = run_rig("contact_mass", 0.2, 1e-3, uw=15.0, omega=omega, fz=4000.0)
    np.testing.assert_allclose(a.fx, b.fx, rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(b.kappa, kap, rtol=1e-12)
    np.testing.assert_allclose(a.omega, omega, rtol=1e-12)


def test_steady_traces_are_the_magic_formula():
    res = run_rig("stretched_string", 0.05, 1e-3, uw=20.0, kappa=-0.2, vw=20 * math.tan(0.05),
                  fz=3000.0)  # fmt: skip
    p = default_tyre().pack()
    f = mf_forces(p, 3000.0, -0.2, 0.05, 0.0, 1.0, 1.0)
    assert res.fx_steady[-1] == pytest.approx(f[0])
    assert res.fy_steady[-1] == pytest.approx(f[1])
    assert res.mz_steady[-1] == pytest.approx(f[2])


@pytest.mark.parametrize("model", MODELS)
def test_init_steady_starts_in_steady_state(model):
    res = run_rig(model, 0.05, 1e-3, uw=U70, kappa=-0.1, vw=0.4, fz=4000.0, init="steady")
    np.testing.assert_allclose(res.fx, res.fx_steady, rtol=1e-7)
    np.testing.assert_allclose(res.fy, res.fy_steady, rtol=1e-7)


@pytest.mark.parametrize("model", MODELS)
def test_free_wheel_equilibrium(model):
    """Constant brake torque on the free wheel: steady state -r_e F_x = T_b."""
    res = run_rig(model, 1.0, 5e-4, uw=U70, fz=4000.0, brake_torque=500.0)
    assert res.fx[-1] == pytest.approx(-500.0 / res.re, rel=1e-4)
    assert res.kappa[-1] < 0
    # locking: a torque above the friction limit stops the wheel and holds it
    lock = run_rig(model, 0.6, 5e-4, uw=U70, fz=4000.0, brake_torque=3000.0)
    assert lock.omega[-1] == 0.0
    assert lock.kappa[-1] == pytest.approx(-1.0)


def test_surface_scaling():
    tp = default_tyre()
    snow = load_surface("snow")
    mux, muy = friction_scale(tp, snow)
    a = run_rig("contact_mass", 0.5, 1e-3, uw=U70, kappa=-0.5, fz=4000.0, surface="snow")
    b = run_rig("contact_mass", 0.5, 1e-3, uw=U70, kappa=-0.5, fz=4000.0, mu=(mux, muy))
    dry = run_rig("contact_mass", 0.5, 1e-3, uw=U70, kappa=-0.5, fz=4000.0)
    np.testing.assert_array_equal(a.fx, b.fx)
    assert abs(a.fx[-1]) < 0.4 * abs(dry.fx[-1])
    assert a.fx[-1] == pytest.approx(a.fx_steady[-1], rel=1e-5)


def _f3db(f, g):
    g = g / g[0]
    i = int(np.argmax(g < 1 / math.sqrt(2)))
    x0, x1 = math.log(f[i - 1]), math.log(f[i])
    return math.exp(x0 + (1 / math.sqrt(2) - g[i - 1]) * (x1 - x0) / (g[i] - g[i - 1]))


@pytest.mark.parametrize("model", MODELS)
def test_bandwidth_order_of_paper(model):
    """Small-signal bandwidth at 70 km/h, Fz = 4000 N (the paper: ~15 Hz for all three):
    slip -> F_x rolls off at U/(2 pi sigma) ~ 5 Hz; with the wheel (I_w = 1.7 kg m^2) the
    brake-torque -> F_x response has its wheel-tyre resonance at 12-15 Hz and falls 3 dB at
    ~20 Hz. Coarse grid here; tests/test_rig.py::test_bandwidth_figures (slow) prints them."""
    f = np.array([0.5, 3.0, 4.0, 5.0, 6.0, 8.0])
    g, _ = slip_frequency_response(model, f, uw=U70, fz=4000.0, dt=5e-4, periods=4)
    assert 3.0 < _f3db(f, g) < 8.0
    ft = np.array([1.0, 8.0, 11.0, 13.0, 15.0, 18.0, 30.0])
    gt, _ = torque_frequency_response(model, ft, uw=U70, fz=4000.0, t_mean=600.0, t_amp=10.0,
                                      dt=5e-4, periods=4)  # fmt: skip
    assert 11.0 <= ft[np.argmax(gt)] <= 15.0
    assert gt.max() > 1.5 * gt[0]
    assert gt[-1] < 0.5 * gt[0]


@pytest.mark.slow
def test_bandwidth_figures(capsys):
    """The figures reported: -3 dB of |F_x/kappa| and the wheel-tyre resonance, per model."""
    f = np.array([0.2, 1, 2, 3, 4, 5, 6, 8, 10, 12, 15, 20, 30, 50, 100])
    ft = np.array([0.5, 2, 5, 8, 10, 11, 12, 13, 14, 15, 16, 18, 20, 22, 25, 30, 40, 60])
    lines = []
    for fz in (3000.0, 4000.0, 4850.0):
        for model in MODELS:
            g, _ = slip_frequency_response(model, f, uw=U70, fz=fz)
            gt, _ = torque_frequency_response(model, ft, uw=U70, fz=fz, t_mean=600.0 * fz / 4e3,
                                              t_amp=10.0)  # fmt: skip
            lines.append(
                f"Fz={fz:.0f} {model:17s} slip->Fx -3dB {_f3db(f, g):5.2f} Hz | torque->Fx "
                f"resonance {ft[np.argmax(gt)]:4.1f} Hz (x{gt.max() / gt[0]:.2f}), "
                f"-3dB {_f3db(ft, gt):5.1f} Hz"
            )
            assert 2.0 < _f3db(f, g) < 10.0
            assert 10.0 <= ft[np.argmax(gt)] <= 16.0
    with capsys.disabled():
        print("\n" + "\n".join(lines))


@pytest.mark.parametrize("model", MODELS)
def test_free_wheel_converges_when_dt_halved(model):
    """ABS-like 10 Hz square brake torque on the free wheel at 70 km/h: the rim force converges
    as dt is halved (symmetric wheel-tyre splitting: about second order for the strings)."""

    def tb(t):
        return 900.0 * (((t + 1e-9) % 0.1) < 0.05)

    h = 1e-3 / 16
    ref = run_rig(model, 0.3, h, uw=U70, fz=4000.0, brake_torque=tb)
    errs = []
    for dt in (1e-3, 5e-4, 2.5e-4):
        res = run_rig(model, 0.3, dt, uw=U70, fz=4000.0, brake_torque=tb)
        errs.append(np.abs(res.fx - ref.fx[:: int(round(dt / h))]).max())
    peak = np.abs(ref.fx).max()
    assert errs[0] < 0.01 * peak, errs
    assert errs[1] < 0.65 * errs[0] and errs[2] < 0.65 * errs[1], errs
