"""The five R13-H procedures: their runs, criteria and verdicts (:func:`run_r13h`)."""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np

from abs_gym.errors import ConfigError
from abs_gym.params.enums import TyreModel
from abs_gym.params.loading import closest
from abs_gym.sim.calibration import calibrated_controller
from abs_gym.sim.driver import LaneKeepingDriver
from abs_gym.sim.metrics import compute_metrics
from abs_gym.sim.r13h.adhesion import adhesion_of
from abs_gym.sim.r13h.config import (
    LOCK_SPEED,
    LOCK_TIME,
    R13H_SCENARIOS,
    RECORD_EVERY,
    T_BRAKE,
    Criterion,
    R13HConfig,
    R13HResult,
)
from abs_gym.sim.r13h.measures import (
    _crossing_time,
    _cycling_before,
    _decel_recovery,
    _lane_margin,
    longest_lock,
    speed_fall_time,
)
from abs_gym.sim.r13h.runs import run_specs
from abs_gym.sim.scenarios import Scenario
from abs_gym.sim.simulator import Simulator, resolve_controller
from abs_gym.sim.spec import RunSpec, resolve_surface
from abs_gym.sim.traces import contact_points
from abs_gym.units import KMH, G


class _RunnerResult:
    """A run done by a user's ``runner``: its traces, cut at the scenario's stop, and the
    standard metrics.

    The traces are scored on the window the simulator records: up to the first sample after
    ``t_brake + 0.05 s`` with the speed below the scenario's ``v_stop`` (3 km/h for the
    no-lock, jump and split runs), as :meth:`Simulator.run` stops; an env episode runs on to
    0.1 m/s, and the crawl to standstill (ABS off below 7 km/h) would otherwise count in the
    peak yaw angle and the lane criteria."""

    def __init__(self, traces: dict, scen: Scenario):
        need = ("t", "speed", "kappa", "X", "Y", "psi", "hand_wheel", "cmd", "distance")
        missing = [k for k in need if k not in traces]
        if missing:
            raise ConfigError(
                f"runner traces lack {missing}; return traces_from_record(rows) of the recorded "
                "state rows (abs_gym.sim.simulator.traces_from_record)"
            )
        t = np.asarray(traces["t"])
        stop = np.nonzero((t >= scen.t_brake + 0.05 - 1e-12) & (traces["speed"] < scen.v_stop))[0]
        if stop.size:
            n = int(stop[0]) + 1
            traces = {
                k: (v[:n] if isinstance(v, np.ndarray) and v.shape[:1] == t.shape else v)
                for k, v in traces.items()
            }
        self.traces = traces
        self.scenario = scen
        self.metrics = compute_metrics(traces, scen.t_brake, scen.v_stop)


class _Ctx:
    def __init__(self, sim, model, controller, cfg, name, runner=None):
        self.sim = sim
        self.model = TyreModel.parse(model)  # once: each run takes it with its own surface
        self.controller = controller
        self.abs_on, _, self.cname = resolve_controller(controller)
        if runner is not None:
            self.cname = getattr(runner, "name", "runner")
        self.runner = runner
        self.run_kw: dict = {}  # sensor / faults / seed of the test runs (run_r13h)
        self.name = name
        self.cfg = cfg
        self.criteria: list[Criterion] = []
        self.preconditions: list[Criterion] = []  # the test surfaces', not the controller's
        self.metrics: dict[str, Any] = {}
        self.runs: dict = {}

    def specs(self, name):
        return run_specs(name, self.cfg, self.sim.vehicle.a)

    def crit(self, name, value, op, limit, clause, unit=""):
        self.criteria.append(Criterion(name, float(value), op, float(limit), clause, unit))

    def run(self, label, scen, surface, driver=None):
        if self.runner is None:
            res = self.sim.run_spec(
                scen, RunSpec(self.model, resolve_surface(surface)), self.controller,
                record_every=RECORD_EVERY, driver=driver, **self.run_kw,
            )  # fmt: skip
        else:
            traces = self.runner(self.name, label, scen, surface, driver, **self.run_kw)
            res = _RunnerResult(traces, scen)
        self.runs[label] = res
        return res

    def surfaces(self, clause):
        """k_H, k_L of the two test surfaces and the surface conditions of 5.3.2-5.3.4: the
        test's preconditions (properties of the surfaces, met or not whatever the controller),
        reported apart from its criteria."""
        kh = adhesion_of(self.sim, self.model, self.cfg.mu_high)["k"]
        kl = adhesion_of(self.sim, self.model, self.cfg.mu_low)["k"]
        self.metrics["k_H"] = kh
        self.metrics["k_L"] = kl
        self.preconditions.append(Criterion("k_H", float(kh), ">=", 0.5, clause))
        self.preconditions.append(Criterion("k_H_over_k_L", float(kh / kl), ">=", 2.0, clause))
        return kh, kl

    def no_lock(self, label, tr, clause):
        self.crit(f"longest_lock_{label}", longest_lock(tr), "<=", LOCK_TIME, clause, "s")
        fast = tr["speed"] > LOCK_SPEED
        k = tr["kappa"][fast]
        # informational: how close the run came to the lock threshold
        self.metrics[f"deepest_slip_{label}"] = float(k.min()) if k.size else 0.0


# ---- the scenarios ------------------------------------------------------------------------


def _adhesion_utilisation(c: _Ctx) -> None:
    cfg = c.cfg
    specs = c.specs("adhesion_utilisation")
    for label, mu in (("high", cfg.mu_high), ("low", cfg.mu_low)):
        ad = adhesion_of(c.sim, c.model, mu)
        res = c.run(f"z_AL_{label}", *specs[f"z_AL_{label}"])
        t = speed_fall_time(res.traces, 45.0 * KMH, 15.0 * KMH, T_BRAKE)
        z_al = 0.849 / t if math.isfinite(t) and t > 0 else 0.0
        P, F_f, F_r, h, E = ad["P"], ad["F_f"], ad["F_r"], ad["h"], ad["E"]
        f_fdyn = F_f + h / E * z_al * P * G
        f_rdyn = F_r - h / E * z_al * P * G
        k_m = (ad["k_f"] * f_fdyn + ad["k_r"] * f_rdyn) / (P * G)
        eps = z_al / k_m
        c.metrics.update(
            {
                f"k_f_{label}": ad["k_f"],
                f"k_r_{label}": ad["k_r"],
                f"z_AL_{label}": z_al,
                f"k_M_{label}": k_m,
                f"F_fdyn_{label}_N": f_fdyn,
                f"F_rdyn_{label}_N": f_rdyn,
                f"abs_cycling_{label}": _cycling_before(res.traces, np.inf),
                f"epsilon_plausible_{label}": bool(eps <= 1.10),  # Appendix 2: > 1 -> repeat
            }
        )
        c.crit(f"epsilon_{label}", eps, ">=", 0.75, "Annex 6, 5.2; Appendix 2")


def _mu_jump_high_low(c: _Ctx) -> None:
    c.surfaces("Annex 6, 5.3.2 (k_H >= 0.5, k_H/k_L >= 2)")
    specs = c.specs("mu_jump_high_low")
    for label in ("40kmh", "high_speed"):
        scen, fmap = specs[f"jump_hl_{label}"]
        x0 = fmap.x0
        res = c.run(f"jump_hl_{label}", scen, fmap)
        tr = res.traces
        t_x = _crossing_time(tr, c.sim, x0, 0)
        j = int(np.searchsorted(tr["t"], t_x))
        c.metrics[f"speed_at_jump_{label}_kmh"] = float(tr["speed"][min(j, len(tr["t"]) - 1)]) * 3.6
        c.metrics[f"abs_cycling_before_jump_{label}"] = _cycling_before(tr, t_x)
        c.no_lock(label, tr, "Annex 6, 5.3.2")


def _mu_jump_low_high(c: _Ctx) -> None:
    cfg = c.cfg
    kh, kl = c.surfaces("Annex 6, 5.3.3 (surfaces as 5.3.2)")
    scen, fmap = c.specs("mu_jump_low_high")["jump_lh"]
    x0 = fmap.x0
    res = c.run("jump_lh", scen, fmap)
    tr = res.traces
    t_x = _crossing_time(tr, c.sim, x0, 0)
    j = int(np.searchsorted(tr["t"], t_x))
    c.metrics["speed_at_jump_kmh"] = float(tr["speed"][min(j, len(tr["t"]) - 1)]) * 3.6
    c.metrics["abs_cycling_before_jump"] = _cycling_before(tr, t_x)
    c.no_lock("jump", tr, "Annex 6, 5.3.3")
    target = 0.75 * kh * G
    c.metrics["decel_target_mps2"] = target
    t_rec = _decel_recovery(tr, t_x, target)
    c.crit(
        "decel_recovery_s", t_rec, "<=", cfg.recovery_time,
        "Annex 6, 5.3.3 ('within a reasonable time': 0.75 k_H g within 1 s, our reading)", "s",
    )  # fmt: skip
    c.crit(
        "lane_margin_m", _lane_margin(tr, c.sim, cfg.lane_width), "<=", 0.0,
        "Annex 6, 5.3.3 (must not deviate from its course: inside a 3.5 m lane)", "m",
    )  # fmt: skip


def _split_mu(c: _Ctx) -> None:
    cfg = c.cfg
    kh, kl = c.surfaces("Annex 6, 5.3.4 (k_H >= 0.5, k_H/k_L >= 2)")
    scen, fmap = c.specs("split_mu")["split_mu"]
    driver = LaneKeepingDriver(c.sim.vehicle.steering_ratio, cfg.driver)
    res = c.run("split_mu", scen, fmap, driver=driver)
    tr = res.traces
    t = tr["t"]
    c.no_lock("split", tr, "Annex 6, 5.3.4")
    tt = speed_fall_time(tr, 45.0 * KMH, 15.0 * KMH, T_BRAKE)
    z = 0.849 / tt if math.isfinite(tt) and tt > 0 else 0.0
    c.crit("z_MALS", z, ">=", 0.75 * (4 * kl + kh) / 5,
           "Annex 6, 5.3.5, Appendix 3: z_MALS >= 0.75 (4 k_L + k_H) / 5")  # fmt: skip
    c.crit("z_MALS_vs_k_L", z, ">=", kl, "Annex 6, 5.3.5, Appendix 3: z_MALS >= k_L")
    after = t >= T_BRAKE
    hw = np.degrees(np.abs(tr["hand_wheel"]))
    first2 = after & (t <= T_BRAKE + 2.0)
    c.crit("steer_first_2s_deg", hw[first2].max(), "<=", 120.0, "Annex 6, 5.3.7", "deg")
    c.crit("steer_total_deg", hw[after].max(), "<=", 240.0, "Annex 6, 5.3.7", "deg")
    yaw = np.degrees(np.abs(tr["psi"][after] - tr["psi"][after][0]))
    c.crit("yaw_deg", yaw.max(), "<=", 15.0, "Annex 6, 5.3.6", "deg")
    c.crit(
        "lane_margin_m", _lane_margin(tr, c.sim, cfg.lane_width), "<=", 0.0,
        "Annex 6, 5.3.6 (must not leave a 3.5 m lane)", "m",
    )  # fmt: skip
    # 5.3.7: the median plane starts on the boundary and no tyre crosses it (our reading:
    # every tyre's contact width stays on its own side of the line Y = 0)
    _, Yc = contact_points(tr, c.sim.vehicle)
    w = c.sim.tyre.width if c.sim.tyre.width > 0 else 0.235
    over = max(
        float(np.max(Yc[after][:, [0, 2]] + 0.5 * w)),  # left tyres: right edge past Y = 0
        float(np.max(-(Yc[after][:, [1, 3]] - 0.5 * w))),  # right tyres: left edge past it
    )
    c.crit("boundary_crossing_m", over, "<=", 0.0, "Annex 6, 5.3.7 (no tyre across the boundary)",
           "m")  # fmt: skip
    c.metrics["max_lateral_offset_m"] = float(np.max(np.abs(tr["Y"][after])))


def _no_lock_high_speed(c: _Ctx) -> None:
    cfg = c.cfg
    for label, (scen, fmap) in c.specs("no_lock_high_speed").items():
        res = c.run(label, scen, fmap)
        c.no_lock(label, res.traces, "Annex 6, 5.3.1")
        c.metrics[f"stopping_distance_{label}_m"] = res.metrics["braking_distance_m"]
    c.metrics["v_high_speed_kmh"] = cfg.v_high_speed * 3.6


_RUNNERS = {
    "adhesion_utilisation": _adhesion_utilisation,
    "mu_jump_high_low": _mu_jump_high_low,
    "mu_jump_low_high": _mu_jump_low_high,
    "split_mu": _split_mu,
    "no_lock_high_speed": _no_lock_high_speed,
}
_CFG_KEYS = tuple(f.name for f in dataclasses.fields(R13HConfig))


def run_r13h(
    name: str, tyre_model, surface=None, controller=None, runner=None, **overrides
) -> R13HResult:
    """Run the R13-H scenario ``name`` (module docstring). The scenario fixes its own surfaces:
    ``surface`` must be None (a ConfigError says how to change them: ``mu_high=``,
    ``mu_low=``). Overrides: the fields of :class:`R13HConfig` and the simulator's (``dt``,
    ``vehicle``, ``tyre``, ``transient``, ``brakes``, ``friction_scaling``), and ``sensor``,
    ``faults``, ``seed`` for the test runs (:meth:`~abs_gym.sim.simulator.Simulator.run`: the
    wheel-speed sensors and faults the ABS runs with; the Appendix 2 adhesion sweeps without ABS
    keep the ideal, healthy car).

    ``runner``: score another controller (e.g. a policy acting through the env) on the same
    runs and criteria: ``runner(name, label, scenario, friction_map, driver) -> traces`` runs
    the test run ``label`` of scenario ``name`` -- exactly ``scenario`` (its speed and
    programmes, built from this call's test conditions) on ``friction_map``; ``driver`` is the
    split-mu :class:`~abs_gym.sim.driver.LaneKeepingDriver` or None -- and returns
    ``traces_from_record(rows)`` of the state rows it recorded (from the brake application on
    is enough; every 2 ms or finer for the lock criterion). ``sensor``, ``faults``, ``seed``
    given here are passed on to it as keywords (a ConfigError if it does not take them). A
    runner with a ``simulator`` attribute (``agents.r13h_policy.env_runner``: its env's plant)
    has the Appendix 2 sweeps (no ABS, in the simulator) and the geometry done on that plant,
    and plant overrides (``vehicle=`` ...) are refused with it. ``runner.name`` (if set) labels
    the result.

    The verdict ``passed`` counts only the controller's criteria (``criteria``); the test
    surfaces' conditions (k_H >= 0.5, k_H / k_L >= 2 for the mu-jump and split-mu tests) are
    properties of the surfaces, reported apart in ``preconditions`` and
    ``metrics["preconditions_met"]``."""
    if name not in _RUNNERS:
        raise ConfigError(
            f"unknown R13-H scenario {name!r}; did you mean {closest(str(name), R13H_SCENARIOS)!r}?"
            f" (valid: {', '.join(R13H_SCENARIOS)})"
        )
    if surface is not None:
        raise ConfigError(
            f"scenario {name!r} fixes its own surfaces (high mu {R13HConfig.mu_high}, low mu "
            f"{R13HConfig.mu_low}); pass surface=None and change them with mu_high= / mu_low="
        )
    sim_keys = ("dt", "vehicle", "tyre", "transient", "brakes", "friction_scaling")
    run_keys = ("sensor", "faults", "seed")  # the test runs' sensors and faults (Simulator.run)
    for k in overrides:
        if k not in _CFG_KEYS and k not in sim_keys and k not in run_keys:
            valid = _CFG_KEYS + sim_keys + run_keys
            raise ConfigError(
                f"unknown option {k!r} of R13-H scenario {name!r}; did you mean "
                f"{closest(k, valid)!r}? (valid: {', '.join(valid)})"
            )
    cfg = R13HConfig(**{k: v for k, v in overrides.items() if k in _CFG_KEYS})
    sim_kw = {k: v for k, v in overrides.items() if k in sim_keys}
    run_kw = {k: v for k, v in overrides.items() if k in run_keys}
    own = getattr(runner, "simulator", None) if runner is not None else None
    if own is not None:  # the runner's plant (its env): the sweeps and geometry use it too
        if sim_kw:
            raise ConfigError(
                f"the runner brings its own plant (its env), so {', '.join(sorted(sim_kw))} "
                "cannot be overridden here: make the runner's env with them instead"
            )
        sim = own
    else:
        sim = Simulator(**sim_kw)
    if runner is not None and run_kw:
        _check_runner_takes(runner, run_kw)
    t0 = time.perf_counter()
    controller = calibrated_controller(controller, sim)  # the ECU's radius for the sim's tyre
    ctx = _Ctx(sim, tyre_model, controller, cfg, name, runner)
    ctx.run_kw = run_kw
    _RUNNERS[name](ctx)
    for cr in ctx.preconditions + ctx.criteria:
        ctx.metrics[cr.name] = cr.value
        ctx.metrics[f"{cr.name}_ok"] = cr.passed
    ctx.metrics["preconditions_met"] = all(cr.passed for cr in ctx.preconditions)
    ctx.metrics["passed"] = all(cr.passed for cr in ctx.criteria)
    return R13HResult(
        name, ctx.model, ctx.cname, ctx.criteria, ctx.metrics, ctx.runs,
        time.perf_counter() - t0, ctx.preconditions,
    )  # fmt: skip


def _check_runner_takes(runner, run_kw: dict) -> None:
    """ConfigError unless ``runner`` accepts the test runs' overrides as keywords."""
    import inspect

    try:
        inspect.signature(runner).bind("name", "label", None, None, None, **run_kw)
    except TypeError:
        raise ConfigError(
            f"the runner does not take {', '.join(f'{k}=' for k in sorted(run_kw))}, so it "
            "cannot honour them: accept them as keyword arguments "
            "(runner(name, label, scenario, friction_map, driver, **run_kw))"
        ) from None


def run_suite(tyre_model, controller=None, runner=None, **overrides) -> dict[str, R13HResult]:
    """Every R13-H scenario for one controller (or ``runner``): {name: R13HResult}."""
    return {
        n: run_r13h(n, tyre_model, None, controller, runner, **overrides) for n in R13H_SCENARIOS
    }
