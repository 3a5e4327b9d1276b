"""Numba kernel of the braking task: sensors, reward terms and episode end for N rows.

No physics here: the vehicle is advanced by :func:`abs_gym.physics.integrate.step_batch`; this
kernel only reads the vehicle state (its output slots are the sensors; the wheel speeds are
the sensor model's ``S_WSS``, not the true spins) and the task's own per-row bookkeeping ``E``
(filters, path reference, running metrics). The single env is the batch with N = 1.
"""

from __future__ import annotations

import math

from numba import prange

from abs_gym.envs import observation as ob
from abs_gym.envs.path import lateral_penalty, path_errors  # noqa: F401  (re-exported)
from abs_gym.physics.abs_bosch import ABS_N_STATE, LPD_N_STATE, bosch_reset, bosch_step, lpdiff_step
from abs_gym.physics.body import C_Y, PV_CORNER, PV_CORNER_STRIDE
from abs_gym.physics.integrate import Plant, step_row
from abs_gym.physics.jit import entry, njit
from abs_gym.physics.state import (
    O_AX,
    O_AY,
    O_HW,
    O_KAPPA,
    O_PCAL,
    O_PM,
    RS_MU_PEAK,
    RS_REF_CURV,
    S_DIST,
    S_R,
    S_T,
    S_U,
    S_V,
    S_WSS,
)
from abs_gym.units import G

# ---- per-row task bookkeeping E[n, E_N] ---------------------------------------------------
E_FILT = 0  # 4 x LPD_N_STATE wheel-acceleration filters
E_ALPHA = E_FILT + 4 * LPD_N_STATE  # 4 filtered wheel angular accelerations [rad/s^2]
E_PREV = E_ALPHA + 4  # 4 previous modulator commands
E_VEST = E_PREV + 4  # ECU-style reference speed estimate [m/s]
E_D_IDEAL = E_VEST + 1  # ideal distance v0^2 / (2 mu g) [m]
E_DIST0 = E_D_IDEAL + 1  # path length at brake application [m]
E_T0 = E_DIST0 + 1  # time at brake application [s]
E_LOCK = E_T0 + 1  # wheel-lock time at speed (mean over wheels) [s]
E_MAXLAT = E_LOCK + 1  # max |lateral deviation| [m]
E_LAT = E_MAXLAT + 1  # lateral deviation now [m]
E_HEAD = E_LAT + 1  # heading error now [rad]
E_STEPS = E_HEAD + 1
E_RET = E_STEPS + 1  # return so far
E_VHAT = E_RET + 1  # ECU vehicle-speed estimate: accelerometer + wheel speeds [m/s]
E_KHAT = E_VHAT + 1  # 4 estimated longitudinal slips (from E_VHAT)
E_ACT = E_KHAT + 4  # 4 actions in force (per wheel, in [-1, 1]; held over the decision period)
E_PHI = E_ACT + 4  # shaping potential of the state at the last decision
E_BOSCH = E_PHI + 1  # ABS_N_STATE: the Bosch controller of the "residual" mode
E_WSCALE = E_BOSCH + ABS_N_STATE  # the ECU's wheel-speed correction (adapted / calibrated radius)
E_WS = E_WSCALE + 1  # 4 corrected wheel speeds omega * E_WSCALE (the residual mode's Bosch input)
# sensor monitor (``sensor_monitor``), per wheel: 1 = sensor rejected, last reading, periods unchanged
E_SFLAG = E_WS + 4
E_SLAST = E_SFLAG + 4
E_SSAME = E_SLAST + 4
E_T_IDEAL = E_SSAME + 4  # ideal stopping time v0 / (mu g) [s] (the yaw term's ``yaw_time``)
E_N = E_T_IDEAL + 1

# ---- constants C[...] -------------------------------------------------------------------------
C_DT = 0  # control period [s]
C_FC = 1  # wheel-acceleration filter cut-off [Hz]
C_R_NOM = 2  # rolling radius the "ECU" uses [m]
C_VEST_DECEL = 3  # max decrease rate of the speed estimate [m/s^2]
C_VEST_ACCEL = 4  # max increase rate [m/s^2]
C_W_DIST = 5
C_W_LOCK = 6
C_W_LAT = 7
C_W_YAW = 8
C_W_SWITCH = 9
C_LOCK_SLIP = 10  # kappa below this counts as locked
C_LOCK_SPEED = 11  # ... above this vehicle speed [m/s]
C_V_STOP = 12  # terminated below this speed [m/s]
C_T_MAX = 13  # truncated after this episode time [s]
C_LAT_SCALE = 14  # [m]
C_YAW_SCALE = 15  # [rad/s]
C_N_CH = 16  # channels of the action (4 or 3)
C_PRIV = 17  # 1: privileged observation
C_MODE = 18  # action mode (M_*)
C_N_ECU = 19  # ECU periods per decision (the action is held over them)
C_SLIP_MAX = 20  # "slip_target": |target slip| of action +1
C_SLIP_GAIN = 21  # "slip_target": inner-loop gain [command per unit slip error]
C_SLIP_TRUE = 22  # "slip_target": 1 = the inner loop reads the true slip (idealised)
C_P_MAX = 23  # "pressure_target": target pressure of action +1 [Pa]
C_P_BAND = 24  # "pressure_target": pressure error of a full-rate command [Pa]
C_RES_SCALE = 25  # "residual": bound of the learned correction
C_V_LOW = 26  # inner loops: full apply below this estimated speed [m/s]
C_OBS_GAIN = 27  # speed estimate: pull towards the wheel-speed reference [1/s]
C_W_SHAPE = 28  # weight of the potential-based shaping term
C_GAMMA = 29  # discount per decision step of the shaping term
C_SLIP_VREF = 30  # "slip_target": the gain falls in proportion to the speed below this [m/s]
C_OBS_AMAX = 31  # speed estimate: largest upward correction rate [m/s^2]
C_OBS_PFREE = 32  # speed estimate: a wheel with less caliper pressure rolls free [Pa]
C_SLIP_MID = 33  # "slip_target": |target| of action 0 on the log scale (0: linear scale)
C_LAT_HUBER = 34  # lateral term quadratic up to this |e_lat|/lat_scale, linear beyond (0: always)
C_RES_VALVE = 35  # "residual": 1 = the sum is a valve command on the valve modulator (0: a rate)
C_MON = 36  # 1: the sensor monitor runs (``sensor_monitor``)
C_MON_DV = 37  # monitor: a reading falling by more than this in one ECU period is a dropout [m/s]
C_MON_NSAME = 38  # monitor: unchanged over this many ECU periods above C_MON_VMIN [m/s]: stuck
C_MON_VMIN = 39
C_YAW_TIME = 40  # the yaw term x C_YAW_TIME / the ideal stopping time (0: not scaled) [s]
C_OBS_FREE = 41  # speed estimate: fastest fall towards a stable free wheel [m/s^2] (0: C_OBS_AMAX)
C_OBS_FREE_ATOL = 42  # ... a free wheel is stable while it accelerates < ax + this [m/s^2]
C_N = 43

# action modes (C_MODE)
M_VALVE = 0
M_RATE = 1
M_PTARGET = 2
M_SLIP = 3
M_RESIDUAL = 4

# reward terms (columns of TERMS)
T_DIST = 0
T_LOCK = 1
T_LAT = 2
T_YAW = 3
T_SWITCH = 4
T_SHAPE = 5
N_TERMS = 6
TERM_NAMES = ("distance", "lock", "lateral", "yaw", "switch", "shaping")


@njit(cache=True)
def _observe_row(x, rs, e, cst, obs):
    n_obs = obs.shape[0]
    for k in range(n_obs):
        obs[k] = 0.0
    for w in range(4):
        obs[ob.O_OMEGA + w] = _reading(x, e, cst, w) * ob.S_OMEGA
        obs[ob.O_ALPHA + w] = e[E_ALPHA + w] * ob.S_ALPHA
        obs[ob.O_P + w] = x[O_PCAL + w] * ob.S_P
        obs[ob.O_PREV + w] = e[E_ACT + w]
        obs[ob.O_KHAT + w] = e[E_KHAT + w]
    obs[ob.O_PM] = x[O_PM] * ob.S_P
    obs[ob.O_AX] = x[O_AX] * ob.S_ACC
    obs[ob.O_AY] = x[O_AY] * ob.S_ACC
    obs[ob.O_YAW] = x[S_R] * ob.S_YAW
    obs[ob.O_STEER] = x[O_HW] * ob.S_STEER
    obs[ob.O_VEST] = e[E_VEST] * ob.S_SPEED
    obs[ob.O_VHAT] = e[E_VHAT] * ob.S_SPEED
    if cst[C_PRIV] > 0.5:
        obs[ob.O_SPEED] = math.hypot(x[S_U], x[S_V]) * ob.S_SPEED
        for w in range(4):
            k = x[O_KAPPA + w]
            obs[ob.O_KAPPA + w] = min(2.0, max(-2.0, k))
        obs[ob.O_MU] = rs[RS_MU_PEAK]
        obs[ob.O_LAT] = e[E_LAT] * ob.S_LAT
        obs[ob.O_HEAD] = e[E_HEAD]
    for k in range(n_obs):
        v = obs[k]
        if not math.isfinite(v):
            obs[k] = 0.0
        elif v > ob.OBS_BOUND:
            obs[k] = ob.OBS_BOUND
        elif v < -ob.OBS_BOUND:
            obs[k] = -ob.OBS_BOUND


@njit(cache=True)
def _reading(x, e, cst, w):
    """Wheel ``w``'s reading for the ECU [rad/s]: its axle partner's once the monitor rejected it."""
    if e[E_SFLAG + w] < 0.5:
        return x[S_WSS + w]
    p = w ^ 1
    if e[E_SFLAG + p] < 0.5:
        return x[S_WSS + p]
    return e[E_VHAT] / max(e[E_WSCALE] * cst[C_R_NOM], 1.0e-6)


@njit(cache=True)
def _monitor(x, e, cst):
    """The ECU's sensor check of one period (``sensor_monitor``): a reading falling by more than
    ``C_MON_DV`` m/s in one period (a signal loss) or unchanged over ``C_MON_NSAME`` periods above
    ``C_MON_VMIN`` m/s (stuck) rejects its sensor for the episode."""
    scale = e[E_WSCALE] * cst[C_R_NOM]
    for w in range(4):
        now = x[S_WSS + w]
        last = e[E_SLAST + w]
        if e[E_SFLAG + w] < 0.5:
            if (last - now) * scale > cst[C_MON_DV]:
                e[E_SFLAG + w] = 1.0
            if now == last and now * scale > cst[C_MON_VMIN]:
                e[E_SSAME + w] += 1.0
                if e[E_SSAME + w] >= cst[C_MON_NSAME]:
                    e[E_SFLAG + w] = 1.0
            else:
                e[E_SSAME + w] = 0.0
        e[E_SLAST + w] = now


@njit(cache=True)
def _wheel_ref(x, pv, e, cst, w):
    """Vehicle (reference-point) longitudinal speed implied by wheel ``w`` [m/s]: its
    peripheral speed ``omega r_nom`` corrected by the yaw rate for the corner's lateral
    position (a corner at body y moves at ``U - r y``)."""
    y = pv[PV_CORNER + w * PV_CORNER_STRIDE + C_Y]
    return _reading(x, e, cst, w) * e[E_WSCALE] * cst[C_R_NOM] + x[S_R] * y


@njit(cache=True)
def _slip_estimates(x, pv, e, cst):
    """Estimated slip per wheel ``omega r_nom / (v_hat - r y) - 1`` from ``E_VHAT``."""
    v = e[E_VHAT]
    for w in range(4):
        y = pv[PV_CORNER + w * PV_CORNER_STRIDE + C_Y]
        vc = v - x[S_R] * y
        if vc < 1.0:
            vc = 1.0
        k = _reading(x, e, cst, w) * e[E_WSCALE] * cst[C_R_NOM] / vc - 1.0
        e[E_KHAT + w] = min(2.0, max(-2.0, k))


@njit(cache=True)
def potential(x, rs, e):
    """Shaping potential: minus the remaining ideal stopping distance ``v^2/(2 mu g)`` in units
    of the episode's ideal distance (``-1`` at brake application, ``0`` at rest)."""
    v2 = x[S_U] * x[S_U] + x[S_V] * x[S_V]
    return -v2 / (2.0 * rs[RS_MU_PEAK] * G) / e[E_D_IDEAL]


@entry(cache=True)
def task_reset_row(x, rs, e, pv, qa, cst, obs):
    """Bookkeeping at brake application (after the lead-in); writes the first observation.

    ``e[E_D_IDEAL]`` and ``e[E_WSCALE]`` (the ECU's wheel-speed correction of the episode, 1
    without adaptation; :meth:`abs_gym.envs.core.BrakingCore.reset_rows`) must have been set by
    the caller.
    """
    d_ideal = e[E_D_IDEAL]
    wscale = e[E_WSCALE]
    for k in range(e.shape[0]):
        e[k] = 0.0
    e[E_D_IDEAL] = d_ideal
    e[E_WSCALE] = wscale
    e[E_T_IDEAL] = math.hypot(x[S_U], x[S_V]) / (rs[RS_MU_PEAK] * G)
    e[E_DIST0] = x[S_DIST]
    e[E_T0] = x[S_T]
    vmax = 0.0
    mode = int(cst[C_MODE])
    a0 = 1.0 if (mode == M_VALVE or mode == M_RATE) else 0.0
    for w in range(4):
        s = e[E_FILT + w * LPD_N_STATE : E_FILT + (w + 1) * LPD_N_STATE]
        lpdiff_step(s, x[S_WSS + w], cst[C_DT], cst[C_FC])
        e[E_PREV + w] = 1.0
        e[E_ACT + w] = a0
        e[E_SLAST + w] = x[S_WSS + w]
        vmax = max(vmax, x[S_WSS + w] * e[E_WSCALE] * cst[C_R_NOM])
    e[E_VEST] = vmax
    # initial speed estimate: the non-driven (front) axle's mean yaw-corrected wheel speed; the
    # driven rear wheels still carry the lead-in's drive slip (+4 % on the inner rear in the turn)
    e[E_VHAT] = max(0.5 * (_wheel_ref(x, pv, e, cst, 0) + _wheel_ref(x, pv, e, cst, 1)), 0.0)
    _slip_estimates(x, pv, e, cst)
    e[E_PHI] = potential(x, rs, e)
    bosch_reset(e[E_BOSCH : E_BOSCH + ABS_N_STATE], qa)
    lat, head = path_errors(x, rs)
    e[E_LAT] = lat
    e[E_HEAD] = head
    _observe_row(x, rs, e, cst, obs)


@njit(cache=True)
def ecu_commands(x, e, qa, cst, act, cmd):
    """The modulator commands of one ECU period from the actions in force ``act`` (4,) and what
    the ECU measures now (action-mode table: ``AbsBrakingEnv`` "Action Space")."""
    mode = int(cst[C_MODE])
    if mode == M_VALVE or mode == M_RATE:
        for w in range(4):
            cmd[w] = act[w]
    elif mode == M_PTARGET:
        for w in range(4):
            target = cst[C_P_MAX] * 0.5 * (act[w] + 1.0)
            c = (target - x[O_PCAL + w]) / cst[C_P_BAND]
            cmd[w] = min(1.0, max(-1.0, c))
    elif mode == M_SLIP:
        low = e[E_VHAT] < cst[C_V_LOW]
        mid = cst[C_SLIP_MID]
        for w in range(4):
            if mid > 0.0:  # log scale: mid^2/max .. mid .. max
                target = -mid * (cst[C_SLIP_MAX] / mid) ** act[w]
            else:  # linear: 0 .. max
                target = -cst[C_SLIP_MAX] * 0.5 * (act[w] + 1.0)
            k = x[O_KAPPA + w] if cst[C_SLIP_TRUE] > 0.5 else e[E_KHAT + w]
            # gain on the slip velocity error: slip dynamics speed up as 1/v
            c = cst[C_SLIP_GAIN] * min(1.0, e[E_VHAT] / cst[C_SLIP_VREF]) * (k - target)
            if low:
                c = 1.0
            cmd[w] = min(1.0, max(-1.0, c))
    else:  # M_RESIDUAL: the Bosch ABS's valve command + the bounded correction
        # (residual_modulator "valve": the sum rounded to a valve command -1/0/+1 for the valve
        # modulator, so a = 0 is the Bosch ABS bit for bit; "rate": the sum as a pressure rate)
        for w in range(4):
            e[E_WS + w] = x[S_WSS + w] * e[E_WSCALE]
        bosch_step(
            e[E_BOSCH : E_BOSCH + ABS_N_STATE],
            qa,
            cst[C_DT],
            e[E_WS : E_WS + 4],
            x[O_PM],
            cmd,
        )
        valve = cst[C_RES_VALVE] > 0.5
        for w in range(4):
            c = cmd[w] + cst[C_RES_SCALE] * act[w]
            if valve:
                cmd[w] = 1.0 if c >= 0.5 else (-1.0 if c <= -0.5 else 0.0)
            else:
                cmd[w] = min(1.0, max(-1.0, c))


@njit(cache=True)
def ecu_update(x, rs, pv, e, cst, cmd, dist_prev, terms):
    """Sensors and reward terms after the physics substeps of one ECU period (``terms`` are
    accumulated over the decision period). Returns True when the car has stopped."""
    dt = cst[C_DT]
    if cst[C_MON] > 0.5:
        _monitor(x, e, cst)
    # ---- sensors: filtered wheel accelerations, reference speed, fused speed estimate ----
    vmax = 0.0
    vref = -1.0e9
    vfree = -1.0e9
    vstable = -1.0e9
    free_rate = cst[C_OBS_FREE]
    for w in range(4):
        s = e[E_FILT + w * LPD_N_STATE : E_FILT + (w + 1) * LPD_N_STATE]
        ws = _reading(x, e, cst, w)
        e[E_ALPHA + w] = lpdiff_step(s, ws, dt, cst[C_FC])
        vmax = max(vmax, ws * e[E_WSCALE] * cst[C_R_NOM])
        vw = _wheel_ref(x, pv, e, cst, w)
        vref = max(vref, vw)
        if x[O_PCAL + w] < cst[C_OBS_PFREE]:
            vfree = max(vfree, vw)
            # free_wheel_reference: an unbraked wheel that is not spinning up (its filtered
            # acceleration no more than the car's plus a tolerance) rolls at the car's speed
            if free_rate > 0.0:
                a_w = e[E_ALPHA + w] * e[E_WSCALE] * cst[C_R_NOM]
                if a_w < x[O_AX] + cst[C_OBS_FREE_ATOL]:
                    vstable = max(vstable, vw)
    v_prev = e[E_VEST]
    e[E_VEST] = min(max(vmax, v_prev - cst[C_VEST_DECEL] * dt), v_prev + cst[C_VEST_ACCEL] * dt)
    # accelerometer prediction, pulled up towards the fastest wheel (a braked wheel is never
    # faster than the car; all four can be slower together)
    # The correction rate is capped: a wheel that overshoots the car's speed (the tyre's
    # carcass wind-up at low speed, up to +10 % slip with the string models) must not drag the
    # estimate up; the accelerometer integral itself drifts slowly.
    v = e[E_VHAT] + dt * x[O_AX]
    k = min(1.0, dt * cst[C_OBS_GAIN])
    if vref > v:
        v += min(k * (vref - v), dt * cst[C_OBS_AMAX])
    elif vstable > -1.0e8:
        # free_wheel_reference: a stable unbraked wheel is the car's speed, whatever the
        # accelerometer integral says (it misses U' = a_x + V r when the car yaws and slides)
        v += max(k * (vstable - v), -dt * free_rate)
    elif vfree > -1.0e8:
        # an unbraked wheel rolls at the car's speed: the estimate may also come down to it
        v += max(k * (vfree - v), -dt * cst[C_OBS_AMAX])
    e[E_VHAT] = max(v, 0.0)
    _slip_estimates(x, pv, e, cst)
    # ---- reward terms ----
    speed = math.hypot(x[S_U], x[S_V])
    ds = x[S_DIST] - dist_prev
    terms[T_DIST] += -cst[C_W_DIST] * ds / e[E_D_IDEAL]
    n_lock = 0.0
    if speed > cst[C_LOCK_SPEED]:
        for w in range(4):
            if x[O_KAPPA + w] < cst[C_LOCK_SLIP]:
                n_lock += 1.0
    terms[T_LOCK] += -cst[C_W_LOCK] * dt * n_lock / 4.0
    e[E_LOCK] += dt * n_lock / 4.0
    lat, head = path_errors(x, rs)
    e[E_LAT], e[E_HEAD] = lat, head
    e[E_MAXLAT] = max(e[E_MAXLAT], abs(lat))
    terms[T_LAT] += -cst[C_W_LAT] * dt * lateral_penalty(lat / cst[C_LAT_SCALE], cst[C_LAT_HUBER])
    r_ref, w_yaw = x[S_U] * rs[RS_REF_CURV], cst[C_W_YAW]
    if cst[C_YAW_TIME] > 0.0:  # per stop a mean over time, whatever the stop's length
        w_yaw *= cst[C_YAW_TIME] / e[E_T_IDEAL]
    terms[T_YAW] += -w_yaw * dt * ((x[S_R] - r_ref) / cst[C_YAW_SCALE]) ** 2
    sw = 0.0
    for w in range(4):
        sw += abs(cmd[w] - e[E_PREV + w])
        e[E_PREV + w] = cmd[w]
    terms[T_SWITCH] += -cst[C_W_SWITCH] * sw / (2.0 * 4.0)
    return speed < cst[C_V_STOP]


# ---- fused physics + task step -------------------------------------------------------------
# Per ECU period of a row: the modulator commands (action mode), the substeps (integrate.step_row,
# step_batch's row loop) and the ECU's sensors / reward terms; C_N_ECU periods per decision, then
# shaping, observation, end flags. Serial for small batches, prange for large ones (one row
# function); the serial one with an empty task (len(cst) == 0): the substeps only (envs.lead_in).


@njit(cache=True, inline="always")
def env_row(
    x, rs, e, pv, p, q, qb, qa, road, qs, st, sv, pt, pvv, act, cmd, dt, n_sub, cst, obs, terms
):
    """Returns (bad slot or -1, terminated, truncated)."""
    for k in range(N_TERMS):
        terms[k] = 0.0
    for w in range(4):
        e[E_ACT + w] = act[w]
    terminated = False
    plant = Plant(rs, pv, p, q, qb, qa, road, qs)
    for _ in range(int(cst[C_N_ECU])):
        ecu_commands(x, e, qa, cst, act, cmd)
        dist_prev = x[S_DIST]
        bad = step_row(x, plant, st, sv, pt, pvv, cmd, -1.0, dt, n_sub)
        if bad >= 0:
            return bad, True, False
        terminated = ecu_update(x, rs, pv, e, cst, cmd, dist_prev, terms)
        if terminated:
            break
    # potential-based shaping F = gamma Phi(s') - Phi(s), Phi(terminal) = 0
    phi = 0.0 if terminated else potential(x, rs, e)
    terms[T_SHAPE] = cst[C_W_SHAPE] * (cst[C_GAMMA] * phi - e[E_PHI])
    e[E_PHI] = phi
    r = 0.0
    for k in range(N_TERMS):
        r += terms[k]
    e[E_RET] += r
    e[E_STEPS] += 1.0
    _observe_row(x, rs, e, cst, obs)
    truncated = (not terminated) and (x[S_T] - e[E_T0] >= cst[C_T_MAX] - 1.0e-9)
    return -1, terminated, truncated


@entry(cache=True, reoptimize=False)
def env_step_serial(
    X, RS, E, pv, p, q, qb, qa, ROAD, QS, ST, SV, PT, PVV, ACT, CMD, dt, n_sub, cst, OBS, TERMS,
    FLAGS, BAD,
):  # fmt: skip
    if cst.shape[0] == 0:
        for i in range(X.shape[0]):
            plant = Plant(RS[i], pv, p, q, qb, qa, ROAD[i], QS[i])
            BAD[i] = step_row(X[i], plant, ST[i], SV[i], PT[i], PVV[i], CMD[i], -1.0, dt, n_sub)
        return
    for i in range(X.shape[0]):
        b, te, tr = env_row(
            X[i], RS[i], E[i], pv, p, q, qb, qa, ROAD[i], QS[i], ST[i], SV[i], PT[i], PVV[i],
            ACT[i], CMD[i], dt, n_sub, cst, OBS[i], TERMS[i],
        )  # fmt: skip
        BAD[i] = b
        FLAGS[i, 0] = te
        FLAGS[i, 1] = tr


@njit(cache=True, parallel=True)
def env_step_parallel(
    X, RS, E, pv, p, q, qb, qa, ROAD, QS, ST, SV, PT, PVV, ACT, CMD, dt, n_sub, cst, OBS, TERMS,
    FLAGS, BAD,
):  # fmt: skip
    for i in prange(X.shape[0]):
        b, te, tr = env_row(
            X[i], RS[i], E[i], pv, p, q, qb, qa, ROAD[i], QS[i], ST[i], SV[i], PT[i], PVV[i],
            ACT[i], CMD[i], dt, n_sub, cst, OBS[i], TERMS[i],
        )  # fmt: skip
        BAD[i] = b
        FLAGS[i, 0] = te
        FLAGS[i, 1] = tr
