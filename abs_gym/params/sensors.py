"""Wheel-speed sensors, the ECU's signal processing, and faults (`SensorParams`, `FaultSpec`).

Values and sources: ``configs/sensors/tone_ring.yaml``; kernels and the packed layout: the
``QS_*`` constants of :mod:`abs_gym.physics.sensors`, the only reader. One packed row per
vehicle (:func:`pack_row`): the sensor, the per-episode noise draws (tooth-pitch errors, ring
phases) and the episode's faults, so that one kernel argument carries them all.

``SensorParams`` is also the env's own ECU description (the observation no longer
reads the Bosch ABS configuration): ``ecu_period`` (the env's default control period and the
sensor read period), ``filter_cutoff`` (the low-pass of the wheel-acceleration observation)
and ``r_nominal`` (the rolling radius the ECU turns wheel speeds into peripheral speeds with;
``None``, the default: calibrated for the env's tyre, :mod:`abs_gym.sim.calibration`).
The Bosch baseline keeps its own calibrated values (``configs/abs/bosch.yaml``); the defaults
here are the same numbers, and the env's Bosch ABS takes the env ECU's rolling radius.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from abs_gym.errors import ConfigError
from abs_gym.params.loading import (
    closest,
    from_mapping,
    load,
    require_nonnegative,
    require_range,
)

SENSOR_KINDS = ("ideal", "tone_ring")
SENSOR_METHODS = ("edge_timing", "count")
SENSOR_RECONSTRUCTIONS = ("hold", "timestamped")
FAULT_KINDS = ("sensor_dropout", "sensor_stuck", "inlet_stuck", "outlet_stuck", "pump_weak")
VALVE_POSITIONS = ("closed", "open")
WHEEL_NAMES = ("FL", "FR", "RL", "RR")


@dataclasses.dataclass(frozen=True)
class SensorParams:
    """The wheel-speed sensors and the ECU's processing of them.

    Fields (SI):
        kind: ``"ideal"`` (the ECU reads the true wheel spin every physics step) or
            ``"tone_ring"`` (edges of a toothed ring, processed every ``ecu_period``).
        teeth: teeth of the tone ring (4 .. 128; 48 is common on passenger cars).
        method: ``"edge_timing"`` (speed from the time between edges, production practice) or
            ``"count"`` (edges counted per period: resolution ``2 pi/(teeth ecu_period)``).
        reconstruction: how the edge-timing ECU turns its period measurements into the speed
            it reads every ``ecu_period``: ``"timestamped"`` (default: each measurement
            ``n pitch / span`` is stamped at the mid-time of its edge interval, the slope
            between the last two is formed with those time stamps and the reading is the newest
            measurement extrapolated to the read time) or ``"hold"`` (the measurement is the
            reading, held until the next edge; the behaviour before this option).
        timer_resolution: tick of the ECU's edge-capture timer [s] (0 = exact).
        timeout: no edge for this long -> the reading is 0 [s] (sets the lowest speed the ECU
            sees: ``2 pi/(teeth timeout)`` rad/s).
        pitch_error: standard deviation of each tooth's pitch as a fraction of the nominal pitch
            (manufacturing tolerance; 0 = perfect ring); drawn per episode, seeded.
        ecu_period: the ECU period [s]: the sensor read period and the env's default control
            period (a whole multiple of the physics step).
        filter_cutoff: -3 dB cut-off [Hz] of the low-pass on the differentiated wheel speed
            (the env's wheel-acceleration observation; the paper's 15 Hz).
        r_nominal: rolling radius [m] the ECU uses for peripheral speeds and slip estimates;
            ``None`` (default): calibrated for the tyre the env is given
            (:func:`abs_gym.sim.calibration.ecu_rolling_radius`: 0.334 m for the default tyre).
    """

    kind: str = "ideal"
    teeth: int = 48
    method: str = "edge_timing"
    reconstruction: str = "timestamped"
    timer_resolution: float = 1.0e-6
    timeout: float = 0.1
    pitch_error: float = 0.0
    ecu_period: float = 2.0e-3
    filter_cutoff: float = 15.0
    r_nominal: float | None = None

    def __post_init__(self) -> None:
        for name, valid in (
            ("kind", SENSOR_KINDS),
            ("method", SENSOR_METHODS),
            ("reconstruction", SENSOR_RECONSTRUCTIONS),
        ):
            v = getattr(self, name)
            if v not in valid:
                guess = closest(str(v), valid)
                hint = f" (did you mean {guess!r}?)" if guess else ""
                raise ConfigError(
                    f"SensorParams.{name} {v!r} is unknown{hint}; valid: {', '.join(valid)}"
                )
        from abs_gym.physics.sensors import N_TEETH_MAX

        if isinstance(self.teeth, bool) or not isinstance(self.teeth, int):
            raise ConfigError(f"SensorParams.teeth must be an int, got {self.teeth!r}")
        if not 4 <= self.teeth <= N_TEETH_MAX:
            raise ConfigError(f"SensorParams.teeth must be in [4, {N_TEETH_MAX}], got {self.teeth}")
        require_nonnegative(self, "timer_resolution", "pitch_error")
        require_range(self, "timer_resolution", 0.0, 1.0e-4)
        require_range(self, "timeout", 1.0e-3, 2.0)
        require_range(self, "pitch_error", 0.0, 0.05)
        require_range(self, "ecu_period", 1.0e-4, 0.02, lo_open=False)
        require_range(self, "filter_cutoff", 0.1, 500.0)
        if self.r_nominal is not None:
            require_range(self, "r_nominal", 0.15, 0.6)
        if self.filter_cutoff >= 0.25 / self.ecu_period:
            raise ConfigError(
                f"SensorParams.filter_cutoff = {self.filter_cutoff!r} Hz is too high for "
                f"ecu_period = {self.ecu_period!r} s (must be < 1/(4 ecu_period))"
            )
        if self.timeout < self.ecu_period:
            raise ConfigError(
                f"SensorParams.timeout ({self.timeout} s) must be at least one ecu_period "
                f"({self.ecu_period} s)"
            )

    # ---- derived values ---------------------------------------------------------------------

    @property
    def pitch(self) -> float:
        """Nominal tooth pitch 2 pi / teeth [rad]."""
        return 2.0 * math.pi / self.teeth

    @property
    def count_resolution(self) -> float:
        """Speed resolution of the counting method, one tooth per period [rad/s]."""
        return self.pitch / self.ecu_period

    @property
    def min_speed(self) -> float:
        """Lowest wheel speed the edge-timing reading shows before it reads 0 [rad/s]."""
        return self.pitch / self.timeout

    # ---- constructors ---------------------------------------------------------------------------

    @classmethod
    def ideal(cls, **overrides: Any) -> SensorParams:
        return cls(kind="ideal", **overrides)

    @classmethod
    def tone_ring(cls, **overrides: Any) -> SensorParams:
        """The default tone ring (``configs/sensors/tone_ring.yaml``), fields overridden."""
        from abs_gym._paths import config_path

        base = load(cls, config_path("sensors", "tone_ring.yaml"))
        return dataclasses.replace(base, **overrides) if overrides else base

    @classmethod
    def from_yaml(cls, path: str | Path) -> SensorParams:
        return load(cls, path)

    # ---- packing ------------------------------------------------------------------------------

    def pack(self, rng: np.random.Generator | None = None) -> np.ndarray:
        """One packed row (layout ``QS_*``) with no faults. ``rng`` draws the ring phases and
        tooth-pitch errors (tone ring only; the ideal sensor draws nothing); ``None``: phase
        0.5 on every wheel and the pitch errors of ``default_rng(0)``."""
        from abs_gym.physics import sensors as ks

        q = np.zeros(ks.QS_N, dtype=np.float64)
        q[ks.QS_KIND] = SENSOR_KINDS.index(self.kind)
        q[ks.QS_TEETH] = self.teeth
        q[ks.QS_METHOD] = SENSOR_METHODS.index(self.method)
        q[ks.QS_RECON] = SENSOR_RECONSTRUCTIONS.index(self.reconstruction)
        q[ks.QS_TICK] = self.timer_resolution
        q[ks.QS_PERIOD] = self.ecu_period
        q[ks.QS_TIMEOUT] = self.timeout
        q[ks.QS_PHASE : ks.QS_PHASE + 4] = 0.5
        for w in range(4):
            q[ks.QS_PITCH + w * ks.N_TEETH_MAX : ks.QS_PITCH + w * ks.N_TEETH_MAX + self.teeth] = (
                self.pitch
            )
        if self.kind == "tone_ring":
            if rng is not None:
                q[ks.QS_PHASE : ks.QS_PHASE + 4] = rng.random(4)
            if self.pitch_error > 0.0:
                g = rng if rng is not None else np.random.default_rng(0)
                for w in range(4):
                    q[ks.QS_PITCH + w * ks.N_TEETH_MAX :][: self.teeth] = self._pitches(g)
        _clear_faults(q)
        return q

    def _pitches(self, rng: np.random.Generator) -> np.ndarray:
        """Tooth pitches with the relative errors, scaled to close the ring (sum = 2 pi)."""
        e = rng.normal(0.0, self.pitch_error, self.teeth)
        e = np.clip(e, -3.0 * self.pitch_error, 3.0 * self.pitch_error)
        pitches = self.pitch * (1.0 + e)
        return pitches * (2.0 * math.pi / pitches.sum())


def _clear_faults(q: np.ndarray) -> None:
    from abs_gym.physics import sensors as ks

    q[ks.QS_F_SENS : ks.QS_F_SENS + 4] = ks.SF_NONE
    q[ks.QS_F_IN : ks.QS_F_IN + 4] = -1.0
    q[ks.QS_F_OUT : ks.QS_F_OUT + 4] = -1.0
    q[ks.QS_F_PUMP : ks.QS_F_PUMP + 4] = 1.0
    for base in (ks.QS_F_SENS_T, ks.QS_F_IN_T, ks.QS_F_OUT_T, ks.QS_F_PUMP_T):
        q[base : base + 4] = ks.NEVER


def _wheel(value: Any) -> int:
    if isinstance(value, str) and value.upper() in WHEEL_NAMES:
        return WHEEL_NAMES.index(value.upper())
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool) and 0 <= value <= 3:
        return int(value)
    raise ConfigError(
        f"FaultSpec.wheel must be 0..3 or one of {', '.join(WHEEL_NAMES)}, got {value!r}"
    )


@dataclasses.dataclass(frozen=True)
class FaultSpec:
    """One fault of one wheel, active from ``t_start`` seconds after the brake application.

    Fields:
        kind: ``"sensor_dropout"`` (the wheel-speed reading is 0, an open circuit),
            ``"sensor_stuck"`` (the reading holds its value at the onset),
            ``"inlet_stuck"`` / ``"outlet_stuck"`` (the valve stays at ``position``),
            ``"pump_weak"`` (the return pump delivers the fraction ``factor`` of its flow: the
            caliper releases more slowly).
        wheel: 0..3 or ``"FL"``, ``"FR"``, ``"RL"``, ``"RR"``.
        t_start: onset after the brake application [s] (>= 0).
        position: ``"closed"`` or ``"open"`` (valve faults only).
        factor: return-flow factor in [0, 1) (``"pump_weak"`` only).
    """

    kind: str
    wheel: Any = 0
    t_start: float = 0.0
    position: str | None = None
    factor: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            guess = closest(str(self.kind), FAULT_KINDS)
            hint = f" (did you mean {guess!r}?)" if guess else ""
            raise ConfigError(
                f"unknown fault kind {self.kind!r}{hint}; valid: {', '.join(FAULT_KINDS)}"
            )
        object.__setattr__(self, "wheel", _wheel(self.wheel))
        if isinstance(self.t_start, bool) or not isinstance(self.t_start, (int, float)):
            raise ConfigError(
                f"FaultSpec.t_start must be a number of seconds, got {self.t_start!r}"
            )
        if not (math.isfinite(self.t_start) and 0.0 <= self.t_start <= 120.0):
            raise ConfigError(f"FaultSpec.t_start must be in [0, 120] s, got {self.t_start!r}")
        valve = self.kind in ("inlet_stuck", "outlet_stuck")
        if valve:
            if self.position not in VALVE_POSITIONS:
                raise ConfigError(
                    f"FaultSpec {self.kind!r} needs position 'closed' or 'open', got {self.position!r}"
                )
        elif self.position is not None:
            raise ConfigError(f"FaultSpec.position only applies to valve faults, not {self.kind!r}")
        if self.kind == "pump_weak":
            f = self.factor
            if isinstance(f, bool) or not isinstance(f, (int, float)) or not (0.0 <= f < 1.0):
                raise ConfigError(f"FaultSpec 'pump_weak' needs factor in [0, 1), got {f!r}")
        elif self.factor is not None:
            raise ConfigError(f"FaultSpec.factor only applies to 'pump_weak', not {self.kind!r}")

    @property
    def slot(self) -> tuple[str, int]:
        """(component, wheel): two faults of one slot cannot be combined."""
        comp = {"sensor_dropout": "sensor", "sensor_stuck": "sensor"}.get(self.kind, self.kind)
        return comp, self.wheel

    def describe(self) -> dict[str, Any]:
        """Plain dict for ``info`` / metrics."""
        out: dict[str, Any] = {
            "kind": self.kind,
            "wheel": WHEEL_NAMES[self.wheel],
            "t_start_s": float(self.t_start),
        }
        if self.position is not None:
            out["position"] = self.position
        if self.factor is not None:
            out["factor"] = float(self.factor)
        return out


def parse_faults(value: Any) -> tuple[FaultSpec, ...]:
    """``None`` / a FaultSpec / a mapping of its fields / a sequence of those -> FaultSpecs
    (strict: unknown keys name the closest valid one; two faults of one slot are an error)."""
    if value is None:
        return ()
    if isinstance(value, (FaultSpec, Mapping)):
        value = [value]
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ConfigError(
            f"faults must be None, a FaultSpec, a mapping such as "
            f"{{'kind': 'sensor_dropout', 'wheel': 'FL'}} or a list of them, got {value!r}"
        )
    out: list[FaultSpec] = []
    for v in value:
        if isinstance(v, FaultSpec):
            out.append(v)
        elif isinstance(v, Mapping):
            out.append(from_mapping(FaultSpec, v, "fault"))
        else:
            raise ConfigError(f"a fault must be a FaultSpec or a mapping, got {v!r}")
    seen: dict = {}
    for f in out:
        if f.slot in seen:
            raise ConfigError(
                f"two faults of the same component: {seen[f.slot].describe()} and {f.describe()}"
            )
        seen[f.slot] = f
    return tuple(out)


def resolve_sensor(value: Any) -> SensorParams:
    """``None`` / ``"ideal"`` / ``"tone_ring"`` / a YAML path / a mapping / a SensorParams."""
    if value is None:
        return SensorParams()
    if isinstance(value, SensorParams):
        return value
    if isinstance(value, str) and value in SENSOR_KINDS:
        return SensorParams.ideal() if value == "ideal" else SensorParams.tone_ring()
    if isinstance(value, Mapping):
        return from_mapping(SensorParams, value, "sensor")
    if isinstance(value, Path) or (isinstance(value, str) and value.endswith((".yaml", ".yml"))):
        return SensorParams.from_yaml(value)
    guess = closest(str(value), SENSOR_KINDS) if isinstance(value, str) else None
    hint = f" (did you mean {guess!r}?)" if guess else ""
    raise ConfigError(
        f"sensor must be 'ideal', 'tone_ring', a YAML path, a mapping or a SensorParams, "
        f"got {value!r}{hint}"
    )


def pack_row(
    sensor: SensorParams,
    faults: Sequence[FaultSpec] = (),
    t_brake: float = 0.0,
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """The packed sensor-and-fault row of one vehicle: ``sensor.pack(rng)`` with ``faults``
    (onsets ``t_brake + t_start``, absolute simulated time)."""
    from abs_gym.physics import sensors as ks

    q = sensor.pack(rng)
    for f in faults:
        w = f.wheel
        t_on = float(t_brake) + float(f.t_start)
        if f.kind in ("sensor_dropout", "sensor_stuck"):
            q[ks.QS_F_SENS + w] = ks.SF_DROPOUT if f.kind == "sensor_dropout" else ks.SF_STUCK
            q[ks.QS_F_SENS_T + w] = t_on
        elif f.kind in ("inlet_stuck", "outlet_stuck"):
            base, tb = (
                (ks.QS_F_IN, ks.QS_F_IN_T)
                if f.kind == "inlet_stuck"
                else (ks.QS_F_OUT, ks.QS_F_OUT_T)
            )
            q[base + w] = 1.0 if f.position == "open" else 0.0
            q[tb + w] = t_on
        else:
            q[ks.QS_F_PUMP + w] = f.factor
            q[ks.QS_F_PUMP_T + w] = t_on
    return q
