"""Tolerance-based regressions of the simulator's results (they replace the bit-identity golden
``scripts/perf_golden.py`` of the earlier speed work: bits may change, physics may not).

What they guard: a change of the numerics that is meant to be exact in exact arithmetic (analytic
instead of finite-difference Jacobians, block solves, shared trigonometry, ...) must leave the
open-loop results where they were. The references are the braking distance and the peak wheel
force (max |F_x| after the brake application) of all 18 open-loop cells (3 tyre models x dry /
wet / snow x straight / turn, package defaults of the one plant, dt = 1 ms, no ABS), recorded with
the kernels of main at ac49223 (the plant, before the kernels of the speed work, docs/performance.md, were merged);
tolerance 0.1 %. (Against the first release's kernels, 2870ad4, the same cells under its defaults
agreed within 3.6e-5 %; docs/performance.md.) The closed loop with the ABS is not
a smooth function of round-off (threshold crossings), so it is guarded by the reproduction's own
tolerances (tests/test_paper.py, tests/test_abs_bosch.py), not here; the step-size convergence by
tests/test_simulator.py (test_convergence_of_the_step and the slow all-cells version).

A change that moves the physics on purpose (new defaults, a model change) updates these numbers
in the same commit and says why. The contact mass's carcass damping default went from 0.002 s to
0.0045 s (env -v2, 2026-12-24): the ac49223 references stay the guard of the kernels and are run
on the -v1 plant (``PLANT_V1``, damping 0.002 s; the string models do not have that damper, so
their cells run the defaults), and ``REFERENCE_V2_CM`` holds the contact mass's cells under the
new default (recorded with the kernels of 42f4a74). ``REFERENCE_CURVE_POW05`` holds the
"curve^0.5" reading's open-loop wet and snow cells as the scalar tyre step gave them (1b4799a),
before that reading moved into the SIMD lanes.
"""

from __future__ import annotations

import pytest

from abs_gym import simulate
from abs_gym.envs import PLANT_V1

TOL = 1.0e-3  # 0.1 %

# (scenario, tyre model, surface): (braking distance [m], peak wheel force [N]) at ac49223
REFERENCE = {
    ("straight", "stretched_string", "dry"): (31.84696386220771, 2703.8810502998995),
    ("straight", "stretched_string", "wet"): (53.0384530520347, 1512.9461543206721),
    ("straight", "stretched_string", "snow"): (103.68369535082309, 739.9960975592775),
    ("straight", "modified_string", "dry"): (31.915633431663252, 2664.144220589497),
    ("straight", "modified_string", "wet"): (53.0684213576136, 1504.6609390453175),
    ("straight", "modified_string", "snow"): (103.69399747990701, 738.9395140336679),
    ("straight", "contact_mass", "dry"): (31.8199492094957, 2770.4722192856984),
    ("straight", "contact_mass", "wet"): (52.91820751109053, 1609.6309137686972),
    ("straight", "contact_mass", "snow"): (103.41212638276637, 852.3918570131841),
    ("turn", "stretched_string", "dry"): (32.02415003777137, 3248.022782788698),
    ("turn", "stretched_string", "wet"): (53.46251379060447, 1765.9584805132672),
    ("turn", "stretched_string", "snow"): (103.79026037165684, 795.47052825648),
    ("turn", "modified_string", "dry"): (32.08790222898065, 3217.5786400580764),
    ("turn", "modified_string", "wet"): (53.486895430580645, 1757.1294026874139),
    ("turn", "modified_string", "snow"): (103.79979872953696, 793.2077791206813),
    ("turn", "contact_mass", "dry"): (31.99421184093789, 3311.2365531095743),
    ("turn", "contact_mass", "wet"): (53.34107253504261, 1858.3764698107104),
    ("turn", "contact_mass", "snow"): (103.5820289459014, 915.2021923115323),
}


# (scenario, surface): contact mass, package defaults (carcass damping 0.0045 s), at 42f4a74
REFERENCE_V2_CM = {
    ("straight", "dry"): (31.822019378590053, 2769.389430917353),
    ("straight", "wet"): (52.920350142250456, 1608.5970482269054),
    ("straight", "snow"): (103.41575039163746, 849.4472842934292),
    ("turn", "dry"): (31.99591952283861, 3311.093156316866),
    ("turn", "wet"): (53.342983005967156, 1857.5566137225194),
    ("turn", "snow"): (103.58481230313178, 913.1354263211051),
}


@pytest.mark.parametrize("cell", sorted(REFERENCE), ids=lambda c: "-".join(c))
def test_open_loop_cell_unchanged(cell):
    scen, model, surf = cell
    d_ref, f_ref = REFERENCE[cell]
    kw = dict(PLANT_V1) if model == "contact_mass" else {}
    m = simulate(scen, model, surf, **kw).metrics
    assert m["braking_distance_m"] == pytest.approx(d_ref, rel=TOL)
    assert m["peak_wheel_force_N"] == pytest.approx(f_ref, rel=TOL)


@pytest.mark.parametrize("cell", sorted(REFERENCE_V2_CM), ids=lambda c: "-".join(c))
def test_open_loop_contact_mass_cell_of_the_default_plant(cell):
    """The default plant's contact mass (carcass damping 0.0045 s): more damping moves the
    open-loop stop by < 0.01 % and lowers the peak force by < 0.5 % (the first ring after the
    application is damped), the guard against an unintended change of the default."""
    scen, surf = cell
    d_ref, f_ref = REFERENCE_V2_CM[cell]
    m = simulate(scen, "contact_mass", surf).metrics
    assert m["braking_distance_m"] == pytest.approx(d_ref, rel=TOL)
    assert m["peak_wheel_force_N"] == pytest.approx(f_ref, rel=TOL)
    d1, f1 = REFERENCE[(scen, "contact_mass", surf)]
    assert abs(d_ref / d1 - 1.0) < 1e-4 and 0.0 < f1 - f_ref < 5e-3 * f1


# (scenario, tyre model, surface): friction scaling "curve^0.5", package defaults otherwise, at
# 1b4799a, where exponents other than 0 and 1 ran the scalar tyre step; since 97bb4b5 they run in
# the SIMD lanes (tyre_lanes.set_friction). Measured agreement: ~1e-15 relative.
REFERENCE_CURVE_POW05 = {
    ("straight", "stretched_string", "wet"): (57.42795477777116, 1507.5752321355756),
    ("straight", "stretched_string", "snow"): (118.17970163345046, 737.5013209629491),
    ("straight", "modified_string", "wet"): (57.504381504837966, 1497.866122495609),
    ("straight", "modified_string", "snow"): (118.23953859125174, 736.0606259315592),
    ("straight", "contact_mass", "wet"): (57.323973700971, 1575.02350675487),
    ("straight", "contact_mass", "snow"): (117.8860330613793, 803.1543016314979),
    ("turn", "stretched_string", "wet"): (57.73887560190553, 1789.0016569555148),
    ("turn", "stretched_string", "snow"): (116.44187717030715, 784.8306274937707),
    ("turn", "modified_string", "wet"): (57.81067201630702, 1777.371201341285),
    ("turn", "modified_string", "snow"): (116.51580797868374, 780.6847150150369),
    ("turn", "contact_mass", "wet"): (57.63507416831162, 1850.797374485739),
    ("turn", "contact_mass", "snow"): (116.3071403919554, 857.1043535698369),
}


@pytest.mark.parametrize("cell", sorted(REFERENCE_CURVE_POW05), ids=lambda c: "-".join(c))
def test_open_loop_curve_pow_cell_unchanged(cell):
    """The "curve^K" reading in the lanes gives the scalar step's results (a wrong slip-stiffness
    factor, e.g. mu instead of mu^0.5, moves these stops by ~8 %)."""
    scen, model, surf = cell
    d_ref, f_ref = REFERENCE_CURVE_POW05[cell]
    m = simulate(scen, model, surf, friction_scaling="curve^0.5").metrics
    assert m["braking_distance_m"] == pytest.approx(d_ref, rel=TOL)
    assert m["peak_wheel_force_N"] == pytest.approx(f_ref, rel=TOL)
