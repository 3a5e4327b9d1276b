"""The braking task's constants as one parameter object: :class:`TaskParams` -> ``cst``.

Everything the task kernel (:mod:`abs_gym.envs.kernel`) reads from its constant array ``cst``:
the action mode and its inner loops, the episode end, the reward weights and the ECU's own
signal processing (wheel-acceleration filter, rolling radius, speed estimators). Built and
validated once by :class:`~abs_gym.envs.core.BrakingCore` from its options
(:meth:`abs_gym.envs.config.CoreConfig.task`);
:meth:`TaskParams.pack` writes every slot by name (``kernel.C_*``). The ECU part comes from
the env's :class:`~abs_gym.params.sensors.SensorParams`, not from the Bosch ABS configuration.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from abs_gym.envs import kernel as K
from abs_gym.errors import ConfigError
from abs_gym.params.loading import unknown_key_message
from abs_gym.units import G

#: action modes (``AbsBrakingEnv`` "Action Space"); "continuous" is the old name of
#: "pressure_rate" (kept as an alias)
ACTION_MODES = (
    "valve",
    "pressure_rate",
    "pressure_target",
    "slip_target",
    "residual",
    "continuous",
)
MODE_CODE = {
    "valve": K.M_VALVE,
    "pressure_rate": K.M_RATE,
    "continuous": K.M_RATE,
    "pressure_target": K.M_PTARGET,
    "slip_target": K.M_SLIP,
    "residual": K.M_RESIDUAL,
}
SLIP_SOURCES = ("estimate", "true")
#: how the residual mode sends the Bosch command + correction (``AbsBrakingEnv`` "Action Space")
RESIDUAL_MODULATORS = ("valve", "rate")


@dataclasses.dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward terms (see ``AbsBrakingEnv`` "Rewards")."""

    distance: float = 1.0
    lock: float = 0.5
    lateral: float = 1.0
    yaw: float = 1.0
    switch: float = 2.0e-4
    lat_scale: float = 1.0  # [m]
    lat_huber: float = 0.0  # lateral term linear beyond |e_lat| = lat_huber x lat_scale (0: never)
    yaw_scale: float = 0.5  # [rad/s]
    yaw_time: float = 0.0  # [s] yaw term x yaw_time / the stop's ideal time v0/(mu g) (0: off)
    lock_slip: float = -0.5  # kappa below this counts as a locked wheel
    lock_speed: float = 3.0  # ... when the vehicle is faster than this [m/s]

    def __post_init__(self):
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise ConfigError(f"reward weight {f.name} must be a finite number, got {v!r}")
        for name in ("distance", "lock", "lateral", "yaw", "switch"):
            if getattr(self, name) < 0:
                raise ConfigError(f"reward weight {name} must be >= 0")
        if self.lat_scale <= 0 or self.yaw_scale <= 0:
            raise ConfigError("reward lat_scale and yaw_scale must be positive")
        if self.yaw_time < 0:
            raise ConfigError("reward yaw_time must be >= 0 (0: the yaw term not scaled)")
        if self.lat_huber < 0:
            raise ConfigError("reward lat_huber must be >= 0 (0: the quadratic lateral term)")


def reward_weights(value: Any) -> RewardWeights:
    """``None`` (defaults), a RewardWeights or a mapping of its fields (strict)."""
    if value is None:
        return RewardWeights()
    if isinstance(value, RewardWeights):
        return value
    if isinstance(value, Mapping):
        valid = [f.name for f in dataclasses.fields(RewardWeights)]
        for k in value:
            if k not in valid:
                raise ConfigError(unknown_key_message(k, valid, "reward_weights"))
        return RewardWeights(**value)
    raise ConfigError(f"reward_weights must be a mapping, got {value!r}")


@dataclasses.dataclass(frozen=True)
class EcuEstimator:
    """The env ECU's speed estimators (``AbsBrakingEnv`` "Observation Space", indices 17, 22).

    Fields (SI): ``vest_decel`` / ``vest_accel`` [m/s^2]: largest fall / rise rate of the
    reference speed (fastest wheel); ``obs_gain`` [1/s]: pull of the fused estimate towards the
    wheel-speed reference; ``obs_amax`` [m/s^2]: at most this fast; ``obs_pfree`` [Pa]: a wheel
    braked below this rolls free (a two-sided reference); ``v_low`` [m/s]: the inner loops apply
    fully below this estimated speed (Bosch: 7 km/h).
    """

    vest_decel: float = 1.2 * G
    vest_accel: float = 0.5 * G
    obs_gain: float = 20.0
    obs_amax: float = 0.2
    obs_pfree: float = 2.0e5
    v_low: float = 7.0 / 3.6
    #: the sensor monitor (``sensor_monitor``): a reading that falls by more than ``mon_dv``
    #: [m/s] in one ECU period (2 ms: 1500 m/s^2, five times what a wheel locking under full
    #: pressure reaches in this model) is a signal loss; one that stays bit for bit the same
    #: over ``mon_nsame`` periods (50 ms) while it reads faster than ``mon_vmin`` [m/s] is stuck
    #: (a tone ring at 5 m/s passes a tooth every 9 ms)
    mon_dv: float = 3.0
    mon_nsame: int = 25
    mon_vmin: float = 5.0
    #: ``free_wheel_reference``: the estimate falls at up to ``obs_free_amax`` [m/s^2] (the
    #: reference speed's own limit, 1.2 g) towards an unbraked wheel (caliper below
    #: ``obs_pfree``) that is not spinning up: its filtered acceleration below the car's
    #: measured one plus ``obs_free_atol`` [m/s^2] (a wheel spinning back up after a release
    #: reaches 10-50 m/s^2; a rolling one follows the car within its filter's lag)
    obs_free_amax: float = 1.2 * G
    obs_free_atol: float = 1.0


@dataclasses.dataclass(frozen=True)
class TaskParams:
    """Validated constants of the braking task (module docstring; ``AbsBrakingEnv``
    "Arguments" for the meaning of each)."""

    action_mode: str = "continuous"
    channels: int = 4
    privileged: bool = False
    control_period: float = 2.0e-3  # [s]
    n_ecu: int = 1  # ECU periods per decision
    slip_source: str = "estimate"
    slip_target_max: float = 0.25
    slip_target_mid: float | None = None
    slip_gain: float = 10.0
    slip_gain_speed: float = 20.0  # [m/s]
    pressure_target_max_bar: float = 160.0
    p_band: float = 4.0e5  # [Pa] "pressure_target": pressure error of a full-rate command
    residual_scale: float = 1.0
    residual_modulator: str = "valve"
    shaping: float = 0.0
    shaping_gamma: float = 0.99
    max_episode_time: float = 20.0  # [s]
    v_stop: float = 0.1  # [m/s]
    weights: RewardWeights = dataclasses.field(default_factory=RewardWeights)
    filter_cutoff: float = 15.0  # [Hz] wheel-acceleration observation (SensorParams)
    r_nominal: float = 0.334  # [m] the ECU's calibrated rolling radius (BrakingCore.r_nominal)
    radius_adaptation: bool = False  # the ECU learns its rolling radius in the lead-in
    sensor_monitor: bool = False  # the ECU replaces an implausible wheel-speed signal
    free_wheel_reference: bool = False  # the speed estimate follows a stable unbraked wheel down
    estimator: EcuEstimator = dataclasses.field(default_factory=EcuEstimator)

    def __post_init__(self) -> None:
        _check_choices(self)
        _check_inner_loops(self)
        _check_episode(self)

    def pack(self) -> np.ndarray:
        """The kernel's constant array ``cst`` (``kernel.C_*`` slots)."""
        w = self.weights
        e = self.estimator
        slots = {
            K.C_DT: self.control_period,
            K.C_FC: self.filter_cutoff,
            K.C_R_NOM: self.r_nominal,
            K.C_VEST_DECEL: e.vest_decel,
            K.C_VEST_ACCEL: e.vest_accel,
            K.C_W_DIST: w.distance,
            K.C_W_LOCK: w.lock,
            K.C_W_LAT: w.lateral,
            K.C_W_YAW: w.yaw,
            K.C_W_SWITCH: w.switch,
            K.C_LOCK_SLIP: w.lock_slip,
            K.C_LOCK_SPEED: w.lock_speed,
            K.C_V_STOP: self.v_stop,
            K.C_T_MAX: self.max_episode_time,
            K.C_LAT_SCALE: w.lat_scale,
            K.C_LAT_HUBER: w.lat_huber,
            K.C_YAW_SCALE: w.yaw_scale,
            K.C_YAW_TIME: w.yaw_time,
            K.C_OBS_FREE: e.obs_free_amax if self.free_wheel_reference else 0.0,
            K.C_OBS_FREE_ATOL: e.obs_free_atol,
            K.C_N_CH: self.channels,
            K.C_PRIV: 1.0 if self.privileged else 0.0,
            K.C_MODE: MODE_CODE[self.action_mode],
            K.C_N_ECU: self.n_ecu,
            K.C_SLIP_MAX: self.slip_target_max,
            K.C_SLIP_GAIN: self.slip_gain,
            K.C_SLIP_TRUE: 1.0 if self.slip_source == "true" else 0.0,
            K.C_P_MAX: self.pressure_target_max_bar * 1.0e5,
            K.C_P_BAND: self.p_band,
            K.C_RES_SCALE: self.residual_scale,
            K.C_V_LOW: e.v_low,
            K.C_OBS_GAIN: e.obs_gain,
            K.C_OBS_AMAX: e.obs_amax,
            K.C_OBS_PFREE: e.obs_pfree,
            K.C_W_SHAPE: self.shaping,
            K.C_GAMMA: self.shaping_gamma,
            K.C_SLIP_VREF: self.slip_gain_speed,
            K.C_SLIP_MID: 0.0 if self.slip_target_mid is None else float(self.slip_target_mid),
            K.C_RES_VALVE: 1.0 if self.residual_modulator == "valve" else 0.0,
            K.C_MON: 1.0 if self.sensor_monitor else 0.0,
            K.C_MON_DV: e.mon_dv,
            K.C_MON_NSAME: float(e.mon_nsame),
            K.C_MON_VMIN: e.mon_vmin,
        }
        if sorted(slots) != list(range(K.C_N)):  # pragma: no cover - layout guard
            raise RuntimeError("TaskParams.pack does not fill every kernel.C_* slot once")
        cst = np.zeros(K.C_N)
        for k, v in slots.items():
            cst[k] = v
        return cst


def _check_choices(t: TaskParams) -> None:
    for name in ("radius_adaptation", "sensor_monitor", "free_wheel_reference"):
        if not isinstance(getattr(t, name), bool):
            raise ConfigError(f"{name} must be True or False, got {getattr(t, name)!r}")
    if t.action_mode not in ACTION_MODES:
        raise ConfigError(
            f"unknown action_mode {t.action_mode!r}; valid: {', '.join(ACTION_MODES)}"
        )
    if t.residual_modulator not in RESIDUAL_MODULATORS:
        raise ConfigError(
            f"unknown residual_modulator {t.residual_modulator!r}; valid: "
            f"{', '.join(RESIDUAL_MODULATORS)}"
        )
    if t.slip_source not in SLIP_SOURCES:
        raise ConfigError(
            f"unknown slip_source {t.slip_source!r}; valid: {', '.join(SLIP_SOURCES)}"
        )
    if t.channels not in (3, 4) or isinstance(t.channels, bool):
        raise ConfigError(
            f"channels must be 4 (one per wheel) or 3 (rear select-low), got {t.channels!r}"
        )


def _check_inner_loops(t: TaskParams) -> None:
    for name, lo, hi in (
        ("slip_target_max", 0.0, 1.0),
        ("slip_gain", 0.0, 1000.0),
        ("slip_gain_speed", 0.0, 100.0),
        ("pressure_target_max_bar", 0.0, 400.0),
        ("residual_scale", 0.0, 2.0),
    ):
        v = getattr(t, name)
        if not (isinstance(v, (int, float)) and lo < v <= hi):
            raise ConfigError(f"{name} must be a number in ({lo}, {hi}], got {v!r}")
    mid = t.slip_target_mid
    if mid is not None and not (isinstance(mid, (int, float)) and 0.0 < mid < t.slip_target_max):
        raise ConfigError(
            f"slip_target_mid must be None (linear scale) or in (0, slip_target_max), got {mid!r}"
        )


def _check_episode(t: TaskParams) -> None:
    s = t.shaping
    if not (isinstance(s, (int, float)) and math.isfinite(s) and s >= 0):
        raise ConfigError(f"shaping must be a finite weight >= 0, got {s!r}")
    if not (isinstance(t.shaping_gamma, (int, float)) and 0.0 < t.shaping_gamma <= 1.0):
        raise ConfigError(f"shaping_gamma must be in (0, 1], got {t.shaping_gamma!r}")
    m = t.max_episode_time
    if not (isinstance(m, (int, float)) and 0 < m <= 120):
        raise ConfigError(f"max_episode_time must be in (0, 120] s, got {m!r}")
    if not (isinstance(t.v_stop, (int, float)) and 0 < t.v_stop < 3):
        raise ConfigError(f"v_stop must be in (0, 3) m/s, got {t.v_stop!r}")
