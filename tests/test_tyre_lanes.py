"""The vehicle step's four-tyre lane kernel (abs_gym.physics.tyre_lanes.tyre_step4) against the
scalar tyre_step_slips, for the three transient models: new states, rim forces and transient
slips equal to round-off (the lanes use the polynomial transcendentals of fastmath, ~3e-16).
Compile-heavy (the lane kernel of each model ~1 min on a cold cache): slow suite."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from abs_gym.params.surface import packed_for_scaling
from abs_gym.params.tir import read_tir
from abs_gym.params.transient import default_transient
from abs_gym.physics import transient as tr
from abs_gym.physics import tyre_lanes as tl
from tests.test_mf_lanes import _mf61_file

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def sample(sample_tir):
    return read_tir(sample_tir)


@pytest.fixture(scope="module")
def mf61(sample_tir, tmp_path_factory):
    extra = "\n".join(["INFLPRES = 250000", "[EXTRA_MF61]", "PPX1 = -0.3", "PPY1 = -0.5"])
    return read_tir(_mf61_file(sample_tir, tmp_path_factory.mktemp("mf61t"), extra))


def _state(model, rng):
    s = np.zeros(tr.N_TYRE_STATE)
    if model == tr.MODEL_CONTACT_MASS:
        s[:] = [
            rng.uniform(-0.01, 0.01),
            rng.uniform(-0.005, 0.005),
            rng.uniform(-5.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-0.9, 0.1),
            rng.uniform(-0.1, 0.1),
        ]
    else:
        s[:2] = [rng.uniform(-0.05, 0.02), rng.uniform(-0.02, 0.02)]
    return s


@pytest.mark.parametrize("model", [0, 1, 2])
@pytest.mark.parametrize("which", ["sample", "mf61"])
@pytest.mark.parametrize("scaling", ["peak", "curve", "curve_file_sigma", "curve^0.5", "curve^0.3"])
def test_tyre_step4_equals_scalar(request, model, which, scaling):
    tp = request.getfixturevalue(which)
    p = packed_for_scaling(tp.pack(), scaling)
    q = dataclasses.replace(default_transient(), sigma_star="kinematic").pack(tp)
    assert tl.lanes_cover(model, p, q)
    rng = np.random.default_rng(11 + model)
    dt = 1e-3
    for _ in range(40):
        ws = tl.work_array(p)
        want = []
        for i in range(4):
            uw = rng.uniform(1.0, 40.0) * rng.choice([-1.0, 1.0])
            vw = rng.uniform(-2.0, 2.0)
            vsx = rng.uniform(-1.2, 0.3) * abs(uw)
            fz = rng.uniform(10.0, 12000.0)
            mux, muy = rng.uniform(0.1, 1.2, 2)
            s = _state(model, rng)
            for k, v in enumerate((uw, vw, vsx, fz)):
                ws[4 * k + i] = v
            tl.set_friction(ws, i, mux, muy)
            ws[tl.W_S + 4 * np.arange(6) + i] = s
            f = tr.tyre_step_slips(model, s, uw, vw, vsx, fz, 0.0, mux, muy, p, q, dt)
            want.append((s.copy(), np.array(f)))
        tl.tyre_step4(model, ws, q, dt)
        for i, (s, f) in enumerate(want):
            got_s = ws[tl.W_S + 4 * np.arange(6) + i]
            got_f = ws[[tl.W_FX + i, tl.W_FY + i, tl.W_MZ + i, tl.W_KT + i, tl.W_AT + i]]
            np.testing.assert_allclose(got_s, s, rtol=1e-9, atol=1e-13)
            np.testing.assert_allclose(got_f, f, rtol=1e-9, atol=1e-7)


def test_cover(sample):
    p = sample.pack()
    q = default_transient().pack(sample)
    explicit = dataclasses.replace(default_transient(), sigma_star="explicit").pack(sample)
    assert tl.lanes_cover(0, p, q) and tl.lanes_cover(2, p, q)
    assert not tl.lanes_cover(1, p, explicit)
    p2 = p.copy()
    from abs_gym.physics import tyre_layout as L

    p2[L.I_SURF_KEXP] = 0.5  # "curve^0.5": the factors mu^0.5 come in per wheel (set_friction)
    assert tl.lanes_cover(0, p2, q) and tl.lanes_cover(1, p2, q) and tl.lanes_cover(2, p2, q)


def test_set_friction_writes_the_scalar_kernels_factors(sample):
    """The lanes' slip-stiffness factors are the scalar kernel's (magic_formula.surface_factor):
    1 for "peak", mu for "curve", mu^K for "curve^K"."""
    from abs_gym.physics import tyre_layout as L

    for kexp, want in ((0.0, lambda m: 1.0), (1.0, lambda m: m), (0.5, np.sqrt),
                       (0.3, lambda m: m**0.3)):  # fmt: skip
        p = sample.pack().copy()
        p[L.I_SURF_KEXP] = kexp
        ws = tl.work_array(p)
        for i, (mx, my) in enumerate(((0.7, 0.75), (0.41, 0.45), (0.2, 0.22), (1.0, 1.0))):
            tl.set_friction(ws, i, mx, my)
            assert ws[tl.W_MUX + i] == mx and ws[tl.W_MUY + i] == my
            np.testing.assert_allclose(ws[tl.W_KSX + i], want(mx), rtol=1e-15)
            np.testing.assert_allclose(ws[tl.W_KSY + i], want(my), rtol=1e-15)


@pytest.mark.parametrize("name", ["ss_step4", "ms_step4", "cm_step4"])
def test_the_lane_loop_is_vectorised(sample, name):
    """Each model's lane kernel compiles to packed (ymm/zmm) double-precision arithmetic (a fresh
    compile: the numba cache keeps no assembly). Guards the layout choices that made the loop
    vectorise (the tyre as a tuple, no array arguments in the loop; docs/performance.md)."""
    import re

    from numba import njit

    from abs_gym.physics.mf_lanes import FASTMATH

    k = njit(fastmath=FASTMATH, error_model="numpy", boundscheck=False)(getattr(tl, name).py_func)
    ws = tl.work_array(sample.pack())
    ws[0:4] = 20.0
    ws[12:16] = 3000.0
    ws[16:24] = 1.0
    ws[tl.W_KSX : tl.W_KSY + 4] = 1.0
    extra = {
        "ss_step4": (),
        "ms_step4": (0.05,),
        "cm_step4": (1.0, 1e5, 1e5, 200.0, 200.0, -1.0, 0.67, 0.76, False, False),
    }[name]
    k(ws, 1e-3, *extra)
    asm = "\n".join(k.inspect_asm().values())
    packed = re.findall(r"\bv(?:fmadd|fmsub|fnmadd|mul|add|sub|div)\w*pd\s[^\n]*%[yz]mm", asm)
    assert len(packed) > 200, len(packed)
