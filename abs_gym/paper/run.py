"""The study's runs: the profiles of settings, the simulators and scenarios, :func:`run_study`."""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import numpy as np

from abs_gym.errors import ConfigError
from abs_gym.paper.reference import MODELS, SURFACES
from abs_gym.params.surface import DEFAULT_FRICTION_SCALING, check_friction_scaling
from abs_gym.params.transient import DAMP_RESIDUAL_V1
from abs_gym.sim.controllers import BoschAbs
from abs_gym.sim.scenarios import (
    PEDAL_APPLY_TIME,
    TURN_HAND_WHEEL_DEG,
    braking_scenarios,
    step_pressure,
)
from abs_gym.sim.simulator import DEFAULT_DT, Simulator, check_ecu_period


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


def abs_params(abs_config):
    """The Bosch ABS parameters of a study: a ``BoschAbsParams``, a path or a file name in
    ``configs/abs/``."""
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
    ctrl = BoschAbs(abs_params(st["abs_config"]))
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
