# The first "paper profile" set (2026-12-12; superseded by configs/abs/bosch_paper.yaml, which is
# calibrated for the file's relaxation lengths). Reproduce its outputs with
#   python -m abs_gym.paper --profile paper --friction-scaling curve --abs-config bosch_paper_curve.yaml
# The Bosch-style 8-phase ABS of configs/abs/bosch.yaml, calibrated for: the whole force-slip
# curve scaled with mu (abs_gym.params.surface.curve_scaled_tyre, relaxation lengths scaled), the
# modified string's sigma* at the kinematic slip (TransientParams.sigma_star = "kinematic"), the
# turn at 20 deg hand-wheel. Every key, unit and rationale not repeated here is that of bosch.yaml;
# the structural values (filter, ECU period, speed estimate, switch-off, phase-2 limit) are the
# same. One parameter set for all tyre models and surfaces, as in the paper.
#
# Calibration (scripts/abs_paper_profile.py): random search over the nine values below
# (700 sets), objective = mean |distance / paper - 1| over the 18 cells of Tables 2 and 4
# + 2 x the excess beyond +-10 % per cell + a penalty for each of the study's findings not met
# (stretched string >= 8 % longer in the turn, modified string and contact mass within 2 % in the
# turn, straight-line spread < 5 %), weights 2 and then 6. The closed loop is not a smooth
# function of these values: 40 sets within +-5 % of the values below give (medians, IQR in
# docs/paper.md) stretched string vs the others in the turn +11 % dry, +5 % wet, +0 % snow, and
# 15.5 of the 18 cells within +-10 %. Compared with bosch.yaml the set reacts more to the wheel:
# lower -a and +a (the 15 Hz wheel/tyre oscillation can start a release or end a hold), a shorter
# apply delay and phase-6 hold, shorter pulses and pauses (phase 7 re-applies faster), a larger
# lambda_1. That is the loop in which the stretched string's undamped low-speed mode costs
# distance (docs/paper.md, "Damping swap").
decel_a: 132.13
accel_a: 17.99
accel_A: 143.42
lambda_1: 0.1166
vref_decel: 5.886
t_apply_delay_ms: 33.3
t_hold_6_ms: 22.1
t_pulse_ms: 3.7
t_pause_ms: 25.1
ecu_period_ms: 2.0
filter_cutoff: 15.0
r_nominal: 0.334
vref_max_decel: 11.772
vref_max_accel: 4.905
v_deactivate_kmh: 7.0
v_activate_kmh: 8.0
p_master_min_bar: 2.0
t_hold_2_max_ms: 100.0
slip_guard: 0.2215
