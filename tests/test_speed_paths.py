"""The shortcuts of the speed work (docs/performance.md) outside the kernels give the same results as the long way:
traces from the trace slots only, the per-process caches of loaded configs and of the
friction multipliers (a changed file is loaded again)."""

from __future__ import annotations

import numpy as np

from abs_gym.params import loading
from abs_gym.params.surface import Surface, friction_scale, load_surface
from abs_gym.params.tir import default_tyre
from abs_gym.sim.simulator import Simulator


def test_traces_from_trace_slots_equal_full_record():
    sim = Simulator()
    a = sim.run("straight", "contact_mass", "wet")
    b = sim.run("straight", "contact_mass", "wet", keep_states=True)
    assert a.states is None and b.states is not None
    assert a.traces.keys() == b.traces.keys()
    for k in a.traces:
        np.testing.assert_array_equal(a.traces[k], b.traces[k], err_msg=k)
    assert a.metrics == b.metrics


def test_load_cache_reloads_a_changed_file(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("name: a\nmu: 0.5\n")
    s1 = load_surface(f)
    assert load_surface(f) is s1  # cached: the same frozen instance
    f.write_text("name: a\nmu: 0.75\n")  # new size (and mtime): loaded again
    assert load_surface(f).mu == 0.75
    assert loading.load(Surface, f).mu == 0.75


def test_friction_scale_cache_is_transparent():
    tp = default_tyre()
    s = Surface.custom(0.6)
    m1 = friction_scale(tp, s, 3500.0, "curve")
    m2 = friction_scale(tp, s, 3500.0, "curve")
    assert m1 == m2
    m3 = friction_scale(tp, Surface.custom(0.61), 3500.0, "curve")
    assert m3[0] > m1[0]
