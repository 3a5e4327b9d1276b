"""The options of a braking env as one value: :class:`CoreConfig`.

``gymnasium.make(id, **kwargs)``, ``AbsBrakingEnv(**kwargs)``, the batched VectorEnv, the SB3
adapter and the plant mixture all build one frozen :class:`CoreConfig` from their keyword
arguments (:meth:`CoreConfig.of`: an unknown name raises TypeError naming the closest) and hand
it to :class:`~abs_gym.envs.core.BrakingCore`, which validates and derives everything from it
once. The fields, their defaults and meaning are the env's arguments (``AbsBrakingEnv``
"Arguments"); a saved policy's env kwargs are these names.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from abs_gym.envs.task import TaskParams
from abs_gym.envs.task import reward_weights as reward_weights_of
from abs_gym.errors import ConfigError
from abs_gym.params.loading import unknown_key_message
from abs_gym.params.surface import DEFAULT_FRICTION_SCALING


@dataclasses.dataclass(frozen=True)
class CoreConfig:
    """Every constructor option of a braking env (module docstring); values as given (the
    core parses and checks them)."""

    # the task: action mode and its inner loops, reward, episode end (-> TaskParams)
    action_mode: str = "continuous"
    channels: int = 4
    control_period: float | None = None
    decision_period: float | None = None
    slip_source: str = "estimate"
    slip_target_max: float = 0.25
    slip_target_mid: float | None = None
    slip_gain: float = 10.0
    slip_gain_speed: float = 20.0
    pressure_target_max_bar: float = 160.0
    residual_scale: float = 1.0
    residual_modulator: str = "valve"
    shaping: float = 0.0
    shaping_gamma: float = 0.99
    privileged: bool = False
    max_episode_time: float = 20.0
    v_stop: float = 0.1
    reward_weights: Any = None
    radius_adaptation: bool = False
    sensor_monitor: bool = False
    free_wheel_reference: bool = False
    # the episodes: what each one draws
    tyre_model: Any = "random"
    surface: Any = "random"
    manoeuvre: Any = "straight"
    speed: Any = None
    road: Any = None
    faults: Any = None
    suite: Any = None
    turn_hand_wheel_deg: float | None = None
    pedal_apply_time: float | None = None
    # the plant: parameter objects or files, the ECU's sensors, the physics step
    vehicle: Any = None
    tyre: Any = None
    transient: Any = None
    brakes: Any = None
    abs_params: Any = None
    sensor: Any = None
    friction_scaling: str = DEFAULT_FRICTION_SCALING
    dt: float | None = None
    parallel: bool | None = None

    def __post_init__(self):
        if self.parallel not in (None, True, False):
            raise ConfigError(f"parallel must be None (auto), True or False, got {self.parallel!r}")

    @classmethod
    def of(cls, config: CoreConfig | None = None, /, **kwargs: Any) -> CoreConfig:
        """``config`` (default: the defaults) with the options ``kwargs`` changed; TypeError
        for a name that is no option."""
        for k in kwargs:
            if k not in FIELDS:
                raise TypeError(unknown_key_message(k, FIELDS, "braking env option"))
        if config is None:
            return cls(**kwargs)
        if not isinstance(config, CoreConfig):
            raise TypeError(f"config must be a CoreConfig, got {type(config).__name__}")
        return dataclasses.replace(config, **kwargs) if kwargs else config

    def replace(self, **kwargs: Any) -> CoreConfig:
        """A copy with the options ``kwargs`` changed (:meth:`of`)."""
        return CoreConfig.of(self, **kwargs)

    def task(self) -> TaskParams:
        """The task's constants of these options (validated; the ECU's periods, filter and
        rolling radius are filled in by the core)."""
        return TaskParams(
            action_mode=self.action_mode, channels=self.channels,
            privileged=bool(self.privileged), slip_source=self.slip_source,
            slip_target_max=self.slip_target_max, slip_target_mid=self.slip_target_mid,
            slip_gain=self.slip_gain, slip_gain_speed=self.slip_gain_speed,
            pressure_target_max_bar=self.pressure_target_max_bar,
            residual_scale=self.residual_scale, residual_modulator=self.residual_modulator,
            shaping=self.shaping, shaping_gamma=self.shaping_gamma,
            max_episode_time=self.max_episode_time, v_stop=self.v_stop,
            weights=reward_weights_of(self.reward_weights),
            radius_adaptation=self.radius_adaptation, sensor_monitor=self.sensor_monitor,
            free_wheel_reference=self.free_wheel_reference,
        )  # fmt: skip


#: the option names (the env's keyword arguments)
FIELDS = tuple(f.name for f in dataclasses.fields(CoreConfig))
