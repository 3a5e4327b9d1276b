"""The anti-lock tests of UN Regulation No 13-H, Annex 6 (and its Appendices 2 and 3), as named
scenarios with pass criteria (docs/r13h.md for the clauses, what is implemented and what could
not be confirmed).

``abs_gym.simulate(name, tyre_model, controller=...)`` with ``name`` in :data:`R13H_SCENARIOS`
runs every test run the scenario needs and returns an :class:`R13HResult`: ``metrics`` holds
every criterion's value (and ``<criterion>_ok``) and ``metrics["passed"]``; ``criteria`` the
criteria with their limits and clauses; ``runs`` the underlying :class:`Result` of each run.

* ``"adhesion_utilisation"`` (5.2, Appendix 2): the adhesion coefficients k_f, k_r of each axle
  without ABS (one axle braked, the largest braking rate without lock, z = 0.566 / t(40 -> 20
  km/h)), z_AL with the ABS from 55 km/h (z_AL = 0.849 / t(45 -> 15 km/h)), the dynamic axle
  loads, k_M and epsilon = z_AL / k_M >= 0.75, on a high (0.8) and a low (0.3) surface;
* ``"mu_jump_high_low"`` (5.3.2): full pedal on high mu, the ABS cycling, then high -> low at
  about 40 km/h and at the high test speed: no lock;
* ``"mu_jump_low_high"`` (5.3.3): low -> high at about 50 km/h with the ABS cycling: no lock,
  the deceleration rises to the high-surface value within 1 s, the car keeps its lane;
* ``"split_mu"`` (5.3.4-5.3.7, Appendix 3): 50 km/h, full pedal suddenly, high mu on the left,
  low on the right, the lane-keeping driver (:mod:`abs_gym.sim.driver`) steering: no lock,
  z_MALS >= 0.75 (4 k_L + k_H) / 5 and >= k_L, yaw angle <= 15 deg and inside a 3.5 m lane
  (5.3.6), hand wheel within 120 deg in the first 2 s and 240 deg in total, no tyre across the
  mu boundary (5.3.7);
* ``"no_lock_high_speed"`` (5.3.1): full pedal at 0.8 v_max (at most 120 km/h) and at 40 km/h,
  on high and low mu: no lock.

Surfaces k_H, k_L for 5.3.2-5.3.5 are the measured adhesion coefficients of the two surfaces
(Appendix 2; the static-load weighted mean of k_f and k_r), checked against k_H >= 0.5 and
k_H / k_L >= 2: the test's preconditions (``R13HResult.preconditions``, ``preconditions_met``),
which hold or not whatever the controller and do not count in its verdict ``passed``. A wheel counts as locked when its peripheral speed stays below 5 % of its
contact point's speed (kinematic slip <= -0.95) for more than 0.1 s while the car is faster than
15 km/h. With the Bosch ABS (four sensors, rear select-low) every wheel is directly controlled;
without ABS every wheel is checked.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np

from abs_gym.errors import ConfigError
from abs_gym.params.enums import TyreModel
from abs_gym.params.loading import closest
from abs_gym.params.road import FrictionMap
from abs_gym.physics.magic_formula import mf_unloaded_radius
from abs_gym.sim.calibration import calibrated_controller
from abs_gym.sim.driver import DriverParams, LaneKeepingDriver
from abs_gym.sim.metrics import compute_metrics
from abs_gym.sim.scenarios import Scenario
from abs_gym.sim.simulator import Simulator, contact_points, resolve_controller

KMH = 1.0 / 3.6
BAR = 1.0e5
G = 9.81

R13H_SCENARIOS = (
    "adhesion_utilisation",
    "mu_jump_high_low",
    "mu_jump_low_high",
    "split_mu",
    "no_lock_high_speed",
)

LOCK_SLIP = -0.95  # a wheel is locked at slip <= this ...
LOCK_TIME = 0.1  # [s] ... for this long ...
LOCK_SPEED = 15.0 * KMH  # [m/s] ... while the car is faster than this
K_LOCK_SPEED = 20.0 * KMH  # Appendix 2: no lock above 20 km/h in the k runs
RECORD_EVERY = 2  # traces every 2 ms
T_BRAKE = 0.5  # [s] lead-in (cruise) before the brake application


@dataclasses.dataclass(frozen=True)
class R13HConfig:
    """Test conditions (SI). ``mu_high``, ``mu_low``: the peak friction of the two test
    surfaces (R13-H: k about 0.8 and k <= 0.3); ``p_full``: the master pressure of "full force"
    [Pa], reached in ``t_apply`` [s] ("suddenly applied"); ``v_max``: the car's maximum speed
    [m/s] (the high test speed is min(0.8 v_max, 120 km/h)); ``lane_width`` [m];
    ``t_cycle``: [s] the ABS cycles this long on the first surface before a mu jump;
    ``recovery_time``: [s] allowed for the deceleration to rise on high mu (5.3.3);
    ``driver``: the split-mu driver's parameters."""

    mu_high: float = 0.8
    mu_low: float = 0.3
    p_full: float = 150.0 * BAR
    t_apply: float = 0.05
    v_max: float = 200.0 * KMH
    lane_width: float = 3.5
    t_cycle: float = 0.6
    recovery_time: float = 1.0
    driver: DriverParams = dataclasses.field(default_factory=DriverParams)

    def __post_init__(self) -> None:
        for name in ("mu_high", "mu_low"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (0.05 <= v <= 1.5):
                raise ConfigError(f"R13HConfig.{name} must be in [0.05, 1.5], got {v!r}")
        if not self.mu_low < self.mu_high:
            raise ConfigError("R13HConfig.mu_low must be below mu_high")
        for name, lo, hi in (
            ("p_full", 10 * BAR, 400 * BAR),
            ("t_apply", 1e-3, 1.0),
            ("v_max", 60 * KMH, 400 * KMH),
            ("lane_width", 2.0, 10.0),
            ("t_cycle", 0.1, 3.0),
            ("recovery_time", 0.1, 5.0),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (lo <= v <= hi):
                raise ConfigError(f"R13HConfig.{name} must be in [{lo:g}, {hi:g}], got {v!r}")
        if not isinstance(self.driver, DriverParams):
            raise ConfigError("R13HConfig.driver must be a DriverParams")

    @property
    def v_high_speed(self) -> float:
        """The high test speed of 5.3.1: 0.8 v_max, at most 120 km/h [m/s]."""
        return min(0.8 * self.v_max, 120.0 * KMH)


@dataclasses.dataclass(frozen=True)
class Criterion:
    """One pass criterion: ``value op limit`` (op '>=' or '<=')."""

    name: str
    value: float
    op: str
    limit: float
    clause: str
    unit: str = ""

    @property
    def passed(self) -> bool:
        if not math.isfinite(self.value):
            return False
        return self.value >= self.limit if self.op == ">=" else self.value <= self.limit


@dataclasses.dataclass
class R13HResult:
    """Outcome of an R13-H scenario (module docstring)."""

    name: str
    tyre_model: TyreModel
    controller: str
    criteria: list
    metrics: dict
    runs: dict
    elapsed_s: float = 0.0
    preconditions: list = dataclasses.field(default_factory=list)

    @property
    def passed(self) -> bool:
        """The controller's verdict: every criterion of :attr:`criteria` met (the test-surface
        preconditions are not the controller's and do not count: :attr:`preconditions_met`)."""
        return bool(self.metrics["passed"])

    @property
    def preconditions_met(self) -> bool:
        """Do the test surfaces qualify (k_H >= 0.5, k_H / k_L >= 2 where the test has them)?
        If not, the run does not test what the regulation means, whatever the verdict."""
        return bool(self.metrics["preconditions_met"])

    def __repr__(self) -> str:
        n_ok = sum(c.passed for c in self.criteria)
        pre = "" if self.preconditions_met else "; test surfaces do NOT meet the preconditions"
        return (
            f"R13HResult({self.name}, {self.tyre_model.value}, controller={self.controller}: "
            f"{'PASSED' if self.passed else 'FAILED'}, {n_ok}/{len(self.criteria)} criteria{pre})"
        )


# ---- helpers ------------------------------------------------------------------------------


def _scenario(name: str, v0: float, p: float, cfg: R13HConfig, v_stop: float, t_max=None):
    """Straight, cruise at v0 until T_BRAKE, then the master pressure ramps to p in t_apply."""
    return Scenario(
        name=name,
        v0=v0,
        t_brake=T_BRAKE,
        steer=((0.0, 0.0),),
        pressure=((0.0, 0.0), (T_BRAKE, 0.0), (T_BRAKE + cfg.t_apply, p)),
        t_max=T_BRAKE + (30.0 if t_max is None else t_max),
        v_stop=v_stop,
    )


def speed_fall_time(tr: dict, v_hi: float, v_lo: float, t_from: float) -> float:
    """Time [s] for the speed to fall from v_hi to v_lo after ``t_from`` (linear
    interpolation between samples); nan if it does not."""
    t = tr["t"]
    v = tr["speed"]
    m = t >= t_from - 1e-12

    start = np.nonzero(m)[0]

    def crossing(level):
        if start.size == 0 or v[start[0]] < level:
            return math.nan  # already slower than ``level`` when the measurement starts
        idx = np.nonzero(m & (v < level))[0]
        if idx.size == 0:
            return math.nan
        j = idx[0]
        v0, v1 = v[j - 1], v[j]
        return float(t[j - 1] + (t[j] - t[j - 1]) * (v0 - level) / (v0 - v1))

    return crossing(v_lo) - crossing(v_hi)


def longest_lock(tr: dict, wheels=(0, 1, 2, 3), v_min: float = LOCK_SPEED) -> float:
    """Longest time [s] any of ``wheels`` spent locked (slip <= LOCK_SLIP) while the car was
    faster than ``v_min``."""
    t = tr["t"]
    fast = tr["speed"] > v_min
    best = 0.0
    for w in wheels:
        lk = (tr["kappa"][:, w] <= LOCK_SLIP) & fast
        start = None
        for j in range(t.size):
            if lk[j] and start is None:
                start = t[j]
            elif not lk[j] and start is not None:
                best = max(best, float(t[j] - start))
                start = None
        if start is not None:
            best = max(best, float(t[-1] - start))
    return best


def _vehicle_numbers(sim) -> dict:
    """P [kg], F_f, F_r [N] static axle loads, h [m] cg height, E [m] wheelbase."""
    vp = sim.vehicle
    loads = vp.static_wheel_loads
    m_u = 2.0 * (vp.front.unsprung_mass + vp.rear.unsprung_mass)
    r0 = mf_unloaded_radius(sim.p)
    h = (vp.sprung_mass * vp.h_G + m_u * r0) / vp.total_mass
    return {
        "P": vp.total_mass,
        "F_f": float(loads[:2].sum()),
        "F_r": float(loads[2:].sum()),
        "h": h,
        "E": vp.wheelbase,
    }


_K_CACHE: dict = {}


def _sim_key(sim) -> tuple:
    return (
        hash(sim.pv.tobytes()),
        hash(sim.p.tobytes()),
        hash(sim.q.tobytes()),
        hash(sim.qb.tobytes()),
        sim.dt,
    )


def axle_braking_rate(sim, model, mu: float, axle: str, p_max: float) -> dict:
    """Appendix 2: the largest braking rate z_m = 0.566 / t(40 -> 20 km/h) with only ``axle``
    ("front" / "rear") braked, without ABS and without wheel lock above 20 km/h, found by a
    pressure sweep (5 bar steps, then bisection of the lock boundary to 0.1 bar)."""
    cmd = [1.0, 1.0, -1.0, -1.0] if axle == "front" else [-1.0, -1.0, 1.0, 1.0]
    wheels = (0, 1) if axle == "front" else (2, 3)
    surface = FrictionMap.uniform(mu)
    runs = 0

    def z_of(p):
        nonlocal runs
        runs += 1
        scen = _scenario(f"k_{axle}", 50.0 * KMH, p, R13HConfig(), 19.0 * KMH, t_max=60.0)
        res = sim.run(scen, model, surface, None, record_every=RECORD_EVERY, commands=cmd)
        tr = res.traces
        locked = longest_lock(tr, wheels, K_LOCK_SPEED) > 0.0
        t = speed_fall_time(tr, 40.0 * KMH, 20.0 * KMH, T_BRAKE)
        return (0.566 / t if math.isfinite(t) and t > 0 else 0.0), locked

    best = (0.0, 0.0)
    p_lo = 0.0  # no pressure: no lock (bisection below 5 bar on very low mu)
    p_hi = None
    p = 5.0 * BAR
    while p <= p_max + 1e-6:
        z, locked = z_of(p)
        if locked:
            p_hi = p
            break
        p_lo = p
        best = max(best, (z, p))
        p += 5.0 * BAR
    if p_hi is not None:
        while p_hi - p_lo > 0.1 * BAR:
            pm = 0.5 * (p_lo + p_hi)
            z, locked = z_of(pm)
            if locked:
                p_hi = pm
            else:
                p_lo = pm
                best = max(best, (z, pm))
    return {"z_m": best[0], "p": best[1], "runs": runs, "lock_found": p_hi is not None}


def adhesion_coefficients(sim, model, mu: float, p_max: float = 150.0 * BAR) -> dict:
    """Appendix 2: k_f, k_r of a surface of peak friction ``mu`` (cached per car and tyre
    model). k_f = (z_m P g - 0.015 F_r) / (F_f + h/E z_m P g), k_r = (z_m P g - 0.015 F_f) /
    (F_r - h/E z_m P g); ``k``: the surface's coefficient, (k_f F_f + k_r F_r) / (P g)."""
    model = TyreModel.parse(model)
    key = (_sim_key(sim), model, float(mu), float(p_max))
    if key in _K_CACHE:
        return _K_CACHE[key]
    vn = _vehicle_numbers(sim)
    P, F_f, F_r, h, E = vn["P"], vn["F_f"], vn["F_r"], vn["h"], vn["E"]
    fr = axle_braking_rate(sim, model, mu, "front", p_max)
    rr = axle_braking_rate(sim, model, mu, "rear", p_max)
    zf, zr = fr["z_m"], rr["z_m"]
    k_f = (zf * P * G - 0.015 * F_r) / (F_f + h / E * zf * P * G)
    k_r = (zr * P * G - 0.015 * F_f) / (F_r - h / E * zr * P * G)
    out = {
        "z_f": zf,
        "z_r": zr,
        "p_f": fr["p"],
        "p_r": rr["p"],
        "k_f": round(k_f, 3),  # Appendix 2: rounded to three decimals
        "k_r": round(k_r, 3),
        "k": round((k_f * F_f + k_r * F_r) / (P * G), 3),
        "runs": fr["runs"] + rr["runs"],
        **vn,
    }
    _K_CACHE[key] = out
    return out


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
        self.model = TyreModel.parse(model)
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
            res = self.sim.run(
                scen, self.model, surface, self.controller, record_every=RECORD_EVERY,
                driver=driver, **self.run_kw,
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
        kh = adhesion_coefficients(self.sim, self.model, self.cfg.mu_high)["k"]
        kl = adhesion_coefficients(self.sim, self.model, self.cfg.mu_low)["k"]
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


def _lane_margin(tr, sim, lane_width) -> float:
    """Largest |Y| of an outer tyre edge minus half the lane width [m] (<= 0: in the lane)."""
    _, Yc = contact_points(tr, sim.vehicle)
    w = sim.tyre.width if sim.tyre.width > 0 else 0.235
    return float(np.max(np.abs(Yc)) + 0.5 * w - 0.5 * lane_width)


def _cycling_before(tr, t_cross) -> bool:
    """Did a front channel release (valve -1) before ``t_cross``?"""
    m = (tr["t"] < t_cross) & (tr["t"] > T_BRAKE)
    return bool(np.any(tr["cmd"][m, :2] < -0.5))


def _crossing_time(tr, sim, x0, wheel) -> float:
    Xc, _ = contact_points(tr, sim.vehicle)
    idx = np.nonzero(Xc[:, wheel] >= x0)[0]
    return float(tr["t"][idx[0]]) if idx.size else math.nan


def _jump_x0(cfg, v_cross, decel):
    """The jump position: the ABS cycles ``t_cycle`` on the first surface, braking from
    ``v0 = v_cross + decel t_cycle``; returns (v0, X of the jump for the front axle)."""
    v0 = v_cross + decel * cfg.t_cycle
    x_brake = v0 * T_BRAKE  # cruise
    x = x_brake + v0 * cfg.t_cycle - 0.5 * decel * cfg.t_cycle**2
    return v0, x


def run_specs(name: str, cfg: R13HConfig | None = None, front_axle: float = 1.1561957064):
    """The test runs of scenario ``name``: {label: (Scenario, FrictionMap)}, the same for
    :func:`run_r13h` and the env (``manoeuvre="split_mu"`` etc.). ``front_axle``: distance
    from the car's reference point to the front axle [m] (VehicleParams.a; places the mu
    jumps). A mu jump lies where the front axle arrives after ``t_cycle`` of braking at
    0.85 mu g (the ABS cycling on the first surface); the speed at the jump is measured."""
    cfg = R13HConfig() if cfg is None else cfg
    hi, lo = cfg.mu_high, cfg.mu_low
    out = {}
    if name == "adhesion_utilisation":
        for lab, mu in (("high", hi), ("low", lo)):
            out[f"z_AL_{lab}"] = (
                _scenario(f"z_AL_{lab}", 55.0 * KMH, cfg.p_full, cfg, 14.0 * KMH),
                FrictionMap.uniform(mu),
            )
    elif name == "mu_jump_high_low":
        for lab, v_cross in (("40kmh", 40.0 * KMH), ("high_speed", cfg.v_high_speed)):
            v0, x0 = _jump_x0(cfg, v_cross, 0.85 * hi * G)
            out[f"jump_hl_{lab}"] = (
                _scenario(f"jump_hl_{lab}", v0, cfg.p_full, cfg, 3.0 * KMH),
                FrictionMap.jump(hi, lo, x0 + front_axle),
            )
    elif name == "mu_jump_low_high":
        v0, x0 = _jump_x0(cfg, 50.0 * KMH, 0.85 * lo * G)
        out["jump_lh"] = (
            _scenario("jump_lh", v0, cfg.p_full, cfg, 3.0 * KMH),
            FrictionMap.jump(lo, hi, x0 + front_axle),
        )
    elif name == "split_mu":
        out["split_mu"] = (
            _scenario("split_mu", 50.0 * KMH, cfg.p_full, cfg, 3.0 * KMH),
            FrictionMap.split(hi, lo, 0.0),  # high on the left
        )
    elif name == "no_lock_high_speed":
        for sp, v0 in (("high_speed", cfg.v_high_speed), ("40kmh", 40.0 * KMH)):
            for lab, mu in (("high", hi), ("low", lo)):
                out[f"{sp}_{lab}"] = (
                    _scenario(f"no_lock_{sp}_{lab}", v0, cfg.p_full, cfg, 3.0 * KMH),
                    FrictionMap.uniform(mu),
                )
    else:
        raise ConfigError(f"unknown R13-H scenario {name!r}; valid: {', '.join(R13H_SCENARIOS)}")
    return out


def env_episodes(front_axle: float = 1.1561957064, cfg: R13HConfig | None = None) -> dict:
    """Every R13-H test run as an env episode: {"<scenario>/<run>": (Scenario, FrictionMap)}
    (one key "split_mu" for the one-run scenario)."""
    out = {}
    for name in R13H_SCENARIOS:
        specs = run_specs(name, cfg, front_axle)
        for lab, spec in specs.items():
            out[name if len(specs) == 1 else f"{name}/{lab}"] = spec
    return out


def env_label(name: str, label: str) -> str:
    """The env ``manoeuvre`` of run ``label`` of scenario ``name`` (:func:`env_episodes`)."""
    return name if len(run_specs(name)) == 1 else f"{name}/{label}"


def env_episode_labels() -> dict[str, tuple[str, ...]]:
    """{scenario: its env episode labels} (:func:`env_episodes`)."""
    keys = tuple(env_episodes())
    return {n: tuple(k for k in keys if k == n or k.startswith(n + "/")) for n in R13H_SCENARIOS}


# ---- the scenarios ------------------------------------------------------------------------


def _adhesion_utilisation(c: _Ctx) -> None:
    cfg = c.cfg
    specs = c.specs("adhesion_utilisation")
    for label, mu in (("high", cfg.mu_high), ("low", cfg.mu_low)):
        ad = adhesion_coefficients(c.sim, c.model, mu)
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


def _decel_recovery(tr, t_from, target) -> float:
    """Time [s] after ``t_from`` until the deceleration (0.1 s central difference of the
    speed) first reaches ``target`` [m/s^2]; nan if never."""
    t = tr["t"]
    v = tr["speed"]
    dt = t[1] - t[0]
    k = max(1, int(round(0.05 / dt)))
    a = np.full(t.size, np.nan)
    a[k:-k] = -(v[2 * k :] - v[: -2 * k]) / (t[2 * k :] - t[: -2 * k])
    idx = np.nonzero((t >= t_from) & (a >= target))[0]
    return float(t[idx[0]] - t_from) if idx.size else math.nan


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
    runner with a ``simulator`` attribute (``agents.r13h_scores.env_runner``: its env's plant)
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


def clear_cache() -> None:
    """Forget the cached adhesion coefficients (Appendix 2 sweeps)."""
    _K_CACHE.clear()
