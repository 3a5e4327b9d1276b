"""Road surfaces (paper Table 1) and the friction scaling of LMUX/LMUY (paper section 5)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from abs_gym.errors import ConfigError
from abs_gym.params.surface import (
    Surface,
    curve_scaled_tyre,
    friction_scale,
    load_surface,
    surface_names,
)
from abs_gym.params.tir import default_tyre, read_tir
from tests.reference import magic_formula_np as ref

TABLE_1 = {"dry": 0.85, "wet": 0.5, "snow": 0.25}


def _peak_mu_dense(tp, fz, mu_x, mu_y):
    """Peak |Fx0|/Fz and |Fy0|/Fz on a dense grid with the NumPy reference (independent check)."""
    kappa = np.linspace(-1.5, 1.5, 30001)
    alpha = np.linspace(-np.pi / 2, np.pi / 2, 30001)
    fx = ref.forces(tp, fz, kappa, 0.0, 0.0, mu_x, mu_y)[0]
    fy = ref.forces(tp, fz, 0.0, alpha, 0.0, mu_x, mu_y)[1]
    return np.max(np.abs(fx)) / fz, np.max(np.abs(fy)) / fz


def test_packaged_surfaces_are_table_1():
    assert set(TABLE_1) <= set(surface_names())
    for name, mu in TABLE_1.items():
        s = load_surface(name)
        assert s.name == name and s.mu == mu and s.v_ref == 20.0
        assert "Table 1" in s.note
    assert load_surface("DRY").mu == 0.85


@pytest.mark.parametrize("name", sorted(TABLE_1))
@pytest.mark.parametrize("fz_static", [None, 3500.0])
def test_peak_friction_at_static_load_equals_mu(name, fz_static):
    tp = default_tyre()
    s = load_surface(name)
    mx, my = friction_scale(tp, s, fz_static)
    fz = tp.fnomin if fz_static is None else fz_static
    px, py = _peak_mu_dense(tp, fz, mx, my)
    assert px == pytest.approx(s.mu, rel=2e-5)
    assert py == pytest.approx(s.mu, rel=2e-5)
    assert 0 < mx < 1 and 0 < my < 1  # the sample's own peaks (1.17, 1.09) are above 0.85


@settings(max_examples=25, deadline=None)
@given(mu=st.floats(1e-3, 1.5), fz=st.floats(500.0, 9000.0))
def test_random_mu(mu, fz):
    tp = default_tyre()
    mx, my = friction_scale(tp, Surface.custom(mu), fz)
    from abs_gym.physics.magic_formula import mf_peak_friction

    px, py = mf_peak_friction(tp.pack(), fz, mx, my)
    assert px == pytest.approx(mu, rel=1e-9)
    assert py == pytest.approx(mu, rel=1e-9)


def test_mu_15_and_mf61(sample_tir, tmp_path):
    text = sample_tir.read_text().replace("'PAC2002'", "'MF_61'")
    tp = read_tir(_write(tmp_path, text))
    for mu in (0.25, 1.5):
        mx, my = friction_scale(tp, Surface.custom(mu))
        px, py = _peak_mu_dense(tp, tp.fnomin, mx, my)
        assert px == pytest.approx(mu, rel=2e-5) and py == pytest.approx(mu, rel=2e-5)


def _write(tmp_path, text):
    p = tmp_path / "mf61.tir"
    p.write_text(text)
    return p


@pytest.mark.parametrize("mu", [0.0, -0.1, 1.5000001, 2.0, float("nan"), float("inf")])
def test_invalid_mu(mu):
    with pytest.raises(ConfigError, match="mu"):
        Surface.custom(mu)
    with pytest.raises(ConfigError, match="mu"):
        Surface(name="x", mu=mu)


def test_invalid_inputs(tmp_path):
    with pytest.raises(ConfigError, match="unknown surface"):
        load_surface("ice_rink")
    bad = tmp_path / "s.yaml"
    bad.write_text("name: s\nmuu: 0.3\n")
    with pytest.raises(ConfigError, match="did you mean 'mu'"):
        load_surface(bad)
    bad.write_text("name: s\nmu: 1.8\n")
    with pytest.raises(ConfigError, match="mu"):
        load_surface(bad)
    good = tmp_path / "g.yaml"
    good.write_text("name: g\nmu: 0.3\nv_ref_kmh: 72\n")
    assert load_surface(good).v_ref == pytest.approx(20.0)
    for fz in (0.0, -1.0, float("nan"), "x"):
        with pytest.raises(ConfigError, match="fz_static"):
            friction_scale(default_tyre(), load_surface("dry"), fz)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="Surface"):
        friction_scale(default_tyre(), 0.85)  # type: ignore[arg-type]


# ---- "curve" friction scaling (curve_scaled_tyre) ----------------------------------------------


def _peak_slip(tp, fz, mu_x, mu_y):
    kappa = np.linspace(-0.6, 0.0, 60001)
    fx = ref.forces(tp, fz, kappa, 0.0, 0.0, mu_x, mu_y)[0]
    return kappa[np.argmax(np.abs(fx))]


@pytest.mark.parametrize("name", sorted(TABLE_1))
def test_curve_scaling_scales_the_whole_curve(name):
    """F_curve(kappa, alpha) = mu_x/1 * F_file(kappa, alpha) (NumPy reference), the peak slip is
    the file's, the peak mu is Table 1's, the relaxation lengths scale and the carcass stiffness
    C_F/sigma of eqs (15)/(18) does not."""
    from abs_gym.params.transient import default_transient

    tp = default_tyre()
    s = load_surface(name)
    fz = 3500.0
    tc = curve_scaled_tyre(tp, s, fz)
    mx, my = friction_scale(tp, s, fz)
    mxc, myc = friction_scale(tc, s, fz)
    assert mxc == pytest.approx(mx, rel=1e-8) and myc == pytest.approx(my, rel=1e-8)
    kappa = np.linspace(-1.0, 0.5, 301)
    for alpha in (0.0, 0.05, -0.12):
        f_file = np.array(ref.forces(tp, fz, kappa, alpha, 0.0, 1.0, 1.0)[:2])
        f_curve = np.array(ref.forces(tc, fz, kappa, alpha, 0.0, mx, my)[:2])
        np.testing.assert_allclose(f_curve[0], mx * f_file[0], rtol=1e-9, atol=1e-6)
        np.testing.assert_allclose(f_curve[1], my * f_file[1], rtol=1e-9, atol=1e-6)
    px, py = _peak_mu_dense(tc, fz, mx, my)
    assert px == pytest.approx(s.mu, rel=2e-5) and py == pytest.approx(s.mu, rel=2e-5)
    assert _peak_slip(tc, fz, mx, my) == pytest.approx(_peak_slip(tp, fz, 1.0, 1.0), abs=1e-4)
    # the default ("peak") scaling moves the peak slip towards zero with mu
    assert abs(_peak_slip(tp, fz, mx, my)) < abs(_peak_slip(tp, fz, 1.0, 1.0)) * (mx + 0.1)
    sk, sa = ref.relaxation_lengths(tp, fz)
    skc, sac = ref.relaxation_lengths(tc, fz)
    assert skc == pytest.approx(mx * sk, rel=1e-12) and sac == pytest.approx(my * sa, rel=1e-12)
    tr = default_transient()
    np.testing.assert_allclose(tr.carcass(tc), tr.carcass(tp), rtol=1e-12)


@pytest.mark.parametrize("name", sorted(TABLE_1))
def test_curve_scaling_with_the_files_relaxation_lengths(name):
    """relaxation="file": the same force-slip curve as "curve" (NumPy reference), the file's
    relaxation lengths (eqs 9-10 have no friction scaling), and so C_F/sigma scaled by mu."""
    from abs_gym.params.transient import default_transient

    tp = default_tyre()
    s = load_surface(name)
    fz = 3500.0
    tc = curve_scaled_tyre(tp, s, fz)
    tf = curve_scaled_tyre(tp, s, fz, relaxation="file")
    mx, my = friction_scale(tp, s, fz)
    kappa = np.linspace(-1.0, 0.5, 301)
    for alpha in (0.0, 0.05, -0.12):
        fc = np.array(ref.forces(tc, fz, kappa, alpha, 0.0, mx, my)[:2])
        ff = np.array(ref.forces(tf, fz, kappa, alpha, 0.0, mx, my)[:2])
        np.testing.assert_array_equal(ff, fc)
    sk, sa = ref.relaxation_lengths(tp, fz)
    skf, saf = ref.relaxation_lengths(tf, fz)
    assert skf == pytest.approx(sk, rel=1e-12) and saf == pytest.approx(sa, rel=1e-12)
    tr = default_transient()
    kx, ky, _, _ = tr.carcass(tp)
    kxf, kyf, _, _ = tr.carcass(tf)
    assert kxf == pytest.approx(mx * kx, rel=1e-9) and kyf == pytest.approx(my * ky, rel=1e-9)
    with pytest.raises(ConfigError, match=r"relaxation must be one of scaled, file, got 'road'"):
        curve_scaled_tyre(tp, s, fz, relaxation="road")


def test_study_simulators_share_one_tyre_and_set_the_modified_strings_closure():
    """The study's simulators: one tyre file for every model and surface (the surface scales it
    inside the kernels), the friction scaling in the packed tyre, sigma* only for the modified
    string."""
    from abs_gym.paper import study_simulators
    from abs_gym.physics import tyre_layout as L

    sf = study_simulators("curve_file_sigma", "kinematic")
    for su in TABLE_1:
        m = sf[su, "modified_string"]
        assert m.transient.sigma_star == "kinematic"
        assert m.tyre == sf[su, "contact_mass"].tyre == default_tyre()
        assert m.p[L.I_SURF_KEXP] == 1.0 and m.p[L.I_SURF_SIGMA] == 0.0


@pytest.mark.parametrize("fz", [2400.0, 4850.0])
def test_curve_file_sigma_scales_the_contact_mass_carcass_with_mu(fz):
    """ "curve_file_sigma": the contact mass's carcass (stiffness and damping) times the wheel's
    multiplier, as the strings' implied C_F/sigma with the file's relaxation lengths; "curve" and
    "peak" keep the file's carcass."""
    from abs_gym.params.surface import packed_for_scaling
    from abs_gym.params.transient import default_transient
    from abs_gym.physics import magic_formula as mf
    from abs_gym.physics import transient as tr

    tp = default_tyre()
    q = default_transient().pack(tp)
    mx, my = friction_scale(tp, load_surface("snow"), fz, "curve")
    base = np.array(tr._carcass(tp.pack(), q, fz, mf.mf_load_terms(tp.pack(), fz, 0.0, mx, my)))
    for scaling, fac in (("curve_file_sigma", (mx, my, mx, my)), ("curve", (1, 1, 1, 1)),
                         ("peak", (1, 1, 1, 1))):  # fmt: skip
        p = packed_for_scaling(tp.pack(), scaling)
        kc = np.array(tr._carcass(p, q, fz, mf.mf_load_terms(p, fz, 0.0, mx, my)))
        np.testing.assert_allclose(kc, base * np.array(fac), rtol=1e-12)


def test_curve_scaling_option_is_validated():
    from abs_gym.paper import run_study

    with pytest.raises(
        ConfigError,
        match=r"unknown friction_scaling .shape.*valid: curve, peak, curve_file_sigma, curve\^K",
    ):
        run_study(quick=True, progress=False, friction_scaling="shape")
    from abs_gym.sim.simulator import Simulator

    with pytest.raises(ConfigError, match=r"did you mean 'curve'"):
        Simulator(friction_scaling="curv")


@pytest.mark.parametrize("name", sorted(TABLE_1))
@pytest.mark.parametrize("fz", [2400.0, 3500.0, 6000.0])
def test_in_kernel_curve_scaling_equals_a_scaled_tyre_file(name, fz):
    """The kernels' "curve" friction scaling (slip stiffnesses and relaxation lengths times the
    wheel's multiplier) gives the forces and relaxation lengths of a tyre file whose LKX/LKY and
    LSGKP/LSGAL carry the multiplier (NumPy reference on that file), i.e. F = m F_file; "peak"
    leaves Kxk and the relaxation lengths as the file's; "curve_file_sigma" scales Kxk only."""
    from abs_gym.params.surface import packed_for_scaling
    from abs_gym.physics import magic_formula as mf
    from abs_gym.physics import transient as tr

    tp = default_tyre()
    s = load_surface(name)
    mx, my = friction_scale(tp, s, fz, "curve")
    tc = curve_scaled_tyre(tp, s, fz)
    kappa = np.linspace(-1.0, 0.5, 151)
    for alpha in (0.0, 0.05, -0.12):
        want = np.array(ref.forces(tc, fz, kappa, alpha, 0.0, mx, my)[:2])
        pc = packed_for_scaling(tp.pack(), "curve")
        got = np.array([mf.mf_forces(pc, fz, k, alpha, 0.0, mx, my)[:2] for k in kappa]).T
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-7)
        # F = m F_file at every slip (the whole curve scales)
        ff = np.array([mf.mf_forces(tp.pack(), fz, k, alpha, 0.0, 1.0, 1.0)[:2] for k in kappa]).T
        np.testing.assert_allclose(got[0], mx * ff[0], rtol=1e-9, atol=1e-6)
    sk_f, sa_f = ref.relaxation_lengths(tp, fz)
    for scaling, kfac, sfac in (
        ("curve", mx, mx),
        ("peak", 1.0, 1.0),
        ("curve_file_sigma", mx, 1.0),
    ):
        p = packed_for_scaling(tp.pack(), scaling)
        ld = mf.mf_load_terms(p, fz, 0.0, mx, my)
        sk, sa = tr._string_lengths(p, fz, 0.0, ld)
        assert sk == pytest.approx(sfac * sk_f, rel=1e-12)
        assert ld.kxk * ld.scale == pytest.approx(
            kfac * mf.mf_slip_stiffness(tp.pack(), fz), rel=1e-12
        )
    # the multipliers are those of "peak" to the accuracy of the peak search (D does not depend on K)
    mp = friction_scale(tp, s, fz, "peak")
    assert mp == pytest.approx((mx, my), rel=1e-6)


@pytest.mark.parametrize("name", sorted(TABLE_1))
@pytest.mark.parametrize("k", [0.3, 0.5])
def test_curve_power_scaling_is_a_tyre_file_with_the_slip_stiffness_times_mu_to_k(name, k):
    """ "curve^K": the kernels' forces are those of a tyre file whose LKX, LKY carry mu_x^K,
    mu_y^K (NumPy reference on that file), the relaxation lengths scale with them, the contact
    mass keeps the file's carcass (one tyre), and the peak slip lies between "peak" and "curve"."""
    from abs_gym.params.surface import packed_for_scaling, scaling_slots
    from abs_gym.params.transient import default_transient
    from abs_gym.physics import magic_formula as mf
    from abs_gym.physics import transient as tr

    tp = default_tyre()
    s = load_surface(name)
    fz = 3500.0
    scaling = f"curve^{k}"
    assert scaling_slots(scaling) == (k, 1.0)
    mx, my = friction_scale(tp, s, fz, scaling)
    c = tp.coefficients
    tk = tp.with_overrides(LKX=c["LKX"] * mx**k, LKY=c["LKY"] * my**k)
    p = packed_for_scaling(tp.pack(), scaling)
    kappa = np.linspace(-1.0, 0.5, 151)
    for alpha in (0.0, 0.05, -0.12):
        want = np.array(ref.forces(tk, fz, kappa, alpha, 0.0, mx, my)[:2])
        got = np.array([mf.mf_forces(p, fz, kk, alpha, 0.0, mx, my)[:2] for kk in kappa]).T
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-7)
    px, _ = _peak_mu_dense(tk, fz, mx, my)
    assert px == pytest.approx(s.mu, rel=2e-5)
    ld = mf.mf_load_terms(p, fz, 0.0, mx, my)
    sk, sa = tr._string_lengths(p, fz, 0.0, ld)
    sk_f, sa_f = ref.relaxation_lengths(tp, fz)
    assert sk == pytest.approx(mx**k * sk_f, rel=1e-12)
    assert sa == pytest.approx(my**k * sa_f, rel=1e-12)
    q = default_transient().pack(tp)
    base = np.array(tr._carcass(tp.pack(), q, fz, mf.mf_load_terms(tp.pack(), fz, 0.0, mx, my)))
    np.testing.assert_allclose(np.array(tr._carcass(p, q, fz, ld)), base, rtol=1e-12)
    s_file = abs(_peak_slip(tp, fz, 1.0, 1.0))
    s_peak = abs(_peak_slip(tp, fz, mx, my))
    s_k = abs(_peak_slip(tk, fz, mx, my))
    if mx < 0.99:
        assert s_peak < s_k < s_file


def test_curve_power_zero_and_one_are_peak_and_curve():
    """ "curve^0" brakes as "peak" and "curve^1" as "curve", bit for bit (wet, contact mass)."""
    from abs_gym.sim.api import simulate

    for alias, named in (("curve^0", "peak"), ("curve^1", "curve")):
        a, b = (simulate("straight", "contact_mass", "wet", controller="bosch",
                         friction_scaling=f, t_max=2.0) for f in (alias, named))  # fmt: skip
        np.testing.assert_array_equal(a.traces["speed"], b.traces["speed"])
        np.testing.assert_array_equal(a.traces["omega"], b.traces["omega"])


@pytest.mark.parametrize("bad", ["curve^2", "curve^-0.1", "curve^x", "curve^nan", "curve^"])
def test_curve_power_exponent_is_validated(bad):
    from abs_gym.params.surface import check_friction_scaling

    with pytest.raises(ConfigError, match=r"exponent K of 'curve\^K' must be a number in \[0, 1\]"):
        check_friction_scaling(bad)
    from abs_gym.paper import main

    with pytest.raises(SystemExit):
        main(["--quick", "--friction-scaling", bad])


def test_env_takes_the_curve_power_scaling():
    """gym.make(..., friction_scaling="curve^0.5") reaches the kernels (surface slots of the
    batch's packed tyre) and runs; an exponent out of range is refused by name."""
    import gymnasium as gym

    import abs_gym  # noqa: F401 - registers the env ids
    from abs_gym.envs import ENV_ID
    from abs_gym.physics import tyre_layout as L

    env = gym.make(ENV_ID, friction_scaling="curve^0.5")
    p = env.unwrapped.core.batch.sim.p
    assert (p[L.I_SURF_KEXP], p[L.I_SURF_SIGMA]) == (0.5, 1.0)
    env.reset(seed=3)
    obs, *_ = env.step(env.action_space.sample())
    assert np.all(np.isfinite(obs))
    with pytest.raises(ConfigError, match=r"curve\^1\.5"):
        gym.make(ENV_ID, friction_scaling="curve^1.5")
