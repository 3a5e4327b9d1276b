"""Fixed-step integration of the 14-DOF vehicle: ``step_one`` and ``step_batch``.

One step of ``dt`` (docs/convergence.md for the choice of ``dt``), in this order:

1. steering: hand-wheel angle -> road-wheel angles (steering ratio, optional Ackermann);
2. body corners: suspension bump travel and rate from the exact rigid-body kinematics;
3. per corner: suspension force (spring curve through the suspension ratio, bump/rebound damper,
   stops) plus anti-roll bar; tyre vertical load (spring-damper, lift-off) on the road height
   under the contact point (``road``, :mod:`abs_gym.physics.road`: the ISO 8608 track raises the
   ground under the tyre spring; the friction map's multipliers under the contact point go to
   the tyre); contact-patch
   velocity -> ISO-W ``(U_w, V_w)`` (``body.sae_to_iso_velocity``, the one conversion);
   effective rolling radius r_e(Fz) from the tyre; modulator and brake torque;
   ``V_sx = U_w - r_e Omega_mid`` (eq 30) with the wheel speed predicted at mid-step from the
   previous rim force (second-order wheel/tyre coupling);
   ``tyre_step`` (each model's own stable scheme: exponential / Rosenbrock, see
   ``abs_gym.physics.transient``) returns the rim forces, taken back to the body at the contact
   patch (``body.iso_to_sae_force``); wheel spin with a stick/slip treatment of the brake
   and rolling-resistance torque (below); unsprung mass (semi-implicit Euler);
4. the ABS ECU (when enabled for the row) every ``ecu_period`` on the measured wheel speeds
   ``x[S_WSS..]`` (the sensor model's output, :mod:`abs_gym.physics.sensors`), at the start of
   the step; the modulators see the row's valve / pump faults; the tone ring counts the
   edges of each wheel's spin over the step, and at the end of the step the sensors write the
   readings (ideal: the spins; tone ring: every read period; then the sensor faults);
5. sprung mass: eqs (1)-(6) (``body.body_accelerations``), semi-implicit (symplectic) Euler:
   velocities first, then Euler angles and global position from the new velocities.

Wheel spin, ``I_w dOmega/dt = -F_x r_e + T_drive - sign(Omega) (T_brake + f_r F_z r_e)``:
the friction torque T_f = T_brake + f_r F_z r_e can only oppose the motion. If the trial
update with the friction sign of the current spin would reverse the wheel within the step, the
wheel stops exactly (Omega = 0, "stuck") when the active torque |T_a| <= T_f; a stuck wheel stays
at 0 until |T_a| exceeds T_f (static friction), then moves in the direction of T_a. The brake
therefore holds a stopped wheel without sign chatter and never drives it backwards.

Tyre side: the tyre file describes one side (``TYRESIDE``); wheels on the other side see the
mirrored tyre (lateral velocity, Fy and Mz mirrored, as MSC Adams does), so that a symmetric car
is symmetric even with the file's ply-steer/conicity shifts.

Lift-off: the tyre's vertical force is zero while its deflection (static deflection +
z_unsprung + road height) is not positive and never pulls; a lifted wheel is then in free
flight (gravity and its suspension force), its tyre transmits no force and the tyre states relax
to zero (``abs_gym.physics.transient``), its spin follows the brake and drive torques alone.

Numerical health: every step checks the integrated part of the state for NaN/inf, the
velocities, rates, roll and pitch and the wheel spins against runaway bounds (``health_check``),
and the vertical positions relative to the road under each wheel (``road_margin``,
``road_bounds``): the suspension travel (body corner minus wheel, ``O_SUSP``) within the bump
and rebound stops' clearances plus ``STOP_OVERTRAVEL``, the tyre deflection (wheel minus road,
``O_DEFL``) below the rim (``rim_deflection``: the rim would reach the road) and above
``-MAX_AIR`` (a tyre that far above the road has left it: launched or rolling over). A car that
follows a hilly road is therefore healthy at any height. The relative quantities are the ones
pass 1 and 2 compute from the step's initial state, and pass 2 takes their margins as it goes
(the corner's parameters are at hand there), so each step checks the state it started from for
them and the state it ends in for the rest. The step returns the index of the offending slot
(-1 if healthy); the Python callers raise ``SimulationError`` naming the state, the bound and
the time (``abs_gym.sim.simulator.health_error``). ``step_ws`` never allocates (``step_one``
allocates its work array).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import prange

from abs_gym.physics.abs_bosch import ABS_N_STATE, QA_ECU_PERIOD, bosch_reset, bosch_step
from abs_gym.physics.body import (
    C_ARB,
    C_BS_CLR,
    C_DT0,
    C_MU,
    C_RS_CLR,
    C_X,
    C_Y,
    PV_CORNER,
    PV_CORNER_STRIDE,
    PV_CRUISE_GAIN,
    PV_DRAG,
    PV_FR,
    PV_G,
    PV_IW,
    PV_MT,
    body_accelerations_sc,
    euler_rates_sc,
    global_velocity_sc,
    iso_to_sae_force_cs,
    level_to_body,
    road_wheel_angles,
    sae_to_iso_velocity_cs,
)
from abs_gym.physics.brakes import (
    MOD_N_STATE,
    brake_torque,
    modulator_init,
    modulator_step_faulty,
)
from abs_gym.physics.fastmath import atan_f, sincos_f
from abs_gym.physics.jit import entry, njit, nonliteral
from abs_gym.physics.magic_formula import (
    mf_effective_radius,
    mf_unloaded_radius,
    surface_factor,
)
from abs_gym.physics.road import MU_STRIDE, R_KIND, R_MU, R_PROF_N, road_height, road_region
from abs_gym.physics.sensors import (
    KIND_TONE_RING,
    QS_F_SENS,
    QS_KIND,
    QS_PERIOD,
    SN_N,
    sensor_fault_value,
    tone_ring_edges,
    tone_ring_init,
    tone_ring_read,
    valve_faults,
)
from abs_gym.physics.state import (
    ABS_SLOTS,
    N_DYN,
    O_ALPHA,
    O_ALPHA_T,
    O_AX,
    O_AY,
    O_DEFL,
    O_DELTA,
    O_FX,
    O_FY,
    O_FZ,
    O_HW,
    O_KAPPA,
    O_KAPPA_T,
    O_MZ,
    O_PCAL,
    O_PM,
    O_RE,
    O_SUSP,
    O_TB,
    O_TDRIVE,
    O_UW,
    RS_ABS_ON,
    RS_CMD_MODE,
    RS_MODEL,
    RS_MUX,
    RS_MUY,
    RS_T_DRIVE_OFF,
    RS_TYRE_SIDE,
    RS_V_SET,
    S_ABS,
    S_CMD,
    S_DIST,
    S_ECU_TIMER,
    S_MOD,
    S_OMEGA,
    S_P,
    S_PHI,
    S_PSI,
    S_Q,
    S_R,
    S_SENS,
    S_SENS_TIMER,
    S_T,
    S_THETA,
    S_TYRE,
    S_U,
    S_V,
    S_W,
    S_WSS,
    S_WU,
    S_X,
    S_Y,
    S_Z,
    S_ZU,
)
from abs_gym.physics.suspension import suspension_force, tyre_vertical_force
from abs_gym.physics.transient import N_TYRE_STATE, Q_V_LOW, tyre_init, tyre_step_slips
from abs_gym.physics.tyre_lanes import (
    W_AT,
    W_FX,
    W_FY,
    W_FZ,
    W_KSX,
    W_KSY,
    W_KT,
    W_LANES,
    W_MUX,
    W_MUY,
    W_MZ,
    W_P,
    W_S,
    W_UW,
    W_VSX,
    W_VW,
    lane_wheel,
    lanes_cover,
    tyre_step4,
    work_array,
)
from abs_gym.physics.tyre_layout import (
    I_ASPECT_RATIO,
    I_RIM_RADIUS,
    I_SURF_KEXP,
    I_UNLOADED_RADIUS,
    I_WIDTH,
)

if ABS_N_STATE > ABS_SLOTS:  # pragma: no cover - layout guard
    raise ImportError(
        f"abs_bosch.ABS_N_STATE = {ABS_N_STATE} exceeds the {ABS_SLOTS} slots reserved in "
        "abs_gym.physics.state; raise ABS_SLOTS"
    )

# step_ws's per-wheel values after the lane blocks of the work array (4 slots each)
W_RE = W_LANES  # effective rolling radius [m]
W_TD = W_LANES + 4  # drive torque [N m]
W_TF = W_LANES + 8  # friction torque (brake + rolling resistance) [N m]
W_FS = W_LANES + 12  # suspension force [N]
W_ZR = W_LANES + 16  # road depth below the corner [m]
W_CD = W_LANES + 20  # cos, sin of the road-wheel angle
W_SD = W_LANES + 24
W_PC = W_LANES + 28  # caliper pressure [Pa]
W_TB = W_LANES + 32  # brake torque [N m]
W_VWR = W_LANES + 36  # V_w (vehicle side, not mirrored) [m/s]
if W_VWR + 4 > W_P:  # pragma: no cover - layout guard
    raise ImportError("tyre_lanes.W_P leaves too few slots for integrate's work array")

# bounds of the health check: velocities and angles far outside anything a car does; the
# vertical positions relative to the road under each wheel (module docstring, "Numerical health")
MAX_SPEED = 120.0  # |U|, |V| [m/s]
MAX_W = 20.0  # |W| [m/s]
MAX_RATE = 30.0  # |p|, |q|, |r| [rad/s]
MAX_ANGLE = 1.2  # |phi|, |theta| [rad] (the car has rolled or pitched over)
MAX_OMEGA = 2000.0  # |Omega| [rad/s]
STOP_OVERTRAVEL = 0.1  # [m] suspension travel past a bump or rebound stop's clearance
MAX_AIR = 1.0  # [m] height of a tyre above the road under it (tyre deflection >= -MAX_AIR)
LOW_SPEED_SLIP = 1.0e-3  # [m/s] below this |U_w| the kinematic slips in the outputs are 0


@njit(cache=True)
def interp_program(tt, vv, t):
    """Piecewise-linear program value at time t (held beyond the ends; repeated times = steps)."""
    n = tt.shape[0]
    if t <= tt[0]:
        return vv[0]
    if t >= tt[n - 1]:
        return vv[n - 1]
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if tt[mid] <= t:
            lo = mid
        else:
            hi = mid
    t0 = tt[lo]
    t1 = tt[hi]
    if t1 <= t0:
        return vv[hi]
    return vv[lo] + (vv[hi] - vv[lo]) * (t - t0) / (t1 - t0)


@njit(cache=True)
def wheel_spin_update(om, t_active, t_friction, iw, dt):
    """Stick/slip update of one wheel spin (module docstring). Returns the new Omega."""
    if om == 0.0:
        if abs(t_active) <= t_friction:
            return 0.0
        sgn = 1.0 if t_active > 0.0 else -1.0
        return dt / iw * (t_active - t_friction * sgn)
    sgn = 1.0 if om > 0.0 else -1.0
    net = t_active - t_friction * sgn
    om_new = om + dt / iw * net
    if om_new * sgn > 0.0:
        return om_new
    # the wheel reaches zero inside the step
    if abs(t_active) <= t_friction:
        return 0.0  # friction holds it: stuck (never reversed by the brake)
    # the active torque (not the brake) reverses it: friction flips sign after the zero crossing
    t0 = -om * iw / net  # time to reach zero, 0 < t0 <= dt
    return (dt - t0) / iw * (t_active + t_friction * sgn)


@entry(cache=True)
def rim_deflection(p):
    """Tyre deflection [m] at which the rim reaches the road: unloaded radius minus rim radius
    (the tyre file's RIM_RADIUS; without it the section height WIDTH x ASPECT_RATIO; without
    either 0.45 x the unloaded radius, a 55-series passenger-car tyre)."""
    r0 = p[I_UNLOADED_RADIUS]
    rr = p[I_RIM_RADIUS]
    if 0.0 < rr < r0:
        return r0 - rr
    h = p[I_WIDTH] * p[I_ASPECT_RATIO]
    if h > 0.0:
        return h
    return 0.45 * r0


@njit(cache=True)
def health_check(x):
    """-1 if the integrated state is finite and inside the runaway bounds, else the slot index
    (velocities, rates, roll and pitch, wheel spins; the bounds relative to the road are
    :func:`road_bounds`, which ``step_ws`` applies as it computes them)."""
    # the sum is finite iff every slot is (or it overflowed: then the scan finds none); four
    # partial sums, so that the additions do not wait on each other
    t0 = t1 = t2 = t3 = 0.0
    n4 = N_DYN - N_DYN % 4
    for k in range(0, n4, 4):
        t0 += x[k]
        t1 += x[k + 1]
        t2 += x[k + 2]
        t3 += x[k + 3]
    for k in range(n4, N_DYN):
        t0 += x[k]
    tot = (t0 + t1) + (t2 + t3)
    if not math.isfinite(tot):
        for k in range(N_DYN):
            if not math.isfinite(x[k]):
                return k
    if abs(x[S_U]) > MAX_SPEED:
        return S_U
    if abs(x[S_V]) > MAX_SPEED:
        return S_V
    if abs(x[S_W]) > MAX_W:
        return S_W
    for k in (S_P, S_Q, S_R):
        if abs(x[k]) > MAX_RATE:
            return k
    if abs(x[S_PHI]) > MAX_ANGLE:
        return S_PHI
    if abs(x[S_THETA]) > MAX_ANGLE:
        return S_THETA
    for i in range(4):
        if abs(x[S_OMEGA + i]) > MAX_OMEGA:
            return S_OMEGA + i
    return -1


@njit(cache=True)
def road_margin(pv, i, s, d, d_rim):
    """How far corner ``i``'s suspension travel ``s`` and tyre deflection ``d`` [m] are out of
    their bounds relative to the road (<= 0: inside): travel within the stops' clearances +
    ``STOP_OVERTRAVEL``, deflection below ``d_rim`` (:func:`rim_deflection`) and above
    ``-MAX_AIR``."""
    base = PV_CORNER + i * PV_CORNER_STRIDE
    return max(
        s - pv[base + C_BS_CLR] - STOP_OVERTRAVEL,
        -s - pv[base + C_RS_CLR] - STOP_OVERTRAVEL,
        d - d_rim,
        -d - MAX_AIR,
    )


@njit(cache=True)
def road_bounds(x, pv, p):
    """-1 if every corner's suspension travel ``x[O_SUSP..]`` and tyre deflection
    ``x[O_DEFL..]`` are inside their bounds relative to the road (:func:`road_margin`), else
    the first slot out of them (a NaN counts as out)."""
    d_rim = rim_deflection(p)
    for i in range(4):
        base = PV_CORNER + i * PV_CORNER_STRIDE
        s = x[O_SUSP + i]
        if not (
            -pv[base + C_RS_CLR] - STOP_OVERTRAVEL <= s <= pv[base + C_BS_CLR] + STOP_OVERTRAVEL
        ):
            return O_SUSP + i
        if not (-MAX_AIR <= x[O_DEFL + i] <= d_rim):
            return O_DEFL + i
    return -1


@entry(cache=True)
def pressures_ok(pm):
    """All master pressures finite and >= 0 (``VehicleBatch.step``'s check: one
    pass, cheaper per call than NumPy reductions on small arrays)."""
    for i in range(pm.shape[0]):
        if not (pm[i] >= 0.0 and math.isfinite(pm[i])):
            return False
    return True


@entry(cache=True)
def first_bad(bad):
    """First row whose health code is >= 0 (a bad slot), or -1."""
    for i in range(bad.shape[0]):
        if bad[i] >= 0:
            return i
    return -1


class Plant(NamedTuple):
    """One row's plant: the packed arrays that the step reads and never writes, by name.

    Built once per kernel call, outside its step loop (``Plant(rs, pv, ...)`` in numba code), and
    passed to :func:`step_ws` and :func:`step_row`. A named tuple costs nothing at run time:
    numba passes a tuple of arrays as the arrays' fields, as it passes the arrays one by one,
    and the compiled step is the same (docs/performance.md, "The step's arguments")."""

    rs: np.ndarray  # the row settings (state.RS_*)
    pv: np.ndarray  # VehicleParams.pack()
    p: np.ndarray  # TyreParams.pack()
    q: np.ndarray  # TransientParams.pack(tyre)
    qb: np.ndarray  # BrakeParams.pack()
    qa: np.ndarray  # BoschAbsParams.pack() (read only when rs[RS_ABS_ON])
    road: np.ndarray  # the packed friction map and road profile (physics.road)
    qs: np.ndarray  # the packed sensors and faults (params.sensors.pack_row)


@njit(cache=True)
def sensors_init(x, qs, t0):
    """Sensor state of the initial state ``x`` at time ``t0``: the ECU reads the true spins;
    a tone ring at its phase with its last edge where the phase puts it (module sensors)."""
    for i in range(4):
        x[S_WSS + i] = x[S_OMEGA + i]
        if qs[QS_KIND] == KIND_TONE_RING:
            ss = x[S_SENS + i * SN_N : S_SENS + (i + 1) * SN_N]
            tone_ring_init(ss, qs, i, x[S_OMEGA + i], t0)
    x[S_SENS_TIMER] = qs[QS_PERIOD]


@njit(cache=True)
def sensors_output(x, qs, dt):
    """The wheel speeds the ECU reads, ``x[S_WSS..]``, at the end of a step (time ``x[S_T]``).

    Ideal sensor: the true spins of this step. Tone ring: a new reading every ``QS_PERIOD``
    (read timer), held in between. Then the sensor faults (dropout 0, stuck: held)."""
    t = x[S_T]
    if qs[QS_KIND] == KIND_TONE_RING:
        x[S_SENS_TIMER] -= dt
        if x[S_SENS_TIMER] > 0.5 * dt:
            return
        x[S_SENS_TIMER] += qs[QS_PERIOD]
        for i in range(4):
            ss = x[S_SENS + i * SN_N : S_SENS + (i + 1) * SN_N]
            held = x[S_WSS + i]
            om = tone_ring_read(ss, qs, t, held)
            if qs[QS_F_SENS + i] > 0.5:
                om = sensor_fault_value(qs, i, t, om, held)
            x[S_WSS + i] = om
    else:
        for i in range(4):
            om = x[S_OMEGA + i]
            if qs[QS_F_SENS + i] > 0.5:
                om = sensor_fault_value(qs, i, t, om, x[S_WSS + i])
            x[S_WSS + i] = om


@entry(cache=True)
def step_one(x, rs, pv, p, q, qb, qa, road, qs, cmd_ext, p_master, hand_wheel, dt, record):
    """Advance one vehicle ``x`` (N_STATE) by ``dt`` in place; returns -1 or the bad slot
    (:func:`step_ws` with a work array of its own; loops call ``step_ws`` with one work array
    for all their steps)."""
    ws = work_array(p)
    plant = Plant(rs, pv, p, q, qb, qa, road, qs)
    return step_ws(x, plant, cmd_ext, p_master, hand_wheel, dt, record, ws)


@njit(cache=True)
def step_ws(x, plant, cmd_ext, p_master, hand_wheel, dt, record, ws):
    """Advance one vehicle ``x`` (N_STATE) by ``dt`` in place; returns -1 or the bad slot.

    ``plant``: the row's read-only packs (:class:`Plant`: row settings, vehicle, tyre,
    transient, brakes, ABS, road, sensors). ``ws``: work array of ``tyre_lanes.work_array(p)``
    (a copy of ``p`` in it; the other slots are scratch, irrelevant on entry): the four
    wheels' tyre inputs and outputs as struct-of-arrays blocks, so that the four tyres are
    stepped as SIMD lanes (``tyre_lanes.tyre_step4``) when they all roll with load (else the
    scalar ``tyre_step_slips`` per wheel). ``cmd_ext`` (4,): modulator commands used when the
    row's ABS is off (valve mode -1/0/+1 or continuous [-1, 1], ``rs[RS_CMD_MODE]``);
    ``p_master`` [Pa]; ``hand_wheel`` [rad, SAE]; ``record``: also write the transient slips
    (``tyre_step_slips``) for traces.
    """
    rs, pv, p, q, qb, qa, road, qs = plant
    model = int(rs[RS_MODEL])
    phi = x[S_PHI]
    theta = x[S_THETA]
    U = x[S_U]
    V = x[S_V]
    W = x[S_W]
    pr = x[S_P]
    qr = x[S_Q]
    rr = x[S_R]
    Z = x[S_Z]
    # the trigonometry of the step by the polynomial sincos of fastmath (~3e-16, no libm call)
    sph, cph = sincos_f(phi)
    sth, cth = sincos_f(theta)
    g = pv[PV_G]
    mT = pv[PV_MT]
    iw = pv[PV_IW]
    fr = pv[PV_FR]
    drag = pv[PV_DRAG]
    d_fl, d_fr = road_wheel_angles(pv, hand_wheel)
    # the trigonometry of the step, once: steer angles (front), roll and pitch
    s_fl, c_fl = sincos_f(d_fl)
    s_fr, c_fr = sincos_f(d_fr)

    # ---- valve commands in force ----
    mode = int(rs[RS_CMD_MODE])
    if rs[RS_ABS_ON] > 0.5:
        # the ECU samples the measured wheel speeds once per period and writes the valve
        # commands in force into x[S_CMD..]; the modulators run in valve mode
        mode = 0
        if x[S_ECU_TIMER] <= 0.5 * dt:
            period = qa[QA_ECU_PERIOD]
            bosch_step(
                x[S_ABS : S_ABS + ABS_N_STATE],
                qa,
                period,
                x[S_WSS : S_WSS + 4],
                p_master,
                x[S_CMD : S_CMD + 4],
            )
            x[S_ECU_TIMER] += period
        x[S_ECU_TIMER] -= dt
    else:
        for i in range(4):
            x[S_CMD + i] = cmd_ext[i]

    # ---- lead-in cruise drive force (rear-wheel drive) ----
    f_drive = 0.0
    if x[S_T] < rs[RS_T_DRIVE_OFF]:
        f_drive = mT * pv[PV_CRUISE_GAIN] * (rs[RS_V_SET] - U)
        if rs[RS_V_SET] > 0.0:  # feed-forward of the resistances while cruising
            f_drive += drag * U * abs(U) + fr * mT * g
        if f_drive < 0.0:
            f_drive = 0.0

    # ---- pass 1: suspension travel and rate of the four corners ----
    for i in range(4):
        base = PV_CORNER + i * PV_CORNER_STRIDE
        xc = pv[base + C_X]
        yc = pv[base + C_Y]
        zc = Z - xc * sth + yc * cth * sph
        vxc = U - rr * yc
        vyc = V + rr * xc
        vzc = W + pr * yc - qr * xc
        dzc = -sth * vxc + cth * sph * vyc + cth * cph * vzc
        x[O_SUSP + i] = zc - x[S_ZU + i]
        x[O_UW + i] = dzc - x[S_WU + i]  # scratch: travel rate (overwritten below)

    # ---- pass 2: per corner, the inputs of the tyres (suspension, load, contact-patch
    # velocity, brakes, mid-step wheel speed) into the lane blocks of ws ----
    tone_ring = qs[QS_KIND] == KIND_TONE_RING
    t0 = x[S_T]
    # the road under the contact points: friction map (kind_map) and profile (rough)
    kind_map = road[R_KIND] > 0.5
    rough = road[R_PROF_N] > 0.5
    mapped = kind_map or rough
    cps = 1.0
    sps = 0.0
    Xc = 0.0
    Yc = 0.0
    h = 0.0
    hs = 0.0
    if mapped:
        cps = math.cos(x[S_PSI])
        sps = math.sin(x[S_PSI])
    v_low = q[Q_V_LOW]
    kexp = p[I_SURF_KEXP]  # the friction scaling's exponent: lanes' slip-stiffness factors
    d_rim = rim_deflection(p)
    worst = -1.0  # the corners' largest margin out of their bounds relative to the road
    lanes = lanes_cover(model, p, q)
    for i in range(4):
        base = PV_CORNER + i * PV_CORNER_STRIDE
        xc = pv[base + C_X]
        yc = pv[base + C_Y]
        s = x[O_SUSP + i]
        sd = x[O_UW + i]
        j = i + 1 if (i % 2) == 0 else i - 1
        f_s = suspension_force(pv, i, s, sd) + pv[base + C_ARB] * (s - x[O_SUSP + j])
        zu = x[S_ZU + i]
        wu = x[S_WU + i]
        # contact patch: road depth below the corner in body z, velocity, ISO-W conversion
        zc = Z - xc * sth + yc * cth * sph
        if mapped:
            # global position of the contact point (corner below the body, yaw only)
            Xc = x[S_X] + cps * xc - sps * yc
            Yc = x[S_Y] + sps * xc + cps * yc
        if rough:
            # road height h (up) and slope under the contact point: the ground rises by h
            h, hs = road_height(road, i % 2, Xc)
            zroad = (-zc - h) / (cth * cph)
        else:
            zroad = -zc / (cth * cph)
        vx = U + qr * zroad - rr * yc
        vy = V + rr * xc - pr * zroad
        if rough:
            # tyre deflection DT0 + zu + h, rate wu + dh/dX dX_contact/dt
            zuh = zu + h
            fz = tyre_vertical_force(pv, i, zuh, wu + hs * (cps * vx - sps * vy))
        else:
            zuh = zu
            fz = tyre_vertical_force(pv, i, zu, wu)
        defl = pv[base + C_DT0] + zuh  # relative to the road
        x[O_DEFL + i] = defl
        worst = max(worst, road_margin(pv, i, s, defl, d_rim))
        if i == 0:
            cd, sd_ = c_fl, s_fl
        elif i == 1:
            cd, sd_ = c_fr, s_fr
        else:
            cd, sd_ = 1.0, 0.0  # cos 0, sin 0
        uw, vw = sae_to_iso_velocity_cs(vx, vy, cd, sd_)
        if fz > 0.0:
            re = mf_effective_radius(p, fz)
        else:
            re = mf_unloaded_radius(p)
        om = x[S_OMEGA + i]
        # brakes (the modulator does not depend on the tyre) and the wheel's friction torque
        ms = x[S_MOD + i * MOD_N_STATE : S_MOD + (i + 1) * MOD_N_STATE]
        fin, fout, fret = valve_faults(qs, i, t0)
        pc = modulator_step_faulty(ms, qb, i, x[S_CMD + i], mode, p_master, dt, fin, fout, fret)
        tb = brake_torque(qb, i, pc)
        t_drive = 0.5 * f_drive * re if i >= 2 else 0.0
        t_fric = tb + fr * fz * re
        # wheel speed predicted at mid-step (previous rim force, this step's brake torque):
        # the tyre sees the slip velocity of the middle of the step, which makes the
        # staggered wheel/tyre coupling second order instead of first
        om_mid = wheel_spin_update(om, -x[O_FX + i] * re + t_drive, t_fric, iw, 0.5 * dt)
        vsx = uw - re * om_mid  # eq (30)
        side = rs[RS_TYRE_SIDE + i]
        if kind_map:
            kreg = R_MU + road_region(road, Xc, Yc) * MU_STRIDE
            mux = road[kreg + i]
            muy = road[kreg + 4 + i]
        else:
            mux = rs[RS_MUX + i]
            muy = rs[RS_MUY + i]
        if not lane_wheel(fz, uw, v_low):
            lanes = False  # lifted or slow wheel: the scalar step (low-speed damper, fade)
        ws[W_UW + i] = uw
        ws[W_VW + i] = side * vw
        ws[W_VSX + i] = vsx
        ws[W_FZ + i] = fz
        ws[W_MUX + i] = mux
        ws[W_MUY + i] = muy
        if kexp == 1.0:  # tyre_lanes.set_friction, with the exponent read once per step
            ws[W_KSX + i] = mux
            ws[W_KSY + i] = muy
        else:
            ws[W_KSX + i] = surface_factor(kexp, mux)
            ws[W_KSY + i] = surface_factor(kexp, muy)
        ws[W_RE + i] = re
        ws[W_TD + i] = t_drive
        ws[W_TF + i] = t_fric
        ws[W_FS + i] = f_s
        ws[W_ZR + i] = zroad
        ws[W_CD + i] = cd
        ws[W_SD + i] = sd_
        ws[W_PC + i] = pc
        ws[W_TB + i] = tb
        ws[W_VWR + i] = vw

    # ---- the four tyres: one lane call, or the scalar step per wheel ----
    if lanes:
        for i in range(4):
            for m in range(N_TYRE_STATE):
                ws[W_S + m * 4 + i] = x[S_TYRE + i * N_TYRE_STATE + m]
        tyre_step4(model, ws, q, dt)
        for i in range(4):
            for m in range(N_TYRE_STATE):
                x[S_TYRE + i * N_TYRE_STATE + m] = ws[W_S + m * 4 + i]
    else:
        for i in range(4):
            ts = x[S_TYRE + i * N_TYRE_STATE : S_TYRE + (i + 1) * N_TYRE_STATE]
            fx, fy_m, mz_m, kt, at = tyre_step_slips(
                model, ts, ws[W_UW + i], ws[W_VW + i], ws[W_VSX + i], ws[W_FZ + i], 0.0,
                ws[W_MUX + i], ws[W_MUY + i], p, q, dt,
            )  # fmt: skip
            ws[W_FX + i] = fx
            ws[W_FY + i] = fy_m
            ws[W_MZ + i] = mz_m
            ws[W_KT + i] = kt
            ws[W_AT + i] = at

    # ---- pass 3: per corner, the forces on the body, wheel spin, unsprung mass, outputs ----
    Fx = 0.0
    Fy = 0.0
    Fz = 0.0
    Mx = 0.0
    My = 0.0
    Mz = 0.0
    for i in range(4):
        base = PV_CORNER + i * PV_CORNER_STRIDE
        xc = pv[base + C_X]
        yc = pv[base + C_Y]
        f_s = ws[W_FS + i]
        # suspension on the body (along body z, pushing up) and its moments about O
        Fz -= f_s
        Mx -= yc * f_s
        My += xc * f_s
        side = rs[RS_TYRE_SIDE + i]
        fx = ws[W_FX + i]
        fy = side * ws[W_FY + i]
        mz = side * ws[W_MZ + i]
        fz = ws[W_FZ + i]
        cd = ws[W_CD + i]
        sd_ = ws[W_SD + i]
        zroad = ws[W_ZR + i]
        re = ws[W_RE + i]
        t_drive = ws[W_TD + i]
        fxh, fyh, mzh = iso_to_sae_force_cs(fx, fy, mz, cd, sd_)  # road plane, heading frame
        fxb, fyb, fzb = level_to_body(sph, cph, sth, cth, fxh, fyh, 0.0)
        nxb, nyb, _ = level_to_body(sph, cph, sth, cth, 0.0, 0.0, -fz)  # normal load, x/y part
        mxb, myb, mzb = level_to_body(sph, cph, sth, cth, 0.0, 0.0, mzh)
        Fx += fxb + nxb
        Fy += fyb + nyb
        Fz += fzb
        Mx += yc * fzb - zroad * fyb + mxb
        My += zroad * fxb - xc * fzb + myb
        Mz += xc * fyb - yc * fxb + mzb
        # wheel spin over the whole step with the new rim force, stick/slip friction
        om = x[S_OMEGA + i]
        t_act = -fx * re + t_drive
        x[S_OMEGA + i] = wheel_spin_update(om, t_act, ws[W_TF + i], iw, dt)
        if tone_ring:
            ss = x[S_SENS + i * SN_N : S_SENS + (i + 1) * SN_N]
            tone_ring_edges(ss, qs, i, om, x[S_OMEGA + i], t0, dt)
        # unsprung mass, vertical (semi-implicit Euler)
        zu = x[S_ZU + i]
        wu = x[S_WU + i]
        mu_ = pv[base + C_MU]
        wu_new = wu + dt * (g + (f_s - fz) / mu_)
        x[S_WU + i] = wu_new
        x[S_ZU + i] = zu + dt * wu_new
        # outputs
        x[O_FX + i] = fx
        x[O_FY + i] = fy
        x[O_MZ + i] = mz
        x[O_FZ + i] = fz
        uw = ws[W_UW + i]
        auw = abs(uw)
        if auw > LOW_SPEED_SLIP:
            x[O_KAPPA + i] = -ws[W_VSX + i] / auw  # eq (32)
            x[O_ALPHA + i] = atan_f(ws[W_VWR + i] / auw)  # eq (33)
        else:
            x[O_KAPPA + i] = 0.0
            x[O_ALPHA + i] = 0.0
        if record:
            x[O_KAPPA_T + i] = ws[W_KT + i]
            x[O_ALPHA_T + i] = side * ws[W_AT + i]
        x[O_PCAL + i] = ws[W_PC + i]
        x[O_TB + i] = ws[W_TB + i]
        x[O_RE + i] = re
        x[O_UW + i] = uw
        if i == 2:
            x[O_TDRIVE] = t_drive

    # ---- aerodynamic drag at O along body x ----
    Fx -= drag * U * abs(U)

    # ---- sprung mass, eqs (1)-(6), semi-implicit Euler ----
    a1, a2, a3, a4, a5, a6 = body_accelerations_sc(
        pv, U, V, W, pr, qr, rr, sph, cph, sth, cth, Fx, Fy, Fz, Mx, My, Mz
    )
    x[O_AX] = a1 - V * rr + W * qr
    x[O_AY] = a2 - W * pr + U * rr
    U += dt * a1
    V += dt * a2
    W += dt * a3
    pr += dt * a4
    qr += dt * a5
    rr += dt * a6
    x[S_U] = U
    x[S_V] = V
    x[S_W] = W
    x[S_P] = pr
    x[S_Q] = qr
    x[S_R] = rr
    dphi, dtheta, dpsi = euler_rates_sc(sph, cph, cth, sth / cth, pr, qr, rr)
    psi = x[S_PSI]
    dX, dY, dZ = global_velocity_sc(sph, cph, sth, cth, psi, U, V, W)
    x[S_PHI] = phi + dt * dphi
    x[S_THETA] = theta + dt * dtheta
    x[S_PSI] = psi + dt * dpsi
    x[S_X] += dt * dX
    x[S_Y] += dt * dY
    x[S_Z] = Z + dt * dZ
    x[S_DIST] += dt * math.sqrt(dX * dX + dY * dY)
    x[S_T] += dt
    x[O_DELTA] = d_fl
    x[O_DELTA + 1] = d_fr
    x[O_HW] = hand_wheel
    x[O_PM] = p_master
    sensors_output(x, qs, dt)
    bad = health_check(x)
    if bad < 0 and not (worst <= 0.0):
        bad = road_bounds(x, pv, p)
    return bad


# reoptimize=False: its helpers' code, optimised by their own libraries, not once more (a
# kernel run once per reset; the same bits, 0.2 CPU s less of the cold start)
@entry(cache=True, reoptimize=False)
def init_state(x, rs, pv, p, q, qa, qs, v0):
    """Rest/cruise initial state at the static design position: body at speed ``v0`` [m/s]
    straight ahead, wheels free rolling (Omega = v0/r_e at the static load), tyres in their
    steady state, modulators released (caliper pressure 0, valves at rest)."""
    for k in range(x.shape[0]):
        x[k] = 0.0
    model = int(rs[RS_MODEL])
    x[S_U] = v0
    for i in range(4):
        fz = tyre_vertical_force(pv, i, 0.0, 0.0)
        re = mf_effective_radius(p, fz)
        x[S_OMEGA + i] = v0 / re
        ts = x[S_TYRE + i * N_TYRE_STATE : S_TYRE + (i + 1) * N_TYRE_STATE]
        tyre_init(model, ts, v0, 0.0, 0.0, fz, 0.0, rs[RS_MUX + i], rs[RS_MUY + i], p, q)
        x[O_FZ + i] = fz
        x[O_DEFL + i] = pv[PV_CORNER + i * PV_CORNER_STRIDE + C_DT0]
        x[O_RE + i] = re
        x[O_UW + i] = v0
        ms = x[S_MOD + i * MOD_N_STATE : S_MOD + (i + 1) * MOD_N_STATE]
        modulator_init(ms, 0.0)
        x[S_CMD + i] = 1.0
    if rs[RS_ABS_ON] > 0.5:
        bosch_reset(x[S_ABS : S_ABS + ABS_N_STATE], qa)
    sensors_init(x, qs, 0.0)


@entry(cache=True, reoptimize=False)
def run_one(
    x, rs, pv, p, q, qb, qa, road, qs, st, sv, pt, pvv, cmd, dt, n_steps, rec_every, rec, slots,
    t_min_stop,
    v_stop,
):  # fmt: skip
    """Run one vehicle with its hand-wheel program (st, sv) and master-pressure program
    (pt, pvv) for at most ``n_steps`` with the constant modulator commands ``cmd`` (4,) (used
    when the row's ABS is off; +1 = apply: no ABS); copy the state slots ``slots`` (int64)
    into the rows of ``rec`` every ``rec_every`` steps.

    Stops early once ``t >= t_min_stop`` and the speed ``hypot(U, V) < v_stop``.
    Returns (steps done, rows recorded, bad slot or -1).
    """
    n_rec = 0
    ws = work_array(p)
    plant = Plant(rs, pv, p, q, qb, qa, road, qs)
    for k in range(n_steps):
        t = x[S_T] + 0.5 * dt  # driver programmes sampled at mid-step (second order)
        hw = interp_program(st, sv, t)
        pm = interp_program(pt, pvv, t)
        bad = step_ws(x, plant, cmd, pm, hw, dt, nonliteral(True), ws)
        if bad >= 0:
            return k + 1, n_rec, bad
        if (k + 1) % rec_every == 0 and n_rec < rec.shape[0]:
            for m in range(slots.shape[0]):
                rec[n_rec, m] = x[slots[m]]
            n_rec += 1
        if x[S_T] >= t_min_stop:
            sp = math.hypot(x[S_U], x[S_V])
            if sp < v_stop:
                if n_rec < rec.shape[0] and (k + 1) % rec_every != 0:
                    for m in range(slots.shape[0]):
                        rec[n_rec, m] = x[slots[m]]
                    n_rec += 1
                return k + 1, n_rec, -1
    return n_steps, n_rec, -1


@njit(cache=True, inline="always")
def step_row(x, plant, st, sv, pt, pvv, cmd, pm_given, dt, n_sub):
    """``n_sub`` calls of ``step_ws`` for one row: the body of ``step_batch``'s row loop.

    The hand-wheel and master-pressure programmes (``st, sv``, ``pt, pvv``) are sampled at
    mid-step; ``pm_given >= 0`` overrides the pressure programme. Returns -1 or the bad slot.
    Public so that fused kernels (the env's physics + task step) use this one copy.
    """
    ws = work_array(plant.p)
    for _ in range(n_sub):
        t = x[S_T] + 0.5 * dt  # driver programmes sampled at mid-step (second order)
        hw = interp_program(st, sv, t)
        pm = pm_given
        if pm < 0.0:
            pm = interp_program(pt, pvv, t)
        b = step_ws(x, plant, cmd, pm, hw, dt, nonliteral(False), ws)
        if b >= 0:
            return b
    return -1


@entry(cache=True)
def step_batch_serial(
    X, RS, pv, p, q, qb, qa, ROAD, QS, ST, SV, PT, PVV, CMD, PM, dt, n_sub, BAD
):  # fmt: skip
    """``step_batch`` on the calling thread only (same rows, same result bit for bit): for
    small batches, where a parallel launch costs more than it saves."""
    for i in range(X.shape[0]):
        plant = Plant(RS[i], pv, p, q, qb, qa, ROAD[i], QS[i])
        BAD[i] = step_row(X[i], plant, ST[i], SV[i], PT[i], PVV[i], CMD[i], PM[i], dt, n_sub)


@njit(cache=True, parallel=True)
def step_batch(X, RS, pv, p, q, qb, qa, ROAD, QS, ST, SV, PT, PVV, CMD, PM, dt, n_sub, BAD):
    """Advance every row of ``X`` [n, N_STATE] by ``n_sub`` steps of ``dt``: ``step_row`` under
    ``prange`` (the batch *is* the loop: rows are independent, results bitwise equal).

    ``RS`` [n, RS_N] row settings; ``ROAD`` [n, width] packed roads (one per row); ``QS``
    [n, QS_N] packed sensors and faults per row; ``ST``, ``SV`` [n, K] hand-wheel programs (time [s], angle
    [rad]); ``PT``, ``PVV`` [n, K] master-pressure programs (time, Pa); ``CMD`` [n, 4] modulator
    commands (held over the substeps); ``PM`` [n] master pressure [Pa] given by the caller, or
    < 0 to follow the row's program; ``BAD`` [n] int64 out: -1 healthy, else the first bad slot
    (the row is not advanced further).
    """
    n = X.shape[0]
    for i in prange(n):
        # each row: n_sub calls of step_ws (in step_row); rows are independent
        plant = Plant(RS[i], pv, p, q, qb, qa, ROAD[i], QS[i])
        BAD[i] = step_row(X[i], plant, ST[i], SV[i], PT[i], PVV[i], CMD[i], PM[i], dt, n_sub)
