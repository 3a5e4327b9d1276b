"""The intended path of a braking run and the reward's lateral shape (numba helpers of
:mod:`abs_gym.envs.kernel`): a row's lateral deviation and heading error from its reference
line or circle, and the lateral term's quadratic / Huber form."""

from __future__ import annotations

import math

from abs_gym.physics.jit import njit
from abs_gym.physics.state import RS_REF_CURV, RS_REF_PSI, RS_REF_X, RS_REF_Y, S_PSI, S_X, S_Y


@njit(cache=True)
def lateral_penalty(z, huber):
    """The lateral term's shape of the normalised deviation ``z``: ``z^2``, or with ``huber`` > 0
    the Huber form, ``z^2`` up to ``|z| = huber`` and ``huber (2 |z| - huber)`` beyond (the same
    value and slope at the joint, a constant slope for large deviations)."""
    a = abs(z)
    if huber <= 0.0 or a <= huber:
        return z * z
    return huber * (2.0 * a - huber)


@njit(cache=True)
def path_errors(x, rs):
    """(lateral deviation [m], heading error [rad]) from the row's intended path: the line
    (curvature 0) or circle through the reference point with the reference heading and
    curvature (SAE sign: positive = turning right); positive lateral deviation = to the right."""
    X = x[S_X]
    Y = x[S_Y]
    x0 = rs[RS_REF_X]
    y0 = rs[RS_REF_Y]
    psi0 = rs[RS_REF_PSI]
    c = rs[RS_REF_CURV]
    if abs(c) < 1.0e-9:
        lat = -(X - x0) * math.sin(psi0) + (Y - y0) * math.cos(psi0)
        head = x[S_PSI] - psi0
    else:
        R = 1.0 / c  # signed radius: centre to the right for c > 0
        xc = x0 - R * math.sin(psi0)
        yc = y0 + R * math.cos(psi0)
        dx = X - xc
        dy = Y - yc
        dist = math.hypot(dx, dy)
        # right of path = outside of a left (c < 0) circle and inside of a right circle
        lat = (abs(R) - dist) if c > 0 else (dist - abs(R))
        # path tangent heading at the closest point
        ang = math.atan2(dy, dx)
        psi_path = ang + (math.pi / 2.0 if c > 0 else -math.pi / 2.0)
        # ang is the direction centre->car; for c > 0 (centre to the right) the tangent is ang + pi/2
        head = x[S_PSI] - psi_path
    head = (head + math.pi) % (2.0 * math.pi) - math.pi
    return lat, head
