"""Named indices of the vehicle state vector ``x`` (one place; docs/architecture.md).

``x`` (float64, ``N_STATE`` slots) holds, in order:

* the sprung mass: global position X, Y, Z of O (Z down, 0 at the static design position),
  Euler angles phi, theta, psi, body velocities U, V, W and rates p, q, r (SAE);
* the four unsprung masses: vertical displacement from the design position (down positive)
  ``ZU[i]`` and velocity ``WU[i]``;
* the four wheel spins ``OMEGA[i]`` [rad/s] (forward rolling positive);
* four tyre states of ``N_TYRE_STATE`` slots (``abs_gym.physics.transient``);
* four modulator states of ``MOD_N_STATE`` slots (``abs_gym.physics.brakes``);
* bookkeeping: simulated time, path length travelled, the ECU timer, the valve commands in
  force (written by the ABS kernel or copied from the caller), and the ABS controller state
  (``ABS_N_STATE`` <= ``ABS_SLOTS`` slots of ``abs_gym.physics.abs_bosch``);
* the wheel-speed sensors (``abs_gym.physics.sensors``): the four speeds the ECU reads
  (``S_WSS``; the true spins with the ideal sensor), the read timer and the tone-ring states;
* outputs written by every step (not integrated): per-wheel rim forces, loads, slips,
  pressures, brake torques, rolling radii, wheel-plane speeds; steer angles, master pressure,
  hand-wheel angle, body accelerations. They make the state self-describing for traces and for
  the env's sensors.

Wheel order everywhere: 0 FL, 1 FR, 2 RL, 3 RR. Slips and forces in the outputs are in each
wheel's ISO-W frame (y left) as the tyre layer defines them, for the physical (un-mirrored)
wheel.
"""

from __future__ import annotations

from abs_gym.physics.brakes import MOD_N_STATE
from abs_gym.physics.sensors import SN_N
from abs_gym.physics.transient import N_TYRE_STATE

# ---- sprung mass ----
S_X = 0
S_Y = 1
S_Z = 2
S_PHI = 3
S_THETA = 4
S_PSI = 5
S_U = 6
S_V = 7
S_W = 8
S_P = 9
S_Q = 10
S_R = 11
# ---- unsprung masses, wheel spins ----
S_ZU = 12  # 4 slots
S_WU = 16  # 4 slots
S_OMEGA = 20  # 4 slots
# ---- tyre and modulator states ----
S_TYRE = 24  # 4 x N_TYRE_STATE
S_MOD = S_TYRE + 4 * N_TYRE_STATE  # 4 x MOD_N_STATE
# ---- bookkeeping ----
S_T = S_MOD + 4 * MOD_N_STATE  # simulated time [s]
S_DIST = S_T + 1  # path length travelled [m]
S_ECU_TIMER = S_T + 2  # time since the last ECU call [s]
S_CMD = S_T + 3  # 4 slots: valve / continuous command in force per wheel
S_ABS = S_T + 7  # ABS_SLOTS slots reserved for the controller state (ABS_N_STATE used)
# Reserved size of the ABS block: the layout does not depend on the controller module; the
# simulator checks ABS_N_STATE <= ABS_SLOTS when it loads the Bosch kernel.
ABS_SLOTS = 80
# ---- wheel-speed sensors (abs_gym.physics.sensors) ----
S_WSS = S_ABS + ABS_SLOTS  # 4 slots: the wheel speeds the ECU reads [rad/s]
S_SENS_TIMER = S_WSS + 4  # time to the next sensor reading [s] (tone ring)
S_SENS = S_SENS_TIMER + 1  # 4 x SN_N: tone-ring state per wheel
N_DYN = S_SENS + 4 * SN_N  # end of the integrated / controller / sensor part
# ---- outputs (per wheel: 4 slots each) ----
O_FX = N_DYN  # rim force along wheel x [N] (ISO-W)
O_FY = O_FX + 4  # rim force along wheel y (ISO-W, left positive) [N]
O_MZ = O_FX + 8  # aligning moment (ISO-W) [N m]
O_FZ = O_FX + 12  # tyre vertical load [N]
O_KAPPA = O_FX + 16  # kinematic longitudinal slip, eq (32) (0 when |U_w| < 0.1 m/s)
O_ALPHA = O_FX + 20  # kinematic slip angle, eq (33) [rad]
O_KAPPA_T = O_FX + 24  # transient slip kappa' (only when traces are recorded)
O_ALPHA_T = O_FX + 28  # transient slip angle alpha' [rad] (only when recorded)
O_PCAL = O_FX + 32  # caliper pressure [Pa]
O_TB = O_FX + 36  # brake torque magnitude [N m]
O_RE = O_FX + 40  # effective rolling radius [m]
O_UW = O_FX + 44  # wheel-plane longitudinal speed U_w [m/s]
O_SUSP = O_FX + 48  # suspension bump travel [m]
O_DELTA = O_FX + 52  # 2 slots: road-wheel angles FL, FR [rad, SAE]
O_HW = O_DELTA + 2  # hand-wheel angle [rad, SAE]
O_PM = O_DELTA + 3  # master-cylinder pressure [Pa]
O_AX = O_DELTA + 4  # longitudinal acceleration of O in body x [m/s^2] (dU - V r + W q)
O_AY = O_DELTA + 5  # lateral acceleration of O in body y [m/s^2] (dV - W p + U r)
O_TDRIVE = O_DELTA + 6  # drive torque per driven (rear) wheel [N m]
# tyre deflection [m] from the unloaded tyre, relative to the road under the wheel (static
# deflection + z_unsprung + road height; negative: the tyre is that far above the road)
O_DEFL = O_DELTA + 7  # 4 slots
N_STATE = O_DEFL + 4


WHEELS = ("FL", "FR", "RL", "RR")


def state_names() -> list[str]:
    """Human-readable name of every slot (used in SimulationError messages)."""
    names = [f"slot{k}" for k in range(N_STATE)]
    for k, n in enumerate(["X", "Y", "Z", "phi", "theta", "psi", "U", "V", "W", "p", "q", "r"]):
        names[k] = n
    for i, w in enumerate(WHEELS):
        names[S_ZU + i] = f"z_unsprung_{w}"
        names[S_WU + i] = f"w_unsprung_{w}"
        names[S_OMEGA + i] = f"omega_{w}"
        for j in range(N_TYRE_STATE):
            names[S_TYRE + i * N_TYRE_STATE + j] = f"tyre_{w}[{j}]"
        for j in range(MOD_N_STATE):
            names[S_MOD + i * MOD_N_STATE + j] = f"modulator_{w}[{j}]"
        names[S_CMD + i] = f"cmd_{w}"
        names[S_WSS + i] = f"omega_measured_{w}"
        for j in range(SN_N):
            names[S_SENS + i * SN_N + j] = f"sensor_{w}[{j}]"
        for base, label in (
            (O_FX, "Fx"),
            (O_FY, "Fy"),
            (O_MZ, "Mz"),
            (O_FZ, "Fz"),
            (O_KAPPA, "kappa"),
            (O_ALPHA, "alpha"),
            (O_KAPPA_T, "kappa_t"),
            (O_ALPHA_T, "alpha_t"),
            (O_PCAL, "p_caliper"),
            (O_TB, "brake_torque"),
            (O_RE, "r_e"),
            (O_UW, "U_w"),
            (O_SUSP, "susp_travel"),
            (O_DEFL, "tyre_deflection"),
        ):
            names[base + i] = f"{label}_{w}"
    names[S_T] = "t"
    names[S_DIST] = "distance"
    names[S_ECU_TIMER] = "ecu_timer"
    names[S_SENS_TIMER] = "sensor_timer"
    for j in range(ABS_SLOTS):
        names[S_ABS + j] = f"abs[{j}]"
    names[O_DELTA] = "delta_FL"
    names[O_DELTA + 1] = "delta_FR"
    names[O_HW] = "hand_wheel"
    names[O_PM] = "p_master"
    names[O_AX] = "ax"
    names[O_AY] = "ay"
    names[O_TDRIVE] = "drive_torque"
    return names


# ---- per-row settings (row array ``rs`` of RS_N float64 slots) ------------------------------
RS_MODEL = 0  # tyre model code (TyreModel.code)
RS_MUX = 1  # 4 slots: LMUX multipliers per wheel (surface)
RS_MUY = 5  # 4 slots: LMUY multipliers per wheel
RS_V_SET = 9  # lead-in cruise speed [m/s]
RS_T_DRIVE_OFF = 10  # drive (cruise) torque active while t < this [s]
RS_ABS_ON = 11  # 1: the Bosch kernel drives the modulators every ECU period
RS_CMD_MODE = 12  # modulator mode of the external command (0 valve, 1 continuous)
RS_MU_PEAK = 13  # the surface's peak friction coefficient (truth for agents)
RS_REF_X = 14  # intended path: reference point, heading and curvature
RS_REF_Y = 15
RS_REF_PSI = 16
RS_REF_CURV = 17  # [1/m], SAE sign (positive = turning right)
RS_T_BRAKE = 18  # brake application time of the scenario [s]
RS_TYRE_SIDE = 19  # 4 slots: +1 tyre as the file's side, -1 mirrored (lateral inputs/outputs)
RS_DIST0 = 23  # path length at the brake application (written by VehicleBatch.reset) [m]
RS_N = 24
