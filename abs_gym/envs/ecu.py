"""The env ECU's timing and calibration: how many physics steps make a control (ECU) period
and how many ECU periods a decision, the ECU's calibrated rolling radius and its adaptation,
and the parameters of the ECU's Bosch ABS (the residual mode's, and the plant's lead-in).
:class:`~abs_gym.envs.core.BrakingCore` checks and derives these once at construction."""

from __future__ import annotations

import math

from abs_gym.errors import ConfigError
from abs_gym.params.sensors import SensorParams

#: default decision period per mode [s]; None = the control (ECU) period. The target modes
#: hold their action for 10 ms (five ECU periods; docs/results.md, "Action modes")
DEFAULT_DECISION_PERIOD = {
    "valve": None,
    "pressure_rate": None,
    "continuous": None,
    "pressure_target": 0.01,
    "slip_target": 0.01,
    "residual": 0.01,
}

#: the ECU's rolling-radius adaptation (``radius_adaptation``): it averages the front wheels'
#: free-rolling radius over the last ``ADAPT_WINDOW`` seconds of the lead-in (every ECU period),
#: learns at most a factor ``1 +- ADAPT_MAX`` (a production ECU's tyre tolerance compensation
#: covers a few per cent; +-15 % also covers a temporary spare wheel) and nothing below
#: ``ADAPT_V_MIN`` [m/s]
ADAPT_WINDOW = 0.5
ADAPT_MAX = 0.15
ADAPT_V_MIN = 5.0


def _whole_multiple(value: float, unit: float) -> int:
    """``value / unit`` if it is a whole number >= 1, else 0."""
    n = int(round(value / unit))
    if n >= 1 and math.isfinite(value) and abs(n * unit - value) < 1e-9 * max(1.0, value):
        return n
    return 0


def control_steps(period: float, dt: float, sensor: SensorParams, action_mode: str, bosch) -> int:
    """Physics steps per control (ECU) period; checks the period against the physics step,
    the tone ring's read period and (residual mode) the Bosch ECU period."""
    n_sub = _whole_multiple(period, dt)
    if not n_sub:
        raise ConfigError(
            f"control_period ({period} s) must be a whole multiple of the physics step ({dt} s)"
        )
    if sensor.kind == "tone_ring" and not _whole_multiple(period, sensor.ecu_period):
        raise ConfigError(
            f"control_period ({period} s) must be a whole multiple of the tone ring's read period "
            f"(sensor ecu_period {sensor.ecu_period} s)"
        )
    if action_mode == "residual" and bosch is not None and abs(period - bosch.period) > 1e-12:
        raise ConfigError(
            f"action_mode 'residual' needs control_period equal to the Bosch ECU period "
            f"({bosch.period} s), got {period} s"
        )
    return n_sub


def decision_steps(decision_period: float | None, action_mode: str, period: float) -> int:
    """ECU periods per decision (the mode's default when ``decision_period`` is None)."""
    dp = DEFAULT_DECISION_PERIOD.get(action_mode) if decision_period is None else decision_period
    dp = period if dp is None else float(dp)
    n_ecu = _whole_multiple(dp, period)
    if not n_ecu:
        raise ConfigError(
            f"decision_period ({decision_period} s) must be a whole multiple of the control "
            f"(ECU) period ({period} s)"
        )
    return n_ecu


def _bosch_params(abs_params):
    from abs_gym.params.abs import BoschAbsParams, default_bosch_abs
    from abs_gym.params.loading import resolve_params

    return resolve_params(abs_params, BoschAbsParams, default_bosch_abs,
                          BoschAbsParams.from_yaml, "abs_params")  # fmt: skip


def ecu_radius(sensor: SensorParams, tyre, vehicle) -> float:
    """[m] the env ECU's calibrated rolling radius: ``sensor.r_nominal`` if set, else derived
    from the tyre (:func:`abs_gym.sim.calibration.ecu_rolling_radius`; 0.334 m for the default
    tyre). The Bosch ABS configuration's ``r_nominal`` does not set it (the env's ECU is
    described by its SensorParams)."""
    from abs_gym.sim.calibration import ecu_rolling_radius

    if sensor.r_nominal is not None:
        return float(sensor.r_nominal)
    return ecu_rolling_radius(tyre, vehicle)
