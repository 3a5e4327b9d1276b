# abs_gym training vehicle: the default BMW 320i laden, derived from configs/vehicle/
# bmw320i.yaml by scripts/derive_vehicle_variants.py; do not edit by hand. Payload
# (mass at distance behind the front axle / height): 68 kg at 1.25 m / 0.55 m, 136 kg at 2.05 m / 0.55 m, 21 kg at 3.2 m / 0.6 m (ISO 2416 occupants).
# Changed: sprung_mass = 1190.71, a = 1.29969, b = 1.27923, h_G = 0.602569, Ixx = 207.949, Iyy = 1738.95, Izz = 1964.05.
# The comments below are the default car's (their values are the default car's where
# this header names a change).
#
# Default passenger car of abs_gym: BMW 320i, 14-DOF model of the paper's section 2.
# Units SI unless the key carries a unit suffix (docs/architecture.md).
#
# [CR] = CommonRoad vehicle models, parameter set "vehicle2" (BMW 320i, US DOT VDANL data),
#        Althoff & Wuersching, "CommonRoad: Vehicle Models" (2020), Tab. 6; PyPI package
#        commonroad-vehicle-models 3.0.2, parameters_vehicle2.yaml (BSD-3-Clause, TU Munich).
#        Values copied unchanged (VDANL symbol in brackets).
# Everything not in [CR] carries its own source or rationale.

name: BMW 320i laden (default + 3 passengers, luggage)

# ---- sprung mass and inertia, eqs (1)-(6) ----
sprung_mass: 1190.7108   # [CR] m_s (SMASS)
Ixx: 207.949          # [CR] I_Phi_s (IXS), sprung-mass roll inertia
Iyy: 1738.953          # [CR] I_y_s (IYS), sprung-mass pitch inertia
Izz: 1964.05          # [CR] I_z (IZZ), taken as the complete vehicle's yaw inertia, as
                                 # eq (6) needs: VDANL names sprung-mass inertias IXS/IYS and this
                                 # one IZZ without 'S' (CR's comment says "sprung mass"); 1792 kg m^2
                                 # = m_T (0.50 L)^2, a usual total value for this size of car
Izx: 0.0                         # [CR] I_xz_s (IXZ) = 0
Ixy: 0.0                         # symmetry of the car about its XZ plane (paper section 2): 0
Iyz: 0.0                         # same reason: 0. The model supports non-zero values (tested).
x_G: 0.0                         # O sits at the cg's longitudinal position (paper section 2)
y_G: 0.0                         # laterally symmetric car
h_G: 0.602569                  # [CR] h_s (HS), sprung-mass cg height above ground; z_G = -h_G
                                 # (O at ground level: CR roll-axis heights h_raf = h_rar = 0)

# ---- geometry ----
a: 1.299686                  # [CR] LENA, sprung cg to front axle
b: 1.279226                  # [CR] LENB, sprung cg to rear axle

front:
  unsprung_mass: 31.8960913028392  # [CR] UMASSF = 63.79 kg is the axle's (m - m_s = 2 x 63.79): /2
  track: 1.38684                   # [CR] T_f (TRWF)
  wheel_rate: 24453.137879749014   # [CR] K_sf (KSF), taken as the wheel rate at design
                                   # (gives 1.5 Hz front ride frequency, a typical sedan value)
  # Spring progression: rate +14 % over the 70 mm to the bump stop. Rationale: mildly
  # progressive coil (Happian-Smith 2002, ch. 9); the bump stop supplies the strong progression.
  spring_progression: 2.0
  # Suspension ratio (Happian-Smith [17] in the paper): MacPherson strut, spring and damper
  # nearly over the wheel, inclined about 15 deg -> ~0.95; ratio falling slightly in bump
  # (-2 % over 70 mm). Chosen representative values, not measured on the car.
  motion_ratio: 0.95
  motion_ratio_slope: -0.3
  # Damping: [CR] K_sdf (KSDF) = 1786.24 N s/m wheel-referred, split bump:rebound = 1:2 with
  # the same mean (rebound typically 2-3x bump: Dixon, The Shock Absorber Handbook, 2007, ch. 1).
  damping_bump: 1190.83
  damping_rebound: 2381.66
  # Anti-roll bars: not in [CR] (its KTSF/KTSR are VDANL auxiliary terms, negative by design).
  # Sized for a total roll gradient of 5 deg/g about the ground-level roll axis (passenger cars
  # 4-7 deg/g: Gillespie, Fundamentals of Vehicle Dynamics, 1992, ch. 8): springs alone give
  # 41 781 N m/rad (9.3 deg/g); 5 deg/g needs 72 441 N m/rad in all, the 30 660 N m/rad of bars
  # split 70/30 front/rear (front-biased roll stiffness, understeering production set-up).
  anti_roll_stiffness: 21462.0
  # Bump and rebound stops: polyurethane bump stop engaging after 70 mm of bump, quadratic
  # law giving ~5 kN after 16 mm of compression; rebound stop at 90 mm. Representative values.
  bump_stop_clearance: 0.07
  bump_stop_stiffness: 2.0e+7
  rebound_stop_clearance: 0.09
  rebound_stop_stiffness: 5.0e+7

rear:
  unsprung_mass: 31.8960913028392  # [CR] UMASSR / 2 (per wheel)
  track: 1.36398                   # [CR] T_r (TRWB)
  wheel_rate: 19635.504745231297   # [CR] K_sr (KSR), wheel rate at design (1.5 Hz ride)
  spring_progression: 2.0          # as front
  # Rear axle: spring seated on the control arm inboard of the wheel -> ratio ~0.7, rising in
  # bump (+5 % over 80 mm), the usual arm-mounted-spring geometry. Representative values.
  motion_ratio: 0.70
  motion_ratio_slope: 0.6
  damping_bump: 1099.39            # [CR] K_sdr (KSDR) = 1649.08 N s/m, split 1:2 as front
  damping_rebound: 2198.78
  anti_roll_stiffness: 9198.0      # 30 % of the bar roll stiffness, see front
  bump_stop_clearance: 0.08
  bump_stop_stiffness: 2.0e+7
  rebound_stop_clearance: 0.10
  rebound_stop_stiffness: 5.0e+7

# ---- tyre vertical: linear spring-damper with lift-off (section 2) ----
tyre_vertical_stiffness: 158294.1398119115  # [CR] K_zt (KZT)
tyre_vertical_damping: 50.0      # VERTICAL_DAMPING of the MSC PAC2002 235/60R16 sample tyre

# ---- wheels ----
wheel_inertia: 1.7               # [CR] I_y_w (wheel + tyre spin inertia)
# Rolling resistance coefficient: passenger radial tyres on asphalt 0.010-0.015 at 70 km/h
# (Gillespie 1992, ch. 4: f_r = 0.01 (1 + v/160 mph) -> 0.0127 at 70 km/h); constant here.
rolling_resistance: 0.012

# ---- aerodynamics ----
# Cd ~0.30 for the E36/E46 3 Series saloon (manufacturer figures 0.29-0.31) times a frontal
# area ~2.0 m^2 (about 0.85 x width 1.61 m x height 1.42 m): Cd*A = 0.60 m^2.
drag_area: 0.60
air_density: 1.2                 # [kg/m^3] air at about 20 deg C, sea level

# ---- steering ----
# Hand-wheel to road-wheel ratio: representative value for a passenger car of this class
# (15-20:1, Gillespie 1992, ch. 9). The paper's 90 deg hand-wheel input gives 5.6 deg.
steering_ratio: 16.0
ackermann: 0.0                   # parallel steer (the paper does not model Ackermann)
max_road_wheel_angle: 1.066      # [CR] steering.max [rad]

# ---- lead-in cruise control (drive torque on the rear wheels until the brake is applied) ----
cruise_gain: 2.0                 # [1/s] speed error -> acceleration demand; chosen
