"""Magic Formula kernels: MFeval reference data, NumPy reference implementation, properties."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from abs_gym.params.tir import default_tyre, read_tir
from abs_gym.physics import magic_formula as mf
from abs_gym.physics import tyre_layout as L
from abs_gym.tyre.steady import (
    carcass_stiffness,
    cornering_stiffness,
    effective_radius,
    relaxation_lengths,
    slip_stiffness,
    steady_state,
)
from tests.reference import magic_formula_np as ref

GRIDS = ("pure_long", "pure_lat", "combined", "load_sweep")


def _csv(refdata, grid):
    path = refdata / "mfeval_outputs" / f"mfeval_pac2002_235_60R16_{grid}.csv"
    return np.genfromtxt(path, delimiter=",", names=True)


@pytest.fixture(scope="module")
def sample(sample_tir):
    return read_tir(sample_tir)


def _mf61_file(sample_tir, tmp_path, extra: str = "", name="mf61.tir"):
    """The sample's coefficients as an MF 6.1 file (FITTYP 61, PTX/PTY removed)."""
    lines = []
    for line in sample_tir.read_text().splitlines():
        s = line.strip().upper()
        if s.startswith(("PTX", "PTY", "PROPERTY_FILE_FORMAT")):
            continue
        lines.append(line)
        if s.startswith("[MODEL]"):
            lines.append("PROPERTY_FILE_FORMAT = 'USER'")
            lines.append("FITTYP = 61")
    lines.append("[OPERATING_CONDITIONS]")
    lines.append("NOMPRES = 220000")
    lines.append(extra)
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


# ---- MFeval reference data -----------------------------------------------------------------


@pytest.mark.parametrize("grid", ["pure_long", "pure_lat", "combined"])
def test_forces_match_mfeval(refdata, sample, grid):
    a = _csv(refdata, grid)
    fx, fy, mz = steady_state(sample, a["Fz"], a["kappa"], a["alpha"], a["gamma"])
    for name, got in (("Fx", fx), ("Fy", fy)):
        want = a[name]
        tol = np.maximum(1.0, 1e-3 * np.abs(want))
        bad = np.abs(got - want) > tol
        assert not bad.any(), (
            f"{grid} {name}: {bad.sum()} points off, worst at "
            f"kappa={a['kappa'][bad][0]}, alpha={a['alpha'][bad][0]}, Fz={a['Fz'][bad][0]}"
        )
    # Mz: MFeval's reading of MF 5.2 differs in detail from PAC2002: loose tolerance
    assert np.all(np.abs(mz - a["Mz"]) <= np.maximum(5.0, 0.05 * np.abs(a["Mz"])))


@pytest.mark.parametrize("grid", GRIDS)
def test_stiffness_relaxation_radius_match_mfeval(refdata, sample, grid):
    a = _csv(refdata, grid)
    fz = a["Fz"]
    sk, sa = relaxation_lengths(sample, fz)
    for got, col in (
        (slip_stiffness(sample, fz), "Kxk"),
        (cornering_stiffness(sample, fz), "Kya"),
        (sk, "sigmax"),
        (sa, "sigmay"),
        (effective_radius(sample, fz), "Re"),
    ):
        np.testing.assert_allclose(got, a[col], rtol=1e-3, err_msg=col)
    cx, cy = carcass_stiffness(sample)
    np.testing.assert_allclose([cx, cy], [a["Cx"][0], a["Cy"][0]], rtol=1e-12)


def test_load_sweep_matches_mfeval(refdata, sample):
    a = _csv(refdata, "load_sweep")
    fx, fy, mz = steady_state(sample, a["Fz"], 0.0, 0.0)
    np.testing.assert_allclose(fx, a["Fx"], atol=1.0, rtol=1e-3)
    np.testing.assert_allclose(fy, a["Fy"], atol=1.0, rtol=1e-3)
    np.testing.assert_allclose(mz, a["Mz"], atol=2.0, rtol=0.05)


def test_readme_anchors(sample):
    fx, _, _ = steady_state(sample, 4850.0, np.array([-0.15, -1.0]), 0.0)
    assert fx[0] == pytest.approx(-5693.3, abs=0.5)
    assert fx[1] == pytest.approx(-4085.9, abs=0.5)
    sk, sa = relaxation_lengths(sample, 4000.0)
    assert float(sk) == pytest.approx(0.6637, abs=1e-4)
    assert float(sa) == pytest.approx(0.5230, abs=1e-4)
    assert float(slip_stiffness(sample, 4000.0)) == pytest.approx(85620, rel=1e-4)
    assert float(cornering_stiffness(sample, 4000.0)) == pytest.approx(-74905, rel=1e-4)


def test_paper_ptx3_sign_deviation(sample):
    """Eq (9) as printed (exp(+PTX3 dfz)) would differ from the documented/MFeval form we use."""
    c = sample.coefficients
    fz = 8000.0
    dfz = (fz - c["FNOMIN"]) / c["FNOMIN"]
    common = fz * (c["PTX1"] + c["PTX2"] * dfz) * c["UNLOADED_RADIUS"] / c["FNOMIN"]
    sk = float(relaxation_lengths(sample, fz)[0])
    assert sk == pytest.approx(common * math.exp(-c["PTX3"] * dfz), rel=1e-12)
    assert abs(sk - common * math.exp(c["PTX3"] * dfz)) > 0.1


def test_default_tyre_reproduces_sample(sample):
    d = default_tyre()
    assert d.format == "PAC2002"
    assert dict(d.coefficients) == dict(sample.coefficients)
    np.testing.assert_array_equal(d.pack(), sample.pack())


# ---- conventions and properties ---------------------------------------------------------------


def test_signs_iso_w(sample):
    fx, fy, _ = steady_state(sample, 4850.0, [-0.1, 0.1, 0.0, 0.0], [0.0, 0.0, 0.05, -0.05])
    assert fx[0] < 0 < fx[1]  # braking gives negative Fx
    assert fy[2] < 0 < fy[3]  # positive alpha gives negative Fy (PKY1 < 0)
    assert float(cornering_stiffness(sample, 4850.0)) < 0


def test_zero_and_low_load(sample):
    p = sample.pack()
    for fz in (0.0, -100.0, -1e9):
        assert mf.mf_forces(p, fz, -0.1, 0.05, 0.0, 1.0, 1.0) == (0.0, 0.0, 0.0)
        assert mf.mf_slip_stiffness(p, fz) == 0.0
        assert mf.mf_cornering_stiffness(p, fz, 0.0) == 0.0
    # below FZMIN: linear in fz, continuous at FZMIN
    fzmin = sample.coefficients["FZMIN"]
    f1 = np.array(mf.mf_forces(p, fzmin, -0.1, 0.05, 0.0, 1.0, 1.0))
    f2 = np.array(mf.mf_forces(p, fzmin * 0.5, -0.1, 0.05, 0.0, 1.0, 1.0))
    np.testing.assert_allclose(f2, 0.5 * f1, rtol=1e-12)
    f3 = np.array(mf.mf_forces(p, fzmin * (1 + 1e-9), -0.1, 0.05, 0.0, 1.0, 1.0))
    np.testing.assert_allclose(f3, f1, rtol=1e-6)
    # relaxation lengths stay positive for every load
    sk, sa = relaxation_lengths(sample, [-10.0, 0.0, 1.0, fzmin])
    assert np.all(sk > 0) and np.all(sa > 0)
    np.testing.assert_allclose(sk, sk[-1])


def test_limits_clamp_like_mfeval(sample):
    p = sample.pack()
    c = sample.coefficients
    a = mf.mf_forces(p, 4850.0, -3.0, 0.0, 0.0, 1.0, 1.0)
    b = mf.mf_forces(p, 4850.0, c["KPUMIN"], 0.0, 0.0, 1.0, 1.0)
    assert a == b
    a = mf.mf_forces(p, 20000.0, -0.1, 0.1, 0.0, 1.0, 1.0)
    b = mf.mf_forces(p, c["FZMAX"], -0.1, 0.1, 0.0, 1.0, 1.0)
    assert a == b


def test_effective_radius(sample):
    re = effective_radius(sample, np.array([-1.0, 0.0, 2000.0, 4850.0, 9000.0]))
    assert re[0] == re[1] == pytest.approx(sample.r0)
    assert np.all(np.diff(re[1:]) < 0)
    assert mf.mf_unloaded_radius(sample.pack()) == sample.r0
    assert mf.mf_vertical_stiffness(sample.pack()) == 2.1e5


def test_wrapper_broadcast_and_validation(sample):
    fx, fy, mz = steady_state(sample, 4850.0, np.linspace(-1, 1, 7)[:, None], np.array([0.0, 0.1]))
    assert fx.shape == fy.shape == mz.shape == (7, 2)
    fx0, _, _ = steady_state(sample, 4850.0, -0.1, 0.0)
    assert fx0.shape == ()
    for kw in ("fz", "kappa", "alpha", "gamma"):
        args = {"fz": 4850.0, "kappa": 0.0, "alpha": 0.0, "gamma": 0.0}
        args[kw] = [0.0, np.nan]
        with pytest.raises(ValueError, match=kw):
            steady_state(sample, **args)
    with pytest.raises(ValueError, match="fz"):
        relaxation_lengths(sample, np.inf)
    with pytest.raises(ValueError, match="broadcast"):
        steady_state(sample, [1.0, 2.0], [0.0, 0.1, 0.2], 0.0)
    with pytest.raises(TypeError):
        steady_state(sample.pack(), 4850.0, 0.0, 0.0)


def test_friction_multipliers_scale_peak(sample):
    fx1, fy1, _ = steady_state(sample, 4850.0, -0.15, 0.0)
    fx5, _, _ = steady_state(sample, 4850.0, -0.15, 0.0, mu_x=0.5)
    _, fy5, _ = steady_state(sample, 4850.0, 0.0, 0.1, mu_y=0.5)
    assert abs(fx5) < 0.55 * abs(fx1)
    _, fy_full, _ = steady_state(sample, 4850.0, 0.0, 0.1)
    assert abs(fy5) < 0.6 * abs(fy_full)
    # slip stiffness is not scaled: small-slip force unchanged
    a = steady_state(sample, 4850.0, -1e-4, 0.0)[0]
    b = steady_state(sample, 4850.0, -1e-4, 0.0, mu_x=0.5, friction_scaling="peak")[0]
    assert float(b) == pytest.approx(float(a), rel=1e-2)
    # "curve" (the default): the whole curve scales, so the small-slip force too
    c = steady_state(sample, 4850.0, -1e-4, 0.0, mu_x=0.5)[0]
    assert float(c) == pytest.approx(0.5 * float(a), rel=1e-2)


def test_layout_constants():
    for i, n in enumerate(L.COEFFICIENTS):
        assert getattr(L, f"I_{n}") == i
    assert len(set(L.COEFFICIENTS)) == L.N_COEFFICIENTS
    flags = [L.I_FORMAT, L.I_HAS_PT, L.I_FZ0P, L.I_DPI, L.I_SURF_KEXP, L.I_SURF_SIGMA]
    assert sorted(flags) == list(range(L.N_COEFFICIENTS, L.N_PACKED))


# ---- numba kernel == plain NumPy reference -------------------------------------------------------


@pytest.fixture(scope="module")
def mf61_pressure(sample_tir, tmp_path_factory):
    """An MF 6.1 file with non-zero pressure, camber and MF 6.1-only terms."""
    extra = "\n".join(
        [
            "INFLPRES = 250000",
            "[EXTRA_MF61]",
            "PPX1 = -0.3",
            "PPX2 = 0.1",
            "PPX3 = -0.05",
            "PPX4 = 0.02",
            "PPY1 = -0.5",
            "PPY2 = 0.8",
            "PPY3 = -0.1",
            "PPY4 = 0.2",
            "PPY5 = 0.3",
            "PKY4 = 1.9",
            "PKY5 = 0.5",
            "PKY6 = -0.9",
            "PKY7 = -0.2",
            "PEY5 = 0.1",
            "RBX3 = 5.0",
            "RBY4 = 2.0",
            "QBZ6 = 0.5",
            "QDZ10 = 0.1",
            "QDZ11 = 0.05",
            "PPZ1 = 0.3",
            "PPZ2 = -0.2",
            "PFZ1 = 0.7",
            "LONGITUDINAL_STIFFNESS = 350000",
            "LATERAL_STIFFNESS = 120000",
        ]
    )
    return read_tir(_mf61_file(sample_tir, tmp_path_factory.mktemp("mf61"), extra))


@pytest.fixture(scope="module")
def unlimited(sample):
    """The sample without validity ranges (no clamping at all)."""
    z = {
        k: 0.0
        for k in ("KPUMIN", "KPUMAX", "ALPMIN", "ALPMAX", "CAMMIN", "CAMMAX", "FZMIN", "FZMAX")
    }
    return sample.with_overrides(**z)


def _kernel(tp, fz, kappa, alpha, gamma, mu_x=1.0, mu_y=1.0):
    p = tp.pack()
    out = np.array(
        [mf.mf_forces(p, *args) for args in np.broadcast(fz, kappa, alpha, gamma, mu_x, mu_y)]
    )
    return out.T


@pytest.mark.parametrize("which", ["sample", "mf61_pressure", "unlimited"])
def test_kernel_equals_numpy_reference_grid(request, which):
    tp = request.getfixturevalue(which)
    fz = np.array([0.0, 100.0, 1000.0, 4850.0, 9000.0, 14000.0])[:, None, None, None]
    kappa = np.linspace(-1.5, 1.5, 13)[None, :, None, None]
    alpha = np.linspace(-1.5, 1.5, 9)[None, None, :, None]
    gamma = np.array([-0.1, 0.0, 0.08])[None, None, None, :]
    want = ref.forces(tp, fz, kappa, alpha, gamma)
    got = steady_state(tp, fz, kappa, alpha, gamma)
    for w, g in zip(want, got, strict=True):
        np.testing.assert_allclose(g, w, rtol=1e-9, atol=1e-6)


@settings(max_examples=150, deadline=None)
@given(
    fz=st.floats(-100.0, 15000.0),
    kappa=st.floats(-2.0, 2.0),
    alpha=st.floats(-1.6, 1.6),
    gamma=st.floats(-0.3, 0.3),
    mu_x=st.floats(0.05, 1.5),
    mu_y=st.floats(0.05, 1.5),
    which=st.sampled_from(["sample", "mf61_pressure", "unlimited"]),
)
def test_kernel_equals_numpy_reference_random(request, fz, kappa, alpha, gamma, mu_x, mu_y, which):
    tp = request.getfixturevalue(which)
    want = ref.forces(tp, fz, kappa, alpha, gamma, mu_x, mu_y)
    got = mf.mf_forces(tp.pack(), fz, kappa, alpha, gamma, mu_x, mu_y)
    for w, g in zip(want, got, strict=True):
        assert g == pytest.approx(float(w), rel=1e-9, abs=1e-6)


@pytest.mark.parametrize("which", ["sample", "mf61_pressure"])
def test_stiffness_kernels_equal_finite_differences(request, which):
    tp = request.getfixturevalue(which)
    fz = np.array([500.0, 2000.0, 4850.0, 8000.0])
    np.testing.assert_allclose(slip_stiffness(tp, fz), ref.slip_stiffness_fd(tp, fz), rtol=1e-5)
    np.testing.assert_allclose(
        cornering_stiffness(tp, fz), ref.cornering_stiffness_fd(tp, fz), rtol=1e-5
    )
    sk, sa = relaxation_lengths(tp, fz)
    rsk, rsa = ref.relaxation_lengths(tp, fz)
    np.testing.assert_allclose(sk, rsk, rtol=1e-5)
    np.testing.assert_allclose(sa, rsa, rtol=1e-5)


# ---- robustness ------------------------------------------------------------------------------


@settings(max_examples=300, deadline=None)
@given(
    fz=st.floats(-1e4, 3 * 4850.0),
    kappa=st.floats(-1.5, 1.5),
    alpha=st.floats(-math.pi / 2, math.pi / 2),
    gamma=st.floats(-0.5, 0.5),
    mu=st.floats(1e-3, 1.5),
    which=st.sampled_from(["sample", "mf61_pressure", "unlimited"]),
)
def test_no_nan_for_finite_inputs(request, fz, kappa, alpha, gamma, mu, which):
    p = request.getfixturevalue(which).pack()
    out = mf.mf_forces(p, fz, kappa, alpha, gamma, mu, mu)
    out += mf.mf_relaxation_lengths(p, fz, gamma)
    out += (mf.mf_slip_stiffness(p, fz), mf.mf_cornering_stiffness(p, fz, gamma))
    out += (mf.mf_effective_radius(p, fz),)
    assert all(math.isfinite(v) for v in out)


@pytest.mark.parametrize("which", ["sample", "mf61_pressure", "unlimited"])
def test_no_nan_extreme_grid(request, which):
    tp = request.getfixturevalue(which)
    big = np.array([-1e12, -1.0, 0.0, 1e-300, 1e-3, 1e6, 1e12])
    fx, fy, mz = steady_state(
        tp,
        big[:, None, None],
        np.array([-1e6, -1.5, 0.0, 1.5, 1e6])[None, :, None],
        np.array([-1e3, -math.pi / 2, 0.0, math.pi / 2, 1e3])[None, None, :],
    )
    assert np.all(np.isfinite(fx)) and np.all(np.isfinite(fy)) and np.all(np.isfinite(mz))


# ---- MF 6.1 -----------------------------------------------------------------------------------


def test_mf61_without_pressure_terms_equals_mf52(sample_tir, sample, tmp_path):
    """At gamma = 0 and nominal pressure with PKY4 = 2 the MF 6.1 and MF 5.2 formulae coincide."""
    tp = read_tir(_mf61_file(sample_tir, tmp_path))
    assert tp.format == "MF61" and tp.coefficients["PKY4"] == 2.0
    fz = np.array([1000.0, 4850.0, 8000.0])[:, None, None]
    kappa = np.linspace(-1, 1, 21)[None, :, None]
    alpha = np.linspace(-0.3, 0.3, 13)[None, None, :]
    for a, b in zip(
        steady_state(tp, fz, kappa, alpha), steady_state(sample, fz, kappa, alpha), strict=True
    ):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(
        cornering_stiffness(tp, fz.ravel()), cornering_stiffness(sample, fz.ravel()), rtol=1e-12
    )


def test_mf61_pressure_and_relaxation(mf61_pressure, sample):
    tp = mf61_pressure
    c = tp.coefficients
    dpi = (250000 - 220000) / 220000
    assert tp.pack()[L.I_DPI] == pytest.approx(dpi)
    kxk61 = float(slip_stiffness(tp, 4850.0))
    kxk52 = float(slip_stiffness(sample, 4850.0))
    assert kxk61 == pytest.approx(kxk52 * (1 + c["PPX1"] * dpi + c["PPX2"] * dpi**2), rel=1e-12)
    # eqs (15), (18): sigma = slip stiffness / carcass stiffness
    sk, sa = relaxation_lengths(tp, 4850.0)
    assert float(sk) == pytest.approx(kxk61 / 350000, rel=1e-9)
    assert float(sa) == pytest.approx(
        abs(float(cornering_stiffness(tp, 4850.0))) / 120000, rel=1e-9
    )
    assert mf.mf_vertical_stiffness(tp.pack()) == pytest.approx(2.1e5 * (1 + 0.7 * dpi))
    # camber moves the MF 6.1 lateral force through the camber stiffness path (PKY6)
    _, fy_p, _ = steady_state(tp, 4850.0, 0.0, 0.0, 0.05)
    _, fy_m, _ = steady_state(tp, 4850.0, 0.0, 0.0, -0.05)
    assert float(fy_p) != pytest.approx(float(fy_m), abs=10.0)


# ---- speed -----------------------------------------------------------------------------------


def test_mf_forces_speed_report(sample, record_property):
    """ns per mf_forces call (compiled; reported, loose bound so a slow machine does not fail)."""
    import numba

    if numba.config.DISABLE_JIT:
        pytest.skip("timing is meaningless with NUMBA_DISABLE_JIT=1")
    p = sample.pack()
    n = 200_000
    kap = np.linspace(-1, 1, n)
    fz = np.full(n, 4850.0)
    fx, fy, mz = (np.empty(n) for _ in range(3))
    from abs_gym.tyre.steady import _forces_loop

    ones = np.ones(n)
    zeros = np.zeros(n)
    _forces_loop(p, fz, kap, zeros + 0.05, zeros, ones, ones, fx, fy, mz)
    t0 = time.perf_counter()
    _forces_loop(p, fz, kap, zeros + 0.05, zeros, ones, ones, fx, fy, mz)
    ns = (time.perf_counter() - t0) / n * 1e9
    record_property("mf_forces_ns", ns)
    print(f"mf_forces: {ns:.0f} ns per call")
    assert ns < 20_000


@pytest.mark.parametrize("which", ["sample", "mf61_pressure", "unlimited"])
def test_stiffness_entries_on_the_block_equal_the_array_form(request, which):
    """``mf_slip_stiffness`` / ``mf_cornering_stiffness`` read the tyre as the step's
    ``PackedBlock`` (one specialisation of their helpers with the step's, compile time): the same
    bits as the former array form, compiled here."""
    from abs_gym.physics import jit
    from abs_gym.physics.fastmath import exp_f

    @jit.entry(cache=False)
    def kxk_array(p, fz):
        if not fz > 0.0:
            return 0.0
        fz, scale = mf._limit_load(p, fz)
        dfz = (fz - p[L.I_FZ0P]) / p[L.I_FZ0P]
        return mf._kxk_e(p, fz, dfz, exp_f(p[L.I_PKX3] * dfz), mf._mf61(p)) * scale

    @jit.entry(cache=False)
    def kya_array(p, fz, gamma):
        if not fz > 0.0:
            return 0.0
        fz, scale = mf._limit_load(p, fz)
        gamma = mf._clip(gamma, p[L.I_CAMMIN], p[L.I_CAMMAX])
        return mf._kya(p, fz, gamma, mf._mf61(p)) * scale

    p = request.getfixturevalue(which).pack()
    for fz in (-10.0, 0.0, 1.0, 90.0, 1000.0, 3456.7, 4850.0, 9000.0, 20000.0):
        assert mf.mf_slip_stiffness(p, fz).hex() == kxk_array(p, fz).hex()
        for gamma in (-0.2, 0.0, 0.05):
            want = kya_array(p, fz, gamma)
            assert mf.mf_cornering_stiffness(p, fz, gamma).hex() == want.hex()
