"""The anti-lock tests of UN Regulation No 13-H, Annex 6 (and its Appendices 2 and 3), as named
scenarios with pass criteria (docs/r13h.md for the clauses, what is implemented and what could
not be confirmed).

``abs_gym.simulate(name, tyre_model, controller=...)`` with ``name`` in :data:`R13H_SCENARIOS`
runs every test run the scenario needs and returns an :class:`R13HResult`: ``metrics`` holds
every criterion's value (and ``<criterion>_ok``) and ``metrics["passed"]``; ``criteria`` the
criteria with their limits and clauses; ``runs`` the underlying :class:`Result` of each run.

* ``"adhesion_utilisation"`` (5.2, Appendix 2): the adhesion coefficients k_f, k_r of each axle
  without ABS (one axle braked, the largest braking rate without lock, z = 0.566 / t(40 -> 20
  km/h)), z_AL with the ABS from 55 km/h (z_AL = 0.849 / t(45 -> 15 km/h)), the dynamic axle
  loads, k_M and epsilon = z_AL / k_M >= 0.75, on a high (0.8) and a low (0.3) surface;
* ``"mu_jump_high_low"`` (5.3.2): full pedal on high mu, the ABS cycling, then high -> low at
  about 40 km/h and at the high test speed: no lock;
* ``"mu_jump_low_high"`` (5.3.3): low -> high at about 50 km/h with the ABS cycling: no lock,
  the deceleration rises to the high-surface value within 1 s, the car keeps its lane;
* ``"split_mu"`` (5.3.4-5.3.7, Appendix 3): 50 km/h, full pedal suddenly, high mu on the left,
  low on the right, the lane-keeping driver (:mod:`abs_gym.sim.driver`) steering: no lock,
  z_MALS >= 0.75 (4 k_L + k_H) / 5 and >= k_L, yaw angle <= 15 deg and inside a 3.5 m lane
  (5.3.6), hand wheel within 120 deg in the first 2 s and 240 deg in total, no tyre across the
  mu boundary (5.3.7);
* ``"no_lock_high_speed"`` (5.3.1): full pedal at 0.8 v_max (at most 120 km/h) and at 40 km/h,
  on high and low mu: no lock.

Surfaces k_H, k_L for 5.3.2-5.3.5 are the measured adhesion coefficients of the two surfaces
(Appendix 2; the static-load weighted mean of k_f and k_r), checked against k_H >= 0.5 and
k_H / k_L >= 2: the test's preconditions (``R13HResult.preconditions``, ``preconditions_met``),
which hold or not whatever the controller and do not count in its verdict ``passed``. A wheel counts as locked when its peripheral speed stays below 5 % of its
contact point's speed (kinematic slip <= -0.95) for more than 0.1 s while the car is faster than
15 km/h. With the Bosch ABS (four sensors, rear select-low) every wheel is directly controlled;
without ABS every wheel is checked.

Modules: :mod:`~abs_gym.sim.r13h.config` (names, constants, :class:`R13HConfig`, results),
:mod:`~abs_gym.sim.r13h.runs` (each scenario's test runs, the env episodes),
:mod:`~abs_gym.sim.r13h.measures`, :mod:`~abs_gym.sim.r13h.adhesion` (Appendix 2),
:mod:`~abs_gym.sim.r13h.procedures` (:func:`run_r13h`); ``python -m abs_gym.sim.r13h`` (=
``abs-gym r13h``) prints the report (:mod:`abs_gym.sim.r13h.__main__`).
"""

from __future__ import annotations

from abs_gym.sim.r13h.adhesion import adhesion_coefficients, axle_braking_rate, clear_cache
from abs_gym.sim.r13h.config import (
    K_LOCK_SPEED,
    LOCK_SLIP,
    LOCK_SPEED,
    LOCK_TIME,
    R13H_SCENARIOS,
    RECORD_EVERY,
    T_BRAKE,
    Criterion,
    R13HConfig,
    R13HResult,
)
from abs_gym.sim.r13h.measures import longest_lock, speed_fall_time
from abs_gym.sim.r13h.procedures import run_r13h, run_suite
from abs_gym.sim.r13h.runs import env_episode_labels, env_episodes, env_label, run_specs

__all__ = [
    "K_LOCK_SPEED",
    "LOCK_SLIP",
    "LOCK_SPEED",
    "LOCK_TIME",
    "R13H_SCENARIOS",
    "RECORD_EVERY",
    "T_BRAKE",
    "Criterion",
    "R13HConfig",
    "R13HResult",
    "adhesion_coefficients",
    "axle_braking_rate",
    "clear_cache",
    "env_episode_labels",
    "env_episodes",
    "env_label",
    "longest_lock",
    "run_r13h",
    "run_specs",
    "run_suite",
    "speed_fall_time",
]
