"""MF 6.1 carcass stiffness with its load and pressure terms (PCFX1..3, PCFY1..3).

Cx = Cx0 (1 + PCFX1 dfz + PCFX2 dfz^2)(1 + PCFX3 dpi), Cy likewise (Besselink, Schmeitz & Pacejka
2010, eqs 17-18), in the MF 6.1 relaxation lengths sigma = |Kxk/Cx|, |Kya/Cy| and in the contact
mass model's carcass. Synthetic MF 6.1 files built from the PAC2002 sample's coefficients.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from abs_gym.params.tir import default_tyre, read_tir
from abs_gym.params.transient import default_transient
from abs_gym.physics import magic_formula as mf
from abs_gym.physics import transient as tr
from abs_gym.tyre.steady import (
    carcass_stiffness,
    cornering_stiffness,
    relaxation_lengths,
    slip_stiffness,
)
from tests.reference import magic_formula_np as ref

FZ0 = 4850.0  # FNOMIN of the sample
CX0, CY0 = 350000.0, 120000.0
NOMPRES, INFLPRES = 220000.0, 260000.0
PCF = {"PCFX1": 0.4, "PCFX2": -0.1, "PCFX3": 0.3, "PCFY1": -0.3, "PCFY2": 0.2, "PCFY3": -0.25}


def _ld(p, fz):
    from abs_gym.physics.magic_formula import mf_load_terms

    return mf_load_terms(p, fz, 0.0, 1.0, 1.0)


def _mf61(sample_tir, tmp_path, *, pcf=PCF, inflpres=INFLPRES, lfzo=None, name="mf61.tir"):
    """The sample's coefficients as an MF 6.1 file (FITTYP 61, no PTX/PTY) with a [STRUCTURAL]
    section (carcass stiffnesses and their PCF* terms) and the given inflation pressure."""
    lines = []
    for line in sample_tir.read_text().splitlines():
        s = line.strip().upper()
        if s.startswith(("PTX", "PTY", "PROPERTY_FILE_FORMAT")):
            continue
        if lfzo is not None and s.startswith("LFZO"):
            line = f"LFZO = {lfzo}"
        lines.append(line)
        if s.startswith("[MODEL]"):
            lines += ["PROPERTY_FILE_FORMAT = 'USER'", "FITTYP = 61"]
    lines += ["[OPERATING_CONDITIONS]", f"NOMPRES = {NOMPRES}", f"INFLPRES = {inflpres}"]
    lines += ["[STRUCTURAL]", f"LONGITUDINAL_STIFFNESS = {CX0}", f"LATERAL_STIFFNESS = {CY0}"]
    lines += [f"{k} = {v}" for k, v in pcf.items()]
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return read_tir(path)


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
    return tmp_path_factory.mktemp("mf61_carcass")


@pytest.fixture(scope="module")
def tyre(sample_tir, tmp):
    """Load and pressure terms on, inflation pressure 260 kPa against a nominal 220 kPa."""
    return _mf61(sample_tir, tmp)


@pytest.fixture(scope="module")
def neutral(sample_tir, tmp):
    """The same file without PCF* terms (the carcass stiffness before this change)."""
    return _mf61(sample_tir, tmp, pcf={}, name="neutral.tir")


def test_reader_keeps_the_pcf_terms(tyre, neutral):
    for k, v in PCF.items():
        assert tyre.coefficients[k] == v and k in tyre.given
        assert neutral.coefficients[k] == 0.0 and k not in neutral.given
    assert not set(PCF) & set(tyre.unknown_keys)


@pytest.mark.parametrize("lfzo", [None, 0.9])
def test_kernel_equals_numpy_reference_away_from_fnomin(sample_tir, tmp, lfzo):
    """Loads 0.5 / 1.5 FNOMIN (and beyond FZMIN..FZMAX, where the load is held), INFLPRES !=
    NOMPRES; with LFZO != 1 too (dfz is taken with Fz0' = FNOMIN LFZO)."""
    tp = _mf61(sample_tir, tmp, lfzo=lfzo, name=f"lfzo_{lfzo}.tir")
    fz = np.array([100.0, 0.5 * FZ0, FZ0, 1.5 * FZ0, 8000.0, 2.5 * FZ0])
    cx, cy = carcass_stiffness(tp, fz)
    rcx, rcy = ref.carcass_stiffness(tp, fz)
    np.testing.assert_allclose(cx, rcx, rtol=1e-13)
    np.testing.assert_allclose(cy, rcy, rtol=1e-13)
    # the reference's stiffnesses are central differences of its forces: rtol 1e-5
    sk, sa = relaxation_lengths(tp, fz)
    rsk, rsa = ref.relaxation_lengths(tp, fz)
    np.testing.assert_allclose(sk, rsk, rtol=1e-5)
    np.testing.assert_allclose(sa, rsa, rtol=1e-5)
    # and against the closed form with the kernel's own slip stiffnesses at the held load
    fzh = np.clip(fz, tp.coefficients["FZMIN"], tp.coefficients["FZMAX"])
    np.testing.assert_allclose(sk, np.abs(slip_stiffness(tp, fzh) / rcx), rtol=1e-13)
    np.testing.assert_allclose(sa, np.abs(cornering_stiffness(tp, fzh) / rcy), rtol=1e-13)
    # the load terms act: the values differ from the nominal ones away from Fz0'
    assert not np.allclose(cx[[1, 3]], CX0 * (1 + PCF["PCFX3"] * (INFLPRES / NOMPRES - 1)))


def test_analytic_at_nominal_load_and_pressure(sample_tir, tmp):
    """At Fz = FNOMIN LFZO and INFLPRES = NOMPRES (dfz = dpi = 0): the file's stiffnesses."""
    tp = _mf61(sample_tir, tmp, inflpres=NOMPRES, name="nominal.tir")
    assert carcass_stiffness(tp) == (CX0, CY0)
    sk, sa = relaxation_lengths(tp, FZ0)
    assert float(sk) == pytest.approx(float(slip_stiffness(tp, FZ0)) / CX0, rel=1e-15)
    assert float(sa) == pytest.approx(abs(float(cornering_stiffness(tp, FZ0))) / CY0, rel=1e-15)
    t9 = _mf61(sample_tir, tmp, inflpres=NOMPRES, lfzo=0.9, name="nominal_lfzo.tir")
    assert carcass_stiffness(t9, 0.9 * FZ0) == pytest.approx((CX0, CY0), rel=1e-15)
    assert carcass_stiffness(t9, FZ0) != pytest.approx((CX0, CY0), rel=1e-6)


def test_pressure_term_alone(tyre):
    """At Fz0' only the pressure factor (1 + PCF*3 dpi) remains."""
    dpi = (INFLPRES - NOMPRES) / NOMPRES
    cx, cy = carcass_stiffness(tyre)
    assert cx == pytest.approx(CX0 * (1 + PCF["PCFX3"] * dpi), rel=1e-15)
    assert cy == pytest.approx(CY0 * (1 + PCF["PCFY3"] * dpi), rel=1e-15)


def test_pcfx1_changes_sigma_kappa(neutral):
    """PCFX1 = 0.5 at half the nominal load: Cx x (1 - 0.25), so sigma_kappa / 0.75."""
    t1 = neutral.with_overrides(PCFX1=0.5)
    sk0, sa0 = relaxation_lengths(neutral, 0.5 * FZ0)
    sk1, sa1 = relaxation_lengths(t1, 0.5 * FZ0)
    assert float(sk1) / float(sk0) == pytest.approx(1.0 / 0.75, rel=1e-13)
    assert float(sa1) == float(sa0)  # the lateral side untouched
    ty = neutral.with_overrides(PCFY2=0.8)
    assert float(relaxation_lengths(ty, 1.5 * FZ0)[1]) / float(sa0) != pytest.approx(1.0)
    assert float(relaxation_lengths(ty, 1.5 * FZ0)[1]) == pytest.approx(
        float(relaxation_lengths(neutral, 1.5 * FZ0)[1]) / (1 + 0.8 * 0.25), rel=1e-13
    )


def test_pac2002_ignores_pcf_terms(sample_tir):
    """The PCF* terms are MF 6.1 parameters: a PAC2002 file's carcass is its own at every load."""
    sample = read_tir(sample_tir)
    t = sample.with_overrides(PCFX1=0.5, PCFY1=0.5, LONGITUDINAL_STIFFNESS=2e5)
    cx, cy = carcass_stiffness(t, [0.5 * FZ0, 1.5 * FZ0])
    assert list(cx) == [2e5, 2e5] and list(cy) == [t.lateral_stiffness] * 2
    np.testing.assert_array_equal(
        relaxation_lengths(t, [2000.0, 7000.0])[0], relaxation_lengths(sample, [2000.0, 7000.0])[0]
    )


def _fx_steady(tp, fz, kappa):
    return float(mf.mf_forces(tp.pack(), fz, kappa, 0.0, 0.0, 1.0, 1.0)[0])


@pytest.mark.parametrize("load", [0.5, 1.0, 1.5])
def test_contact_mass_carcass_follows_the_load(tyre, load):
    """The contact mass deflects by F/Cx(Fz) in steady state (tyre_init), the same carcass as the
    string models' sigma = Kxk/Cx, and a step from that state stays there."""
    trp = default_transient()
    q = trp.pack(tyre)
    assert q[tr.Q_K_LOAD] == 1.0 and q[tr.Q_C_LOAD] == 1.0
    kx0, ky0, cx0, _ = trp.carcass(tyre)
    assert (kx0, ky0) == carcass_stiffness(tyre)  # at FNOMIN, pressure term included
    p = tyre.pack()
    fz, uw, kappa = load * FZ0, 20.0, -0.02
    cx_fz, _ = carcass_stiffness(tyre, fz)
    s = np.zeros(tr.N_TYRE_STATE)
    tr.tyre_init(tr.MODEL_CONTACT_MASS, s, uw, 0.0, -kappa * uw, fz, 0.0, 1.0, 1.0, p, q)
    fx = _fx_steady(tyre, fz, kappa)
    assert s[tr.S_U] == pytest.approx(fx / float(cx_fz), rel=1e-12)
    f0 = s.copy()
    fxa, _, _ = tr.tyre_step(
        tr.MODEL_CONTACT_MASS, s, uw, 0.0, -kappa * uw, fz, 0.0, 1, 1, p, q, 1e-3
    )
    assert fxa == pytest.approx(fx, rel=1e-9)
    np.testing.assert_allclose(s, f0, rtol=1e-9, atol=1e-12)
    # damping in proportion (damp_residual * k at this load)
    kc = tr._carcass(p, q, fz, _ld(p, fz))
    assert kc[0] == pytest.approx(float(cx_fz), rel=1e-13)
    assert kc[2] == pytest.approx(trp.damp_residual * float(cx_fz), rel=1e-13)


def test_contact_mass_carcass_constant_when_set_or_pac2002(tyre):
    trp = default_transient()
    assert trp.pack(default_tyre())[tr.Q_K_LOAD] == 0.0
    given = type(trp)(**{**trp.__dict__, "k_cx": 2e5, "k_cy": 1e5})
    q = given.pack(tyre)
    assert q[tr.Q_K_LOAD] == 0.0
    assert tr._carcass(tyre.pack(), q, 0.5 * FZ0, _ld(tyre.pack(), 0.5 * FZ0)) == (
        2e5,
        1e5,
        q[tr.Q_C_CX],
        q[tr.Q_C_CY],
    )
    damped = type(trp)(**{**trp.__dict__, "c_cx": 300.0})
    q = damped.pack(tyre)
    assert q[tr.Q_K_LOAD] == 1.0 and q[tr.Q_C_LOAD] == 0.0
    assert tr._carcass(tyre.pack(), q, 0.5 * FZ0, _ld(tyre.pack(), 0.5 * FZ0))[2] == 300.0


def test_load_dependent_carcass_floored(neutral):
    """A file whose carcass stiffness would turn negative at high load keeps a positive one."""
    t = neutral.with_overrides(PCFX2=-1.5)  # 1 - 1.5 dfz^2 < 0 for dfz > 0.82
    p, q = t.pack(), default_transient().pack(t)
    kc = tr._carcass(p, q, 3.0 * FZ0, _ld(p, 3.0 * FZ0))  # held at FZMAX = 10125 N: dfz = 1.09
    assert kc[0] == pytest.approx(tr.CARCASS_MIN * q[tr.Q_K_CX]) and kc[0] > 0
    sk, _ = relaxation_lengths(t, 3.0 * FZ0)
    assert float(sk) > 0 and math.isfinite(float(sk))


def test_eq9_exponent_sign_figures():
    """The docstring's figures: exp(-PTX3 dfz) makes sigma_kappa exp(-2 PTX3 dfz) = 1.37-1.95
    times the paper's printed exp(+PTX3 dfz) at 3500-2000 N on the default tyre (0.61 at 7000 N)."""
    t = default_tyre()
    c = t.coefficients
    fz = np.array([2000.0, 3500.0, 4850.0, 7000.0])
    dfz = (fz - c["FNOMIN"] * c["LFZO"]) / (c["FNOMIN"] * c["LFZO"])
    printed = (
        fz * (c["PTX1"] + c["PTX2"] * dfz) * np.exp(c["PTX3"] * dfz) * c["UNLOADED_RADIUS"]
    ) / c["FNOMIN"]
    ratio = relaxation_lengths(t, fz)[0] / printed
    np.testing.assert_allclose(ratio, [1.95, 1.37, 1.0, 0.61], atol=0.006)
    np.testing.assert_allclose(ratio, np.exp(-2 * c["PTX3"] * dfz), rtol=1e-13)
