"""Reproduction of the study's results (paper section 5, Tables 2-4, Figs 5-18).

Command line::

    python -m abs_gym.paper [--out DIR] [--quick] [--no-figures] [--profile default|v1|v0]
                            [--friction-scaling peak|curve|curve_file_sigma|curve^K]
                            [--turn-hand-wheel DEG] [--pedal-apply-time SECONDS]
                            [--ms-sigma-star explicit|implicit|kinematic] [--abs-config YAML]
                            [--dt SECONDS] [--cm-damping SECONDS]

For each tyre model (stretched string, modified string, contact mass) x surface (dry, wet,
snow) it runs, with the default car, tyre, brakes and the Bosch ABS of
``configs/abs/bosch.yaml`` (one parameter set for everything, as in the paper):

* ``straight`` (section 5.1): ABS braking from 70 km/h -> Table 2 (braking distance);
* ``turn`` (section 5.2): ABS braking in the left turn -> Table 4 (braking distance) and, on
  dry, Table 3 (average brake force per wheel);
* the same two manoeuvres without ABS (caliper pressure follows the master cylinder; the
  wheels lock) -> ABS versus no ABS: distance, lateral deviation, heading change;
* ``step_pressure`` (section 5.3, open loop, 34 km/h, dry) -> the decay of the longitudinal
  force oscillation after each pressure pulse, per tyre model (Fig. 18).

Definitions of the reported quantities (all counted from the scenario's brake application):

* braking distance: path length from ``t_brake`` until the speed falls below 0.1 m/s
  (:mod:`abs_gym.sim.metrics`);
* average brake force of a wheel (Table 3): the time average of ``-F_x`` (wheel x axis,
  positive when braking) over the braking phase ``[t_brake, stop]``;
* relative difference: ``(ours - paper) / paper``;
* low-speed oscillation (Figs 5, 7, 9, 11): per front wheel, the number of *positive-slip
  excursions*, upward crossings of the kinematic slip ``kappa = +0.01`` (the wheel momentarily
  faster than the ground by more than 1 %, i.e. slip momentarily positive) while the vehicle
  speed lies between 2 and 5 m/s; the table gives the larger of FL and FR, the largest
  positive slip reached there, and the wheel-speed fluctuation about the vehicle speed: the
  standard deviation of ``U_w - r_e omega`` [m/s] in the same window;
* step test (Fig. 18), front-left wheel, for each pressure step k (pulse from ``t_k`` to
  ``t_k + t_pulse``, next step at ``t_k + T``): ``F_ref`` = mean ``-F_x`` over the last 100 ms
  before the next step, ``e(t) = |-F_x(t) - F_ref|`` after the pulse ends, ``e_0 = max e``;
  *settling time* = the last time ``e > 0.1 e_0`` minus the end of the pulse (10 % band), and
  *decay ratio* = the second largest local maximum of ``e`` over ``e_0`` (a first-order-like
  response gives a small ratio, a lightly damped oscillation one near 1). The tables give the
  mean over the steps;
* lateral deviation: the largest distance from the intended path (the circle of the yaw
  curvature at the brake point, :mod:`abs_gym.sim.metrics`), heading change ``psi(stop) -
  psi(t_brake)`` (negative = to the left).

``--quick`` (for CI, ~1 min after compilation): dry only, all three tyre models, straight and
turn with ABS, the turn without ABS, and a 4-step pressure test; no figures unless asked for
with ``--figures``. The full run writes the figures; :func:`run_study` is the Python API.

Outputs in ``DIR`` (default ``out/paper``): ``table2.{csv,md}``, ``table3.{csv,md}``,
``table4.{csv,md}``, ``abs_vs_no_abs.{csv,md}``, ``step_test.{csv,md}``,
``findings.{csv,md}``, ``tables.md`` (all of them), and the figures ``fig_straight_<surface>.png``
(Figs 5-10), ``fig_turn_<model>_dry.png`` (Figs 11-16), ``fig_paths.png`` (Fig. 17),
``fig_step.png`` (Fig. 18).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
from pathlib import Path

import numpy as np

from abs_gym.errors import ConfigError
from abs_gym.params.surface import (
    DEFAULT_FRICTION_SCALING,
    FRICTION_SCALINGS,
    check_friction_scaling,
)
from abs_gym.params.transient import DAMP_RESIDUAL_V1
from abs_gym.sim.controllers import BoschAbs
from abs_gym.sim.scenarios import (
    PEDAL_APPLY_TIME,
    TURN_HAND_WHEEL_DEG,
    braking_scenarios,
    step_pressure,
)
from abs_gym.sim.simulator import DEFAULT_DT, Simulator, check_ecu_period

MODELS = ("stretched_string", "modified_string", "contact_mass")
MODEL_LABEL = {
    "stretched_string": "Stretched string",
    "modified_string": "Modified stretched string",
    "contact_mass": "Contact mass",
}
SURFACES = ("dry", "wet", "snow")
WHEELS = ("FL", "FR", "RL", "RR")

# The paper's values (Tables 2-4), [m] and [N].
PAPER_TABLE2 = {
    "stretched_string": (25.82, 41.33, 82.83),
    "modified_string": (25.21, 40.16, 82.46),
    "contact_mass": (25.29, 40.26, 82.27),
}
PAPER_TABLE4 = {
    "stretched_string": (29.44, 49.12, 96.65),
    "modified_string": (25.5, 42.86, 89.01),
    "contact_mass": (25.55, 42.87, 88.87),
}
PAPER_TABLE3 = {
    "stretched_string": (2910.0, 3808.0, 1808.0, 1806.0),
    "modified_string": (3255.0, 4801.0, 1693.0, 1669.0),
    "contact_mass": (3281.0, 4762.0, 1678.0, 1656.0),
}

V_OSC = (2.0, 5.0)  # speed window of the low-speed oscillation count [m/s]
KAPPA_POS = 0.01  # positive-slip excursion threshold
STEP_SETTLE_BAND = 0.1  # settling band, fraction of the first deviation
STEP_REF_WINDOW = 0.1  # [s] window for the settled force level before the next step
STEP_WHEEL = 0  # FL


# ---- measures --------------------------------------------------------------------------------


def low_speed_oscillation(traces: dict, t_brake: float) -> dict:
    """Positive-slip excursions of the front wheels at low speed (module docstring)."""
    t = traces["t"]
    sel = (t >= t_brake) & (traces["speed"] > V_OSC[0]) & (traces["speed"] < V_OSC[1])
    counts = []
    kmax = []
    fluct = []
    for w in (0, 1):
        k = traces["kappa"][sel, w]
        if k.size < 2:
            counts.append(0)
            kmax.append(0.0)
            continue
        up = (k[1:] > KAPPA_POS) & (k[:-1] <= KAPPA_POS)
        # only crossings inside one contiguous window (the mask can have gaps)
        idx = np.nonzero(sel)[0]
        contiguous = np.diff(idx) == 1
        counts.append(int(np.sum(up & contiguous)))
        kmax.append(float(np.max(k)))
        if "uw" in traces and "wheel_speed" in traces:
            dv = traces["uw"][sel, w] - traces["wheel_speed"][sel, w]
            fluct.append(float(np.std(dv)))
    return {
        "pos_slip_excursions": max(counts),
        "max_pos_slip": max(kmax),
        "speed_fluctuation": max(fluct) if fluct else math.nan,
    }


def step_decay(traces: dict, n_steps: int, t_pulse: float, period: float, t0: float):
    """(mean settling time [s], mean decay ratio, per-step lists) of the step test."""
    t = traces["t"]
    f = -traces["fx"][:, STEP_WHEEL]
    settle, ratio = [], []
    for k in range(n_steps):
        tk = t0 + k * period
        a = tk + t_pulse
        b = tk + period
        if b > t[-1] or traces["speed"][np.searchsorted(t, b) - 1] < 1.0:
            break
        ref = (t >= b - STEP_REF_WINDOW) & (t < b)
        f_ref = float(np.mean(f[ref]))
        win = (t >= a) & (t < b)
        tw = t[win]
        e = np.abs(f[win] - f_ref)
        e0 = float(np.max(e))
        if e0 <= 0.0:
            continue
        above = np.nonzero(e > STEP_SETTLE_BAND * e0)[0]
        settle.append(float(tw[above[-1]] - a) if above.size else 0.0)
        # local maxima of e after the first maximum
        i0 = int(np.argmax(e))
        rest = e[i0 + 1 :]
        if rest.size > 2:
            pk = np.nonzero((rest[1:-1] > rest[:-2]) & (rest[1:-1] >= rest[2:]))[0] + 1
            ratio.append(float(np.max(rest[pk]) / e0) if pk.size else 0.0)
        else:
            ratio.append(0.0)
    return (
        float(np.mean(settle)) if settle else math.nan,
        float(np.mean(ratio)) if ratio else math.nan,
        settle,
        ratio,
    )


# ---- the study -------------------------------------------------------------------------------


def _cases(quick: bool):
    surfaces = ("dry",) if quick else SURFACES
    cases = []
    for scen in ("straight", "turn"):
        for su in surfaces:
            for mo in MODELS:
                cases.append((scen, mo, su, True))
    no_abs_scen = ("turn",) if quick else ("straight", "turn")
    for scen in no_abs_scen:
        for su in surfaces:
            for mo in MODELS:
                cases.append((scen, mo, su, False))
    return cases


def _default_sigma_star() -> str:
    from abs_gym.params.transient import default_transient

    return default_transient().sigma_star


def _default_cm_damping() -> float:
    from abs_gym.params.transient import default_transient

    return float(default_transient().damp_residual)


_DEFAULT_PROFILE = {
    "friction_scaling": DEFAULT_FRICTION_SCALING,
    "turn_hand_wheel_deg": TURN_HAND_WHEEL_DEG,
    "pedal_apply_time_s": PEDAL_APPLY_TIME,
    "ms_sigma_star": _default_sigma_star(),
    "abs_config": "bosch.yaml",
    "dt": DEFAULT_DT,
    "cm_damping": _default_cm_damping(),
}

PROFILES = {
    "default": _DEFAULT_PROFILE,
    "v1": {**_DEFAULT_PROFILE, "cm_damping": DAMP_RESIDUAL_V1},
    "v0": {
        "friction_scaling": "peak",
        "turn_hand_wheel_deg": 90.0,
        "pedal_apply_time_s": 0.15,
        "ms_sigma_star": "explicit",
        "abs_config": "bosch_v0.yaml",
        "dt": DEFAULT_DT,
        "cm_damping": DAMP_RESIDUAL_V1,
    },
}
"""Settings of the reproduction. ``default``: the package defaults, the paper's system as best
read (docs/paper.md, "The plant"; env ``-v2``). ``v1``: the defaults of 2026-12-16 (env ``-v1``:
the contact mass's carcass damping 0.002 s instead of 0.0045 s). ``v0``: the first release's
defaults (the literal readings: "peak" friction scaling, the paper's 90 deg hand-wheel, sigma* at
the linear string's slip, configs/abs/bosch_v0.yaml with the fastest-wheel speed estimate), kept
reproducible."""


def study_scenarios(turn_hand_wheel_deg: float, pedal_apply_time_s: float) -> dict:
    """``{"straight": Scenario, "turn": Scenario}`` of the study: the turn at
    ``turn_hand_wheel_deg`` [deg] counter-clockwise, the driver's pressure ramp in
    ``pedal_apply_time_s`` [s] (:func:`abs_gym.sim.scenarios.braking_scenarios`, validated)."""
    return braking_scenarios(turn_hand_wheel_deg, pedal_apply_time_s)


def _abs_params(abs_config):
    from abs_gym._paths import config_path
    from abs_gym.params.abs import BoschAbsParams

    if isinstance(abs_config, BoschAbsParams):
        return abs_config
    p = Path(str(abs_config))
    if not p.is_file():
        p = config_path("abs", str(abs_config))
    return BoschAbsParams.from_yaml(p)


def friction_scaling_arg(text: str) -> str:
    """argparse ``type`` of a friction scaling (:func:`abs_gym.params.surface.check_friction_scaling`;
    the error names the valid ones)."""
    try:
        return check_friction_scaling(text)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def study_simulators(
    friction_scaling: str = DEFAULT_FRICTION_SCALING,
    ms_sigma_star: str = "explicit",
    dt: float = DEFAULT_DT,
    cm_damping: float | None = None,
) -> dict:
    """``{(surface, model): Simulator}`` of the study with the default car, brakes and
    transient parameters, the friction scaling ``friction_scaling``
    (:data:`abs_gym.params.surface.FRICTION_SCALINGS`, applied per wheel inside the kernels), the
    modified string's ``sigma_star``, the physics step ``dt`` [s] and, when given, the carcass
    damping of the contact mass ``cm_damping`` (``TransientParams.damp_residual`` [s], c = value x
    carcass stiffness; only the contact mass has a carcass damper); settings equal to the
    defaults share one Simulator."""
    from abs_gym.params.transient import SIGMA_STAR_MODES, default_transient

    check_friction_scaling(friction_scaling)
    if ms_sigma_star not in SIGMA_STAR_MODES:
        raise ConfigError(
            f"ms_sigma_star must be one of {', '.join(SIGMA_STAR_MODES)}, got {ms_sigma_star!r}"
        )
    tr = None  # the default transient parameters
    if cm_damping is not None:
        if not (math.isfinite(cm_damping) and cm_damping >= 0.0):
            raise ConfigError(f"cm_damping must be a finite number >= 0 [s], got {cm_damping!r}")
        tr = dataclasses.replace(default_transient(), damp_residual=float(cm_damping))
    sim = Simulator(transient=tr, dt=dt, friction_scaling=friction_scaling)
    ms_tr = dataclasses.replace(sim.transient, sigma_star=ms_sigma_star)
    ms_sim = sim
    if ms_tr != sim.transient:
        ms_sim = Simulator(vehicle=sim.vehicle, tyre=sim.tyre, transient=ms_tr, brakes=sim.brakes,
                           dt=dt, friction_scaling=friction_scaling)  # fmt: skip
    return {
        (su, mo): ms_sim if mo == "modified_string" else sim for su in SURFACES for mo in MODELS
    }


def run_study(
    quick: bool = False,
    progress: bool = True,
    keep_traces: bool = True,
    friction_scaling: str | None = None,
    turn_hand_wheel_deg: float | None = None,
    ms_sigma_star: str | None = None,
    abs_config=None,
    profile: str = "default",
    dt: float | None = None,
    pedal_apply_time_s: float | None = None,
    cm_damping: float | None = None,
) -> dict:
    """Run the study; returns ``{"runs": {(scenario, model, surface, abs): Result}, "step":
    {model: Result}, "step_setup": dict, "quick": bool, "settings": dict}``.

    ``profile``: ``"default"`` (the package defaults) or ``"v0"`` (the first release's,
    :data:`PROFILES`); the other arguments, when given, override the profile's value:
    ``friction_scaling``: :data:`abs_gym.params.surface.FRICTION_SCALINGS` (module docstring
    there).
    ``turn_hand_wheel_deg``: hand-wheel angle of the turn (counter-clockwise; the paper's 90 deg
    puts our car at 0.75 g, a milder angle approaches the paper's turn).
    ``pedal_apply_time_s``: the driver's master-pressure ramp to 120 bar [s].
    ``ms_sigma_star``: ``TransientParams.sigma_star`` of the modified string.
    ``abs_config``: the Bosch ABS parameters (a file name in ``configs/abs/``, a path or a
    ``BoschAbsParams``).
    ``dt``: the physics step [s] (default :data:`abs_gym.sim.simulator.DEFAULT_DT`; the ABS ECU
    period must be a whole multiple of it).
    ``cm_damping``: the contact mass's carcass damping, ``TransientParams.damp_residual`` [s]
    (c = value x carcass stiffness; docs/paper.md, "The step test and the carcass damping")."""
    from tqdm import tqdm

    if profile not in PROFILES:
        raise ConfigError(f"profile must be one of {', '.join(PROFILES)}, got {profile!r}")
    st = dict(PROFILES[profile])
    for k, v in (("friction_scaling", friction_scaling), ("turn_hand_wheel_deg",
                 turn_hand_wheel_deg), ("ms_sigma_star", ms_sigma_star),
                 ("abs_config", abs_config), ("dt", dt),
                 ("pedal_apply_time_s", pedal_apply_time_s), ("cm_damping", cm_damping)):  # fmt: skip
        if v is not None:
            st[k] = v
    cm = None if st["cm_damping"] == _DEFAULT_PROFILE["cm_damping"] else float(st["cm_damping"])
    sims = study_simulators(st["friction_scaling"], st["ms_sigma_star"], st["dt"], cm)
    scens = study_scenarios(st["turn_hand_wheel_deg"], st["pedal_apply_time_s"])
    ctrl = BoschAbs(_abs_params(st["abs_config"]))
    check_ecu_period(np.asarray(ctrl.packed, dtype=np.float64), st["dt"])
    cases = _cases(quick)
    n_steps = 4 if quick else 12
    step_kw = dict(n_steps=n_steps, t_max=1.5 + 0.5 * n_steps + 0.2)
    total = len(cases) + len(MODELS)
    runs: dict = {}
    steps: dict = {}
    bar = tqdm(total=total, desc="paper", unit="run", disable=not progress)
    for scen, mo, su, abs_on in cases:
        bar.set_postfix_str(f"{scen} {mo} {su} {'ABS' if abs_on else 'no ABS'}")
        res = sims[su, mo].run(scens[scen], mo, su, ctrl if abs_on else None)
        if not keep_traces and not (scen == "turn" and su == "dry"):
            res.traces = {}
        runs[(scen, mo, su, abs_on)] = res
        bar.update()
    scen_step = step_pressure(**step_kw)
    for mo in MODELS:
        bar.set_postfix_str(f"step_pressure {mo}")
        steps[mo] = sims["dry", mo].run(scen_step, mo, "dry", None)
        bar.update()
    bar.close()
    import inspect

    d = {k: v.default for k, v in inspect.signature(step_pressure).parameters.items()}
    d.update(step_kw)
    st["turn_hand_wheel_deg"] = float(st["turn_hand_wheel_deg"])
    if not isinstance(st["abs_config"], (str, Path)):
        st["abs_config"] = "BoschAbsParams(...)"
    st["profile"] = profile
    return {"runs": runs, "step": steps, "step_setup": d, "quick": quick, "settings": st}


def _rel(ours: float, ref: float) -> float:
    return (ours - ref) / ref


def tables(study: dict) -> dict:
    """The result tables as lists of row dicts (keys = CSV columns)."""
    runs = study["runs"]
    surfaces = [s for s in SURFACES if ("straight", MODELS[0], s, True) in runs]
    out: dict = {}
    for name, scen, paper in (
        ("table2", "straight", PAPER_TABLE2),
        ("table4", "turn", PAPER_TABLE4),
    ):
        rows = []
        for mo in MODELS:
            row = {"model": mo}
            for su in surfaces:
                j = SURFACES.index(su)
                d = runs[(scen, mo, su, True)].metrics["braking_distance_m"]
                row[f"{su}_m"] = round(d, 2)
                row[f"{su}_paper_m"] = paper[mo][j]
                row[f"{su}_rel"] = round(_rel(d, paper[mo][j]), 4)
            rows.append(row)
        out[name] = rows
    rows = []
    for mo in MODELS:
        m = runs[("turn", mo, "dry", True)].metrics
        f = [m[f"avg_brake_force_{w}_N"] for w in WHEELS]
        tot = sum(f)
        ptot = sum(PAPER_TABLE3[mo])
        row = {"model": mo}
        for w, fw, pw in zip(WHEELS, f, PAPER_TABLE3[mo], strict=True):
            row[f"{w}_N"] = round(fw, 1)
            row[f"{w}_paper_N"] = pw
            row[f"{w}_rel"] = round(_rel(fw, pw), 4)
            row[f"{w}_share"] = round(fw / tot, 4)
            row[f"{w}_paper_share"] = round(pw / ptot, 4)
        rows.append(row)
    out["table3"] = rows
    rows = []
    for scen in ("straight", "turn"):
        for su in surfaces:
            for mo in MODELS:
                if (scen, mo, su, False) not in runs:
                    continue
                a = runs[(scen, mo, su, True)].metrics
                n = runs[(scen, mo, su, False)].metrics
                rows.append(
                    {
                        "scenario": scen,
                        "surface": su,
                        "model": mo,
                        "abs_distance_m": round(a["braking_distance_m"], 2),
                        "no_abs_distance_m": round(n["braking_distance_m"], 2),
                        "abs_max_lat_dev_m": round(a["max_lateral_deviation_m"], 2),
                        "no_abs_max_lat_dev_m": round(n["max_lateral_deviation_m"], 2),
                        "abs_heading_change_deg": round(math.degrees(a["heading_change_rad"]), 1),
                        "no_abs_heading_change_deg": round(
                            math.degrees(n["heading_change_rad"]), 1
                        ),
                    }
                )
    out["abs_vs_no_abs"] = rows
    st = study["step_setup"]
    t0 = st["t_steps"]
    rows = []
    for mo in MODELS:
        r = study["step"][mo]
        ts, ratio, s_list, _ = step_decay(
            r.traces, st["n_steps"], st["t_pulse"], st["step_period"], t0
        )
        rows.append(
            {
                "model": mo,
                "settling_time_s": round(ts, 4),
                "decay_ratio": round(ratio, 4),
                "steps_evaluated": len(s_list),
            }
        )
    out["step_test"] = rows
    rows = []
    for scen in ("straight", "turn"):
        for su in surfaces:
            for mo in MODELS:
                res = runs[(scen, mo, su, True)]
                if not res.traces:
                    continue
                osc = low_speed_oscillation(res.traces, res.scenario.t_brake)
                rows.append(
                    {
                        "scenario": scen,
                        "surface": su,
                        "model": mo,
                        "pos_slip_excursions_2_5mps": osc["pos_slip_excursions"],
                        "max_pos_slip_2_5mps": round(osc["max_pos_slip"], 4),
                        "wheel_speed_fluct_2_5mps": round(osc["speed_fluctuation"], 4),
                        "stopping_time_s": round(res.metrics["stopping_time_s"], 3),
                    }
                )
    out["low_speed_oscillation"] = rows
    out["findings"] = findings(out, surfaces)
    return out


def findings(t: dict, surfaces) -> list:
    """The study's qualitative findings, each with our number and whether it holds."""
    rows = []
    t2 = {r["model"]: r for r in t["table2"]}
    t4 = {r["model"]: r for r in t["table4"]}
    for su in surfaces:
        d4 = {mo: t4[mo][f"{su}_m"] for mo in MODELS}
        others = max(d4["modified_string"], d4["contact_mass"])
        margin = d4["stretched_string"] / others - 1.0
        rows.append(
            {
                "finding": f"turn {su}: stretched string brakes longest (paper: "
                f"{PAPER_TABLE4['stretched_string'][SURFACES.index(su)] / max(PAPER_TABLE4['modified_string'][SURFACES.index(su)], PAPER_TABLE4['contact_mass'][SURFACES.index(su)]) - 1:+.1%})",  # noqa: E501
                "value": round(margin, 4),
                "holds": bool(margin > 0.02),
            }
        )
        ms_cm = abs(d4["modified_string"] / d4["contact_mass"] - 1.0)
        rows.append(
            {
                "finding": f"turn {su}: modified string and contact mass within 2 %",
                "value": round(ms_cm, 4),
                "holds": bool(ms_cm < 0.02),
            }
        )
        d2 = [t2[mo][f"{su}_m"] for mo in MODELS]
        spread = max(d2) / min(d2) - 1.0
        rows.append(
            {
                "finding": f"straight {su}: models within 5 %",
                "value": round(spread, 4),
                "holds": bool(spread < 0.05),
            }
        )
    t3 = {r["model"]: r for r in t["table3"]}
    ok_outer = all(t3[mo]["FR_N"] > t3[mo]["FL_N"] for mo in MODELS)
    rows.append(
        {
            "finding": "Table 3: outer front (FR) > inner front (FL), every model",
            "value": round(min(t3[mo]["FR_N"] - t3[mo]["FL_N"] for mo in MODELS), 1),
            "holds": bool(ok_outer),
        }
    )
    ok_rear = all(
        max(t3[mo]["RL_N"], t3[mo]["RR_N"]) < min(t3[mo]["FL_N"], t3[mo]["FR_N"]) for mo in MODELS
    )
    rows.append(
        {
            "finding": "Table 3: rears < fronts, every model",
            "value": round(
                min(
                    min(t3[mo]["FL_N"], t3[mo]["FR_N"]) - max(t3[mo]["RL_N"], t3[mo]["RR_N"])
                    for mo in MODELS
                ),
                1,
            ),
            "holds": bool(ok_rear),
        }
    )
    ss_front = t3["stretched_string"]["FL_N"] + t3["stretched_string"]["FR_N"]
    other_front = min(t3[mo]["FL_N"] + t3[mo]["FR_N"] for mo in MODELS[1:])
    rows.append(
        {
            "finding": "Table 3: stretched string lowest front brake force (FL + FR)",
            "value": round(ss_front - other_front, 1),
            "holds": bool(ss_front < other_front),
        }
    )
    st = {r["model"]: r for r in t["step_test"]}
    order = (
        st["contact_mass"]["settling_time_s"]
        < st["modified_string"]["settling_time_s"]
        < (st["stretched_string"]["settling_time_s"])
    )
    rows.append(
        {
            "finding": "step test: settling time contact mass < modified string < stretched string",
            "value": "SS/MS/CM " + "/".join(f"{st[mo]['settling_time_s']:.3f}" for mo in MODELS),
            "holds": bool(order),
        }
    )
    order_r = (
        st["contact_mass"]["decay_ratio"]
        < st["modified_string"]["decay_ratio"]
        < (st["stretched_string"]["decay_ratio"])
    )
    rows.append(
        {
            "finding": "step test: decay ratio contact mass < modified string < stretched string",
            "value": "SS/MS/CM " + "/".join(f"{st[mo]['decay_ratio']:.3f}" for mo in MODELS),
            "holds": bool(order_r),
        }
    )
    osc = t["low_speed_oscillation"]
    for su in surfaces:
        sel = {r["model"]: r for r in osc if r["scenario"] == "straight" and r["surface"] == su}
        if len(sel) < 3:
            continue
        for key, what, fmt, versus in (
            ("pos_slip_excursions_2_5mps", "low-speed positive-slip excursions", "{}", "others"),
            ("max_pos_slip_2_5mps", "largest positive slip at 2-5 m/s", "{:.3f}", "contact mass"),
            ("wheel_speed_fluct_2_5mps", "wheel-speed fluctuation about the vehicle speed at "
             "2-5 m/s (std, m/s)", "{:.3f}", "contact mass"),
        ):  # fmt: skip
            ss = sel["stretched_string"][key]
            if versus == "others":
                ref = max(sel[mo][key] for mo in MODELS[1:])
            else:
                ref = sel["contact_mass"][key]
            rows.append(
                {
                    "finding": f"straight {su}: {what}, stretched string > {versus}",
                    "value": "SS/MS/CM " + "/".join(fmt.format(sel[mo][key]) for mo in MODELS),
                    "holds": bool(ss > ref),
                }
            )
    for r in t["abs_vs_no_abs"]:
        if r["scenario"] != "turn":
            continue
        rows.append(
            {
                "finding": f"turn {r['surface']} {r['model']}: ABS keeps the car steerable "
                "(heading change with ABS larger than without)",
                "value": f"ABS {r['abs_heading_change_deg']} / no ABS {r['no_abs_heading_change_deg']} deg",
                "holds": bool(
                    abs(r["abs_heading_change_deg"]) > abs(r["no_abs_heading_change_deg"])
                ),
            }
        )
        rows.append(
            {
                "finding": f"turn {r['surface']} {r['model']}: ABS keeps the car on its path "
                "(max lateral deviation from the brake-point circle with ABS < half of without)",
                "value": f"ABS {r['abs_max_lat_dev_m']} / no ABS {r['no_abs_max_lat_dev_m']} m",
                "holds": bool(r["abs_max_lat_dev_m"] < 0.5 * r["no_abs_max_lat_dev_m"]),
            }
        )
    return rows


# ---- output ----------------------------------------------------------------------------------


def _write_csv(path: Path, rows: list) -> None:
    if not rows:
        return
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def _fmt(v) -> str:
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return f"{v:.4g}" if abs(v) < 1e4 else f"{v:.0f}"
    return str(v)


def _md_table(rows: list, rel_pct: bool = True) -> str:
    if not rows:
        return "(no rows)\n"
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for r in rows:
        cells = []
        for k in keys:
            v = r[k]
            if rel_pct and k.endswith("_rel") and isinstance(v, float):
                cells.append(f"{100 * v:+.1f} %")
            else:
                cells.append(_fmt(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


TITLES = {
    "table2": "Table 2: braking distance, straight line, 70 km/h, ABS [m]",
    "table4": "Table 4: braking distance while cornering, 70 km/h, ABS [m]",
    "table3": "Table 3: average brake force per wheel, cornering, dry, ABS [N] "
    "(time average of -Fx over the braking phase; share = fraction of the four-wheel sum)",
    "abs_vs_no_abs": "ABS versus no ABS (locked wheels)",
    "step_test": "Step-pressure test, 34 km/h, dry, front-left longitudinal force: mean "
    "settling time (10 % band) and decay ratio after each pulse",
    "low_speed_oscillation": "Low-speed oscillation: positive-slip excursions (kappa > +0.01) of "
    "the front wheels at 2-5 m/s",
    "findings": "The study's findings",
}


def write_tables(tabs: dict, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    parts = []
    for name, rows in tabs.items():
        _write_csv(out / f"{name}.csv", rows)
        md = f"### {TITLES.get(name, name)}\n\n" + _md_table(rows)
        (out / f"{name}.md").write_text(md)
        parts.append(md)
    (out / "tables.md").write_text("\n".join(parts))


# ---- figures ---------------------------------------------------------------------------------


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _after(res, pad=0.2):
    t = res.traces["t"]
    return t >= res.scenario.t_brake - pad


def fig_straight(study: dict, surface: str, path: Path) -> None:
    """Figs 5-10: front wheel of each model: speeds, slip, pressure, longitudinal force."""
    plt = _plt()
    fig, ax = plt.subplots(4, 3, figsize=(12, 9), sharex="col")
    for j, mo in enumerate(MODELS):
        r = study["runs"][("straight", mo, surface, True)]
        tr = r.traces
        s = _after(r)
        t = tr["t"][s]
        ax[0, j].plot(t, tr["wheel_speed"][s, 0], lw=0.8, label="wheel (FL)")
        ax[0, j].plot(t, tr["uw"][s, 0], "k--", lw=0.8, label="vehicle at wheel")
        ax[1, j].plot(t, tr["kappa"][s, 0], lw=0.8)
        ax[2, j].plot(t, tr["p_caliper"][s, 0] / 1e5, lw=0.8, label="FL")
        ax[2, j].plot(t, tr["p_caliper"][s, 2] / 1e5, lw=0.8, label="rear")
        ax[3, j].plot(t, tr["fx"][s, 0], lw=0.8)
        ax[0, j].set_title(f"{MODEL_LABEL[mo]}: {r.metrics['braking_distance_m']:.1f} m")
        ax[1, j].set_ylim(-0.6, 0.3)
        ax[3, j].set_xlabel("t [s]")
    ax[0, 0].set_ylabel("speed [m/s]")
    ax[1, 0].set_ylabel("slip kappa [-]")
    ax[2, 0].set_ylabel("pressure [bar]")
    ax[3, 0].set_ylabel("Fx FL [N]")
    ax[0, 0].legend(fontsize=7)
    ax[2, 0].legend(fontsize=7)
    for a in ax.flat:
        a.grid(alpha=0.3)
    fig.suptitle(f"Straight-line ABS braking from 70 km/h, {surface} (paper Figs 5-10 style)")
    fig.tight_layout()
    fig.savefig(path, dpi=60)
    plt.close(fig)


def fig_turn(study: dict, model: str, surface: str, path: Path) -> None:
    """Figs 11-16: four wheels in the turn: speed, slip, pressure, Fx, lateral slip, Fy."""
    plt = _plt()
    r = study["runs"][("turn", model, surface, True)]
    tr = r.traces
    s = _after(r)
    t = tr["t"][s]
    fig, ax = plt.subplots(3, 2, figsize=(12, 9), sharex=True)
    for w, name in enumerate(WHEELS):
        ax[0, 0].plot(t, tr["wheel_speed"][s, w], lw=0.7, label=name)
        ax[1, 0].plot(t, tr["kappa"][s, w], lw=0.7, label=name)
        ax[2, 0].plot(t, tr["fx"][s, w], lw=0.7, label=name)
        ax[1, 1].plot(t, np.degrees(tr["alpha"][s, w]), lw=0.7, label=name)
        ax[2, 1].plot(t, tr["fy"][s, w], lw=0.7, label=name)
        if w < 3:
            ax[0, 1].plot(t, tr["p_caliper"][s, w] / 1e5, lw=0.7, label=name if w < 2 else "rear")
    ax[0, 0].plot(t, tr["speed"][s], "k--", lw=0.8, label="vehicle")
    ax[0, 1].plot(t, tr["p_master"][s] / 1e5, "k:", lw=0.8, label="master")
    ax[0, 0].set_ylabel("speed [m/s]")
    ax[1, 0].set_ylabel("slip kappa [-]")
    ax[1, 0].set_ylim(-0.6, 0.3)
    ax[2, 0].set_ylabel("Fx (ISO-W) [N]")
    ax[0, 1].set_ylabel("pressure [bar]")
    ax[1, 1].set_ylabel("slip angle [deg]")
    ax[2, 1].set_ylabel("Fy (ISO-W, left +) [N]")
    for a in ax.flat:
        a.grid(alpha=0.3)
        a.legend(fontsize=6, loc="upper right")
    ax[2, 0].set_xlabel("t [s]")
    ax[2, 1].set_xlabel("t [s]")
    fig.suptitle(
        f"ABS braking in the left turn, {MODEL_LABEL[model]}, {surface}: "
        f"{r.metrics['braking_distance_m']:.1f} m (paper Figs 11-16 style)"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=60)
    plt.close(fig)


def fig_paths(study: dict, path: Path) -> None:
    """Fig. 17: vehicle paths in the turn, ABS (three models) and no ABS, per surface."""
    plt = _plt()
    surfaces = [s for s in SURFACES if ("turn", MODELS[0], s, True) in study["runs"]]
    fig, ax = plt.subplots(1, len(surfaces), figsize=(4.5 * len(surfaces), 4.5), squeeze=False)
    for j, su in enumerate(surfaces):
        a = ax[0, j]
        for mo in MODELS:
            tr = study["runs"][("turn", mo, su, True)].traces
            a.plot(tr["Y"], tr["X"], lw=1.0, label=f"{MODEL_LABEL[mo]}, ABS")
        key = ("turn", "contact_mass", su, False)
        if key in study["runs"] and study["runs"][key].traces:
            tr = study["runs"][key].traces
            a.plot(tr["Y"], tr["X"], "k--", lw=0.8, label="contact mass, no ABS")
        a.set_xlabel("Y [m] (right +)")
        a.set_ylabel("X [m]")
        a.set_aspect("equal", adjustable="datalim")
        a.set_title(f"turn, {su}")
        a.grid(alpha=0.3)
        a.legend(fontsize=6)
    fig.suptitle("Vehicle paths, ABS braking while cornering from 70 km/h (paper Fig. 17 style)")
    fig.tight_layout()
    fig.savefig(path, dpi=60)
    plt.close(fig)


def fig_step(study: dict, path: Path) -> None:
    """Fig. 18: step pressure input and the longitudinal force of each model."""
    plt = _plt()
    fig, ax = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    r0 = study["step"][MODELS[0]]
    ax[0].plot(r0.traces["t"], r0.traces["p_caliper"][:, 0] / 1e5, label="caliper FL")
    ax[0].plot(r0.traces["t"], r0.traces["p_master"] / 1e5, "k:", label="master")
    ax[0].set_ylabel("pressure [bar]")
    ax[0].legend(fontsize=7)
    for j, mo in enumerate(MODELS):
        tr = study["step"][mo].traces
        ax[j + 1].plot(tr["t"], -tr["fx"][:, 0], lw=0.8)
        ax[j + 1].set_ylabel("-Fx FL [N]")
        ax[j + 1].set_title(MODEL_LABEL[mo], fontsize=9)
    for a in ax:
        a.grid(alpha=0.3)
    ax[-1].set_xlabel("t [s]")
    fig.suptitle("Step brake pressure, 34 km/h, dry, straight (paper Fig. 18 style)")
    fig.tight_layout()
    fig.savefig(path, dpi=60)
    plt.close(fig)


def write_figures(study: dict, out: Path) -> list:
    out.mkdir(parents=True, exist_ok=True)
    files = []
    surfaces = [s for s in SURFACES if ("straight", MODELS[0], s, True) in study["runs"]]
    for su in surfaces:
        p = out / f"fig_straight_{su}.png"
        fig_straight(study, su, p)
        files.append(p)
    for mo in MODELS:
        p = out / f"fig_turn_{mo}_dry.png"
        fig_turn(study, mo, "dry", p)
        files.append(p)
    p = out / "fig_paths.png"
    fig_paths(study, p)
    files.append(p)
    p = out / "fig_step.png"
    fig_step(study, p)
    files.append(p)
    return files


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m abs_gym.paper", description=__doc__.split("\n\n")[0]
    )
    ap.add_argument("--out", default="out/paper", help="output folder (default out/paper)")
    ap.add_argument(
        "--quick",
        action="store_true",
        help="reduced set for CI: dry only, straight + turn with ABS, turn without ABS, "
        "4-step pressure test, no figures unless --figures",
    )
    ap.add_argument("--figures", action="store_true", help="write figures in quick mode too")
    ap.add_argument("--no-figures", action="store_true", help="tables only")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument(
        "--profile",
        choices=tuple(PROFILES),
        default="default",
        help="'default' (the package defaults, docs/paper.md 'The plant'; env -v2), 'v1' (the "
        "defaults of env -v1: contact-mass carcass damping 0.002 s) or 'v0' (the first "
        "release's: peak friction scaling, 90 deg turn, explicit sigma*, configs/abs/"
        "bosch_v0.yaml); the options below override single settings of the profile",
    )
    ap.add_argument(
        "--friction-scaling",
        type=friction_scaling_arg,
        default=None,
        metavar="{" + ",".join(FRICTION_SCALINGS) + ",curve^K}",
        help="how a surface scales the tyre: 'curve' (the whole force-slip curve scales with mu, "
        "relaxation lengths with it, the carcass is the tyre's), 'peak' (LMUX/LMUY only: the "
        "peak slip falls with mu), 'curve_file_sigma' (as 'curve', with the file's "
        "relaxation lengths and a carcass scaled with mu) or 'curve^K', 0 <= K <= 1 (slip "
        "stiffnesses and relaxation lengths scale with mu^K, the carcass is the tyre's)",
    )
    ap.add_argument(
        "--turn-hand-wheel",
        type=float,
        default=None,
        metavar="DEG",
        help=f"hand-wheel angle of the turn [deg] (default {TURN_HAND_WHEEL_DEG:g}; the paper "
        "prints 90, profile v0)",
    )
    ap.add_argument(
        "--pedal-apply-time",
        type=float,
        default=None,
        metavar="SECONDS",
        help=f"the driver's pressure ramp to 120 bar [s] (default {PEDAL_APPLY_TIME:g})",
    )
    ap.add_argument(
        "--ms-sigma-star",
        choices=("explicit", "implicit", "kinematic"),
        default=None,
        help="closure of the modified string's sigma* (TransientParams.sigma_star)",
    )
    ap.add_argument(
        "--abs-config",
        default=None,
        metavar="YAML",
        help="Bosch ABS parameters: a file in configs/abs/ or a path",
    )
    ap.add_argument(
        "--dt",
        type=float,
        default=None,
        metavar="SECONDS",
        help="physics step (default 0.001; the 2 ms ECU period must be a whole multiple of it)",
    )
    ap.add_argument(
        "--cm-damping",
        type=float,
        default=None,
        metavar="SECONDS",
        help=f"carcass damping of the contact mass, c = SECONDS x carcass stiffness (default "
        f"{_DEFAULT_PROFILE['cm_damping']:g}, TMeasy's xi = 0.5 rule; {DAMP_RESIDUAL_V1:g} = "
        "MF-Swift's DAMP_RESIDUAL, "
        "env -v1; docs/paper.md)",
    )
    args = ap.parse_args(argv)
    out = Path(args.out)
    study = run_study(
        quick=args.quick,
        progress=not args.no_progress,
        friction_scaling=args.friction_scaling,
        turn_hand_wheel_deg=args.turn_hand_wheel,
        ms_sigma_star=args.ms_sigma_star,
        abs_config=args.abs_config,
        profile=args.profile,
        dt=args.dt,
        pedal_apply_time_s=args.pedal_apply_time,
        cm_damping=args.cm_damping,
    )
    tabs = tables(study)
    write_tables(tabs, out)
    st = study["settings"]
    if st != {**PROFILES["default"], "profile": "default"}:
        tm = out / "tables.md"
        note = (
            f"Settings: profile '{st['profile']}': friction scaling '{st['friction_scaling']}', "
            f"turn hand-wheel {st['turn_hand_wheel_deg']:g} deg, pedal ramp "
            f"{st['pedal_apply_time_s']:g} s, modified string sigma* '{st['ms_sigma_star']}', "
            f"ABS {st['abs_config']}, dt {st['dt'] * 1e3:g} ms, contact-mass carcass damping "
            f"{st['cm_damping']:g} s (package defaults: "
            + ", ".join(str(v) for v in PROFILES["default"].values())
            + ").\n\n"
        )
        tm.write_text(note + tm.read_text())
    figs = []
    if not args.no_figures and (not args.quick or args.figures):
        figs = write_figures(study, out)
    print((out / "tables.md").read_text())
    print(f"wrote {len(tabs)} tables and {len(figs)} figures to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


__all__ = [
    "MODELS",
    "PAPER_TABLE2",
    "PAPER_TABLE3",
    "PAPER_TABLE4",
    "PROFILES",
    "SURFACES",
    "low_speed_oscillation",
    "main",
    "run_study",
    "study_simulators",
    "step_decay",
    "tables",
]
