# Wheel-speed sensors as tone rings, loaded strictly into abs_gym.params.sensors.SensorParams
# (SI unless a key has a unit suffix: _ms -> s). Model: abs_gym.physics.sensors; the ideal
# sensor (the package default, kind: ideal) reads the true wheel spin.
kind: tone_ring
# Teeth of the ring. Passenger-car ABS rings have 40-100 teeth; 48 is the default here and a
# common count (e.g. a 44-tooth ring and an active sensor of 1-2000 Hz in a Hyundai workshop
# manual's specification table). At 48 teeth one edge per 7.5 deg of wheel rotation: at
# 70 km/h (58 rad/s) 445 edges/s, ~0.9 per 2 ms ECU period; at 5 km/h one edge every 31 ms.
teeth: 48
# Production ECUs time the edges with a capture timer (the speed is the angle between the
# reference edge and the newest edge over the time between them); "count" counts the edges per
# period (resolution one tooth per period: 2 pi/(teeth T) = 65 rad/s at 2 ms, for analysis).
method: edge_timing
# How the edge-timing ECU forms the reading it gives every period: "timestamped" (each period
# measurement is the mean speed over its edge interval, stamped at the interval's mid-time;
# the slope of the last two is formed with their time stamps and the reading is extrapolated to
# the read time: no half-interval lag, no hold-and-jump) or "hold" (the measurement is held
# until the next edge; the model before this option). docs/sensors.md, "ECU reconstruction".
reconstruction: timestamped
# Capture timer tick: 1 us (a 1 MHz timer; microcontroller capture units run at 1-40 MHz).
timer_resolution: 1.0e-6
# No edge for 100 ms -> the ECU reads 0: the lowest speed it sees is 2 pi/(48 x 0.1 s)
# = 1.3 rad/s = 1.6 km/h at the 0.334 m rolling radius (active sensors work down to ~0.1 km/h,
# the ECU's ABS switches off at 7 km/h anyway).
timeout_ms: 100.0
# Tooth-pitch error, 1 sigma as a fraction of the pitch (a sintered or stamped ring: ~0.2-0.5 %
# of the pitch, not re-checked against a published tolerance). 0 = perfect ring; the speed
# reading then carries only the timer quantisation.
pitch_error: 0.003
# The ECU: its period (the sensor read period, the env's default control period), the
# observation's wheel-acceleration filter (paper section 3: 15 Hz); the same numbers as the
# Bosch ABS's own calibration (configs/abs/bosch.yaml). The nominal rolling radius r_nominal is
# not set: the env calibrates it for its tyre (abs_gym.sim.calibration; 0.334 m for the default
# tyre, as before). Setting it here fixes it whatever the tyre.
ecu_period_ms: 2.0
filter_cutoff: 15.0
