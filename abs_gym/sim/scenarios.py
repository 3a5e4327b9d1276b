"""The manoeuvres of the paper's section 5 as scenario objects.

A :class:`Scenario` is the driver: initial speed, a hand-wheel program, a master-cylinder
pressure program (piecewise linear in time, repeated times make steps), the brake application
time ``t_brake`` (from which braking distance and stopping time are counted) and the run limit.
Until ``t_brake`` a cruise controller holds ``v0`` with drive torque on the rear wheels (the
driver keeps the speed during the lead-in); from ``t_brake`` on the drive is off.

Built-in scenarios (:func:`get_scenario`):

* ``"straight"`` (section 5.1): 70 km/h straight, brake applied at 1 s;
* ``"turn"`` (section 5.2): 70 km/h, 90 deg counter-clockwise hand-wheel input at 0.2 s (a
  0.2 s ramp, i.e. 450 deg/s, as a fast driver's step), brake 1 s after (t = 1.2 s), the
  hand wheel held;
* ``"step_pressure"`` (section 5.3, Fig. 18): 34 km/h straight, pressure ramp from 0.5 s, then
  from 1.5 s pressure steps, each starting with a short pulse; open loop.

Pressure levels: the paper gives none. The emergency stop applies 120 bar in 0.15 s
(panic application with a vacuum booster, ~800 bar/s; enough to lock every wheel on dry asphalt
with the default brakes, which lock a front wheel at ~50 bar). The step test keeps the slip
low as the paper describes ("no danger of wheel locking"): ramp to 6 bar by 1.0 s, then every
0.5 s a step of +2 bar, each starting with a 40 ms pulse of +8 bar above the new level.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from abs_gym.errors import ConfigError
from abs_gym.params import loading
from abs_gym.units import BAR, KMH

TURN_HAND_WHEEL_DEG = 20.0
"""Hand-wheel angle [deg, counter-clockwise] of the ``"turn"`` scenario (module docstring)."""
PEDAL_APPLY_TIME = 0.15
"""[s] the driver's master-pressure ramp from 0 to ``p_brake`` in the emergency stops."""
PROGRAM_LEN = 64  # fixed length of the padded program arrays of the kernels


def _check_program(name: str, prog) -> tuple[tuple[float, float], ...]:
    try:
        pts = tuple((float(t), float(v)) for t, v in prog)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"Scenario.{name} must be a sequence of (time, value) pairs") from exc
    if not pts:
        raise ConfigError(f"Scenario.{name} must have at least one point")
    if len(pts) > PROGRAM_LEN:
        raise ConfigError(f"Scenario.{name} has {len(pts)} points, at most {PROGRAM_LEN}")
    ts = [t for t, _ in pts]
    if not all(math.isfinite(t) and math.isfinite(v) for t, v in pts):
        raise ConfigError(f"Scenario.{name} contains a non-finite value")
    if any(b < a for a, b in zip(ts[:-1], ts[1:], strict=True)):
        raise ConfigError(f"Scenario.{name}: times must be non-decreasing")
    return pts


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A driver programme (all SI: m/s, s, rad, Pa).

    name: label; v0: initial (cruise) speed; t_brake: brake application time (start of the
    braking-distance count, end of the cruise drive); steer: (t, hand-wheel angle) points, SAE
    sign (counter-clockwise/left negative); pressure: (t, master pressure) points; t_max: run
    limit; v_stop: speed below which the vehicle counts as stopped.
    """

    name: str
    v0: float
    t_brake: float
    steer: tuple
    pressure: tuple
    t_max: float
    v_stop: float = 0.1

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ConfigError("Scenario.name must be a non-empty string")
        loading.require_range(self, "v0", 0.0, 70.0)
        loading.require_nonnegative(self, "t_brake")
        loading.require_positive(self, "t_max", "v_stop")
        if self.t_max <= self.t_brake:
            raise ConfigError("Scenario.t_max must be later than t_brake")
        object.__setattr__(self, "steer", _check_program("steer", self.steer))
        object.__setattr__(self, "pressure", _check_program("pressure", self.pressure))
        if any(v < 0 for _, v in self.pressure):
            raise ConfigError("Scenario.pressure must be >= 0 Pa")
        if any(abs(v) > 4 * math.pi for _, v in self.steer):
            raise ConfigError("Scenario.steer: hand-wheel angle beyond two turns")

    def replace(self, **overrides) -> Scenario:
        """Copy with fields replaced strictly (unknown key -> error naming the closest)."""
        return loading.replace(self, where=f"scenario {self.name!r}", **overrides)

    @staticmethod
    def _pad(prog) -> tuple[np.ndarray, np.ndarray]:
        t = np.empty(PROGRAM_LEN)
        v = np.empty(PROGRAM_LEN)
        n = len(prog)
        t[:n] = [a for a, _ in prog]
        v[:n] = [b for _, b in prog]
        t[n:] = t[n - 1]
        v[n:] = v[n - 1]
        return t, v

    def steer_program(self) -> tuple[np.ndarray, np.ndarray]:
        """(times, hand-wheel angles) padded to PROGRAM_LEN for the kernels."""
        return self._pad(self.steer)

    def pressure_program(self) -> tuple[np.ndarray, np.ndarray]:
        """(times, master pressures) padded to PROGRAM_LEN for the kernels."""
        return self._pad(self.pressure)

    def hand_wheel(self, t: float) -> float:
        ts, vs = self.steer_program()
        return float(np.interp(t, ts, vs))


def straight(
    v0: float = 70 * KMH,
    t_brake: float = 1.0,
    p_brake: float = 120 * BAR,
    t_apply: float = PEDAL_APPLY_TIME,
    t_max: float | None = None,
) -> Scenario:
    """Section 5.1: straight-line braking from 70 km/h, brake applied after 1 s."""
    return Scenario(
        name="straight",
        v0=v0,
        t_brake=t_brake,
        steer=((0.0, 0.0),),
        pressure=((0.0, 0.0), (t_brake, 0.0), (t_brake + t_apply, p_brake)),
        t_max=t_brake + 25.0 if t_max is None else t_max,
    )


def turn(
    v0: float = 70 * KMH,
    t_steer: float = 0.2,
    hand_wheel: float = -math.radians(TURN_HAND_WHEEL_DEG),
    t_ramp: float = 0.2,
    t_brake: float = 1.2,
    p_brake: float = 120 * BAR,
    t_apply: float = PEDAL_APPLY_TIME,
    t_max: float | None = None,
) -> Scenario:
    """Section 5.2: 70 km/h, 90 deg counter-clockwise hand wheel at 0.2 s, brake 1 s after."""
    return Scenario(
        name="turn",
        v0=v0,
        t_brake=t_brake,
        steer=((0.0, 0.0), (t_steer, 0.0), (t_steer + t_ramp, hand_wheel)),
        pressure=((0.0, 0.0), (t_brake, 0.0), (t_brake + t_apply, p_brake)),
        t_max=t_brake + 25.0 if t_max is None else t_max,
    )


def step_pressure(
    v0: float = 34 * KMH,
    t_ramp: float = 0.5,
    t_ramp_end: float = 1.0,
    p_ramp: float = 6 * BAR,
    t_steps: float = 1.5,
    step_period: float = 0.5,
    p_step: float = 2 * BAR,
    p_pulse: float = 8 * BAR,
    t_pulse: float = 0.04,
    n_steps: int = 12,
    t_max: float = 8.0,
) -> Scenario:
    """Section 5.3, Fig. 18: 34 km/h, ramp at 0.5 s, pressure steps with pulses from 1.5 s."""
    pts = [(0.0, 0.0), (t_ramp, 0.0), (t_ramp_end, p_ramp), (t_steps, p_ramp)]
    level = p_ramp
    for k in range(n_steps):
        t0 = t_steps + k * step_period
        level += p_step
        pts += [
            (t0, level + p_pulse),
            (t0 + t_pulse, level + p_pulse),
            (t0 + t_pulse, level),
            (t0 + step_period, level),
        ]
    return Scenario(
        name="step_pressure",
        v0=v0,
        t_brake=t_ramp,
        steer=((0.0, 0.0),),
        pressure=tuple(pts),
        t_max=t_max,
    )


SCENARIOS = {"straight": straight, "turn": turn, "step_pressure": step_pressure}


def braking_scenarios(
    turn_hand_wheel_deg: float | None = None, pedal_apply_time: float | None = None
) -> dict[str, Scenario]:
    """The two ABS manoeuvres ``{"straight": ..., "turn": ...}``: the turn with
    ``turn_hand_wheel_deg`` [deg] counter-clockwise, both with the driver's pressure ramp
    ``pedal_apply_time`` [s]; None keeps :data:`TURN_HAND_WHEEL_DEG`, :data:`PEDAL_APPLY_TIME`.
    Both validated (a ConfigError names the argument)."""
    kw = {}
    if pedal_apply_time is not None:
        ta = pedal_apply_time
        if isinstance(ta, bool) or not isinstance(ta, (int, float)) or not (0.0 < ta <= 2.0):
            raise ConfigError(f"pedal_apply_time must be in (0, 2] s, got {ta!r}")
        kw["t_apply"] = float(ta)
    turn_kw = dict(kw)
    if turn_hand_wheel_deg is not None:
        hw = turn_hand_wheel_deg
        if isinstance(hw, bool) or not isinstance(hw, (int, float)) or not (0.0 < hw <= 540.0):
            raise ConfigError(f"turn_hand_wheel_deg must be in (0, 540] deg, got {hw!r}")
        turn_kw["hand_wheel"] = -math.radians(float(hw))
    return {"straight": straight(**kw), "turn": turn(**turn_kw)}


def get_scenario(scenario: str | Scenario, **overrides) -> Scenario:
    """A built-in scenario by name (``straight``, ``turn``, ``step_pressure``) or a Scenario.

    ``overrides`` are passed to the factory (e.g. ``v0``, ``t_brake``, ``p_brake``); unknown
    names raise ConfigError naming the closest valid one.
    """
    if isinstance(scenario, Scenario):
        return scenario.replace(**overrides) if overrides else scenario
    if not isinstance(scenario, str) or scenario not in SCENARIOS:
        valid = ", ".join(SCENARIOS)
        guess = loading.closest(str(scenario), SCENARIOS)
        raise ConfigError(
            f"unknown scenario {scenario!r}; did you mean {guess!r}? (valid: {valid})"
        )
    factory = SCENARIOS[scenario]
    import inspect

    params = inspect.signature(factory).parameters
    for key in overrides:
        if key not in params:
            raise ConfigError(loading.unknown_key_message(key, params, f"scenario {scenario!r}"))
    return factory(**overrides)
