"""The road under each wheel: friction maps and ISO 8608 road profiles (abs_gym.params.road,
abs_gym.physics.road) and their effect on the vehicle (docs/road.md)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from abs_gym import simulate
from abs_gym.errors import ConfigError
from abs_gym.params.road import FrictionMap, RoadProfile, iso8608_gd0, pack_road
from abs_gym.physics import road as R
from abs_gym.sim.batch import VehicleBatch
from abs_gym.sim.scenarios import get_scenario
from abs_gym.sim.simulator import Simulator, road_heights

# ---- parameter objects ------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"kind": "splitt", "mu_a": 0.8, "mu_b": 0.2}, "kind"),
        ({"kind": "split", "mu_a": 0.8}, "mu_b"),
        ({"kind": "split", "mu_a": 0.0, "mu_b": 0.2}, "mu_a"),
        ({"kind": "jump", "mu_a": 0.8, "mu_b": 1.7}, "mu_b"),
        ({"kind": "uniform", "mu_a": 0.8, "mu_b": 0.3}, "mu_b"),
        ({"kind": "checkerboard", "mu_a": 0.8, "mu_b": 0.3, "cell_x": 0.0}, "cell_x"),
        ({"kind": "jump", "mu_a": 0.8, "mu_b": 0.3, "x0": float("nan")}, "x0"),
        ({"kind": "patches", "mu_a": 0.8, "patches": ((0, 1, 0, 1, 0.3, 9),)}, "patches[0]"),
        ({"kind": "patches", "mu_a": 0.8, "patches": ((1, 0, 0, 1, 0.3),)}, "patches[0]"),
        ({"kind": "patches", "mu_a": 0.8, "patches": ((0, 1, 0, 1, -0.3),)}, "patches[0][4]"),
        ({"kind": "patches", "mu_a": 0.8}, "patches"),
    ],
)
def test_friction_map_errors_name_the_field(kwargs, field):
    with pytest.raises(ConfigError, match=re.escape(f"FrictionMap.{field}")):
        FrictionMap(**kwargs)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"iso_class": "Z"}, "iso_class"),
        ({"seed": -1}, "seed"),
        ({"dx": 0.0}, "dx"),
        ({"length": 1.0}, "length"),
        ({"n_max": 20.0}, "n_max"),
        ({"n_min": 1e-4}, "n_min"),
        ({"track_correlation": 1.5}, "track_correlation"),
    ],
)
def test_road_profile_errors_name_the_field(kwargs, field):
    with pytest.raises(ConfigError, match=re.escape(f"RoadProfile.{field}")):
        RoadProfile(**kwargs)


def test_bad_road_and_surface_options_are_clear():
    with pytest.raises(ConfigError, match="road must be"):
        simulate("straight", "contact_mass", "dry", road=3)
    with pytest.raises(ConfigError, match="ISO 8608"):
        simulate("straight", "contact_mass", "dry", road="Q")
    with pytest.raises(ConfigError, match="FrictionMap"):
        simulate("straight", "contact_mass", 0.5)


MAPS = [
    FrictionMap.split(0.9, 0.2, y0=0.3),
    FrictionMap.jump(0.8, 0.15, x0=12.0),
    FrictionMap.jump(0.15, 0.8, x0=-3.0),
    FrictionMap.checkerboard(0.9, 0.3, cell_x=4.0, cell_y=2.5, x0=1.0, y0=-0.5),
    FrictionMap.with_patches(
        0.8, [(5, 10, -math.inf, 0.0, 0.2), (0, 20, -1, 1, 0.5), (30, math.inf, -5, 5, 0.1)]
    ),
]


@pytest.mark.parametrize("fmap", MAPS, ids=lambda m: m.kind)
def test_kernel_region_lookup_matches_numpy_map(fmap):
    """road_region (numba) picks the region whose mu FrictionMap.mu_at (NumPy) gives."""
    mult = [(np.full(4, mu), np.full(4, mu)) for mu in fmap.regions]
    road = pack_road(fmap, mult, None)
    rng = np.random.default_rng(1)
    X = rng.uniform(-20, 60, 2000)
    Y = rng.uniform(-6, 6, 2000)
    got = np.array(
        [road[R.R_MU_VAL + R.road_region(road, x, y)] for x, y in zip(X, Y, strict=True)]
    )
    np.testing.assert_array_equal(got, fmap.mu_at(X, Y))


def test_split_map_sides_and_reference_mu():
    m = FrictionMap.split(0.8, 0.2)
    assert m.mu_at([0, 0], [-1.0, 1.0]).tolist() == [0.8, 0.2]  # left (Y < 0) high
    assert m.mu == pytest.approx(0.5)
    assert FrictionMap.jump(0.8, 0.2, 10.0).mu == 0.8


# ---- kernel behaviour on the friction map -------------------------------------------------------


def test_uniform_map_is_the_surface_bit_for_bit():
    a = simulate("straight", "contact_mass", "wet").traces
    b = simulate("straight", "contact_mass", FrictionMap.uniform(0.5)).traces
    for k in ("X", "U", "omega", "fx", "fz"):
        np.testing.assert_array_equal(a[k], b[k])


@pytest.mark.parametrize("high_side", ["left", "right"])
def test_split_mu_stop_without_abs_yaws_toward_the_high_side(high_side):
    """Locked wheels, more braking force on the high side: the yaw moment turns the car toward
    it (SAE: psi < 0 = to the left)."""
    fmap = FrictionMap.split(0.85, 0.2) if high_side == "left" else FrictionMap.split(0.2, 0.85)
    tr = simulate("straight", "contact_mass", fmap, t_max=3.0).traces
    j = int(np.searchsorted(tr["t"], 2.0))  # 1 s after the brake application
    sign = -1.0 if high_side == "left" else 1.0
    assert sign * tr["psi"][j] > math.radians(5.0)
    assert sign * tr["r"][j] > 0.0
    # the brake forces: high side larger
    fx = -tr["fx"][int(np.searchsorted(tr["t"], 1.4))]
    hi, lo = ((0, 2), (1, 3)) if high_side == "left" else ((1, 3), (0, 2))
    assert fx[list(hi)].sum() > 2.0 * fx[list(lo)].sum()


def test_mu_jump_changes_each_tyre_force_when_its_own_contact_point_crosses():
    """A high -> low jump at X = x0: each wheel's braking force falls when its own contact
    point crosses x0, the fronts first, the rears a wheelbase later (delay L / speed)."""
    x0 = 28.0
    sim = Simulator()
    res = sim.run(
        get_scenario("straight", p_brake=40e5, t_max=3.0),
        "contact_mass",
        FrictionMap.jump(0.85, 0.2, x0),
    )
    tr = res.traces
    L = sim.vehicle.wheelbase
    a = sim.vehicle.a
    t = tr["t"]
    t_cross = np.empty(4)
    for i in range(4):
        j = int(np.argmax(tr["mu_contact"][:, i] < 0.5))
        t_cross[i] = t[j]
        xi = a if i < 2 else -sim.vehicle.b
        assert tr["X"][j] + xi == pytest.approx(x0, abs=0.05)
    assert t_cross[0] == t_cross[1] and t_cross[2] == t_cross[3]
    v = tr["U"][int(np.searchsorted(t, t_cross[0]))]
    assert t_cross[2] - t_cross[0] == pytest.approx(L / v, rel=0.03)
    f = -tr["fx"]
    jf = int(np.searchsorted(t, t_cross[0]))
    jr = int(np.searchsorted(t, t_cross[2]))
    k = 40  # 40 ms
    for i in (0, 1):  # fronts: force falls after their crossing
        assert f[jf + k, i] < 0.5 * f[jf - 2, i]
    for i in (2, 3):  # rears: not yet at the fronts' crossing, then falls at their own
        assert f[jf + k, i] > 0.7 * f[jf - 2, i]
        assert f[jr + k, i] < 0.5 * f[jr - 2, i]


# ---- road profile -----------------------------------------------------------------------------


def _welch(h, dx, nseg=2048):
    w = np.hanning(nseg)
    out = []
    for s in range(0, h.size - nseg + 1, nseg // 2):
        seg = h[s : s + nseg] - h[s : s + nseg].mean()
        out.append(2.0 * np.abs(np.fft.rfft(w * seg)) ** 2 * dx / np.sum(w * w))
    return np.arange(nseg // 2 + 1) / (nseg * dx), np.mean(out, axis=0)


ISO_BAND = {"A": (0.0, 32e-6), "B": (32e-6, 128e-6), "C": (128e-6, 512e-6), "D": (512e-6, 2048e-6)}


@pytest.mark.parametrize("iso_class", "ABCD")
@pytest.mark.parametrize("seed", [0, 7])
def test_profile_psd_matches_its_iso_class(iso_class, seed):
    """Welch PSD of each track, straight-line fit of log Gd over 0.05-2 cycles/m: Gd(n0)
    within 10 % of the class value (inside the class band) and waviness 2 +- 0.1."""
    rp = RoadProfile(iso_class, seed)
    assert rp.gd_n0 == iso8608_gd0(iso_class)
    for tr in rp.tracks():
        n, P = _welch(tr, rp.dx)
        band = (n >= 0.05) & (n <= 2.0)
        A = np.vstack([np.ones(band.sum()), np.log10(n[band] / 0.1)]).T
        c0, c1 = np.linalg.lstsq(A, np.log10(P[band]), rcond=None)[0]
        gd0 = 10.0**c0
        assert gd0 == pytest.approx(rp.gd_n0, rel=0.10)
        lo, hi = ISO_BAND[iso_class]
        assert lo < gd0 < hi
        assert -c1 == pytest.approx(2.0, abs=0.1)


def test_profile_is_seeded_and_tracks_correlate_as_asked():
    a = RoadProfile("C", 3).tracks()
    np.testing.assert_array_equal(a, RoadProfile("C", 3).tracks())
    assert not np.array_equal(a, RoadProfile("C", 4).tracks())
    assert abs(np.corrcoef(a)[0, 1]) < 0.3
    b = RoadProfile("C", 3, track_correlation=0.8).tracks()
    assert np.corrcoef(b)[0, 1] == pytest.approx(0.8, abs=0.1)
    assert np.std(b[1]) == pytest.approx(np.std(b[0]), rel=0.15)


def test_kernel_height_matches_numpy_profile():
    rp = RoadProfile("D", 2, fade_start=-2.0, fade_length=4.0)
    road = pack_road(None, None, rp)
    X = np.random.default_rng(0).uniform(-5, 2 * rp.length, 3000)
    for track in (0, 1):
        k = np.array([R.road_height(road, track, x)[0] for x in X])
        np.testing.assert_allclose(k, rp.height(X, track), rtol=0, atol=1e-12)
        np.testing.assert_allclose(road_heights(road, track, X), rp.height(X, track), atol=1e-12)
    # slope: finite difference of the kernel's height
    x = 57.32  # inside a grid interval
    h1 = R.road_height(road, 0, x + 1e-6)[0]
    h0 = R.road_height(road, 0, x - 1e-6)[0]
    assert R.road_height(road, 0, x)[1] == pytest.approx((h1 - h0) / 2e-6, rel=1e-4)
    assert R.road_height(road, 0, -2.5) == (0.0, 0.0)  # before the fade-in: level


def _cruise(road, t_max=6.0, v0=20.0):
    from abs_gym.sim.scenarios import Scenario

    scen = Scenario(
        "cruise", v0=v0, t_brake=t_max - 0.5, steer=((0, 0),), pressure=((0, 0),), t_max=t_max
    )
    return simulate(scen, "contact_mass", "dry", road=road)


def test_wheel_loads_fluctuate_on_a_rough_road_and_not_on_a_flat_one():
    flat = _cruise(None).traces
    rough = _cruise("C").traces
    sl = (flat["t"] > 2.0) & (flat["t"] < 5.0)  # cruising
    assert np.std(flat["fz"][sl], axis=0).max() < 2.0  # [N]
    sd = np.std(rough["fz"][sl], axis=0)
    assert np.all(sd > 300.0)  # class C at 20 m/s: several hundred newtons
    assert np.all(
        rough["fz"][sl].mean(axis=0) == pytest.approx(flat["fz"][sl].mean(axis=0), rel=0.03)
    )


def test_rear_wheels_follow_the_front_with_the_wheelbase_delay():
    """Cross-correlation of the front and rear unsprung motion peaks at L / v."""
    v0 = 20.0
    res = _cruise(RoadProfile("C", 5), t_max=8.0, v0=v0)
    tr = res.traces
    L = Simulator().vehicle.wheelbase
    sl = tr["t"] > 1.0
    dt = tr["t"][1] - tr["t"][0]
    for f_i, r_i in ((0, 2), (1, 3)):
        zf = tr["road_height"][sl, f_i]
        zr = tr["road_height"][sl, r_i]
        lags = np.arange(0, 300)
        cc = [np.dot(zf[: zf.size - k], zr[k:]) for k in lags]
        assert lags[int(np.argmax(cc))] * dt == pytest.approx(L / v0, abs=0.004)
        uf = tr["z_unsprung"][sl, f_i] - tr["z_unsprung"][sl, f_i].mean()
        ur = tr["z_unsprung"][sl, r_i] - tr["z_unsprung"][sl, r_i].mean()
        cc = [np.dot(uf[: uf.size - k], ur[k:]) for k in lags]
        assert lags[int(np.argmax(cc))] * dt == pytest.approx(L / v0, abs=0.03)


def test_batch_rows_with_roads_equal_simulate_lead_in():
    """VehicleBatch rows with a friction map and a rough road reach the same state at t_brake
    as simulate(), and a flat row next to them is untouched."""
    fmap = FrictionMap.split(0.8, 0.3)
    b = VehicleBatch(3)
    b.configure(0, "straight", "contact_mass", fmap, road="B")
    b.configure(1, "straight", "contact_mass", "dry")
    b.configure(2, "straight", "contact_mass", "dry", road=RoadProfile("D", 1))
    b.reset()
    assert b.ROAD.shape[1] > R.R_HEADER
    for row, surf, road in ((0, fmap, "B"), (1, "dry", None), (2, "dry", RoadProfile("D", 1))):
        tr = simulate("straight", "contact_mass", surf, road=road, t_max=1.5).traces
        j = int(np.searchsorted(tr["t"], 1.0 - 1e-9))
        assert b.X[row, 0] == pytest.approx(tr["X"][j], abs=1e-9)
        assert b.X[row, 1] == pytest.approx(tr["Y"][j], abs=1e-9)
    b.step(np.ones((3, 4)), p_master=np.full(3, 50e5), n_sub=500)
    assert np.all(np.isfinite(b.X))


def test_default_profile_starts_level_under_the_whole_car():
    """The car starts at rest on level ground (init_state assumes a flat road): the default
    fade-in keeps every wheel's road height 0 at the start and at full height from X = 5 m."""
    rp = RoadProfile("D", 4)
    vp = Simulator().vehicle
    for track in (0, 1):
        assert np.all(rp.height(vp.corner_x, track) == 0.0)
        far = np.linspace(5.0, 50.0, 1000)
        np.testing.assert_allclose(
            rp.height(far + rp.length, track), rp.height(far, track), atol=1e-12
        )
        assert np.std(rp.height(far, track)) > 0.01  # class D: centimetres


def test_friction_map_and_profile_load_strictly_from_yaml(tmp_path):
    from abs_gym.params.loading import from_mapping

    f = tmp_path / "split.yaml"
    f.write_text("kind: split\nmu_a: 0.8\nmu_b: 0.3\n")
    res = simulate("straight", "contact_mass", str(f), t_max=1.5)
    assert res.surface == FrictionMap.split(0.8, 0.3)
    f.write_text("kind: split\nmu_a: 0.8\nmu_bb: 0.3\n")
    with pytest.raises(ConfigError, match="did you mean 'mu_b'"):
        simulate("straight", "contact_mass", str(f))
    m = from_mapping(FrictionMap, {"kind": "patches", "mu_a": 0.8, "patches": [[0, 5, -1, 1, 0.2]]})
    assert m.patches == ((0.0, 5.0, -1.0, 1.0, 0.2),)
    with pytest.raises(ConfigError, match="did you mean 'iso_class'"):
        from_mapping(RoadProfile, {"iso_clas": "C"})
