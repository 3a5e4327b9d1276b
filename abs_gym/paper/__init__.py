"""Reproduction of the study's results (paper section 5, Tables 2-4, Figs 5-18).

Command line (``abs-gym paper`` is the same)::

    python -m abs_gym.paper [--out DIR] [--quick] [--no-figures] [--profile default|v1|v0]
                            [--friction-scaling peak|curve|curve_file_sigma|curve^K]
                            [--turn-hand-wheel DEG] [--pedal-apply-time SECONDS]
                            [--ms-sigma-star explicit|implicit|kinematic] [--abs-config YAML]
                            [--dt SECONDS] [--cm-damping SECONDS]

For each tyre model (stretched string, modified string, contact mass) x surface (dry, wet,
snow) it runs, with the default car, tyre, brakes and the Bosch ABS of
``configs/abs/bosch.yaml`` (one parameter set for everything, as in the paper):

* ``straight`` (section 5.1): ABS braking from 70 km/h -> Table 2 (braking distance);
* ``turn`` (section 5.2): ABS braking in the left turn -> Table 4 (braking distance) and, on
  dry, Table 3 (average brake force per wheel);
* the same two manoeuvres without ABS (caliper pressure follows the master cylinder; the
  wheels lock) -> ABS versus no ABS: distance, lateral deviation, heading change;
* ``step_pressure`` (section 5.3, open loop, 34 km/h, dry) -> the decay of the longitudinal
  force oscillation after each pressure pulse, per tyre model (Fig. 18).

Definitions of the reported quantities (all counted from the scenario's brake application):

* braking distance: path length from ``t_brake`` until the speed falls below 0.1 m/s
  (:mod:`abs_gym.sim.metrics`);
* average brake force of a wheel (Table 3): the time average of ``-F_x`` (wheel x axis,
  positive when braking) over the braking phase ``[t_brake, stop]``;
* relative difference: ``(ours - paper) / paper``;
* low-speed oscillation (Figs 5, 7, 9, 11): per front wheel, the number of *positive-slip
  excursions*, upward crossings of the kinematic slip ``kappa = +0.01`` (the wheel momentarily
  faster than the ground by more than 1 %, i.e. slip momentarily positive) while the vehicle
  speed lies between 2 and 5 m/s; the table gives the larger of FL and FR, the largest
  positive slip reached there, and the wheel-speed fluctuation about the vehicle speed: the
  standard deviation of ``U_w - r_e omega`` [m/s] in the same window;
* step test (Fig. 18), front-left wheel, for each pressure step k (pulse from ``t_k`` to
  ``t_k + t_pulse``, next step at ``t_k + T``): ``F_ref`` = mean ``-F_x`` over the last 100 ms
  before the next step, ``e(t) = |-F_x(t) - F_ref|`` after the pulse ends, ``e_0 = max e``;
  *settling time* = the last time ``e > 0.1 e_0`` minus the end of the pulse (10 % band), and
  *decay ratio* = the second largest local maximum of ``e`` over ``e_0`` (a first-order-like
  response gives a small ratio, a lightly damped oscillation one near 1). The tables give the
  mean over the steps;
* lateral deviation: the largest distance from the intended path (the circle of the yaw
  curvature at the brake point, :mod:`abs_gym.sim.metrics`), heading change ``psi(stop) -
  psi(t_brake)`` (negative = to the left).

``--quick`` (for CI, ~1 min after compilation): dry only, all three tyre models, straight and
turn with ABS, the turn without ABS, and a 4-step pressure test; no figures unless asked for
with ``--figures``. The full run writes the figures; :func:`run_study` is the Python API.

Modules: :mod:`~abs_gym.paper.reference` (the grid, the paper's values),
:mod:`~abs_gym.paper.metrics` (the measures), :mod:`~abs_gym.paper.run` (profiles, simulators,
:func:`run_study`), :mod:`~abs_gym.paper.tables` (tables and their files),
:mod:`~abs_gym.paper.findings`, :mod:`~abs_gym.paper.figures`, :mod:`~abs_gym.paper.cli`
(``main``).

Outputs in ``DIR`` (default ``out/paper``): ``table2.{csv,md}``, ``table3.{csv,md}``,
``table4.{csv,md}``, ``abs_vs_no_abs.{csv,md}``, ``step_test.{csv,md}``,
``findings.{csv,md}``, ``tables.md`` (all of them), and the figures ``fig_straight_<surface>.png``
(Figs 5-10), ``fig_turn_<model>_dry.png`` (Figs 11-16), ``fig_paths.png`` (Fig. 17),
``fig_step.png`` (Fig. 18).
"""

from __future__ import annotations

from abs_gym.paper.cli import main
from abs_gym.paper.figures import fig_paths, fig_step, fig_straight, fig_turn, write_figures
from abs_gym.paper.findings import findings
from abs_gym.paper.metrics import (
    KAPPA_POS,
    STEP_REF_WINDOW,
    STEP_SETTLE_BAND,
    STEP_WHEEL,
    V_OSC,
    low_speed_oscillation,
    step_decay,
)
from abs_gym.paper.reference import (
    MODEL_LABEL,
    MODELS,
    PAPER_TABLE2,
    PAPER_TABLE3,
    PAPER_TABLE4,
    SURFACES,
    WHEELS,
)
from abs_gym.paper.run import (
    PROFILES,
    abs_params,
    friction_scaling_arg,
    run_study,
    study_scenarios,
    study_simulators,
)
from abs_gym.paper.tables import TITLES, tables, write_tables

__all__ = [
    "KAPPA_POS",
    "MODELS",
    "MODEL_LABEL",
    "PAPER_TABLE2",
    "PAPER_TABLE3",
    "PAPER_TABLE4",
    "PROFILES",
    "STEP_REF_WINDOW",
    "STEP_SETTLE_BAND",
    "STEP_WHEEL",
    "SURFACES",
    "TITLES",
    "V_OSC",
    "WHEELS",
    "abs_params",
    "fig_paths",
    "fig_step",
    "fig_straight",
    "fig_turn",
    "findings",
    "friction_scaling_arg",
    "low_speed_oscillation",
    "main",
    "run_study",
    "step_decay",
    "study_scenarios",
    "study_simulators",
    "tables",
    "write_figures",
    "write_tables",
]
