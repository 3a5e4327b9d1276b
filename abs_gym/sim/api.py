"""The one-call entry point :func:`simulate`: a manoeuvre of the paper's section 5 (one
:class:`~abs_gym.sim.simulator.Simulator` run) or a UN R13-H test (:mod:`abs_gym.sim.r13h`,
several runs). Arguments and overrides: :mod:`abs_gym.sim.simulator`. It sits above both
modules, so that neither imports the other's caller (no import cycle).
"""

from __future__ import annotations

from abs_gym.errors import ConfigError
from abs_gym.params import loading
from abs_gym.sim.calibration import calibrated_controller
from abs_gym.sim.r13h import R13H_SCENARIOS, run_r13h
from abs_gym.sim.scenarios import SCENARIOS, get_scenario
from abs_gym.sim.simulator import RUN_KEYS, SIM_KEYS, Simulator
from abs_gym.sim.spec import RunSpec


def simulate(scenario, tyre_model, surface=None, controller=None, **overrides):
    """Run a manoeuvre of the paper's section 5 or an R13-H test (the arguments: the module
    docstring of :mod:`abs_gym.sim.simulator`).

    ``scenario`` in {"straight", "turn", "step_pressure"} or a Scenario; ``tyre_model`` a
    TyreModel, its name or code; ``surface`` in {"dry", "wet", "snow"}, a YAML path, a Surface
    or a FrictionMap; ``controller`` None (no ABS), "bosch" or a BoschAbs. Returns a
    :class:`Result`.

    ``scenario`` in :data:`abs_gym.sim.r13h.R13H_SCENARIOS` ("adhesion_utilisation",
    "mu_jump_high_low", "mu_jump_low_high", "split_mu", "no_lock_high_speed"): the UN R13-H
    Annex 6 test, which fixes its own surfaces (``surface`` must be None; ``mu_high=``,
    ``mu_low=`` change them); returns an :class:`abs_gym.sim.r13h.R13HResult` whose
    ``metrics`` hold every criterion's value and ``metrics["passed"]``.

    ``sensor``, ``faults``, ``seed``: the wheel-speed sensors and faults (:meth:`Simulator.run`).
    """
    if isinstance(scenario, str) and scenario in R13H_SCENARIOS:
        return run_r13h(scenario, tyre_model, surface, controller, **overrides)
    if isinstance(scenario, str) and scenario not in SCENARIOS:
        valid = (*SCENARIOS, *R13H_SCENARIOS)
        raise ConfigError(
            f"unknown scenario {scenario!r}; did you mean {loading.closest(scenario, valid)!r}? "
            f"(valid: {', '.join(valid)})"
        )
    if surface is None:
        raise ConfigError(
            f"simulate({scenario!r}, ...) needs a surface ('dry', 'wet', 'snow', a Surface or a "
            f"FrictionMap); only the R13-H scenarios ({', '.join(R13H_SCENARIOS)}) fix their own"
        )
    sim_kw = {k: overrides.pop(k) for k in list(overrides) if k in SIM_KEYS}
    road = overrides.pop("road", None)
    run_kw = {k: overrides.pop(k) for k in list(overrides) if k in RUN_KEYS}
    try:
        scen = get_scenario(scenario, **overrides)
    except ConfigError as exc:
        raise ConfigError(
            f"{exc} (simulator overrides: {', '.join(SIM_KEYS + RUN_KEYS)}, road)"
        ) from None
    record_every = sim_kw.pop("record_every", 1)
    sim = Simulator(**sim_kw)
    controller = calibrated_controller(controller, sim)
    spec = RunSpec.of(tyre_model, surface, road)  # resolved once, passed down
    return sim.run_spec(scen, spec, controller, record_every=record_every, **run_kw)
