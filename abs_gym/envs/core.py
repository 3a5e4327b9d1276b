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

from abs_gym import _background
from abs_gym.envs import kernel as K
from abs_gym.envs import observation as ob
from abs_gym.envs.actions import action_space, observation_space, per_wheel_actions
from abs_gym.envs.config import CoreConfig
from abs_gym.envs.ecu import (  # noqa: F401  (the ECU's timing and calibration, re-exported)
    ADAPT_MAX,
    ADAPT_V_MIN,
    ADAPT_WINDOW,
    DEFAULT_DECISION_PERIOD,
    _bosch_params,
    control_steps,
    decision_steps,
    ecu_radius,
)
from abs_gym.envs.lead_in import LeadIn
from abs_gym.envs.options import (
    EpisodeChoice,
    OptionSet,
    manoeuvre_name,
    parse_options,
    suite_options,
)
from abs_gym.envs.score import (  # noqa: F401  (the episode's score, re-exported)
    FINAL_FLAGS,
    LEGACY_METRICS,
    SCORE_METRICS,
    episode_score,
    friction_limit_ratio,
)
from abs_gym.envs.semantics import (  # noqa: F401  (semantics_differences re-exported)
    SEMANTICS_VERSION,
    action_semantics,
    semantics_differences,
)
from abs_gym.envs.task import (  # noqa: F401  (ACTION_MODES, MODE_CODE, SLIP_SOURCES re-exported)
    ACTION_MODES,
    MODE_CODE,
    SLIP_SOURCES,
    G,
    RewardWeights,
    TaskParams,
)
from abs_gym.errors import SimulationError
from abs_gym.params.road import RoadProfile
from abs_gym.params.sensors import (
    FaultSpec,
    SensorParams,
    parse_faults,
    resolve_sensor,
)
from abs_gym.physics import state as S
from abs_gym.physics.peak_slip import peak_slip
from abs_gym.sim.batch import PARALLEL_MIN_ROWS, VehicleBatch
from abs_gym.sim.controllers import BoschAbs
from abs_gym.sim.r13h import env_episodes
from abs_gym.sim.ride import check_road_speed
from abs_gym.sim.scenarios import Scenario, braking_scenarios
from abs_gym.sim.simulator import health_error

#: re-draws of one row in one reset before its options count as unable to make an episode
MAX_REDRAWS = 16
_TERM_KEYS = tuple(f"reward_{name}" for name in K.TERM_NAMES)


def manoeuvre_scenarios(
    turn_hand_wheel_deg: float | None = None, pedal_apply_time: float | None = None
) -> dict[str, Scenario]:
    """The env's manoeuvres as scenarios (:func:`abs_gym.sim.scenarios.braking_scenarios`)."""
    return braking_scenarios(turn_hand_wheel_deg, pedal_apply_time)


class BrakingCore:
    """N braking episodes advanced together (module docstring).

    ``config``: the options as one :class:`~abs_gym.envs.config.CoreConfig` (what the envs
    build from their keyword arguments); ``kwargs`` (the same names) change it. ``sensor``: the wheel-speed sensors and the ECU's signal processing (a
    :class:`~abs_gym.params.sensors.SensorParams`, ``"ideal"`` (default) or ``"tone_ring"``);
    ``faults``: the faults of every episode (FaultSpecs; ``reset(options={"faults": ...})``
    sets them per episode). The other arguments: ``AbsBrakingEnv`` "Arguments".
    """

    def __init__(self, n_envs: int = 1, config: CoreConfig | None = None, **kwargs: Any):
        #: the options (:class:`~abs_gym.envs.config.CoreConfig`; ``kwargs`` change them)
        self.config = c = CoreConfig.of(config, **kwargs)
        task = c.task()  # the task's constants first: a bad option fails before the plant
        # a cold start: the vehicle step in a second process, the env's helpers here meanwhile
        # (before the plant's parameter-time kernels, so that they are in the cache when the
        # child's env kernel reaches them after the step)
        _background.start(env=True)
        _background.compile_share()
        _background.compile_here()
        self.n = int(n_envs)
        self.parallel = (self.n >= PARALLEL_MIN_ROWS) if c.parallel is None else bool(c.parallel)
        self.sensor: SensorParams = resolve_sensor(c.sensor)
        self.faults: tuple[FaultSpec, ...] = parse_faults(c.faults)
        self.options: OptionSet = dataclasses.replace(
            parse_options(c.tyre_model, c.surface, c.manoeuvre, c.speed, c.road),
            faults=self.faults,
            sensor_noise=self.sensor.kind == "tone_ring",
        )
        if c.suite is not None:  # draw each episode from a suite's cells (abs_gym.envs.suites)
            self.options = suite_options(self.options, c.suite)
        self.scenarios = manoeuvre_scenarios(c.turn_hand_wheel_deg, c.pedal_apply_time)
        bosch_p = _bosch_params(c.abs_params)
        self.batch = VehicleBatch(
            self.n, vehicle=c.vehicle, tyre=c.tyre, transient=c.transient, brakes=c.brakes,
            controller=BoschAbs(bosch_p), friction_scaling=c.friction_scaling, sensor=self.sensor,
            **({} if c.dt is None else {"dt": c.dt}),
        )  # fmt: skip
        #: [m] the ECU's calibrated rolling radius (:func:`ecu_radius`); the default Bosch ABS
        #: (``abs_params`` None: the residual mode's) uses the same; a given one its own
        self.r_nominal = ecu_radius(self.sensor, self.batch.sim.tyre, self.batch.sim.vehicle)
        if c.abs_params is None and self.r_nominal != bosch_p.r_nominal:
            bosch_p = dataclasses.replace(bosch_p, r_nominal=self.r_nominal)
            self.batch.qa[:] = bosch_p.pack()
        bosch = BoschAbs(bosch_p)
        #: the parameters of the ECU's Bosch ABS (with the ECU's rolling radius)
        self.abs_params = bosch_p
        self.dt = self.batch.dt
        # the R13-H test runs as episodes: {label: (Scenario, FrictionMap)} (their own surface)
        self.fixed_episodes = env_episodes(self.batch.sim.vehicle.a)
        period = self.sensor.ecu_period if c.control_period is None else float(c.control_period)
        self.n_sub = control_steps(period, self.dt, self.sensor, c.action_mode, bosch)
        self.control_period = period
        self.n_ecu = decision_steps(c.decision_period, c.action_mode, period)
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
        """What the env's action and observation mean, as plain JSON values
        (:func:`abs_gym.envs.semantics.action_semantics`)."""
        return action_semantics(self.task, self.control_period, self.decision_period, self.n_obs)

    # ---- spaces and actions ----------------------------------------------------------------

    def single_observation_space(self) -> spaces.Box:
        return observation_space(self.n_obs)

    def single_action_space(self) -> spaces.Space:
        return action_space(self.action_mode, self.channels)

    def commands(self, actions: Any) -> np.ndarray:
        """Validate the (n, channels) actions and expand them to per-wheel actions (n, 4) in
        [-1, 1] (:func:`abs_gym.envs.actions.per_wheel_actions`, written into one array)."""
        return per_wheel_actions(actions, self.n, self.channels, self.action_mode, self.ACT)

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
        """Episode score (added to ``info`` at the episode's end; :func:`episode_score`)."""
        return episode_score(
            self.batch.X[i], self.E[i], bool(self.FLAGS[i, 0]), bool(self.failed[i]),
            self.errors[i], self.choices[i].faults, self.task.sensor_monitor,
        )  # fmt: skip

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
