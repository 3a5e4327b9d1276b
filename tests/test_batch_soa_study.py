"""studies.batch_soa: the measured prototype of the step across rows computes the product's step.

Its timings (docs/performance.md, "Tried: the step across rows") mean something only if it does
the same physics as ``integrate.step_batch_serial``; these tests check that on the benchmark's
rows, and that its finite check reports a row that went bad. Slow: the prototype compiles in
~20 s (it is not cached). If the vehicle step changes and the prototype is not worth following,
delete the study, this file and the section of docs/performance.md together.
"""

from __future__ import annotations

import numpy as np
import pytest

from abs_gym.physics import state as S

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def proto():
    from studies.batch_soa import Prototype

    return Prototype(64)


def test_prototype_follows_the_product_step(proto):
    """20 calls of 10 steps (apply, apply, hold, release): every integrated slot and output of
    the prototype equals the product's to 1e-12 relative (floor 1), and the vehicles did brake."""
    u0 = proto.X[:, S.S_U].copy()
    bad = 0
    for k in range(20):
        proto.product_call(k)
        bad += proto.prototype_call(k)
    diff, slot = proto.max_difference()
    assert bad == 0
    assert diff < 1e-12, (diff, S.state_names()[slot])
    assert np.all(proto.X[:, S.S_U] < u0 - 0.5)  # 0.2 s of braking took off > 0.5 m/s
    assert np.all(proto.X[:, S.O_PCAL : S.O_PCAL + 4] > 0.0)


def test_prototype_finite_check_reports_a_bad_row(proto):
    """A NaN in one row's wheel spin: that row, and only that row, is reported."""
    from studies.batch_soa import OX, C

    a = proto.AB.copy()
    try:
        proto.AB[1, OX + (S.S_OMEGA + 2) * C + 5] = np.nan
        assert proto.prototype_call(0) == 1
    finally:
        proto.AB[:] = a
