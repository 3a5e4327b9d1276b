"""Tolerance-based regressions of the simulator's results (they replace the bit-identity golden
``scripts/perf_golden.py`` of the earlier speed work: bits may change, physics may not).

What they guard: a change of the numerics that is meant to be exact in exact arithmetic (analytic
instead of finite-difference Jacobians, block solves, shared trigonometry, ...) must leave the
open-loop results where they were. The references are the braking distance and the peak wheel
force (max |F_x| after the brake application) of all 18 open-loop cells (3 tyre models x dry /
wet / snow x straight / turn, package defaults, dt = 1 ms, no ABS), recorded with the kernels of
main at 2870ad4 (before issue 14, "Speed"); tolerance 0.1 %. The closed loop with the ABS is not
a smooth function of round-off (threshold crossings), so it is guarded by the reproduction's own
tolerances (tests/test_paper.py, tests/test_abs_bosch.py), not here; the step-size convergence by
tests/test_simulator.py (test_convergence_of_the_step and the slow all-cells version).

A change that moves the physics on purpose (new defaults, a model change) updates these numbers
in the same commit and says why.
"""

from __future__ import annotations

import pytest

from abs_gym import simulate

TOL = 1.0e-3  # 0.1 %

# (scenario, tyre model, surface): (braking distance [m], peak wheel force [N]) at 2870ad4
REFERENCE = {
    ("straight", "stretched_string", "dry"): (33.9250464650443, 2692.9402406282798),
    ("straight", "stretched_string", "wet"): (61.08639462879819, 1503.8017067569783),
    ("straight", "stretched_string", "snow"): (127.59542720586201, 736.2195907155717),
    ("straight", "modified_string", "dry"): (34.03461417489675, 2665.5084097256185),
    ("straight", "modified_string", "wet"): (61.20534747573814, 1497.1841648804277),
    ("straight", "modified_string", "snow"): (127.71508860720614, 735.2766143114807),
    ("straight", "contact_mass", "dry"): (33.94359092944511, 2728.641881526426),
    ("straight", "contact_mass", "wet"): (61.02570617699091, 1549.4634141284637),
    ("straight", "contact_mass", "snow"): (127.35434027423665, 783.4788200810032),
    ("turn", "stretched_string", "dry"): (33.621886891590336, 3083.214513367371),
    ("turn", "stretched_string", "wet"): (60.861622248584915, 1978.4518068360646),
    ("turn", "stretched_string", "snow"): (122.14907628626608, 628.4276055960144),
    ("turn", "modified_string", "dry"): (33.68361381844781, 3066.415451605852),
    ("turn", "modified_string", "wet"): (59.752364230236466, 1386.585873436037),
    ("turn", "modified_string", "snow"): (122.19461975527007, 631.37310109451),
    ("turn", "contact_mass", "dry"): (33.59111155849616, 3147.4563319896492),
    ("turn", "contact_mass", "wet"): (59.645429729310266, 1525.2849797691183),
    ("turn", "contact_mass", "snow"): (122.20400436475215, 781.8498535384799),
}


@pytest.mark.parametrize("cell", sorted(REFERENCE), ids=lambda c: "-".join(c))
def test_open_loop_cell_unchanged(cell):
    scen, model, surf = cell
    d_ref, f_ref = REFERENCE[cell]
    m = simulate(scen, model, surf).metrics
    assert m["braking_distance_m"] == pytest.approx(d_ref, rel=TOL)
    assert m["peak_wheel_force_N"] == pytest.approx(f_ref, rel=TOL)
