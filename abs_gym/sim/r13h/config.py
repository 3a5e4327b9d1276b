"""The R13-H tests' names, constants, test conditions (:class:`R13HConfig`) and results."""

from __future__ import annotations

import dataclasses
import math

from abs_gym.errors import ConfigError
from abs_gym.params.enums import TyreModel
from abs_gym.sim.driver import DriverParams
from abs_gym.units import BAR, KMH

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
