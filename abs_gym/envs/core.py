"""The braking task over N rows: shared by the single env and the batched VectorEnv.

:class:`BrakingCore` owns a :class:`~abs_gym.sim.batch.VehicleBatch` (the plant: all physics),
the task bookkeeping ``E`` and the numba task kernel (:mod:`abs_gym.envs.kernel`: sensors,
reward terms, episode end). ``AbsBrakingEnv`` is this core with N = 1; ``AbsBrakingVectorEnv``
with N rows; neither adds physics or reward code of its own.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from gymnasium import spaces

from abs_gym.envs import kernel as K
from abs_gym.envs import observation as ob
from abs_gym.envs.lead_in import LeadIn
from abs_gym.envs.options import (
    EpisodeChoice,
    OptionSet,
    manoeuvre_name,
    parse_options,
    suite_options,
)
from abs_gym.envs.task import (  # noqa: F401  (ACTION_MODES, MODE_CODE, SLIP_SOURCES re-exported)
    ACTION_MODES,
    MODE_CODE,
    SLIP_SOURCES,
    G,
    RewardWeights,
    TaskParams,
)
from abs_gym.envs.task import reward_weights as reward_weights_of
from abs_gym.errors import ConfigError, SimulationError
from abs_gym.params.road import RoadProfile
from abs_gym.params.sensors import (
    WHEEL_NAMES,
    FaultSpec,
    SensorParams,
    parse_faults,
    resolve_sensor,
)
from abs_gym.params.surface import DEFAULT_FRICTION_SCALING
from abs_gym.physics import state as S
from abs_gym.physics.peak_slip import peak_slip
from abs_gym.sim.batch import PARALLEL_MIN_ROWS, VehicleBatch
from abs_gym.sim.controllers import BoschAbs
from abs_gym.sim.r13h import env_episodes
from abs_gym.sim.ride import check_road_speed
from abs_gym.sim.scenarios import Scenario, braking_scenarios
from abs_gym.sim.simulator import health_error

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

#: version of :meth:`BrakingCore.action_semantics`'s record
SEMANTICS_VERSION = 1


def semantics_differences(recorded: dict, actual: dict) -> list[str]:
    """The differences between a policy's recorded action semantics and an env's, one line
    each (``"decision_period: trained with 0.01, this env 0.002"``); empty when they agree.
    A key missing on one side counts as a difference (a setting the other mode reads)."""
    out = []
    for k in sorted(set(recorded) | set(actual)):
        if k == "version":
            continue
        a, b = recorded.get(k, "<not set>"), actual.get(k, "<not set>")
        if isinstance(a, float) and isinstance(b, float):
            same = math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
        else:
            same = a == b
        if not same:
            out.append(f"{k}: trained with {a!r}, this env {b!r}")
    return out


#: the episode's score, added to ``info`` at its end (see AbsBrakingEnv "Episode End")
SCORE_METRICS = (
    "braking_distance_m",
    "ideal_distance_m",
    "friction_limit_ratio",
    "stopping_time_s",
    "max_lateral_deviation_m",
    "final_heading_error_rad",
    "wheel_lock_time_s",
)
#: old names of score keys, still in ``info`` (as aliases) and read from old result files:
#: ``abs_efficiency`` was v0^2 / (2 mu g) / distance, which is no bound (rolling resistance,
#: drag and the load dependence of mu are in the plant: it reaches 1.005), so it is now
#: ``friction_limit_ratio``; the benchmark's efficiency is the ceiling's
#: (``agents.benchmark.ceiling.ceiling_efficiency``)
LEGACY_METRICS = {"abs_efficiency": "friction_limit_ratio"}
FINAL_FLAGS = ("stopped", "numerical_failure")
#: re-draws of one row in one reset before its options count as unable to make an episode
MAX_REDRAWS = 16
_TERM_KEYS = tuple(f"reward_{name}" for name in K.TERM_NAMES)


def friction_limit_ratio(distance: float, ideal_distance: float) -> float:
    """``ideal_distance / distance``: the stop's length against the friction limit v0^2 /
    (2 mu_peak g) of a point mass (formerly ``abs_efficiency``; not a bound: drag, rolling
    resistance and the load dependence of mu let a stop reach it). NaN when ``distance <= 0``."""
    return ideal_distance / distance if distance > 0 else float("nan")


def manoeuvre_scenarios(
    turn_hand_wheel_deg: float | None = None, pedal_apply_time: float | None = None
) -> dict[str, Scenario]:
    """The env's manoeuvres as scenarios (:func:`abs_gym.sim.scenarios.braking_scenarios`)."""
    return braking_scenarios(turn_hand_wheel_deg, pedal_apply_time)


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


class BrakingCore:
    """N braking episodes advanced together (module docstring).

    ``sensor``: the wheel-speed sensors and the ECU's signal processing (a
    :class:`~abs_gym.params.sensors.SensorParams`, ``"ideal"`` (default) or ``"tone_ring"``);
    ``faults``: the faults of every episode (FaultSpecs; ``reset(options={"faults": ...})``
    sets them per episode). The other arguments: ``AbsBrakingEnv`` "Arguments".
    """

    def __init__(
        self,
        n_envs: int = 1,
        *,
        action_mode: str = "continuous",
        channels: int = 4,
        tyre_model: Any = "random",
        surface: Any = "random",
        manoeuvre: Any = "straight",
        speed: Any = None,
        control_period: float | None = None,
        decision_period: float | None = None,
        slip_source: str = "estimate",
        slip_target_max: float = 0.25,
        slip_target_mid: float | None = None,
        slip_gain: float = 10.0,
        slip_gain_speed: float = 20.0,
        pressure_target_max_bar: float = 160.0,
        residual_scale: float = 1.0,
        residual_modulator: str = "valve",
        shaping: float = 0.0,
        shaping_gamma: float = 0.99,
        privileged: bool = False,
        max_episode_time: float = 20.0,
        v_stop: float = 0.1,
        reward_weights: Any = None,
        dt: float | None = None,
        vehicle=None,
        tyre=None,
        transient=None,
        brakes=None,
        abs_params=None,
        parallel: bool | None = None,
        friction_scaling: str = DEFAULT_FRICTION_SCALING,
        turn_hand_wheel_deg: float | None = None,
        pedal_apply_time: float | None = None,
        sensor: Any = None,
        faults: Any = None,
        road: Any = None,
        suite: Any = None,
        radius_adaptation: bool = False,
        sensor_monitor: bool = False,
    ):
        if parallel not in (None, True, False):
            raise ConfigError(f"parallel must be None (auto), True or False, got {parallel!r}")
        # the task's constants first: a bad argument fails before the plant is built
        task = TaskParams(
            action_mode=action_mode, channels=channels, privileged=bool(privileged),
            slip_source=slip_source, slip_target_max=slip_target_max,
            slip_target_mid=slip_target_mid, slip_gain=slip_gain,
            slip_gain_speed=slip_gain_speed, pressure_target_max_bar=pressure_target_max_bar,
            residual_scale=residual_scale, residual_modulator=residual_modulator,
            shaping=shaping, shaping_gamma=shaping_gamma,
            max_episode_time=max_episode_time, v_stop=v_stop,
            weights=reward_weights_of(reward_weights), radius_adaptation=radius_adaptation,
            sensor_monitor=sensor_monitor,
        )  # fmt: skip
        self.n = int(n_envs)
        self.parallel = (self.n >= PARALLEL_MIN_ROWS) if parallel is None else bool(parallel)
        self.sensor: SensorParams = resolve_sensor(sensor)
        self.faults: tuple[FaultSpec, ...] = parse_faults(faults)
        self.options: OptionSet = dataclasses.replace(
            parse_options(tyre_model, surface, manoeuvre, speed, road),
            faults=self.faults,
            sensor_noise=self.sensor.kind == "tone_ring",
        )
        if suite is not None:  # draw each episode from a suite's cells (abs_gym.envs.suites)
            self.options = suite_options(self.options, suite)
        self.scenarios = manoeuvre_scenarios(turn_hand_wheel_deg, pedal_apply_time)
        bosch_p = _bosch_params(abs_params)
        self.batch = VehicleBatch(
            self.n, vehicle=vehicle, tyre=tyre, transient=transient, brakes=brakes,
            controller=BoschAbs(bosch_p), friction_scaling=friction_scaling, sensor=self.sensor,
            **({} if dt is None else {"dt": dt}),
        )  # fmt: skip
        #: [m] the ECU's calibrated rolling radius (:func:`ecu_radius`); the default Bosch ABS
        #: (``abs_params`` None: the residual mode's) uses the same; a given one its own
        self.r_nominal = ecu_radius(self.sensor, self.batch.sim.tyre, self.batch.sim.vehicle)
        if abs_params is None and self.r_nominal != bosch_p.r_nominal:
            bosch_p = dataclasses.replace(bosch_p, r_nominal=self.r_nominal)
            self.batch.qa[:] = bosch_p.pack()
        bosch = BoschAbs(bosch_p)
        #: the parameters of the ECU's Bosch ABS (with the ECU's rolling radius)
        self.abs_params = bosch_p
        self.dt = self.batch.dt
        # the R13-H test runs as episodes: {label: (Scenario, FrictionMap)} (their own surface)
        self.fixed_episodes = env_episodes(self.batch.sim.vehicle.a)
        period = self.sensor.ecu_period if control_period is None else float(control_period)
        self.n_sub = control_steps(period, self.dt, self.sensor, action_mode, bosch)
        self.control_period = period
        self.n_ecu = decision_steps(decision_period, action_mode, period)
        self.decision_period = self.n_ecu * period
        self.task = dataclasses.replace(
            task,
            control_period=period,
            n_ecu=self.n_ecu,
            filter_cutoff=self.sensor.filter_cutoff,
            r_nominal=self.r_nominal,
        )
        self.cst = self.task.pack()
        if self.task.radius_adaptation:
            self.batch.radius_window = ADAPT_WINDOW
        self.check_roads(self.options)
        self._allocate()

    def check_roads(self, options: OptionSet) -> None:
        """ConfigError if a rough road the episodes of ``options`` can draw is beyond its
        validity limits at the fastest speed they can start with (road holding and cross-slope,
        :mod:`abs_gym.sim.ride`; docs/road.md, "Validity limits"). Construction and
        ``reset(options=...)`` call it, so a refused combination never reaches a reset."""
        vehicle = self.batch.sim.vehicle
        for o in options.cells or (options,):
            roads = [r for r in o.roads if r is not None]
            if not roads:
                continue
            v = 0.0
            for m in o.manoeuvres:
                if isinstance(m, Scenario):
                    v = max(v, m.v0)
                elif m in self.fixed_episodes:  # an R13-H run: its own speed
                    v = max(v, self.fixed_episodes[m][0].v0)
                elif o.speed_range is not None:
                    v = max(v, o.speed_range[1])
                else:
                    v = max(v, self.scenarios[m].v0)
            for r in roads:
                prof = RoadProfile(r) if isinstance(r, str) else r
                label = repr(r) if isinstance(r, str) else "a RoadProfile"
                check_road_speed(
                    prof, vehicle, v, f"env options: road {label}, episodes from up to {v:.3g} m/s"
                )

    def _allocate(self) -> None:
        """Per-row arrays of the task kernel and the bookkeeping of the episodes."""
        n = self.n
        self.n_obs = ob.obs_size(self.privileged)
        # the lead-ins through the env's step kernel: one compile of the vehicle step, not two
        self.batch.lead_in_kernel = LeadIn(self.n_obs)
        self.E = np.zeros((n, K.E_N))
        self.OBS = np.zeros((n, self.n_obs))
        self.TERMS = np.zeros((n, K.N_TERMS))
        self.FLAGS = np.zeros((n, 2), dtype=np.bool_)
        self.ACT = np.ones((n, 4))
        self.CMD = np.ones((n, 4))
        self.failed = np.zeros(n, dtype=bool)
        self.errors: list[str | None] = [None] * n
        #: per row: the draws whose lead-in failed at a reset (each re-drawn, reset_drawn)
        self.reset_redraws = np.zeros(n, dtype=np.int64)
        #: per row: the episodes ended by a numerical failure of a step
        self.step_failures = np.zeros(n, dtype=np.int64)
        self.choices: list[EpisodeChoice | None] = [None] * n
        self._choice_infos: list[dict | None] = [None] * n  # per episode, built on first use
        self._kappa_peak = np.zeros((n, 4))
        self._peak_cache: dict = {}

    # ---- the task's settings (TaskParams) ---------------------------------------------------

    @property
    def action_mode(self) -> str:
        return self.task.action_mode

    @property
    def channels(self) -> int:
        return int(self.task.channels)

    @property
    def privileged(self) -> bool:
        return self.task.privileged

    @property
    def weights(self) -> RewardWeights:
        return self.task.weights

    @property
    def slip_source(self) -> str:
        return self.task.slip_source

    @property
    def shaping(self) -> float:
        return float(self.task.shaping)

    @property
    def shaping_gamma(self) -> float:
        return float(self.task.shaping_gamma)

    @property
    def cmd_mode(self) -> int:
        """Modulator mode of the commands: 0 valve (the valve mode, the residual mode with
        ``residual_modulator="valve"``), 1 continuous (every other mode)."""
        if self.action_mode == "valve":
            return 0
        if self.action_mode == "residual" and self.task.residual_modulator == "valve":
            return 0
        return 1

    # ---- what the action and the observation mean ------------------------------------------

    def action_semantics(self) -> dict[str, Any]:
        """What the env's action and observation mean, as plain JSON values: the record a saved
        policy keeps (``policy_io.json`` "semantics") and is checked against
        (:func:`semantics_differences`). The action mode (``"continuous"`` as its current name
        ``"pressure_rate"``), channels, control and decision periods, the observation layout
        (version, size, privileged) and the settings of the mode's inner loop; settings another
        mode does not read are left out."""
        t = self.task
        mode = "pressure_rate" if t.action_mode == "continuous" else t.action_mode
        out: dict[str, Any] = {
            "version": SEMANTICS_VERSION,
            "action_mode": mode,
            "channels": int(t.channels),
            "control_period": float(self.control_period),
            "decision_period": float(self.decision_period),
            "observation_layout": ob.OBS_LAYOUT_VERSION,
            "observation_size": int(self.n_obs),
            "privileged": bool(t.privileged),
        }
        if mode == "slip_target":
            out.update(
                slip_source=t.slip_source,
                slip_target_max=float(t.slip_target_max),
                slip_target_mid=None if t.slip_target_mid is None else float(t.slip_target_mid),
                slip_gain=float(t.slip_gain),
                slip_gain_speed=float(t.slip_gain_speed),
            )
        elif mode == "pressure_target":
            out["pressure_target_max_bar"] = float(t.pressure_target_max_bar)
        elif mode == "residual":
            out["residual_scale"] = float(t.residual_scale)
            out["residual_modulator"] = t.residual_modulator
        return out

    # ---- spaces ----------------------------------------------------------------------------

    def single_observation_space(self) -> spaces.Box:
        return spaces.Box(-ob.OBS_BOUND, ob.OBS_BOUND, (self.n_obs,), np.float64)

    def single_action_space(self) -> spaces.Space:
        if self.action_mode == "valve":
            return spaces.MultiDiscrete([3] * self.channels)
        return spaces.Box(-1.0, 1.0, (self.channels,), np.float32)

    # ---- actions -----------------------------------------------------------------------------

    def commands(self, actions: Any) -> np.ndarray:
        """Validate the (n, channels) actions and expand them to per-wheel actions (n, 4) in
        [-1, 1] (valve: -1 release, 0 hold, +1 apply); the kernel turns them into modulator
        commands each ECU period."""
        a = np.asarray(actions)
        want = (self.n, self.channels)
        if a.shape != want:
            if self.n == 1 and a.shape == (self.channels,):
                a = a.reshape(want)
            else:
                raise ValueError(
                    f"action must have shape {want[1:] if self.n == 1 else want}, got {a.shape}"
                )
        if self.action_mode == "valve":
            if not np.issubdtype(a.dtype, np.integer):
                af = a.astype(np.float64)
                if not np.all(np.isfinite(af)) or np.any(af != np.round(af)):
                    raise ValueError(
                        f"valve actions must be integers 0 (release), 1 (hold), 2 (apply); got {a.tolist()}"
                    )
                a = af.astype(np.int64)
            if np.any((a < 0) | (a > 2)):
                raise ValueError(
                    f"valve actions must be 0 (release), 1 (hold) or 2 (apply); got {a.tolist()}"
                )
            c = a.astype(np.float64) - 1.0
        else:
            c = a.astype(np.float64)
            if not np.isfinite(c).all():
                raise ValueError(f"{self.action_mode} actions must be finite, got {a.tolist()}")
            np.minimum(c, 1.0, out=c)  # documented: outside the box -> clipped
            np.maximum(c, -1.0, out=c)
        cmd = self.ACT
        if self.channels == 4:
            cmd[:] = c
        else:
            cmd[:, :3] = c
            cmd[:, 3] = c[:, 2]
        return cmd

    # ---- reset ---------------------------------------------------------------------------------

    def reset_rows(self, rows, choices: list[EpisodeChoice], on_error: str = "raise") -> dict:
        """Start the episodes ``choices`` in ``rows`` (lead-in to the brake application).

        A lead-in that fails numerically raises SimulationError (``on_error="raise"``, the
        single env), or with ``"report"`` leaves that row to be re-drawn and returns
        ``{row: why}`` (the other rows start their episodes); :meth:`reset_drawn` re-draws."""
        b = self.batch
        final = []
        for i, ch in zip(rows, choices, strict=True):
            if isinstance(ch.manoeuvre, Scenario):  # its own speed, on the episode's surface
                scen = ch.manoeuvre
                ch = dataclasses.replace(ch, speed=None)
            elif ch.manoeuvre in self.fixed_episodes:  # an R13-H run: its own map and speed
                scen, fmap = self.fixed_episodes[ch.manoeuvre]
                ch = dataclasses.replace(ch, surface=fmap, speed=None)
            else:
                scen = self.scenarios[ch.manoeuvre]
            final.append(ch)
            sens = self.sensor if ch.sensor is None else ch.sensor
            if sens is not self.sensor:
                control_steps(self.control_period, self.dt, sens, self.action_mode, None)
            rng = None if ch.noise_seed is None else np.random.default_rng(ch.noise_seed)
            b.configure(
                i,
                scen,
                ch.tyre_model,
                ch.surface,
                abs_on=False,
                cmd_mode=self.cmd_mode,
                v0=ch.speed,
                road=ch.road,
                sensor=sens,
                faults=ch.faults,
                rng=rng,
            )
        choices = final
        failed = b.reset(list(rows), on_error=on_error)
        for i, ch in zip(rows, choices, strict=True):
            if i in failed:
                failed[i] = f"reset of env row {i} ({self._describe(i, ch)}): {failed[i]}"
                self.failed[i] = True
                self.errors[i] = failed[i]
                continue
            x = b.X[i]
            v0 = math.hypot(x[S.S_U], x[S.S_V])
            mu = b.RS[i, S.RS_MU_PEAK]
            self.E[i, K.E_D_IDEAL] = v0 * v0 / (2.0 * mu * G)
            self.E[i, K.E_WSCALE] = self._wheel_scale(i, x)
            K.task_reset_row(x, b.RS[i], self.E[i], b.sim.pv, b.qa, self.cst, self.OBS[i])
            self.failed[i] = False
            self.errors[i] = None
            self.choices[i] = ch
            self._choice_infos[i] = None
            self._kappa_peak[i] = self._peak_slips(i, x)
        return failed

    def _wheel_scale(self, i: int, x: np.ndarray) -> float:
        """The ECU's wheel-speed correction factor of row ``i``'s episode: 1 without
        ``radius_adaptation``; with it, the front wheels' free-rolling radius averaged over the
        lead-in's last ``ADAPT_WINDOW`` s (:attr:`VehicleBatch.free_radius`: ``(U - r y_w) /
        omega_w`` against the vehicle's reference speed, a speed signal independent of the
        wheel speeds such as satellite navigation; here the true speed of each front corner)
        over the calibrated radius, clipped to ``1 +- ADAPT_MAX``; 1 below ``ADAPT_V_MIN``. The
        driven rear wheels carry the lead-in's drive slip: they take the front factor."""
        if not self.task.radius_adaptation:
            return 1.0
        r = float(self.batch.free_radius[i])
        if not math.isfinite(r) or x[S.S_U] < ADAPT_V_MIN:
            return 1.0
        f = r / self.r_nominal
        return min(1.0 + ADAPT_MAX, max(1.0 - ADAPT_MAX, f))

    def reset_drawn(self, rows, options: OptionSet, rngs) -> dict[int, list[str]]:
        """Start new episodes in ``rows``, each drawn from ``options`` with its row's generator
        ``rngs[i]``: the batched envs' reset. A row whose lead-in fails numerically is re-drawn
        (its generator's next draw: a new road seed, tyre, surface, speed ...) while the other
        rows go on; each failed draw is counted in :attr:`reset_redraws`. Returns
        ``{row: [why each failed draw failed]}`` for the rows that were re-drawn (empty when
        none was). A row whose draws fail :data:`MAX_REDRAWS` + 1 times in a row raises
        SimulationError: its options cannot make a healthy episode."""
        pending = [int(i) for i in rows]
        out: dict[int, list[str]] = {}
        for _ in range(MAX_REDRAWS + 1):
            choices = [options.sample(rngs[i]) for i in pending]
            failed = self.reset_rows(pending, choices, on_error="report")
            if not failed:
                return out
            for i, why in failed.items():
                out.setdefault(i, []).append(why)
                self.reset_redraws[i] += 1
            pending = [i for i in pending if i in failed]
        i = pending[0]
        raise SimulationError(
            f"env row {i}: {MAX_REDRAWS + 1} draws in a row failed in their lead-in, so its "
            f"options cannot make a healthy episode; the last: {out[i][-1]}"
        )

    def _describe(self, i: int, ch: EpisodeChoice) -> str:
        road = "flat" if ch.road is None else f"ISO 8608 {ch.road.iso_class}, seed {ch.road.seed}"
        return (
            f"{ch.tyre_model.value}, {ch.surface.name}, {manoeuvre_name(ch.manoeuvre)}, "
            f"{self.batch.scenario(i).v0:.3g} m/s, road {road}"
        )

    def _peak_slips(self, i: int, x: np.ndarray) -> np.ndarray:
        """Peak-friction slip per wheel at the load at brake application (cached)."""
        rs = self.batch.RS[i]
        fz = x[S.O_FZ : S.O_FZ + 4]
        key = (rs[S.RS_MUX : S.RS_MUX + 4].tobytes(), np.round(fz, -1).tobytes())
        out = self._peak_cache.get(key)
        if out is None:
            p = self.batch.sim.p
            out = np.array(
                [
                    peak_slip(p, float(fz[w]), float(rs[S.RS_MUX + w]), float(rs[S.RS_MUY + w]))
                    for w in range(4)
                ]
            )
            if len(self._peak_cache) > 1024:
                self._peak_cache.clear()
            self._peak_cache[key] = out
        return out

    # ---- step ----------------------------------------------------------------------------------

    def step(self, act: np.ndarray) -> None:
        """Advance every row by one decision period with per-wheel actions ``act`` (n, 4)
        (from :meth:`commands`)."""
        b = self.batch
        kern = K.env_step_parallel if self.parallel else K.env_step_serial
        kern(
            b.X,
            b.RS,
            self.E,
            *b.plant_args(),
            act,
            self.CMD,
            self.dt,
            self.n_sub,
            self.cst,
            self.OBS,
            self.TERMS,
            self.FLAGS,
            b.BAD,
        )
        if (b.BAD >= 0).any():
            for i in np.nonzero(b.BAD >= 0)[0]:
                if not self.failed[i]:
                    self.step_failures[i] += 1
                self.failed[i] = True
                self.errors[i] = str(
                    health_error(b.X[i], int(b.BAD[i]), f"env row {i}", b.sim.pv, b.sim.p)
                )
            for i in np.nonzero(self.failed)[0]:
                self.FLAGS[i, 0] = True
                self.FLAGS[i, 1] = False
                self.TERMS[i] = 0.0
                self.OBS[i] = np.nan_to_num(
                    self.OBS[i], nan=0.0, posinf=ob.OBS_BOUND, neginf=-ob.OBS_BOUND
                )

    # ---- info ------------------------------------------------------------------------------------

    def choice_info(self, i: int) -> dict[str, Any]:
        """The episode's choices of row ``i`` (a fresh dict per call; built once per episode)."""
        c = self._choice_infos[i]
        if c is None:
            ch = self.choices[i]
            c = {
                "tyre_model": ch.tyre_model.value,
                "surface": ch.surface.name,
                "manoeuvre": manoeuvre_name(ch.manoeuvre),
                "mu": float(ch.surface.mu),
                "initial_speed_mps": float(self.batch.scenario(i).v0),
                "road": "flat" if ch.road is None else f"ISO 8608 {ch.road.iso_class}",
                "sensor": self.batch.row_sensor(i).kind,
                "cell": ch.cell,
                "faults": [f.describe() for f in ch.faults],
            }
            self._choice_infos[i] = c
        return {**c, "faults": list(c["faults"])}

    def terms_info(self, i: int) -> dict[str, float]:
        return dict(zip(_TERM_KEYS, self.TERMS[i].tolist(), strict=True))

    def final_info(self, i: int) -> dict[str, Any]:
        """Episode score (added to ``info`` at the episode's end)."""
        b = self.batch
        e = self.E[i]
        x = b.X[i]
        dist = float(x[S.S_DIST] - e[K.E_DIST0])
        d_ideal = float(e[K.E_D_IDEAL])
        out = {
            "braking_distance_m": dist,
            "ideal_distance_m": d_ideal,
            "friction_limit_ratio": friction_limit_ratio(dist, d_ideal),
            "stopping_time_s": float(x[S.S_T] - e[K.E_T0]),
            "max_lateral_deviation_m": float(e[K.E_MAXLAT]),
            "final_heading_error_rad": float(e[K.E_HEAD]),
            "wheel_lock_time_s": float(e[K.E_LOCK]),
            "episode_return": float(e[K.E_RET]),
            "stopped": bool(self.FLAGS[i, 0] and not self.failed[i]),
            "numerical_failure": bool(self.failed[i]),
            "faults": [f.describe() for f in self.choices[i].faults],
        }
        if self.task.sensor_monitor:  # the wheels whose sensor the ECU judged faulty
            out["sensors_rejected"] = [WHEEL_NAMES[w] for w in range(4) if e[K.E_SFLAG + w] > 0.5]
        for old, new in LEGACY_METRICS.items():
            out[old] = out[new]
        if self.failed[i]:
            out["error"] = self.errors[i]
        return out

    @property
    def wheel_speed_scale(self) -> np.ndarray:
        """Per row the ECU's wheel-speed correction factor of the episode (its adapted over
        its calibrated rolling radius; 1 without ``radius_adaptation``), a copy, shape (n,)."""
        return self.E[:, K.E_WSCALE].copy()

    @property
    def rolling_radius(self) -> np.ndarray:
        """Per row the rolling radius [m] the ECU uses this episode (calibrated x adapted)."""
        return self.E[:, K.E_WSCALE] * self.r_nominal

    @property
    def kappa_peak(self) -> np.ndarray:
        """Privileged: per row and wheel the slip of the steady-state Magic Formula's peak
        braking force at the load at brake application, on the episode's surface (a read-only
        view, shape ``(n, 4)``; updated at each reset of a row)."""
        v = self._kappa_peak.view()
        v.flags.writeable = False
        return v

    def truth(self, i: int) -> dict[str, Any]:
        """Privileged truth of row ``i`` (for oracles and research; not an ECU signal)."""
        b = self.batch
        x = b.X[i]
        return {
            "speed": float(math.hypot(x[S.S_U], x[S.S_V])),
            "omega": x[S.S_OMEGA : S.S_OMEGA + 4].copy(),
            "kappa": x[S.O_KAPPA : S.O_KAPPA + 4].copy(),
            "kappa_peak": self._kappa_peak[i].copy(),
            "alpha": x[S.O_ALPHA : S.O_ALPHA + 4].copy(),
            "fz": x[S.O_FZ : S.O_FZ + 4].copy(),
            "mu": float(b.RS[i, S.RS_MU_PEAK]),
            "position": x[S.S_X : S.S_Y + 1].copy(),
            "lateral_deviation": float(self.E[i, K.E_LAT]),
            "heading_error": float(self.E[i, K.E_HEAD]),
        }
