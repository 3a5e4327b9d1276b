"""Sprung-mass dynamics (paper section 2, eqs (1)-(6)), kinematics and the SAE <-> ISO-W conversion.

Frames (docs/architecture.md): body SAE frame x forward, y right, z down, origin O at the
longitudinal/lateral position of the sprung-mass cg and, in the static design position, at
ground level; global frame X forward at t = 0, Y right, Z down (road plane Z = 0). Euler angles
phi (roll), theta (pitch), psi (yaw) in the z-y-x (yaw-pitch-roll) sequence.

Modelling choices (documented here once):

* Eqs (1)-(6) are used exactly as printed, with m_T in the x, y and yaw equations and m_s in the
  z, roll and pitch equations, the cg offsets x_G, y_G, z_G and the full inertia tensor with its
  products of inertia. The 6x6 matrix multiplying (dU, dV, dW, dp, dq, dr) is constant (it
  depends on the parameters only), so it is assembled and inverted once in
  ``VehicleParams.pack()`` (`PV_MINV`); each step multiplies the right-hand side by it.
* Road flat in its geometry: a road profile (:mod:`abs_gym.physics.road`) enters only as the
  vertical input of the tyre springs and the depth of the contact points, its slope does not
  tilt the force directions (slopes of a few per cent). The unsprung masses have no x/y freedom (they ride with the body, hence m_T in (1),
  (2)). Forces given in the road-level heading frame (tyre forces in the road plane, tyre
  normal loads and gravity along the vertical) are resolved into body axes with the pitch and
  roll angles (``level_to_body``). Eqs (1), (2) take the body-x/y components of the tyre road
  forces, of the tyre normal loads and of the gravity on m_T (the latter two cancel to first
  order; together they keep the horizontal motion exact for a pitched body). Eq (3) takes the
  body-z components of the tyre road forces, the suspension forces (along body z) and gravity
  on m_s; the normal loads reach the body only through the unsprung masses and suspensions.
  Gravity on the sprung mass also gives its moment about O (the destabilising m_s g h sin(phi)
  roll moment and its pitch counterpart).
* Tyre road forces act on the body at the contact-patch positions r_i = (x_i, y_i, z_i), z_i
  the body-frame depth of the road below the corner (about 0 since O is at ground level).
* Aerodynamic drag -0.5 rho CdA U|U| acts along body x at O.
"""

from __future__ import annotations

import math

from abs_gym.physics.jit import njit

# ---- packed vehicle parameter vector (VehicleParams.pack) ------------------------------------
PV_MINV = 0  # 36 entries: inverse of the 6x6 mass matrix of eqs (1)-(6), row-major
PV_MT = 36
PV_MS = 37
PV_IXX = 38
PV_IYY = 39
PV_IZZ = 40
PV_IXY = 41
PV_IYZ = 42
PV_IZX = 43
PV_XG = 44
PV_YG = 45
PV_ZG = 46
PV_G = 47
PV_A = 48
PV_B = 49
PV_TF = 50
PV_TR = 51
PV_KT = 52  # tyre vertical stiffness [N/m]
PV_CT = 53  # tyre vertical damping [N s/m]
PV_IW = 54  # wheel spin inertia [kg m^2]
PV_FR = 55  # rolling-resistance coefficient [-]
PV_DRAG = 56  # 0.5 rho Cd A [kg/m]
PV_STEER_RATIO = 57
PV_ACKERMANN = 58
PV_MAX_STEER = 59
PV_CRUISE_GAIN = 60
PV_CORNER = 64  # four corner blocks (FL FR RL RR)
PV_CORNER_STRIDE = 20
# offsets inside a corner block
C_X = 0  # body x of the corner [m]
C_Y = 1  # body y of the corner [m]
C_MU = 2  # unsprung mass [kg]
C_MR0 = 3  # motion ratio at design
C_MR_SLOPE = 4  # relative motion-ratio change per metre of bump [1/m]
C_KS = 5  # spring rate at the spring [N/m]
C_PROG = 6  # spring progression [1/m of wheel travel]
C_FSP0 = 7  # spring preload at design [N]
C_CB = 8  # damper coefficient at the damper, bump [N s/m]
C_CR = 9  # damper coefficient at the damper, rebound [N s/m]
C_BS_CLR = 10  # bump-stop clearance [m of wheel travel]
C_BS_K = 11  # bump-stop quadratic stiffness [N/m^2]
C_RS_CLR = 12  # rebound-stop clearance [m]
C_RS_K = 13  # rebound-stop quadratic stiffness [N/m^2]
C_ARB = 14  # anti-roll bar: K_arb / track^2 [N/m] per unit differential travel
C_FZ0 = 15  # static tyre load [N]
C_DT0 = 16  # static tyre deflection [m]
PV_SIZE = PV_CORNER + 4 * PV_CORNER_STRIDE


@njit(cache=True)
def body_accelerations(pv, U, V, W, p, q, r, phi, theta, Fx, Fy, Fz, Mx, My, Mz):
    """Accelerations (dU, dV, dW, dp, dq, dr) from eqs (1)-(6).

    ``Fx..Mz``: the external forces and moments about O in body axes *without* gravity (tyres,
    normal loads in x/y, suspension, aerodynamics); gravity is added here (module docstring).
    """
    return body_accelerations_sc(
        pv,
        U,
        V,
        W,
        p,
        q,
        r,
        math.sin(phi),
        math.cos(phi),
        math.sin(theta),
        math.cos(theta),
        Fx,
        Fy,
        Fz,
        Mx,
        My,
        Mz,
    )


@njit(cache=True, inline="always")
def body_accelerations_sc(pv, U, V, W, p, q, r, sph, cph, sth, cth, Fx, Fy, Fz, Mx, My, Mz):
    """:func:`body_accelerations` with sin/cos of roll and pitch given (the step has them)."""
    mT = pv[PV_MT]
    ms = pv[PV_MS]
    Ixx = pv[PV_IXX]
    Iyy = pv[PV_IYY]
    Izz = pv[PV_IZZ]
    Ixy = pv[PV_IXY]
    Iyz = pv[PV_IYZ]
    Izx = pv[PV_IZX]
    xG = pv[PV_XG]
    yG = pv[PV_YG]
    zG = pv[PV_ZG]
    g = pv[PV_G]
    gx = -g * sth
    gy = g * sph * cth
    gz = g * cph * cth
    # gravity: on m_T along body x, y (eqs 1, 2), on m_s along z (eq 3), moment r_G x m_s g
    Fx = Fx + mT * gx
    Fy = Fy + mT * gy
    Fz = Fz + ms * gz
    Mx = Mx + ms * (yG * gz - zG * gy)
    My = My + ms * (zG * gx - xG * gz)
    Mz = Mz + ms * (xG * gy - yG * gx)
    pp = p * p
    qq = q * q
    rr = r * r
    # right-hand sides: eqs (1)-(6) with the acceleration terms moved to the left
    r1 = Fx + mT * (V * r - W * q) + ms * (xG * (qq + rr) - yG * p * q - zG * p * r)  # eq (1)
    r2 = Fy + mT * (W * p - U * r) + ms * (yG * (rr + pp) - zG * q * r - xG * p * q)  # eq (2)
    r3 = Fz + ms * (U * q - V * p) + ms * (zG * (pp + qq) - xG * p * r - yG * q * r)  # eq (3)
    r4 = (
        Mx
        + (Iyy - Izz) * q * r
        - Iyz * (rr - qq)
        + Izx * p * q
        - Ixy * p * r
        - ms * yG * (V * p - U * q)
        + ms * zG * (U * r - W * p)
    )  # eq (4)
    r5 = (
        My
        + (Izz - Ixx) * p * r
        - Izx * (pp - rr)
        + Ixy * q * r
        - Iyz * q * p
        - ms * zG * (W * q - V * r)
        + ms * xG * (V * p - U * q)
    )  # eq (5)
    r6 = (
        Mz
        + (Ixx - Iyy) * p * q
        - Ixy * (qq - pp)
        + Iyz * r * p
        - Izx * r * q
        - mT * xG * (U * r - W * p)
        + mT * yG * (W * q - V * r)
    )  # eq (6)
    m = PV_MINV
    a1 = (
        pv[m + 0] * r1
        + pv[m + 1] * r2
        + pv[m + 2] * r3
        + pv[m + 3] * r4
        + pv[m + 4] * r5
        + pv[m + 5] * r6
    )
    a2 = (
        pv[m + 6] * r1
        + pv[m + 7] * r2
        + pv[m + 8] * r3
        + pv[m + 9] * r4
        + pv[m + 10] * r5
        + pv[m + 11] * r6
    )
    a3 = (
        pv[m + 12] * r1
        + pv[m + 13] * r2
        + pv[m + 14] * r3
        + pv[m + 15] * r4
        + pv[m + 16] * r5
        + pv[m + 17] * r6
    )
    a4 = (
        pv[m + 18] * r1
        + pv[m + 19] * r2
        + pv[m + 20] * r3
        + pv[m + 21] * r4
        + pv[m + 22] * r5
        + pv[m + 23] * r6
    )
    a5 = (
        pv[m + 24] * r1
        + pv[m + 25] * r2
        + pv[m + 26] * r3
        + pv[m + 27] * r4
        + pv[m + 28] * r5
        + pv[m + 29] * r6
    )
    a6 = (
        pv[m + 30] * r1
        + pv[m + 31] * r2
        + pv[m + 32] * r3
        + pv[m + 33] * r4
        + pv[m + 34] * r5
        + pv[m + 35] * r6
    )
    return a1, a2, a3, a4, a5, a6


@njit(cache=True)
def level_to_body(sph, cph, sth, cth, fx, fy, fz):
    """Vector from the road-level heading frame to body axes: R^T with R = Ry(theta) Rx(phi)."""
    a = fx * sth + fz * cth
    return fx * cth - fz * sth, fy * cph + a * sph, -fy * sph + a * cph


@njit(cache=True)
def euler_rates(phi, theta, p, q, r):
    """(dphi, dtheta, dpsi) from body rates, z-y-x Euler angles."""
    return euler_rates_sc(math.sin(phi), math.cos(phi), math.cos(theta), math.tan(theta), p, q, r)


@njit(cache=True, inline="always")
def euler_rates_sc(sph, cph, cth, tth, p, q, r):
    """:func:`euler_rates` with sin/cos of roll, cos/tan of pitch given."""
    dphi = p + (q * sph + r * cph) * tth
    dtheta = q * cph - r * sph
    dpsi = (q * sph + r * cph) / cth
    return dphi, dtheta, dpsi


@njit(cache=True)
def global_velocity(phi, theta, psi, U, V, W):
    """(dX, dY, dZ): body velocity of O rotated to the global frame, R = Rz(psi) Ry(theta) Rx(phi)."""
    return global_velocity_sc(
        math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta), psi, U, V, W
    )


@njit(cache=True, inline="always")
def global_velocity_sc(sph, cph, sth, cth, psi, U, V, W):
    """:func:`global_velocity` with sin/cos of roll and pitch given."""
    sps = math.sin(psi)
    cps = math.cos(psi)
    dX = U * cps * cth + V * (cps * sth * sph - sps * cph) + W * (cps * sth * cph + sps * sph)
    dY = U * sps * cth + V * (sps * sth * sph + cps * cph) + W * (sps * sth * cph - cps * sph)
    dZ = -U * sth + V * cth * sph + W * cth * cph
    return dX, dY, dZ


@njit(cache=True)
def corner_vertical(Z, phi, theta, U, V, W, p, q, r, xc, yc):
    """Global depth and vertical velocity of the body corner point (xc, yc, 0), and the body-z
    depth z_c of the road plane below it (the contact-patch z of r_i).

    Returns (Zc, dZc, z_road).
    """
    sph = math.sin(phi)
    cph = math.cos(phi)
    sth = math.sin(theta)
    cth = math.cos(theta)
    Zc = Z - xc * sth + yc * cth * sph
    vx = U - r * yc
    vy = V + r * xc
    vz = W + p * yc - q * xc
    dZc = -sth * vx + cth * sph * vy + cth * cph * vz
    z_road = -Zc / (cth * cph)
    return Zc, dZc, z_road


@njit(cache=True)
def sae_to_iso_velocity(vx, vy, delta):
    """THE conversion SAE body -> ISO-W wheel frame (docs/architecture.md).

    (vx, vy): contact-patch velocity in SAE body axes (y right); delta: road-wheel steer angle,
    SAE sign (positive steers right). Returns (uw, vw): velocity along the wheel's ISO-W x
    (forward in the wheel plane) and ISO-W y (left positive): ``vw_iso = -vw_sae``.
    """
    return sae_to_iso_velocity_cs(vx, vy, math.cos(delta), math.sin(delta))


@njit(cache=True, inline="always")
def sae_to_iso_velocity_cs(vx, vy, c, s):
    """:func:`sae_to_iso_velocity` with ``c, s`` = cos, sin of the steer angle given."""
    uw = vx * c + vy * s
    vw_sae = -vx * s + vy * c
    return uw, -vw_sae


@njit(cache=True)
def iso_to_sae_force(fx, fy_iso, mz_iso, delta):
    """THE conversion back: ISO-W rim force (fx, fy, mz) -> SAE body (Fx, Fy, Mz).

    ``Fy_sae = -Fy_iso``, ``Mz_sae = -Mz_iso``, Fx the same; then rotated by the steer angle.
    """
    return iso_to_sae_force_cs(fx, fy_iso, mz_iso, math.cos(delta), math.sin(delta))


@njit(cache=True, inline="always")
def iso_to_sae_force_cs(fx, fy_iso, mz_iso, c, s):
    """:func:`iso_to_sae_force` with ``c, s`` = cos, sin of the steer angle given."""
    fy = -fy_iso
    return fx * c - fy * s, fx * s + fy * c, -mz_iso


@njit(cache=True)
def road_wheel_angles(pv, hand_wheel):
    """Front road-wheel angles (FL, FR) [rad, SAE] from the hand-wheel angle [rad, SAE sign:
    positive clockwise = right turn; the paper's counter-clockwise input is negative].

    delta0 = hand_wheel / steering_ratio; with Ackermann fraction A the inner wheel steers more:
    delta_i = delta0 + A (delta_ackermann_i - delta0), cot(outer) - cot(inner) = track / L.
    """
    d0 = hand_wheel / pv[PV_STEER_RATIO]
    dmax = pv[PV_MAX_STEER]
    if d0 > dmax:
        d0 = dmax
    elif d0 < -dmax:
        d0 = -dmax
    A = pv[PV_ACKERMANN]
    if A == 0.0 or abs(d0) < 1e-9:
        return d0, d0
    L = pv[PV_A] + pv[PV_B]
    t = pv[PV_TF]
    R = L / math.tan(abs(d0))
    d_in = math.atan(L / (R - 0.5 * t))
    d_out = math.atan(L / (R + 0.5 * t))
    sgn = 1.0 if d0 > 0 else -1.0
    a_in = abs(d0) + A * (d_in - abs(d0))
    a_out = abs(d0) + A * (d_out - abs(d0))
    if sgn > 0:  # right turn: FR inner
        return a_out, a_in
    return -a_in, -a_out
