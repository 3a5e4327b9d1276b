# The FIRST RELEASE's Bosch ABS calibration (the package default until the "one plant" defaults,
# 2026-12-16; env ids *-v0, `python -m abs_gym.paper --profile v0`): calibrated for the "peak"
# friction scaling, the 90 deg turn, sigma* at the linear string's slip, the fastest-wheel speed
# estimate and the slip guard also in phase 4 (the dataclass defaults of the keys not given here).
# Kept unchanged so that the first release's results stay reproducible; configs/abs/bosch.yaml
# is the current default.
#
# The paper's Bosch-style 8-phase ABS (section 3, Fig. 2), loaded strictly into
# abs_gym.params.abs.BoschAbsParams. SI unless a key has a unit suffix (_ms -> s, _kmh -> m/s,
# _bar -> Pa). The paper gives the structure of the cycle but no numbers ("relies more on the
# concept rather than the exact nature of the data"), so every value below is either from a
# published description of the Bosch cycle or a stated engineering rationale. The same
# parameters are used for all tyre models and surfaces, as in the paper.
#
# Conversions used in the comments: g = 9.81 m/s^2; wheel peripheral <-> angular acceleration
# with r_nominal = 0.334 m: 1 g peripheral = 29.4 rad/s^2.

# ==== Calibration against the paper's Tables 2 and 4 (the first release, 2026-12-12) ===================
# One parameter set for all tyre models and surfaces (paper: "The ABS parameters ... were kept
# the same for all the tyre models"). Method, with the tools in studies/ (abs_diag.py traces the
# controller's phases; abs_sweep.py random search; abs_coord.py coordinate descent):
#   (1) 45 random sets on the 'straight' stop, objective = mean |distance / paper Table 2 - 1|
#       over 3 models x 3 surfaces (+ 0.2 per second of locked wheel above 3 m/s);
#   (2) two coordinate-descent passes from the best random set on 'straight';
#   (3) two more passes on 'straight' + 'turn' (Tables 2 and 4, 18 cells).
# Braking distance [m], stretched string / modified string / contact mass (paper in brackets):
#   before (-a 120, +a 15, +A 150, lambda_1 0.1, t_apply 30, t_hold_6 20 ms, pulse 4/30 ms):
#     straight dry 33.9/30.7/27.1  wet 62.9/65.7/47.1  snow 103.3/106.4/95.1
#   after (the values below, vehicle/tyre code of 2026-12-12 16:30):
#     straight dry 26.2/26.1/26.0 (25.8/25.2/25.3) wet 48.1/47.1/47.0 (41.3/40.2/40.3)
#              snow 99.2/99.9/97.8 (82.8/82.5/82.3)
#     turn     dry 31.1/30.8/31.2 (29.4/25.5/25.6) wet 50.9/50.5/50.3 (49.1/42.9/42.9)
#              snow 111.2/109.7/109.4 (96.7/89.0/88.9)
#   Neighbours of the optimum (score = mean |rel. difference| over the 18 cells, optimum 0.148):
#   +A 80: 0.173; t_apply 70 ms: 0.157; pause 50 ms: 0.153; t_hold_6 60 ms: 0.165; guard 0.25:
#   0.152; +a 60 with +A 120: 0.197; guard 0.15 with +a 5, V_Ref 0.3 g (step 2's optimum): 0.19.
#   A finer pass (each value moved by 10-25 %) gave 0.145-0.182, no systematic gain; single cells
#   scatter by up to ~10 % (docs/paper.md, "Sensitivity").
# What the search taught (traces): the losses are under-braking after each release, not
# over-braking. A release ends at alpha > 0 (paper) but the 15 Hz filter (~10 ms lag), the ECU
# period and the 3-4 ms valve delays add ~15 ms of release at ~1300 bar/s, so each cycle drops
# 15-25 bar too far; every extra release costs distance. Hence a high -a (fewer releases
# triggered by the 15 Hz wheel/tyre mode, +-140 rad/s^2 at small slip), a long phase-4 hold with
# a moderate +A (most of the re-apply happens in phase 5 at the full rate while the wheel still
# re-accelerates strongly), and a slip guard that catches the slow creep into lock on snow.
# A lower guard (0.1) or a speed estimate allowed to rise faster (so that the guard acts
# earlier) made every surface worse (more releases). A least speed difference for the slip
# criteria (tried: 0.5-1.5 m/s) did not change the low-speed oscillation (docs/paper.md).
# ===============================================================================================

# ---- wheel angular acceleration thresholds [rad/s^2] (paper: angular, not peripheral) --------
# -a must lie above any deceleration a stably rolling wheel sees at the vehicle's maximum
# deceleration (~1.0-1.2 g on dry asphalt = 29-35 rad/s^2), otherwise phase 2 starts on every
# hard stop; Bosch (Bauer (ed.), "Driving-safety systems", 1999, ref [18]; Bosch Automotive
# Handbook, "Typical control cycles") notes that -a may be passed while mu is still in the stable
# range, which is why phase 2 only holds. It must also lie above the transient wheel
# deceleration caused by one phase-7 pressure pulse (~4-6 bar x 22.7 N m/bar = 90-136 N m on
# I_w = 1.7 kg m^2, i.e. 50-80 rad/s^2 before filtering), otherwise phase 7 ends at every pulse
# far below the friction peak, while a high -a is reached too late on low friction by a slowly decelerating
# wheel. With the 14-DOF vehicle and the transient tyres the wheel/tyre in-plane mode also makes
# the wheel acceleration oscillate by about +-140 rad/s^2 (~15 Hz, at the filter cut-off)
# at small slip on dry asphalt, which ends phase 7 at every oscillation if -a is below ~120.
# Checks at 70 km/h, 150 bar pedal (120 bar in the 14-DOF scenario), with 6 ms phase-7 pulses:
# (1) quarter car (tests/test_abs_bosch.py::_quarter_car, Burckhardt dry/wet/snow): ABS
#     efficiency = ideal peak-mu stop / actual stop, and locked time above 3 m/s:
#       -a =  50, no guard : 0.73 / 0.79 / 0.83   (phase 7 ends at ~5 % slip on dry)
#       -a =  80, no guard : 0.82 / 0.85 / 0.87
#       -a = 120, no guard : 0.85 / 0.86 / 0.80, rear wheels locked 14 s on snow
#       -a = 120, slip_guard 0.2: 0.84 / 0.86 / 0.93, no lock
# (2) 14-DOF vehicle, its first working version on 2026-12-12 (abs_gym.simulate 'straight',
#     contact mass), braking distance dry / wet / snow [m] (paper Table 2: 25.3 / 40.3 / 82.3);
#     these figures move with the vehicle model:
#       -a =  80, no guard : 48.9 / 75.1 / 103.7, rear lock 4.5 s on snow
#       -a = 120, no guard : 27.8 / 47.1 / 102.9, lock 7.3 s on snow
#       -a = 120, slip_guard 0.2: 28.9 / 48.2 / 97.6, no lock (27.9 / 47.9 / 97.6 with the
#                                 vehicle model's next revision)
#       -a = 160, slip_guard 0.2: 27.4 / 48.6 / 119.8, no lock
# 120 rad/s^2 = 4.1 g peripheral. To be re-checked whenever the vehicle model changes.
# Calibrated (see the block above): 150 rad/s^2 = 5.1 g peripheral, above the +-140 rad/s^2 of
# the wheel/tyre mode after filtering; the value before the calibration was 120.
decel_a: 150.0
# +a marks the return of the wheel to the stable part of the mu-slip curve ("slightly
# underbraked", Bosch handbook): a small positive acceleration, 15 rad/s^2 = 0.5 g peripheral.
# Calibrated: 40 rad/s^2 (1.4 g peripheral): phase 6 ends as soon as the re-acceleration has
# mostly died away (the wheel is close to the vehicle speed, still underbraked), so the pulse
# train starts early; 15 before the calibration.
accel_a: 40.0
# +A is "a relatively high threshold" (Bosch handbook): the wheel is re-accelerating strongly
# because the brake is far underbraked; ~10 x +a as in the usual reading of the Bosch cycle.
# A front wheel held at ~30 bar after a release on dry asphalt re-accelerates at
# (mu Fz r - T_b)/I_w ~ (1.0*4000*0.334 - 700)/1.7 ~ 370 rad/s^2, on snow ~100-150 rad/s^2,
# so phase 5 occurs on high friction and is skipped (4 -> 5 -> 6 at once) on low friction.
# Calibrated: 100 rad/s^2 (3.4 g, 2.5 x +a): phase 5 (fast re-apply) is used on dry and wet;
# 150 before the calibration.
accel_A: 100.0

# ---- slip threshold ---------------------------------------------------------------------------
# lambda_1 as a fraction of V_Ref. The PAC2002 sample tyre peaks at kappa = -0.15 at nominal
# load (refdata anchor); the release must start before the peak is passed by much, allowing for
# ~10 ms of valve delay and filter lag: 0.10 (Bosch handbook: optimum slip 8-25 %, depending
# on the surface). Calibrated: 0.08 (0.10 before); the low-friction peaks of the scaled tyre
# lie at 4-6 % slip (wet, snow).
lambda_1: 0.08
# V_Ref falls at a preset deceleration from the start of phase 2 (paper). 0.6 g: between the
# decelerations reachable on snow (~0.3 g) and dry asphalt (~1 g), so V_Ref overestimates the
# vehicle speed on dry (earlier, safe release) and underestimates it on snow (deeper slip,
# which snow tolerates).
# Kept by the calibration (0.3 g was within 1 % on the objective).
vref_decel: 5.886

# ---- timings ---------------------------------------------------------------------------------
# Phase 4 "apply delay": long enough for the wheel to reach its re-acceleration peak after the
# release (wheel-spin time constant I_w/(r^2 dFx/dv) ~ 10-30 ms), short against the 80-200 ms
# of one control cycle (5-12 cycles/s: BMW E38 ABS description; Saab: up to 12 cycles/s).
# Calibrated: 50 ms (half a control cycle): the wheel completes its re-acceleration first, so
# that phase 5 starts from a known +A crossing; 30 ms before the calibration.
t_apply_delay_ms: 50.0
# Phase 6 hold: shorter than phase 4, the wheel is near the stable range already.
# Calibrated: 40 ms; 20 ms before the calibration.
t_hold_6_ms: 40.0
# Phase 7 pulse train: on high friction "the subsequent pressure rise must be 5 to 10 times
# slower than in the initial braking phase" (Bosch handbook, "Typical control cycles").
# 4 ms apply / 30 ms hold = duty cycle 0.12; with the modulator's 4 ms opening and 3 ms closing
# delays the inlet is open ~3 ms per 34 ms (~4 bar per pulse at 100 bar across the valve), i.e.
# ~1/11 of the full build-up rate. A 6 ms pulse (duty 1/6, ~1/7 of the rate) excited the ~15 Hz
# wheel/tyre mode more: 14-DOF straight stops dry / wet / snow [m], stretched string | modified
# string | contact mass, -a = 120, guard 0.2:
#   t_pulse 6 ms: 41.8/76.2/124.8 | 38.0/68.2/105.0 | 27.8/47.9/97.6
#   t_pulse 4 ms: 33.9/62.9/103.3 | 30.7/65.7/106.4 | 27.1/47.1/95.1
# (quarter car: 0.84/0.86/0.93 -> 0.85/0.88/0.90 ABS efficiency).
# Calibrated: 6 ms apply / 40 ms hold (duty 0.13, ~1/9 of the full build-up rate, inside the
# handbook's 5-10x slower range); 4/30 ms before the calibration.
t_pulse_ms: 6.0
t_pause_ms: 40.0

# ---- ECU -------------------------------------------------------------------------------------
# ECU period 2 ms. Production ABS ECUs ran 5-10 ms loops (7-10 ms is the figure usually quoted);
# 2 ms is chosen so that (i) the phase-7 pulses (4 ms) and the solenoid delays (3-4 ms) are
# resolved by whole periods, (ii) the 15 Hz filter is far below the 250 Hz Nyquist frequency, so
# its pre-warped Tustin discretisation is within 0.3 % of the analogue filter, (iii) it is an
# integer multiple of sub-millisecond physics steps. The paper's controller ran inside the
# Simulink loop (C S-function) at the simulation step.
ecu_period_ms: 2.0
# Paper, section 3: low-pass filter on the differentiated wheel speed with a 15 Hz cut-off.
filter_cutoff: 15.0
# The rolling radius the ECU is calibrated with: the effective rolling radius of the default
# tyre (PAC2002 235/60R16, mf_effective_radius at 4-5 kN: 0.3333-0.3338 m).
r_nominal: 0.334

# ---- the ECU's vehicle-speed estimate ---------------------------------------------------------
# Fastest wheel's peripheral speed, falling by at most 1.2 g (a passenger car's maximum braking
# deceleration ~1.0-1.1 g, with margin) and rising by at most 0.5 g (wheels re-accelerating
# after a release can briefly overshoot the vehicle speed; the car itself cannot accelerate
# while braking).
vref_max_decel: 11.772
vref_max_accel: 4.905

# ---- activation --------------------------------------------------------------------------------
# Production practice: "The ABS is operational when ... a speed of 5-7 km/h has been attained;
# all braking operations in the locking range are controlled starting at the so-called control
# speed of 8 km/h" (Mercedes-Benz W140 ABS description); control ends "shortly before the
# vehicle stops". Off below 7 km/h, armed again above 8 km/h.
v_deactivate_kmh: 7.0
v_activate_kmh: 8.0
# Below this master pressure the driver is not braking (brake-light switch / pressure sensor
# threshold): a running cycle ends.
p_master_min_bar: 2.0

# ---- guard (not in the paper) -------------------------------------------------------------------
# Longest phase-2 hold. If -a is passed on the stable side of the mu-slip curve (a fast pedal
# application) and the vehicle then decelerates at least as fast as V_Ref's preset slope, the
# wheel never reaches the lambda_1 threshold and the paper's phase 2 would hold the pressure for
# the rest of the stop (observed in a quarter-car check on the wet surface: held at 31 bar,
# slip 3.6 %). After this time the channel continues with the phase-7 stepwise build-up.
# 0.1 s ~ one control cycle (5-12 cycles/s).
t_hold_2_max_ms: 100.0

# Slip guard (not in the paper): in phases 4-7, a wheel slower than (1 - slip_guard) x the ECU's
# speed estimate is released again (phase 3). The paper's cycle has no slip criterion after
# phase 2; without the guard a slowly decelerating wheel on low friction creeps into lock (see
# the -a checks above). Production cycles for low friction also use a slip criterion after the
# release (the Bosch handbook's low-mu cycle, as recalled; not re-checked here). 0.2 = twice
# lambda_1: it only acts when the wheel is far past the friction peak. 0 = the paper's cycle.
# Kept by the calibration (0.15 and 0.25 were worse, 0.1 much worse: more releases).
slip_guard: 0.2
