"""The vectorised Magic Formula lane kernel (abs_gym.physics.mf_lanes) against the scalar
kernel mf_forces: the same forces to round-off (1e-9 relative), every branch of the scalar
code (load limits, fz <= 0, clipped slips, camber, MF 6.1, friction scalings)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from abs_gym.params.surface import packed_for_scaling
from abs_gym.params.tir import read_tir
from abs_gym.physics import magic_formula as mf
from abs_gym.physics.mf_lanes import lanes_supported, mf_forces_lanes, packed_tuple
from tests.test_magic_formula import _mf61_file

# The lane Magic Formula serves the vehicle step's tyre lanes (tests/test_tyre_lanes.py); this
# module tests the spike's kernels on separate arrays, in the slow suite (`python -m pytest -m
# slow`).
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def sample(sample_tir):
    return read_tir(sample_tir)


@pytest.fixture(scope="module")
def mf61(sample_tir, tmp_path_factory):
    extra = "\n".join(
        [
            "INFLPRES = 250000",
            "[EXTRA_MF61]",
            "PPX1 = -0.3",
            "PPX3 = -0.05",
            "PPY1 = -0.5",
            "PPY2 = 0.8",
            "PPY3 = -0.1",
            "PKY4 = 1.9",
            "PKY5 = 0.5",
            "PKY6 = -0.9",
            "PEY5 = 0.1",
            "RBX3 = 5.0",
            "RBY4 = 2.0",
            "QBZ6 = 0.5",
            "QDZ10 = 0.1",
            "PPZ1 = 0.3",
        ]
    )
    return read_tir(_mf61_file(sample_tir, tmp_path_factory.mktemp("mf61l"), extra))


def _inputs(n, seed):
    rng = np.random.default_rng(seed)
    fz = rng.uniform(-500.0, 16000.0, n)
    special = [0.0, -1.0, 1.0, 50.0, 200.0, 4850.0, 1e6, 3000.0]  # <= 0, < FZMIN, > FZMAX
    fz[: min(n, 8)] = special[: min(n, 8)] if n > 4 else [0.0, -1.0, 150.0, 1e6][:n]
    kappa = rng.uniform(-2.0, 2.0, n)
    alpha = rng.uniform(-1.6, 1.6, n)
    gamma = rng.uniform(-0.3, 0.3, n)
    gamma[: n // 2] = 0.0  # the vehicle's camber
    mu = rng.uniform(0.05, 1.5, n)
    return fz, kappa, alpha, gamma, mu, rng.uniform(0.05, 1.5, n)


@pytest.mark.parametrize("which", ["sample", "mf61"])
@pytest.mark.parametrize("scaling", ["peak", "curve"])
@pytest.mark.parametrize("n", [4, 203])
def test_lanes_equal_scalar_kernel(request, which, scaling, n):
    p = packed_for_scaling(request.getfixturevalue(which).pack(), scaling)
    assert lanes_supported(p)
    x = _inputs(n, seed=n)
    got = [np.empty(n) for _ in range(3)]
    mf_forces_lanes(packed_tuple(p), *x, *got)
    want = np.array([mf.mf_forces(p, *a) for a in zip(*x, strict=True)]).T
    for g, w in zip(got, want, strict=True):
        np.testing.assert_allclose(g, w, rtol=1e-9, atol=1e-9 * 1000.0)
    assert (got[0][:2] == 0.0).all() and (got[1][:2] == 0.0).all()  # fz <= 0: no force


def test_nan_propagates(sample):
    p = sample.pack()
    x = [a.copy() for a in _inputs(4, seed=1)]
    x[0][:] = 4000.0
    x[1][2] = np.nan  # kappa of the third tyre
    got = [np.empty(4) for _ in range(3)]
    mf_forces_lanes(packed_tuple(p), *x, *got)
    assert np.isnan(got[0][2]) and np.isfinite(got[0][[0, 1, 3]]).all()


def test_unsupported_scaling_is_reported(sample):
    p = sample.pack().copy()
    from abs_gym.physics import tyre_layout as L

    p[L.I_SURF_KEXP] = 0.5
    assert not lanes_supported(p)


@pytest.mark.slow
def test_the_loop_is_vectorised(sample):
    """The lane loop compiles to packed (ymm/zmm) double-precision arithmetic (a fresh compile,
    ~1 min: the numba cache keeps no assembly)."""
    from numba import njit

    from abs_gym.physics.mf_lanes import FASTMATH

    k = njit(fastmath=FASTMATH, error_model="numpy", boundscheck=False)(mf_forces_lanes.py_func)
    x = _inputs(8, seed=3)
    k(packed_tuple(sample.pack()), *x, *[np.empty(8) for _ in range(3)])
    asm = "\n".join(k.inspect_asm().values())
    packed = re.findall(r"\bv(?:fmadd|fmsub|fnmadd|mul|add|sub|div)\w*pd\s[^\n]*%[yz]mm", asm)
    assert len(packed) > 200, len(packed)
