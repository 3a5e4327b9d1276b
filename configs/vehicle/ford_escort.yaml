# Second car of abs_gym: Ford Escort, 14-DOF model of the paper's section 2, built the way
# configs/vehicle/bmw320i.yaml was. The benchmark's held-out vehicle (test_out, kind "vehicle";
# docs/benchmark.md): no training recipe may use it.
# Units SI unless the key carries a unit suffix (docs/architecture.md).
#
# [CR] = CommonRoad vehicle models, parameter set "vehicle1" (Ford Escort, US DOT VDANL data),
#        Althoff & Wuersching, "CommonRoad: Vehicle Models" (2020), Tab. 6; PyPI package
#        commonroad-vehicle-models 3.0.2, parameters_vehicle1.yaml (BSD-3-Clause, TU Munich).
#        Values copied unchanged (VDANL symbol in brackets).
# [BMW] = the same choice as configs/vehicle/bmw320i.yaml, for the same reason (see there).
# Everything else carries its own source or rationale. The brakes, the tyre (CR's R_w = 0.344 m
# and I_y_w = 1.7 kg m^2 are the default 235/60R16's) and the ABS calibration stay the package
# defaults: the same hardware on a lighter, front-heavier car (62.9 % of the sprung mass on the
# front axle against 55.2 % for the BMW).

name: Ford Escort (CommonRoad vehicle1 / VDANL)

# ---- sprung mass and inertia, eqs (1)-(6) ----
sprung_mass: 1094.542720290477   # [CR] m_s (SMASS)
Ixx: 244.04723069965206          # [CR] I_Phi_s (IXS), sprung-mass roll inertia
Iyy: 1342.2597688480864          # [CR] I_y_s (IYS), sprung-mass pitch inertia
Izz: 1538.8533713561394          # [CR] I_z (IZZ), taken as the complete vehicle's yaw inertia [BMW]
Izx: 0.0                         # [CR] I_xz_s (IXZ) = 0
Ixy: 0.0                         # [BMW] symmetry about the XZ plane
Iyz: 0.0                         # [BMW]
x_G: 0.0                         # [BMW] O at the cg's longitudinal position
y_G: 0.0                         # laterally symmetric car
h_G: 0.59436                     # [CR] h_s (HS), sprung-mass cg height above ground
                                 # (CR roll-axis heights h_raf = h_rar = 0)

# ---- geometry ----
a: 0.88392                       # [CR] LENA, sprung cg to front axle
b: 1.50876                       # [CR] LENB, sprung cg to rear axle

front:
  unsprung_mass: 32.836281608714316  # [CR] UMASSF = 65.67 kg is the axle's: /2
  track: 1.389888                  # [CR] T_f (TRWF)
  wheel_rate: 21898.332429625985   # [CR] K_sf (KSF), taken as the wheel rate at design
                                   # (1.27 Hz front ride frequency)
  spring_progression: 2.0          # [BMW]
  motion_ratio: 0.95               # [BMW] MacPherson strut (the Escort's front axle too)
  motion_ratio_slope: -0.3         # [BMW]
  # Damping: [CR] K_sdf (KSDF) = 1459.39 N s/m wheel-referred, split bump:rebound = 1:2 with
  # the same mean [BMW].
  damping_bump: 972.93
  damping_rebound: 1945.85
  # Anti-roll bars: sized as for the BMW for a total roll gradient of 5 deg/g about the
  # ground-level roll axis, K = m_s g h_s (1/phi + 1): springs alone give 43 336 N m/rad,
  # 5 deg/g needs 79 513 N m/rad in all; the 36 178 N m/rad of bars split 70/30 front/rear.
  anti_roll_stiffness: 25324.0
  bump_stop_clearance: 0.07        # [BMW] representative values
  bump_stop_stiffness: 2.0e+7
  rebound_stop_clearance: 0.09
  rebound_stop_stiffness: 5.0e+7

rear:
  unsprung_mass: 32.836281608714316  # [CR] UMASSR / 2 (per wheel)
  track: 1.423416                  # [CR] T_r (TRWB)
  wheel_rate: 21898.332429625985   # [CR] K_sr (KSR), wheel rate at design (1.66 Hz ride)
  spring_progression: 2.0          # [BMW]
  motion_ratio: 0.70               # [BMW] representative arm-mounted-spring geometry
  motion_ratio_slope: 0.6
  damping_bump: 972.93             # [CR] K_sdr (KSDR) = 1459.39 N s/m, split 1:2 as front
  damping_rebound: 1945.85
  anti_roll_stiffness: 10853.0     # 30 % of the bar roll stiffness, see front
  bump_stop_clearance: 0.08        # [BMW]
  bump_stop_stiffness: 2.0e+7
  rebound_stop_clearance: 0.10
  rebound_stop_stiffness: 5.0e+7

# ---- tyre vertical: linear spring-damper with lift-off (section 2) ----
tyre_vertical_stiffness: 189785.5477234252  # [CR] K_zt (KZT)
tyre_vertical_damping: 50.0      # VERTICAL_DAMPING of the PAC2002 235/60R16 sample tyre [BMW]

# ---- wheels ----
wheel_inertia: 1.7               # [CR] I_y_w (wheel + tyre spin inertia)
rolling_resistance: 0.012        # [BMW] passenger radial tyres, Gillespie 1992, ch. 4

# ---- aerodynamics ----
# Cd ~0.34, a representative value for a compact hatchback of the Escort's era (not a
# manufacturer figure), times a frontal area ~2.0 m^2 (about 0.85 x [CR] width 1.674 m x
# height 1.40 m): Cd*A = 0.68 m^2.
drag_area: 0.68
air_density: 1.2                 # [kg/m^3] air at about 20 deg C, sea level

# ---- steering ----
steering_ratio: 16.0             # [BMW] representative, 15-20:1 (Gillespie 1992, ch. 9)
ackermann: 0.0                   # [BMW] parallel steer
max_road_wheel_angle: 0.91       # [CR] steering.max [rad]

# ---- lead-in cruise control (drive torque on the rear wheels until the brake is applied) ----
cruise_gain: 2.0                 # [BMW] the lead-in's speed controller, not the car's drivetrain
