"""Reproduction of the study (abs_gym.paper): measures, quick-mode regression, findings.

The quick study (dry; straight and turn with ABS, turn without ABS, 4-step pressure test) runs
once per session (~5 s after numba compilation). The full study (all surfaces) is slow.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from abs_gym import paper
from abs_gym.params.abs import default_bosch_abs
from abs_gym.physics import abs_bosch as K
from abs_gym.sim.controllers import BoschAbs

# ---- regression values of the quick-mode tables ------------------------------------------------
# Produced by `python -m abs_gym.paper --quick` with the package defaults of 2026-12-24 (the "one
# plant", env -v2: "curve" friction scaling, configs/abs/bosch.yaml, 20 deg turn, kinematic sigma*,
# contact-mass carcass damping 0.0045 s; see docs/paper.md). QUICK_*_V1: the same with the -v1
# plant (damping 0.002 s, `--profile v1`). Tolerances: distances 3 % (a changed threshold or timing moves them by more),
# average forces 8 %, step-test settling times 20 % (they are read off a 10 % band and jump by one
# oscillation period).
QUICK_T2_DRY = {"stretched_string": 26.09, "modified_string": 25.63, "contact_mass": 25.54}
QUICK_T4_DRY = {"stretched_string": 27.91, "modified_string": 26.69, "contact_mass": 26.69}
QUICK_T3 = {
    "stretched_string": (2138.5, 2594.6, 946.6, 948.0),
    "modified_string": (2601.3, 2975.9, 972.4, 974.2),
    "contact_mass": (2590.6, 2977.7, 990.2, 993.4),
}
QUICK_STEP_SETTLE = {"stretched_string": 0.191, "modified_string": 0.1215, "contact_mass": 0.0977}
QUICK_T2_DRY_V1 = {"stretched_string": 26.09, "modified_string": 25.63, "contact_mass": 25.74}
QUICK_T4_DRY_V1 = {"stretched_string": 27.91, "modified_string": 26.69, "contact_mass": 26.82}
QUICK_STEP_SETTLE_V1 = {"stretched_string": 0.191, "modified_string": 0.1215, "contact_mass": 0.124}
TOL_D, TOL_F, TOL_STEP = 0.03, 0.08, 0.20


@pytest.fixture(scope="module")
def quick():
    study = paper.run_study(quick=True, progress=False)
    return study, paper.tables(study)


def _by_model(rows):
    return {r["model"]: r for r in rows}


# ---- the measures on synthetic signals ---------------------------------------------------------


def _step_traces(zeta, f_n=15.0, n_steps=3, t_pulse=0.04, period=0.5, t0=1.5, dt=1e-3):
    """A force that jumps at each pulse end and rings as a damped sine of damping ratio zeta."""
    t = np.arange(0.0, t0 + n_steps * period + 0.01, dt)
    f = np.full_like(t, 500.0)
    wn = 2 * math.pi * f_n
    wd = wn * math.sqrt(1 - zeta**2)
    for k in range(n_steps):
        a = t0 + k * period + t_pulse
        s = t >= a
        tau = t[s] - a
        f[s] += 100.0 + 300.0 * np.exp(-zeta * wn * tau) * np.cos(wd * tau) * (tau < period)
    tr = {"t": t, "fx": np.repeat(-f[:, None], 4, axis=1), "speed": np.full_like(t, 9.0)}
    return tr


def test_step_decay_measures_a_damped_sine():
    zeta = 0.1
    tr = _step_traces(zeta)
    ts, ratio, s_list, r_list = paper.step_decay(tr, 3, 0.04, 0.5, 1.5)
    assert len(s_list) == 3
    # 10 % band of an exp(-zeta wn t) envelope: t = ln(10) / (zeta wn), within one half period
    t_exp = math.log(10.0) / (zeta * 2 * math.pi * 15.0)
    assert abs(ts - t_exp) < 0.5 / 15.0
    # next peak of |e| half a period later: ratio exp(-zeta pi / sqrt(1 - zeta^2))
    assert ratio == pytest.approx(math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), abs=0.03)


def test_step_decay_orders_damping():
    t_lo = paper.step_decay(_step_traces(0.05), 3, 0.04, 0.5, 1.5)[0]
    t_hi = paper.step_decay(_step_traces(0.3), 3, 0.04, 0.5, 1.5)[0]
    assert t_hi < 0.5 * t_lo


def test_low_speed_oscillation_counts_positive_slip_excursions():
    t = np.arange(0.0, 4.0, 1e-3)
    speed = np.linspace(10.0, 0.0, t.size)
    kap = np.full((t.size, 4), -0.05)
    osc = (speed > 2.0) & (speed < 5.0)
    kap[osc, 0] = 0.05 * np.sin(2 * math.pi * 15.0 * t[osc])  # 15 Hz, momentarily positive
    tr = {"t": t, "speed": speed, "kappa": kap}
    res = paper.low_speed_oscillation(tr, 0.0)
    n_expected = 15.0 * osc.sum() * 1e-3  # one upward crossing of +0.01 per period
    assert abs(res["pos_slip_excursions"] - n_expected) <= 1
    assert res["max_pos_slip"] == pytest.approx(0.05, abs=1e-3)
    kap[:, 0] = -0.05
    assert paper.low_speed_oscillation(tr, 0.0)["pos_slip_excursions"] == 0


# ---- controller properties the study relies on -------------------------------------------------


def test_filter_cutoff_is_the_papers_15_hz_and_minus_3db():
    qp = default_bosch_abs()
    assert qp.filter_cutoff == 15.0  # paper section 3
    dt = qp.ecu_period
    b, c = K.lpdiff_coeffs(qp.filter_cutoff, dt)
    for f, expect in ((15.0, 1.0 / math.sqrt(2.0)), (1.0, 1.0)):
        z = np.exp(1j * 2 * math.pi * f * dt)
        h = b * (1 - 1 / z) / (1 + c / z)
        ideal = 1j * 2 * math.pi * f
        assert abs(h) / abs(ideal) == pytest.approx(expect, rel=0.01)


def test_select_low_in_the_closed_loop(quick):
    """Rear select-low: one pressure for both rear wheels, driven by the slower rear wheel."""
    study, _ = quick
    tr = study["runs"][("turn", "contact_mass", "dry", True)].traces
    assert np.array_equal(tr["cmd"][:, 2], tr["cmd"][:, 3])
    assert np.max(np.abs(tr["p_caliper"][:, 2] - tr["p_caliper"][:, 3])) == 0.0
    # fronts are independent: in the turn their commands differ part of the time
    assert np.mean(tr["cmd"][:, 0] != tr["cmd"][:, 1]) > 0.05


def test_simulator_closed_loop_is_the_wrapper_kernel(quick):
    """The simulator's closed loop and BoschAbs.step are the same kernel: replaying the recorded
    wheel speeds through BoschAbs.step gives the recorded valve commands, period by period."""
    study, _ = quick
    tr = study["runs"][("turn", "stretched_string", "dry", True)].traces
    ctrl = BoschAbs()
    k_per = round(ctrl.period / 1e-3)
    n = len(tr["t"])
    for k in range(0, n - k_per, k_per):
        cmd = ctrl.step(tr["omega"][k], tr["p_master"][k + 1])
        for j in range(1, k_per + 1):
            assert np.array_equal(cmd, tr["cmd"][k + j]), f"period at t = {tr['t'][k]:.3f} s"


# ---- quick-mode regression ---------------------------------------------------------------------


def test_quick_tables_regression(quick):
    _, t = quick
    t2 = _by_model(t["table2"])
    t4 = _by_model(t["table4"])
    t3 = _by_model(t["table3"])
    st = _by_model(t["step_test"])
    for mo in paper.MODELS:
        assert t2[mo]["dry_m"] == pytest.approx(QUICK_T2_DRY[mo], rel=TOL_D), mo
        assert t4[mo]["dry_m"] == pytest.approx(QUICK_T4_DRY[mo], rel=TOL_D), mo
        for w, ref in zip(paper.WHEELS, QUICK_T3[mo], strict=True):
            assert t3[mo][f"{w}_N"] == pytest.approx(ref, rel=TOL_F), (mo, w)
        assert st[mo]["settling_time_s"] == pytest.approx(QUICK_STEP_SETTLE[mo], rel=TOL_STEP)
    # the paper's columns and the relative differences are what they claim to be
    for mo in paper.MODELS:
        assert t2[mo]["dry_paper_m"] == paper.PAPER_TABLE2[mo][0]
        assert t2[mo]["dry_rel"] == pytest.approx(
            t2[mo]["dry_m"] / paper.PAPER_TABLE2[mo][0] - 1, abs=1e-3
        )


def test_quick_tables_within_10_percent_of_table2_dry(quick):
    _, t = quick
    for r in t["table2"]:
        assert abs(r["dry_rel"]) < 0.10, r


def test_cli_quick_writes_tables(tmp_path, capsys):
    assert paper.main(["--quick", "--out", str(tmp_path), "--no-progress"]) == 0
    assert "Table 2" in capsys.readouterr().out
    assert (tmp_path / "tables.md").exists()
    assert not list(tmp_path.glob("*.png"))  # quick mode: no figures unless --figures


def test_quick_mode_outputs(tmp_path, quick):
    _, t = quick
    paper.write_tables(t, tmp_path)
    for name in ("table2", "table3", "table4", "abs_vs_no_abs", "step_test", "findings"):
        assert (tmp_path / f"{name}.csv").exists()
        assert (tmp_path / f"{name}.md").read_text().startswith("### ")
    assert "paper" in (tmp_path / "table2.md").read_text()


# ---- the study's findings that we reproduce (dry) -----------------------------------------------


def test_finding_straight_models_within_5_percent(quick):
    _, t = quick
    d = [r["dry_m"] for r in t["table2"]]
    assert max(d) / min(d) - 1 < 0.05


def test_finding_table3_outer_front_more_than_inner_and_rears_less(quick):
    _, t = quick
    for r in t["table3"]:
        assert r["FR_N"] > r["FL_N"] * 1.1, r  # outer front (FR in the left turn)
        assert max(r["RL_N"], r["RR_N"]) < min(r["FL_N"], r["FR_N"]), r


def test_finding_step_test_contact_mass_decays_fastest(quick):
    """The paper's step test (Fig. 18): the contact mass damps the force oscillations after each
    pulse fastest, then the modified string, then the stretched string (settling time and decay
    ratio). With the -v1 plant's carcass damping (0.002 s) the contact mass was not faster than
    the modified string (docs/paper.md, "The step test and the contact mass's carcass damping")."""
    _, t = quick
    st = _by_model(t["step_test"])
    cm, ms, ss = (st[m]["settling_time_s"] for m in ("contact_mass", "modified_string",
                                                       "stretched_string"))  # fmt: skip
    assert cm < 0.9 * ms and ms < 0.75 * ss
    dr = {m: st[m]["decay_ratio"] for m in paper.MODELS}
    assert dr["contact_mass"] < dr["modified_string"] < 0.8 * dr["stretched_string"]


def test_finding_abs_keeps_the_car_steerable_in_the_turn(quick):
    _, t = quick
    rows = [r for r in t["abs_vs_no_abs"] if r["scenario"] == "turn"]
    assert len(rows) == 3
    for r in rows:
        # with ABS the car stays on its circle; locked, it slides off it (in the mild default
        # turn the locked car yaws about as much, so the heading change does not separate them)
        assert r["abs_max_lat_dev_m"] < 0.3 * r["no_abs_max_lat_dev_m"], r
        assert abs(r["abs_heading_change_deg"]) >= abs(r["no_abs_heading_change_deg"]), r


def test_finding_stretched_string_brakes_longest_in_the_turn(quick):
    _, t = quick
    d4 = {r["model"]: r["dry_m"] for r in t["table4"]}
    assert d4["stretched_string"] > 1.02 * max(d4["modified_string"], d4["contact_mass"])
    assert abs(d4["modified_string"] / d4["contact_mass"] - 1.0) < 0.02


def test_findings_report_path_keeping_per_turn_case(quick):
    """The findings table has, for each turn case, the lateral-deviation measure of
    steerability (the heading change alone fails in a mild turn, where a locked car yaws)."""
    _, t = quick
    rows = [r for r in paper.findings(t, ("dry",)) if "keeps the car on its path" in r["finding"]]
    assert len(rows) == 3 and all(r["holds"] for r in rows)


def test_string_low_speed_damper_is_outside_the_abs_range(quick):
    """docs/paper.md, experiment (a): the string models' low-speed damper acts below v_low only,
    where the ABS is already off, so switching it off leaves the stretched string's ABS stops
    unchanged. Fails if v_low is raised into the ABS range (then the study would carry a damper
    the paper's eqs (7)-(12) do not have) or the ABS deactivation speed drops below v_low."""
    import dataclasses

    from abs_gym.params.transient import default_transient
    from abs_gym.sim.simulator import Simulator

    study, _ = quick
    tp = default_transient()
    assert tp.v_low < default_bosch_abs().v_deactivate
    sim = Simulator(transient=dataclasses.replace(tp, damp_vlow=0.0))
    ctrl = BoschAbs()
    for scen in ("straight", "turn"):
        ref = study["runs"][(scen, "stretched_string", "dry", True)].metrics["braking_distance_m"]
        d = sim.run(scen, "stretched_string", "dry", ctrl).metrics["braking_distance_m"]
        assert abs(d - ref) < 0.02, (scen, d, ref)


@pytest.mark.slow
def test_full_study_abs_beats_locked_wheels_in_a_straight_line():
    study = paper.run_study(quick=False, progress=False)
    t = paper.tables(study)
    for r in t["abs_vs_no_abs"]:
        if r["scenario"] == "straight":
            assert r["abs_distance_m"] < 0.9 * r["no_abs_distance_m"], r
    # straight-line differences between the models stay below 5 % on every surface
    for su in paper.SURFACES:
        d = [r[f"{su}_m"] for r in t["table2"]]
        assert max(d) / min(d) - 1 < 0.05, su
    # no wheel locks with ABS above the deactivation speed on any surface (the controller works)
    for (scen, _mo, _su, abs_on), res in study["runs"].items():
        if abs_on and res.traces:
            sp = res.traces["speed"]
            k = res.traces["kappa"]
            locked = (k < -0.9) & (sp[:, None] > 3.0)
            assert locked.sum() == 0, (scen, _mo, _su)


def test_default_plant_brings_wet_within_10_percent_where_v0_was_17_percent_long():
    """Straight wet, contact mass: the first release's plant (profile v0: "peak" friction
    scaling, bosch_v0.yaml) 47.0 m (+17 % on the paper's 40.26 m); the default plant within
    10 % (docs/paper.md, "The plant")."""
    from abs_gym.paper import PROFILES, study_scenarios, study_simulators

    paper_wet = paper.PAPER_TABLE2["contact_mass"][1]
    d = {}
    for name in ("v0", "default"):
        st = PROFILES[name]
        sim = study_simulators(st["friction_scaling"], st["ms_sigma_star"])["wet", "contact_mass"]
        scen = study_scenarios(st["turn_hand_wheel_deg"], st["pedal_apply_time_s"])["straight"]
        ctrl = BoschAbs(paper.abs_params(st["abs_config"]))
        d[name] = sim.run(scen, "contact_mass", "wet", ctrl).metrics["braking_distance_m"]
    assert d["v0"] == pytest.approx(47.04, rel=TOL_D)
    assert abs(d["default"] / paper_wet - 1.0) < 0.10 < abs(d["v0"] / paper_wet - 1.0)


@pytest.mark.parametrize("hw", [0.0, -90.0, 1000.0, float("nan"), True])
def test_turn_hand_wheel_is_validated(hw):
    from abs_gym.errors import ConfigError

    with pytest.raises(ConfigError, match="turn_hand_wheel_deg must be in"):
        paper.run_study(quick=True, progress=False, turn_hand_wheel_deg=hw)


def test_cli_friction_scaling_and_hand_wheel(tmp_path):
    """The CLI options reach the study: the literal "peak" friction scaling and the paper's
    printed 90 deg turn with the default ABS (dry: straight stretched string 26.66 m instead of
    26.09 m, turn 33.07 m instead of 27.91 m) and the settings line names them."""
    import csv

    argv = ["--quick", "--out", str(tmp_path), "--no-progress", "--friction-scaling", "peak"]
    assert paper.main(argv + ["--turn-hand-wheel", "90"]) == 0
    assert (
        (tmp_path / "tables.md")
        .read_text()
        .startswith("Settings: profile 'default': friction scaling 'peak', turn hand-wheel 90 deg")
    )
    for name, value in (("table2", 26.66), ("table4", 33.07)):
        with open(tmp_path / f"{name}.csv") as fh:
            row = next(r for r in csv.DictReader(fh) if r["model"] == "stretched_string")
        assert float(row["dry_m"]) == pytest.approx(value, rel=TOL_D)


# ---- the first release's plant (profile v0) -----------------------------------------------------


def test_v0_profile_reproduces_the_first_release():
    """`--profile v0` (and the env ids *-v0) keep the first release's readings: its quick-mode
    distances and step-test settling times (the values of the package defaults until 2026-12-16)."""
    study = paper.run_study(quick=True, progress=False, profile="v0")
    assert study["settings"] == {
        "friction_scaling": "peak",
        "turn_hand_wheel_deg": 90.0,
        "pedal_apply_time_s": 0.15,
        "ms_sigma_star": "explicit",
        "abs_config": "bosch_v0.yaml",
        "dt": 0.001,
        "cm_damping": 0.002,
        "profile": "v0",
    }
    t = paper.tables(study)
    d2 = {r["model"]: r["dry_m"] for r in t["table2"]}
    d4 = {r["model"]: r["dry_m"] for r in t["table4"]}
    ts = {r["model"]: r["settling_time_s"] for r in t["step_test"]}
    # the closed loop is not smooth in round-off (ABS threshold crossings): the analytic Magic
    # Formula partials of the speed work (modified string, contact mass) moved these two straight dry
    # stops by 0.04 m (26.06 -> 26.10, 26.02 -> 26.06 m, 0.15 %): within the closed-loop scatter
    # over step sizes (docs/convergence.md), so they are checked to 0.5 %
    assert d2 == pytest.approx(
        {"stretched_string": 26.16, "modified_string": 26.06, "contact_mass": 26.02}, rel=0.005
    )
    assert d4 == {"stretched_string": 31.09, "modified_string": 30.81, "contact_mass": 31.21}
    assert ts == {"stretched_string": 0.2605, "modified_string": 0.237, "contact_mass": 0.1362}


def test_v1_profile_reproduces_the_v1_plant():
    """`--profile v1` (and the env ids *-v1) keep the plant of 2026-12-16: the defaults with the
    contact mass's carcass damping at 0.002 s; its quick-mode tables are those defaults' values
    (the string models' are the current defaults' as well: they have no carcass damper)."""
    study = paper.run_study(quick=True, progress=False, profile="v1")
    assert study["settings"]["cm_damping"] == 0.002
    t = paper.tables(study)
    assert {r["model"]: r["dry_m"] for r in t["table2"]} == QUICK_T2_DRY_V1
    assert {r["model"]: r["dry_m"] for r in t["table4"]} == QUICK_T4_DRY_V1
    ts = {r["model"]: r["settling_time_s"] for r in t["step_test"]}
    assert ts == pytest.approx(QUICK_STEP_SETTLE_V1, rel=TOL_STEP)


@pytest.mark.parametrize("dt", [3e-4, -1.0, 0.02, "1ms"])
def test_study_step_size_is_validated(dt):
    from abs_gym.errors import ConfigError

    with pytest.raises(ConfigError, match="dt"):
        paper.run_study(quick=True, progress=False, dt=dt)


def test_cli_step_size(tmp_path):
    """--dt reaches every simulator of the study (dry straight, contact mass: 25.54 m at 1 ms,
    25.56 m at 0.5 ms) and the settings line. The closed loop is not smooth in
    round-off (ABS threshold crossings), so the value is checked to the convergence criterion,
    0.5 %, not to the last digit (the speed work's analytic contact-mass Jacobian changes round-off)."""
    import csv

    argv = ["--quick", "--out", str(tmp_path), "--no-progress", "--dt", "0.0005"]
    assert paper.main(argv) == 0
    assert "dt 0.5 ms" in (tmp_path / "tables.md").read_text().splitlines()[0]
    with open(tmp_path / "table2.csv") as fh:
        row = next(r for r in csv.DictReader(fh) if r["model"] == "contact_mass")
    assert float(row["dry_m"]) == pytest.approx(25.56, rel=0.005)


def test_profile_and_overrides_are_validated():
    from abs_gym.errors import ConfigError

    with pytest.raises(ConfigError, match="profile must be one of default, v1, v0"):
        paper.run_study(quick=True, progress=False, profile="fast")
    with pytest.raises(ConfigError, match="ms_sigma_star must be one of"):
        paper.run_study(quick=True, progress=False, ms_sigma_star="exact")


def test_cli_contact_mass_damping(tmp_path):
    """--cm-damping sets the contact mass's carcass damping (c = value x stiffness) and nothing
    else: the string models' distances and step test are unchanged, the contact mass's settling
    time rises with the -v1 plant's 0.002 s (full step test CM 0.139 s against 0.099 s with the
    default 0.0045 s, docs/paper.md), and the value is in the settings line."""
    import csv

    def rows(folder):
        with open(folder / "step_test.csv") as fh:
            st = {r["model"]: float(r["settling_time_s"]) for r in csv.DictReader(fh)}
        with open(folder / "table2.csv") as fh:
            d = {r["model"]: float(r["dry_m"]) for r in csv.DictReader(fh)}
        return st, d

    base, damped = tmp_path / "base", tmp_path / "damped"
    assert paper.main(["--quick", "--out", str(base), "--no-progress"]) == 0
    argv = ["--quick", "--out", str(damped), "--no-progress", "--cm-damping", "0.002"]
    assert paper.main(argv) == 0
    assert "contact-mass carcass damping 0.002 s" in (damped / "tables.md").read_text()
    (st0, d0), (st1, d1) = rows(base), rows(damped)
    for mo in ("stretched_string", "modified_string"):
        assert st1[mo] == st0[mo] and d1[mo] == d0[mo]
    assert st1["contact_mass"] > 1.1 * st0["contact_mass"]


@pytest.mark.parametrize("bad", [-0.001, float("nan"), float("inf")])
def test_contact_mass_damping_is_validated(bad):
    from abs_gym.errors import ConfigError

    with pytest.raises(ConfigError, match="cm_damping must be a finite number >= 0"):
        paper.study_simulators("curve", "kinematic", cm_damping=bad)


def test_speed_band_distances_of_a_constant_deceleration():
    """studies.ss_turn_penalty.band_distances: at a constant deceleration a the distance covered
    while the speed falls from hi to lo is (hi^2 - lo^2) / (2 a)."""
    from types import SimpleNamespace

    from studies.ss_turn_penalty import BANDS, band_distances

    a, v0, t_b, dt = 8.0, 19.0, 0.5, 1e-4
    t = np.arange(0.0, t_b + v0 / a, dt)
    v = np.where(t < t_b, v0, v0 - a * (t - t_b))
    d = band_distances(SimpleNamespace(traces={"t": t, "speed": v}), t_b)
    hi = [v0, *BANDS[1:-1]]
    want = [(h * h - lo * lo) / (2 * a) for h, lo in zip(hi, BANDS[1:], strict=True)]
    assert d == pytest.approx(want, abs=2 * v0 * dt)
