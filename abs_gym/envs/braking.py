"""``AbsBrakingEnv``: learning anti-lock braking by brake-pressure modulation."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from abs_gym.envs.config import CoreConfig
from abs_gym.envs.core import BrakingCore
from abs_gym.envs.options import manoeuvre_name, override


class AbsBrakingEnv(gym.Env):
    """Emergency braking of a 14-DOF passenger car with transient tyres; the agent modulates
    the brake pressure of each wheel below the driver's demand, as an ABS does.

    ## Description
    The plant is abs_gym's numba simulator (section 2 of *"Influence of tyre transience on
    anti-lock braking"*): a 14-DOF vehicle (BMW 320i data), a PAC2002 Magic Formula tyre with one
    of the paper's three transient tyre models (stretched string, modified stretched string,
    contact mass), brakes with a hydraulic modulator per wheel (inlet/outlet solenoid valves,
    switching delays, orifice-limited rates). Each episode starts at brake application: the
    driver has cruised at the initial speed (and, in the ``"turn"`` manoeuvre, turned the hand
    wheel counter-clockwise at 0.2 s, by ``turn_hand_wheel_deg``, and held it), then demands full
    braking through the master cylinder (120 bar within ``pedal_apply_time``). The agent cannot brake harder than the driver; it
    can only hold or release pressure, as a real ABS.

    ## Action Space
    ``action_mode`` (all but ``"valve"``: ``Box(-1, 1, (channels,), float32)``, actions outside
    the box clipped; a NaN or wrongly shaped action raises ValueError). The action is held for
    the decision period; the modes with an inner loop recompute the modulator command from it
    every ECU period (``control_period``, 2 ms) inside the numba kernel:

    | mode | action a per channel | a = 0 means | physical meaning |
    |---|---|---|---|
    | ``"valve"`` | ``MultiDiscrete([3] * channels)``: 0 release, 1 hold, 2 apply | (1 = hold) | the modulator's inlet/outlet solenoid states (switching delays apply) |
    | ``"pressure_rate"`` (alias ``"continuous"``) | -1 full release .. +1 full apply | hold the pressure | commanded caliper pressure rate as a fraction of the orifice limit (a proportional valve, lag ``tau_continuous``) |
    | ``"pressure_target"`` | target ``p* = p_max (a + 1)/2``, ``p_max = pressure_target_max_bar`` (160 bar) | ``p* = 80 bar`` | the modulator tracks ``p*`` on the measured caliper pressure: rate command ``clip((p* - p)/4 bar, -1, 1)``; never above the master pressure |
    | ``"slip_target"`` | target slip ``k* = -slip_target_max (a + 1)/2`` (linear, 0 .. -0.25); with ``slip_target_mid=m``: ``k* = -m (slip_target_max/m)^a`` (log scale) | ``k* = -0.125`` (log: ``-m``) | an inner wheel-slip loop drives each wheel to ``k*``: rate command ``clip(slip_gain min(1, v_hat/slip_gain_speed) (k - k*), -1, 1)`` (gain 10 per unit slip, falling below 20 m/s because the slip dynamics speed up as 1/v), full apply below 7 km/h; ``k`` is the ECU's slip estimate (``slip_source="estimate"``, default) or the true slip (``"true"``, idealised studies) |
    | ``"residual"`` | correction: valve command ``round(c_Bosch + residual_scale a)`` in -1/0/+1 (``residual_modulator="valve"``, default), or pressure rate ``clip(c_Bosch + residual_scale a, -1, 1)`` (``"rate"``) | the Bosch ABS, bit for bit (``"valve"``) | the paper's 8-phase ABS (its own speed estimate, abs_bosch.py) runs in the kernel every ECU period; ``"valve"``: the sum, rounded (ties away from 0), drives the valve modulator as the Bosch baseline does, so a = 0 is the baseline's trajectory bit for bit and a correction of 0.5 or more moves the valve state by one step; ``"rate"`` (the mode before the ECU calibration work): the sum as a pressure rate without solenoid delays, a = 0 up to 7 % from the baseline |

    ``channels=4``: FL, FR, RL, RR; ``channels=3``: FL, FR and one rear channel driving both rear
    wheels (select-low hardware). The driver demands full braking (120 bar); no mode brakes
    harder than the master cylinder.

    ``decision_period`` [s]: a whole multiple of ``control_period``; default 10 ms for
    ``"pressure_target"``, ``"slip_target"`` and ``"residual"``, the control period (2 ms) for
    ``"valve"`` and ``"pressure_rate"`` (their v0 behaviour). One ``step()`` = one decision.

    ## Observation Space
    ``Box(-8, 8, (27,), float64)`` (35 with ``privileged=True``): what an ABS/ESC ECU measures,
    scaled by powers of two (exact; :func:`abs_gym.envs.observation.decode_observation`):

    | index | signal | unit | scale |
    |---|---|---|---|
    | 0-3 | wheel speed FL FR RL RR (the sensor's reading, ``sensor=``) | rad/s | 1/64 |
    | 4-7 | wheel angular acceleration (differentiated, 15 Hz low-pass) | rad/s^2 | 1/512 |
    | 8-11 | caliper pressure FL FR RL RR | Pa | 2^-24 (~168 bar -> 1) |
    | 12 | master-cylinder pressure | Pa | 2^-24 |
    | 13 | longitudinal acceleration (body x, SAE) | m/s^2 | 1/16 |
    | 14 | lateral acceleration (body y, SAE right) | m/s^2 | 1/16 |
    | 15 | yaw rate (SAE, clockwise positive) | rad/s | 1/2 |
    | 16 | hand-wheel angle (SAE: left negative) | rad | 1/4 |
    | 17 | reference speed: fastest wheel, falling at most 1.2 g | m/s | 1/64 |
    | 18-21 | previous action per wheel (valve: -1/0/+1) | - | 1 |
    | 22 | ECU vehicle-speed estimate (accelerometer + wheel speeds) | m/s | 1/64 |
    | 23-26 | ECU slip estimate per wheel (from index 22) | - | 1 |
    | 27 | (privileged) true vehicle speed | m/s | 1/64 |
    | 28-31 | (privileged) true longitudinal slip kappa | - | 1 |
    | 32 | (privileged) surface peak friction mu | - | 1 |
    | 33 | (privileged) lateral deviation from the intended path | m | 1/4 |
    | 34 | (privileged) heading error | rad | 1 |

    ECU state estimation (every ECU period, in the kernel): ``v_hat`` integrates the measured
    longitudinal acceleration and is pulled up towards the fastest wheel's speed (each wheel's
    ``omega r_nom`` corrected by the yaw rate for its lateral position) with gain 20 1/s, at
    most 0.2 m/s^2 (a wheel overshooting the car's speed must not drag it up), and pulled
    towards (also down to) a wheel braked below 2 bar, which rolls free. So it holds when all
    four wheels slip together (wet, snow), where index 17 reads low by about the slip. Slip
    estimate: ``omega r_nom / (v_hat - r y_wheel) - 1``. The Bosch baseline keeps its own
    estimate (the paper's, index 17's law).

    ## Rewards
    Per step (one decision), the sum of six terms, each in ``info``
    (``reward_distance`` ... ``reward_shaping``) and summing to the reward; the first five
    are summed over the ECU periods of the decision (``dt_c`` each):

    ``r = -w_d ds/d_ideal - w_l dt_c n_lock/4 - w_y dt_c (e_lat/1 m)^2
          - w_r dt_c ((r - U c_path)/0.5 rad/s)^2 - w_s sum|u - u_prev|/8 + F``

    with ``ds`` the path length travelled, ``d_ideal = v0^2/(2 mu g)`` the ideal stopping
    distance at the surface's peak friction (so the distance terms of an episode sum to
    ``-w_d`` x braking distance / ideal distance, whatever the shaping), ``n_lock`` the number
    of wheels with slip below -0.5 while the car is faster than 3 m/s, ``e_lat`` the lateral
    deviation from the intended path (the straight line, or the arc the car was on at brake
    application), ``c_path`` that path's curvature, ``u`` the modulator commands. Default
    weights ``w_d=1, w_l=0.5, w_y=1, w_r=1, w_s=2e-4`` (``reward_weights={...}``). With
    ``reward_weights={"lat_huber": h}`` (h > 0) the lateral term is the Huber form of
    ``e_lat/1 m``: quadratic up to ``h`` and linear (with the same slope at the joint) beyond,
    so that large, hardly controllable deviations (a snow turn) do not dominate the return.
    With ``reward_weights={"yaw_time": T}`` (T > 0 s) the yaw-rate term is scaled by
    ``T / t_ideal``, ``t_ideal = v0/(mu g)`` the ideal stopping time: an episode's yaw terms then
    sum to about ``-w_r T`` x the mean of ``((r - U c_path)/0.5 rad/s)^2`` over the stop, whatever
    its length (unscaled, a 2 s dry stop weighs its yaw errors three times less than a 6 s snow
    stop, as the distance term does not).

    ``F = shaping (shaping_gamma Phi(s') - Phi(s))`` is potential-based shaping (Ng, Harada &
    Russell 1999) with ``Phi(s) = -v^2/(2 mu g)/d_ideal``, minus the remaining ideal stopping
    distance in units of ``d_ideal`` (-1 at brake application), and ``Phi = 0`` at the terminal
    state (stopped). Off by default (``shaping=0``). Invariance: with ``shaping_gamma`` equal to
    the learner's discount per decision, the optimal policies of the discounted task are
    unchanged (Ng et al., Theorem 1); with ``shaping_gamma = 1`` the shaping terms of an episode
    that stops sum to exactly ``shaping`` (the undiscounted return, i.e. the score, is shifted
    by a constant, so its ranking of policies is unchanged). Per step at ``shaping_gamma = 1``,
    distance term + F ~ ``v dt (|a|/(mu g) - 1)/d_ideal``: zero while the car decelerates at
    the surface's peak friction, negative otherwise.

    ## Starting State
    At brake application after the lead-in: speed ``speed`` (default 70 km/h, the paper's),
    wheels free rolling, tyres in their steady state, in the turn steady cornering.

    ## Episode End
    Terminated when the vehicle speed falls below ``v_stop`` (0.1 m/s): the car has stopped.
    Truncated after ``max_episode_time`` (20 s) of braking. A numerical failure of the
    simulation terminates the episode with ``info["numerical_failure"] = True`` and
    ``info["error"]`` (the observation stays finite); ``reset()`` is then required. A reset
    whose lead-in fails numerically raises SimulationError (the batched envs re-draw that row
    instead and report it in ``info["reset_redraws"]``, ``info["reset_errors"]``). At the end
    ``info`` holds the score: ``braking_distance_m``, ``ideal_distance_m``,
    ``friction_limit_ratio`` (ideal / actual; also under its old name ``abs_efficiency``),
    ``stopping_time_s``, ``max_lateral_deviation_m``, ``final_heading_error_rad``,
    ``wheel_lock_time_s`` (mean over the four wheels of the time spent with slip below -0.5
    while faster than 3 m/s), ``episode_return``.

    ## Arguments
    ``gymnasium.make("abs_gym/AbsBraking-v3", **kwargs)``. The defaults below are the class's
    (and the ``-v2`` ids'); the main id ``abs_gym/AbsBraking-v3`` registers the task that SB3's
    PPO learns with its default hyperparameters over them (``abs_gym.envs.TASK_V3``):
    ``action_mode="slip_target"``, ``slip_target_mid=0.1``, ``shaping=1``,
    ``shaping_gamma=1``, ``reward_weights={"lateral": 0, "yaw": 0}``, random tyre model,
    surface and manoeuvre, ``speed=(50/3.6, 90/3.6)``; kwargs override them.

    * ``action_mode``: ``"valve"`` | ``"pressure_rate"`` (= ``"continuous"``, the default) |
      ``"pressure_target"`` | ``"slip_target"`` | ``"residual"``; ``channels``: 4 | 3;
    * ``decision_period`` [s]; ``slip_source`` (``"estimate"`` | ``"true"``),
      ``slip_target_max`` (0.25), ``slip_target_mid`` (None: linear scale), ``slip_gain`` (10),
      ``slip_gain_speed`` (20 m/s), ``pressure_target_max_bar`` (160), ``residual_scale`` (1),
      ``residual_modulator`` (``"valve"`` | ``"rate"``); ``shaping`` (0), ``shaping_gamma`` (0.99): see the tables above;
    * ``tyre_model``: ``"stretched_string"`` | ``"modified_string"`` | ``"contact_mass"`` |
      ``"random"`` | a list of names (drawn per episode);
    * ``surface``: ``"dry"`` | ``"wet"`` | ``"snow"`` | ``"random"`` | a list | a friction
      coefficient | a ``(mu_lo, mu_hi)`` range | a ``Surface`` | a ``FrictionMap`` (mu per
      contact point: split, jump, patches, checkerboard; :mod:`abs_gym.params.road`);
    * ``manoeuvre``: ``"straight"`` | ``"turn"`` | ``"random"`` | an UN R13-H test
      (``"adhesion_utilisation"``, ``"mu_jump_high_low"``, ``"mu_jump_low_high"``,
      ``"split_mu"``, ``"no_lock_high_speed"``: each of its runs is an episode with the run's own
      friction map and speed, ``surface`` and ``speed`` do not apply; the hand wheel stays
      straight, the env has no steering driver) | a run ``"<test>/<run>"`` | a list | a
      :class:`~abs_gym.sim.scenarios.Scenario` (its own speed and programmes, on the episode's
      ``surface``: e.g. an R13-H run with other test conditions);
    * ``road``: ``"flat"`` (default) | an ISO 8608 class ``"A"``..``"H"`` (a new seed per
      episode) | a ``RoadProfile`` (fixed) | a list of these (drawn per episode); a road beyond
      its validity limits at the fastest initial speed the episodes can draw (the car's road
      holding, the cross-slope of independent tracks: class E above 20.9 m/s, F above 6.5 m/s,
      G and H; docs/road.md) raises ConfigError at construction and at ``reset(options=...)``;
    * ``speed``: initial speed [m/s] or a ``(lo, hi)`` range (default None: the scenario's
      70 km/h, the paper's);
    * ``control_period``: [s], default the Bosch ECU period (2 ms; a whole multiple of the 1 ms
      physics step): no longer than the ABS's own cycle, so a learned controller is not
      handicapped against the baseline, and short against the 10-20 ms wheel-slip dynamics;
    * ``privileged``: add true speed, slips, mu and path errors to the observation;
    * ``max_episode_time``, ``v_stop``, ``reward_weights``, ``render_mode``
      (``"rgb_array"``: a dashboard image; ``"human"``: the same in a matplotlib window);
    * ``parallel``: None (default: the batched env runs its rows under ``prange`` from 64 rows
      on, serially below), True or False;
    * ``vehicle``, ``tyre``, ``transient``, ``brakes``, ``abs_params``, ``dt``: plant
      parameters (objects or YAML paths), defaults from ``configs/``;
    * ``friction_scaling``: how a surface scales the tyre, ``"curve"`` (default) | ``"peak"`` |
      ``"curve_file_sigma"`` | ``"curve^K"`` with 0 <= K <= 1 (:mod:`abs_gym.params.surface`);
    * ``turn_hand_wheel_deg``, ``pedal_apply_time``: the driver of the manoeuvres (defaults
      :data:`abs_gym.sim.scenarios.TURN_HAND_WHEEL_DEG`, ``PEDAL_APPLY_TIME``);
    * ``sensor``: the wheel-speed sensors and the env's ECU, ``"ideal"`` (default: the true
      spins), ``"tone_ring"`` (48 teeth, edge timing every ECU period, seeded tooth-pitch noise)
      or a :class:`~abs_gym.params.sensors.SensorParams` (also the ECU period = default
      ``control_period``, the 15 Hz acceleration filter, the rolling radius: calibrated for
      the env's tyre unless ``r_nominal`` is set, :mod:`abs_gym.sim.calibration`); every
      wheel-speed signal above (indices 0-7, 17, 22-26) and the residual mode's Bosch ABS use
      its reading;
    * ``radius_adaptation``: the ECU learns its rolling radius in the free-rolling lead-in of
      each episode (default False; docs/sensors.md, "ECU calibration");
    * ``sensor_monitor``: the ECU's plausibility check of the wheel-speed signals (default
      False): a reading that falls faster than a wheel can decelerate (a signal loss) or stays
      bit for bit the same over 50 ms above 5 m/s (stuck) is rejected for the episode and the
      axle partner's reading used in its place, in every signal above (indices 0-7, 17, 22-26)
      and the inner loops; ``info["sensors_rejected"]`` names the wheels at the episode's end.
      Healthy sensors are never rejected (the same episodes bit for bit; tested). The Bosch
      ABS (its own ECU) does not use it. docs/sensors.md, "Sensor monitor";
    * ``free_wheel_reference``: the ECU's speed estimate (index 22) falls at up to 1.2 g towards
      an unbraked wheel that is not spinning up (default False: at most 0.2 m/s^2, as towards
      any wheel); without it the accelerometer integral runs away above the car when the car
      slides (it misses ``U' = a_x + V r``) and the slip-target loop releases every brake. The
      Bosch ABS does not use it. docs/sensors.md, "The env ECU's speed estimate in a slide";
    * ``faults``: faults of every episode (:class:`~abs_gym.params.sensors.FaultSpec`s or
      mappings: sensor dropout / stuck, inlet / outlet valve stuck, weak return pump; onsets
      after the brake application); docs/sensors.md;
    * ``suite``: draw each episode from a named suite's cells (:mod:`abs_gym.envs.suites`:
      ``"paper"``, ``"robust"``, ``"r13h"``; one extra draw per episode, ``info["cell"]``);
      ``reset`` options then apply in every cell.

    ``reset(options={"tyre_model": ..., "surface": ..., "manoeuvre": ..., "speed": ...,
    "road": ..., "faults": ..., "sensor": ...})`` overrides the constructor's choice for that
    episode; ``info["tyre_model"]``, ``info["surface"]``, ``info["manoeuvre"]``, ``info["road"]``,
    ``info["sensor"]`` report it as plain strings, ``info["faults"]`` the faults as dicts.
    Randomness comes only
    from ``self.np_random`` (``reset(seed=...)``).

    ## Version History
    One place: CHANGELOG.md, "Env ids: versions" (v0-v3 and what changed since, with no change of
    the dynamics of any healthy run: the ECU calibration, ``radius_adaptation``,
    ``sensor_monitor``, the residual mode's valve modulator).
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 25}

    def __init__(self, render_mode: str | None = None, **kwargs: Any):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"unknown render_mode {render_mode!r}; valid: {self.metadata['render_modes']}"
            )
        self.render_mode = render_mode
        self.core = BrakingCore(1, CoreConfig.of(**kwargs))
        self.observation_space = self.core.single_observation_space()
        self.action_space = self.core.single_action_space()
        self._needs_reset = True
        self._hist: dict[str, list] | None = None
        self._fig = None

    # ---- properties ----
    @property
    def control_period(self) -> float:
        return self.core.control_period

    @property
    def decision_period(self) -> float:
        return self.core.decision_period

    @property
    def action_mode(self) -> str:
        return self.core.action_mode

    def truth(self) -> dict[str, Any]:
        """Privileged truth (speed, slips, peak slips, loads, mu, path errors)."""
        return self.core.truth(0)

    def action_semantics(self) -> dict[str, Any]:
        """What the action and observation mean (:meth:`BrakingCore.action_semantics`)."""
        return self.core.action_semantics()

    # ---- gymnasium API ----
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        opts = override(self.core.options, options)
        if options:
            self.core.check_roads(opts)
        choice = opts.sample(self.np_random)
        self.core.reset_rows([0], [choice])
        self._needs_reset = False
        info = self.core.choice_info(0)
        if self.render_mode is not None:
            self._hist = {
                k: [] for k in ("t", "speed", "wheel_speed", "slip", "pressure", "X", "Y")
            }
            self._record()
        return self.core.OBS[0].copy(), info

    def step(self, action):
        if self._needs_reset:
            raise RuntimeError(
                "AbsBrakingEnv: call reset() before step() (episode ended or not started)"
            )
        core = self.core
        cmd = core.commands(action)
        core.step(cmd)
        terminated = bool(core.FLAGS[0, 0])
        truncated = bool(core.FLAGS[0, 1])
        reward = float(core.TERMS[0].sum())
        info = core.choice_info(0)
        info.update(core.terms_info(0))
        if terminated or truncated:
            info.update(core.final_info(0))
            self._needs_reset = True
        if self._hist is not None:
            self._record()
        return core.OBS[0].copy(), reward, terminated, truncated, info

    def _record(self):
        b = self.core.batch
        h = self._hist
        x = b.X[0]
        from abs_gym.physics import state as S

        h["t"].append(x[S.S_T])
        h["speed"].append(float(np.hypot(x[S.S_U], x[S.S_V])))
        h["wheel_speed"].append(x[S.S_OMEGA : S.S_OMEGA + 4] * x[S.O_RE : S.O_RE + 4])
        h["slip"].append(x[S.O_KAPPA : S.O_KAPPA + 4].copy())
        h["pressure"].append(x[S.O_PCAL : S.O_PCAL + 4].copy())
        h["X"].append(x[S.S_X])
        h["Y"].append(x[S.S_Y])

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode")
            return None
        from abs_gym.envs.render import dashboard

        h = {k: np.asarray(v) for k, v in (self._hist or {}).items()}
        ch = self.core.choices[0]
        title = (
            f"{ch.tyre_model.value}, {ch.surface.name}, {manoeuvre_name(ch.manoeuvre)}"
            if ch
            else ""
        )
        img = dashboard(h, title)
        if self.render_mode == "human":
            import matplotlib.pyplot as plt

            if self._fig is None:
                self._fig = plt.figure()
            plt.figure(self._fig.number)
            plt.clf()
            plt.imshow(img)
            plt.axis("off")
            plt.pause(0.001)
            return None
        return img

    def close(self):
        if self._fig is not None:
            import matplotlib.pyplot as plt

            plt.close(self._fig)
            self._fig = None
