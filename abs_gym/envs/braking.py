"""``AbsBrakingEnv``: learning anti-lock braking by brake-pressure modulation."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from abs_gym.envs.core import BrakingCore
from abs_gym.envs.options import override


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
    ``action_mode="continuous"`` (default): ``Box(-1, 1, (channels,), float32)``, the commanded
    caliper pressure rate as a fraction of the hydraulic limit per channel (-1 full release,
    0 hold, +1 full apply; apply never exceeds the master-cylinder pressure). Actions outside
    the box are clipped. ``action_mode="valve"``: ``MultiDiscrete([3] * channels)``: 0 release
    (outlet valve open), 1 hold (both closed), 2 apply (inlet open), the modulator's solenoid
    states. ``channels=4``: FL, FR, RL, RR; ``channels=3``: FL, FR and one rear channel driving
    both rear wheels (select-low hardware). A NaN or wrongly shaped action raises ValueError.

    ## Observation Space
    ``Box(-8, 8, (22,), float64)`` (30 with ``privileged=True``): what an ABS/ESC ECU measures,
    scaled by powers of two (exact; :func:`abs_gym.envs.observation.decode_observation`):

    | index | signal | unit | scale |
    |---|---|---|---|
    | 0-3 | wheel speed FL FR RL RR | rad/s | 1/64 |
    | 4-7 | wheel angular acceleration (differentiated, 15 Hz low-pass) | rad/s^2 | 1/512 |
    | 8-11 | caliper pressure FL FR RL RR | Pa | 2^-24 (~168 bar -> 1) |
    | 12 | master-cylinder pressure | Pa | 2^-24 |
    | 13 | longitudinal acceleration (body x, SAE) | m/s^2 | 1/16 |
    | 14 | lateral acceleration (body y, SAE right) | m/s^2 | 1/16 |
    | 15 | yaw rate (SAE, clockwise positive) | rad/s | 1/2 |
    | 16 | hand-wheel angle (SAE: left negative) | rad | 1/4 |
    | 17 | reference-speed estimate from the wheel speeds | m/s | 1/64 |
    | 18-21 | previous modulator command per wheel | - | 1 |
    | 22 | (privileged) true vehicle speed | m/s | 1/64 |
    | 23-26 | (privileged) true longitudinal slip kappa | - | 1 |
    | 27 | (privileged) surface peak friction mu | - | 1 |
    | 28 | (privileged) lateral deviation from the intended path | m | 1/4 |
    | 29 | (privileged) heading error | rad | 1 |

    ## Rewards
    Per step (control period ``dt_c``), the sum of five terms, each in ``info``
    (``reward_distance`` ... ``reward_switch``) and summing to the reward:

    ``r = -w_d ds/d_ideal - w_l dt_c n_lock/4 - w_y dt_c (e_lat/1 m)^2
          - w_r dt_c ((r - U c_path)/0.5 rad/s)^2 - w_s sum|u - u_prev|/8``

    with ``ds`` the path length travelled in the step, ``d_ideal = v0^2/(2 mu g)`` the ideal
    stopping distance at the surface's peak friction (so the distance terms of an episode sum
    to ``-w_d`` x braking distance / ideal distance), ``n_lock`` the number of wheels with slip
    below -0.5 while the car is faster than 3 m/s, ``e_lat`` the lateral deviation from the
    intended path (the straight line, or the arc the car was on at brake application),
    ``c_path`` that path's curvature, ``u`` the modulator commands. Default weights
    ``w_d=1, w_l=0.5, w_y=1, w_r=1, w_s=2e-4`` (``reward_weights={...}``).

    ## Starting State
    At brake application after the lead-in: speed ``speed`` (default 70 km/h, the paper's),
    wheels free rolling, tyres in their steady state, in the turn steady cornering.

    ## Episode End
    Terminated when the vehicle speed falls below ``v_stop`` (0.1 m/s): the car has stopped.
    Truncated after ``max_episode_time`` (20 s) of braking. A numerical failure of the
    simulation terminates the episode with ``info["numerical_failure"] = True`` and
    ``info["error"]`` (the observation stays finite); ``reset()`` is then required. At the end
    ``info`` holds the score: ``braking_distance_m``, ``ideal_distance_m``, ``abs_efficiency``
    (ideal / actual), ``stopping_time_s``, ``max_lateral_deviation_m``,
    ``final_heading_error_rad``, ``wheel_lock_time_s`` (mean over the four wheels of the time
    spent with slip below -0.5 while faster than 3 m/s), ``episode_return``.

    ## Arguments
    ``gymnasium.make("abs_gym/AbsBraking-v1", **kwargs)``:

    * ``action_mode``: ``"continuous"`` | ``"valve"``; ``channels``: 4 | 3;
    * ``tyre_model``: ``"stretched_string"`` | ``"modified_string"`` | ``"contact_mass"`` |
      ``"random"`` | a list of names (drawn per episode);
    * ``surface``: ``"dry"`` | ``"wet"`` | ``"snow"`` | ``"random"`` | a list | a friction
      coefficient | a ``(mu_lo, mu_hi)`` range | a ``Surface``;
    * ``manoeuvre``: ``"straight"`` | ``"turn"`` | ``"random"``;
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
      ``"curve_file_sigma"`` (:mod:`abs_gym.params.surface`);
    * ``turn_hand_wheel_deg``, ``pedal_apply_time``: the driver of the manoeuvres (defaults
      :data:`abs_gym.sim.scenarios.TURN_HAND_WHEEL_DEG`, ``PEDAL_APPLY_TIME``).

    ``reset(options={"tyre_model": ..., "surface": ..., "manoeuvre": ..., "speed": ...})``
    overrides the constructor's choice for that episode; ``info["tyre_model"]``,
    ``info["surface"]``, ``info["manoeuvre"]`` report it as plain strings. Randomness comes only
    from ``self.np_random`` (``reset(seed=...)``).

    ## Version History
    * v1: the "one plant" defaults (docs/paper.md, "The plant"): friction scaling ``"curve"``,
      the recalibrated Bosch ABS (adaptive speed estimate, no slip guard in its phase-4 hold),
      the modified string's sigma* at the kinematic slip, a 20 deg turn. Same kwargs as v0.
    * v0: initial release; still registered (``abs_gym/AbsBraking-v0`` etc.) with the first
      release's plant as kwargs (``abs_gym.envs.PLANT_V0``).
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 25}

    def __init__(self, render_mode: str | None = None, **kwargs: Any):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"unknown render_mode {render_mode!r}; valid: {self.metadata['render_modes']}"
            )
        self.render_mode = render_mode
        self.core = BrakingCore(1, **kwargs)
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
    def action_mode(self) -> str:
        return self.core.action_mode

    def truth(self) -> dict[str, Any]:
        """Privileged truth (speed, slips, peak slips, loads, mu, path errors)."""
        return self.core.truth(0)

    # ---- gymnasium API ----
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        opts = override(self.core.options, options)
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
        title = f"{ch.tyre_model.value}, {ch.surface.name}, {ch.manoeuvre}" if ch else ""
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
