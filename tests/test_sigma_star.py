"""Modified string: the exact (implicit) fixed point of eqs (17)/(20) and (14)/(19).

``TransientParams.sigma_star = "implicit"`` solves sigma*(kappa') kappa' = u1 with the Magic
Formula force at the transient slip itself; the default ``"explicit"`` evaluates sigma* at the
linear string's slip u1/sigma0. Checked here against the NumPy Magic Formula reference
(``tests.reference.magic_formula_np``), for steady state and for the slip-dependent lag.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from abs_gym.errors import ConfigError
from abs_gym.params.tir import default_tyre
from abs_gym.params.transient import SIGMA_STAR_MODES, default_transient
from abs_gym.physics import transient as tr
from abs_gym.physics.magic_formula import (
    mf_cornering_stiffness,
    mf_forces,
    mf_relaxation_lengths,
    mf_slip_stiffness,
)
from abs_gym.tyre.rig import run_rig
from tests.reference import magic_formula_np as mfr

U70 = 70.0 / 3.6
FZ = 4000.0
MS = tr.MODEL_MODIFIED_STRING


@pytest.fixture(scope="module")
def tyre():
    return default_tyre()


@pytest.fixture(scope="module")
def implicit():
    return dataclasses.replace(default_transient(), sigma_star="implicit")


@pytest.fixture(scope="module")
def pq(tyre, implicit):
    return np.ascontiguousarray(tyre.pack()), implicit.pack(tyre)


def test_option_is_validated_and_packed(tyre, implicit):
    assert SIGMA_STAR_MODES == ("explicit", "implicit", "kinematic")
    assert default_transient().sigma_star == "kinematic"  # the default since 2026-12-16
    assert default_transient().pack(tyre)[tr.Q_SIGMA_STAR] == 2.0
    explicit = dataclasses.replace(default_transient(), sigma_star="explicit")
    assert explicit.pack(tyre)[tr.Q_SIGMA_STAR] == 0.0
    assert implicit.pack(tyre)[tr.Q_SIGMA_STAR] == 1.0
    with pytest.raises(ConfigError, match=r"sigma_star must be one of explicit, implicit.*'exact'"):
        dataclasses.replace(default_transient(), sigma_star="exact")


def _deflection_reference(tyre, kt, ta, eps):
    """(u1, v1) that eqs (17), (20) and (14), (19) give for the transient slips (kt, tan alpha' ta),
    with the NumPy reference Magic Formula."""
    p = tyre.pack()
    sk, sa = (float(x) for x in mf_relaxation_lengths(p, FZ, 0.0))
    ck = abs(float(mf_slip_stiffness(p, FZ)))
    ca = abs(float(mf_cornering_stiffness(p, FZ, 0.0)))
    fx, fy, _ = (float(x) for x in mfr.forces(tyre, FZ, kt, math.atan(ta), 0.0, 1.0, 1.0))
    sks = sk / ck * (abs(fx) + ck * eps) / (abs(kt) + eps)  # eq (17)
    sas = sa / ca * (abs(fy) + ca * eps) / (abs(ta) + eps)  # eq (14)
    return sks * kt, sas * ta  # eqs (20), (19)


@pytest.mark.parametrize(
    "kt, ta",
    [(-0.01, 0.0), (-0.05, 0.02), (-0.12, 0.0), (-0.25, 0.05), (0.08, -0.03), (-0.15, 0.15),
     (0.0, 0.1), (-0.2, -0.25)],
)  # fmt: skip
def test_fixed_point_matches_reference(tyre, implicit, pq, kt, ta):
    """The kernel's slips at the reference deflections are the slips that produced them."""
    p, q = pq
    u1, v1 = _deflection_reference(tyre, kt, ta, implicit.eps_f)
    s = np.array([u1, v1, 0, 0, 0, 0], dtype=float)
    k_out, a_out = tr.transient_slips(MS, s, U70, 0.0, 0.0, FZ, 0.0, 1.0, 1.0, p, q)
    assert k_out == pytest.approx(kt, rel=1e-7, abs=1e-10)
    assert math.tan(a_out) == pytest.approx(ta, rel=1e-7, abs=1e-10)


def test_falling_branch_takes_the_first_root(tyre, implicit, pq):
    """g(kappa') = sigma* kappa' peaks near kappa' = -0.4 (dry, 4000 N) and falls slowly after:
    the deflection of kappa' = -0.9 is also reached on the rising side, and that root is taken."""
    p, q = pq
    u1, _ = _deflection_reference(tyre, -0.9, 0.0, implicit.eps_f)
    s = np.array([u1, 0, 0, 0, 0, 0], dtype=float)
    kt, _ = tr.transient_slips(MS, s, U70, 0.0, 0.0, FZ, 0.0, 1.0, 1.0, p, q)
    assert -0.4 < kt < -0.1
    assert _deflection_reference(tyre, kt, 0.0, implicit.eps_f)[0] == pytest.approx(u1, rel=1e-9)


def test_explicit_and_implicit_agree_in_the_linear_range(tyre, pq):
    p, q_imp = pq
    q_exp = dataclasses.replace(default_transient(), sigma_star="explicit").pack(tyre)
    sk, _ = mf_relaxation_lengths(p, FZ, 0.0)
    for frac, tol in ((0.005, 2e-3), (0.02, 0.03)):
        s = np.array([-frac * sk, 0, 0, 0, 0, 0], dtype=float)
        ke, _ = tr.transient_slips(MS, s, U70, 0.0, 0.0, FZ, 0.0, 1.0, 1.0, p, q_exp)
        ki, _ = tr.transient_slips(MS, s, U70, 0.0, 0.0, FZ, 0.0, 1.0, 1.0, p, q_imp)
        assert ki == pytest.approx(ke, rel=tol)
    # near the force peak the exact fixed point slides further than the one-pass evaluation
    s = np.array([-0.07 * sk, 0, 0, 0, 0, 0], dtype=float)
    ke, _ = tr.transient_slips(MS, s, U70, 0.0, 0.0, FZ, 0.0, 1.0, 1.0, p, q_exp)
    ki, _ = tr.transient_slips(MS, s, U70, 0.0, 0.0, FZ, 0.0, 1.0, 1.0, p, q_imp)
    assert ki < ke < 0.0


def test_deflection_beyond_friction_slides_and_stays_finite(pq):
    """A deflection no slip can hold (more than sigma*(kappa_max) kappa_max) gives a slip past
    the file's limit, a saturated force and a rate that pulls the deflection back."""
    p, q = pq
    s = np.array([-0.5, 0.0, 0, 0, 0, 0], dtype=float)
    kt, _ = tr.transient_slips(MS, s, U70, 0.0, 0.0, FZ, 0.0, 1.0, 1.0, p, q)
    assert kt < -1.5
    ds = np.empty(6)
    fx, _, _ = tr.tyre_rhs(MS, s, U70, 0.0, 0.0, FZ, 0.0, 1.0, 1.0, p, q, ds)
    assert fx == pytest.approx(mf_forces(p, FZ, -1.5, 0.0, 0.0, 1.0, 1.0)[0], rel=1e-9)
    assert ds[0] > 0.0
    for _ in range(500):  # sigma0/U = 34 ms once the contact holds again
        tr.tyre_step(MS, s, U70, 0.0, 0.0, FZ, 0.0, 1.0, 1.0, p, q, 1e-3)
    assert np.all(np.isfinite(s)) and abs(s[0]) < 1e-6


def _assert_init_is_steady_state(p, q, cases):
    """tyre_init at (uw, kappa, alpha) gives zero deflection rates and the steady MF force."""
    ds = np.empty(6)
    for uw, kap, alpha in cases:
        s = np.zeros(6)
        vsx, vw = -kap * uw, uw * math.tan(alpha)
        tr.tyre_init(MS, s, uw, vw, vsx, FZ, 0.0, 1.0, 1.0, p, q)
        f = tr.tyre_rhs(MS, s, uw, vw, vsx, FZ, 0.0, 1.0, 1.0, p, q, ds)
        np.testing.assert_allclose(f, mf_forces(p, FZ, kap, alpha, 0.0, 1.0, 1.0), rtol=1e-8)
        np.testing.assert_allclose(ds[:2], 0.0, atol=1e-8)


def test_tyre_init_is_steady_state(pq):
    _assert_init_is_steady_state(*pq, ((U70, -0.1, 0.05), (3.0, -0.3, -0.1), (40.0, 0.05, 0.0)))


@pytest.mark.parametrize(
    "closure, kappa, alpha",
    [("implicit", -0.05, 0.0), ("implicit", -0.3, 0.0), ("implicit", -0.1, 0.06),
     ("implicit", 0.0, -0.15), ("kinematic", -0.05, 0.0), ("kinematic", -0.8, 0.0),
     ("kinematic", -0.1, 0.06), ("kinematic", 0.0, -0.15)],
)  # fmt: skip
def test_constant_slip_converges_to_steady_state(closure, kappa, alpha):
    """The implicit closure only up to the maximum of sigma* kappa' (see below)."""
    transient = dataclasses.replace(default_transient(), sigma_star=closure)
    res = run_rig("modified_string", 1.0, 1e-3, uw=U70, kappa=kappa, vw=U70 * math.tan(alpha),
                  fz=FZ, transient=transient)  # fmt: skip
    assert res.fx[-1] == pytest.approx(res.fx_steady[-1], rel=2e-5, abs=1e-3)
    assert res.fy[-1] == pytest.approx(res.fy_steady[-1], rel=2e-5, abs=1e-3)
    assert res.kappa_transient[-1] == pytest.approx(kappa, abs=1e-6)


def test_lag_shortens_with_slip_faster_than_explicit(implicit):
    """The slip step's 63 % time: both closures start at the string's sigma0/U and shorten with
    slip; beyond the force peak the exact fixed point responds faster."""

    def t63(transient, kap):
        res = run_rig("modified_string", 0.3, 1e-4, uw=U70, fz=FZ, transient=transient,
                      kappa=lambda t: np.where(t >= 0.05, kap, 0.0))  # fmt: skip
        k = res.kappa_transient
        i = np.argmax((res.t > 0.05) & (k <= 0.632 * kap))
        return res.t[i] - 0.05

    sk, _ = mf_relaxation_lengths(default_tyre().pack(), FZ, 0.0)
    exp = dataclasses.replace(default_transient(), sigma_star="explicit")
    small = t63(implicit, -0.005)
    assert small == pytest.approx(sk / U70, rel=0.05)
    ti = [t63(implicit, k) for k in (-0.005, -0.1, -0.3)]
    te = [t63(exp, k) for k in (-0.005, -0.1, -0.3)]
    assert ti[0] > ti[1] > ti[2]
    assert ti[2] < te[2]


def test_no_steady_state_beyond_the_maximum_of_g(implicit):
    """The defect of the exact closure (why the default is explicit): past the maximum of
    g = sigma* kappa' (kappa' ~ -0.4 here) the fixed point lies on the falling branch, where
    du1/dt = |U| (kappa - kappa'(u1)) is unstable, so a wheel held at kappa = -0.8 (or locked)
    never settles: its transient slip keeps jumping between the branch's end and sliding. The
    explicit closure settles there (test_transient.py)."""
    res = run_rig("modified_string", 0.5, 1e-3, uw=U70, kappa=-0.8, fz=FZ, transient=implicit)
    tail = res.kappa_transient[-100:]
    assert np.all(np.isfinite(tail)) and np.all(np.isfinite(res.fx))
    assert tail.max() - tail.min() > 0.1  # no steady state
    p = default_tyre().pack()
    peak = max(abs(mf_forces(p, FZ, k, 0.0, 0.0, 1.0, 1.0)[0]) for k in np.linspace(-1.5, 0, 301))
    assert np.abs(res.fx).max() <= 1.0001 * peak  # chattering, but bounded by friction
    exp = run_rig("modified_string", 0.5, 1e-3, uw=U70, kappa=-0.8, fz=FZ)
    assert exp.kappa_transient[-1] == pytest.approx(-0.8, abs=1e-6)


# ---- sigma* at the kinematic slip ("kinematic") -------------------------------------------------


@pytest.fixture(scope="module")
def kinematic():
    return dataclasses.replace(default_transient(), sigma_star="kinematic")


def test_kinematic_rhs_matches_reference(tyre, kinematic):
    """ds/dt and the force: sigma* of eqs (17)/(14) from the steady-state force at the kinematic
    slip of eqs (32)/(33) (NumPy reference Magic Formula), kappa' = u1/sigma*, eq (16)."""
    p = np.ascontiguousarray(tyre.pack())
    q = kinematic.pack(tyre)
    assert q[tr.Q_SIGMA_STAR] == 2.0
    eps = kinematic.eps_f
    sk, sa = (float(x) for x in mf_relaxation_lengths(p, FZ, 0.0))
    ck = abs(float(mf_slip_stiffness(p, FZ)))
    ca = abs(float(mf_cornering_stiffness(p, FZ, 0.0)))
    ds = np.empty(6)
    for uw, kap, tal, u1, v1 in ((U70, -0.1, 0.03, -0.02, 0.01), (5.0, -0.4, -0.1, -0.05, 0.0),
                                 (12.0, 0.02, 0.0, 0.004, -0.003)):  # fmt: skip
        vsx, vw = -kap * uw, tal * uw
        fx, fy, _ = (float(x) for x in mfr.forces(tyre, FZ, kap, math.atan(tal), 0.0, 1.0, 1.0))
        sks = sk / ck * (abs(fx) + ck * eps) / (abs(kap) + eps)
        sas = sa / ca * (abs(fy) + ca * eps) / (abs(tal) + eps)
        s = np.array([u1, v1, 0, 0, 0, 0], dtype=float)
        f = tr.tyre_rhs(MS, s, uw, vw, vsx, FZ, 0.0, 1.0, 1.0, p, q, ds)
        assert ds[0] == pytest.approx(-vsx - uw * u1 / sks, rel=1e-9)
        assert ds[1] == pytest.approx(vw - uw * v1 / sas, rel=1e-9)
        f_ref = mfr.forces(tyre, FZ, u1 / sks, math.atan(v1 / sas), 0.0, 1.0, 1.0)
        np.testing.assert_allclose(f[:2], [float(x) for x in f_ref[:2]], rtol=1e-9)


def test_kinematic_init_is_steady_state_and_standstill_is_finite(tyre, kinematic):
    p = np.ascontiguousarray(tyre.pack())
    q = kinematic.pack(tyre)
    _assert_init_is_steady_state(p, q, ((U70, -0.1, 0.05), (3.0, -0.8, -0.1), (40.0, 0.05, 0.0)))
    # a wheel spinning at standstill: the slip is limited, the step stays finite
    s = np.zeros(6)
    for _ in range(1000):
        f = tr.tyre_step(MS, s, 0.0, 0.0, -2.0, FZ, 0.0, 1.0, 1.0, p, q, 1e-3)
    assert np.all(np.isfinite(s)) and np.all(np.isfinite(f))


def test_kinematic_lag_shortens_with_slip(kinematic):
    sk, _ = mf_relaxation_lengths(default_tyre().pack(), FZ, 0.0)

    def t63(kap):
        res = run_rig("modified_string", 0.3, 1e-4, uw=U70, fz=FZ, transient=kinematic,
                      kappa=lambda t: np.where(t >= 0.05, kap, 0.0))  # fmt: skip
        i = np.argmax((res.t > 0.05) & (res.kappa_transient <= 0.632 * kap))
        return res.t[i] - 0.05

    ts = [t63(k) for k in (-0.005, -0.1, -0.3)]
    assert ts[0] == pytest.approx(sk / U70 * 0.9, rel=0.15)
    assert ts[0] > ts[1] > ts[2]
