"""Measures of a test run's traces: speed-fall times, wheel lock, lane margins, crossings."""

from __future__ import annotations

import math

import numpy as np

from abs_gym.sim.r13h.config import LOCK_SLIP, LOCK_SPEED, T_BRAKE
from abs_gym.sim.traces import contact_points


def speed_fall_time(tr: dict, v_hi: float, v_lo: float, t_from: float) -> float:
    """Time [s] for the speed to fall from v_hi to v_lo after ``t_from`` (linear
    interpolation between samples); nan if it does not."""
    t = tr["t"]
    v = tr["speed"]
    m = t >= t_from - 1e-12

    start = np.nonzero(m)[0]

    def crossing(level):
        if start.size == 0 or v[start[0]] < level:
            return math.nan  # already slower than ``level`` when the measurement starts
        idx = np.nonzero(m & (v < level))[0]
        if idx.size == 0:
            return math.nan
        j = idx[0]
        v0, v1 = v[j - 1], v[j]
        return float(t[j - 1] + (t[j] - t[j - 1]) * (v0 - level) / (v0 - v1))

    return crossing(v_lo) - crossing(v_hi)


def longest_lock(tr: dict, wheels=(0, 1, 2, 3), v_min: float = LOCK_SPEED) -> float:
    """Longest time [s] any of ``wheels`` spent locked (slip <= LOCK_SLIP) while the car was
    faster than ``v_min``."""
    t = tr["t"]
    fast = tr["speed"] > v_min
    best = 0.0
    for w in wheels:
        lk = (tr["kappa"][:, w] <= LOCK_SLIP) & fast
        start = None
        for j in range(t.size):
            if lk[j] and start is None:
                start = t[j]
            elif not lk[j] and start is not None:
                best = max(best, float(t[j] - start))
                start = None
        if start is not None:
            best = max(best, float(t[-1] - start))
    return best


def _lane_margin(tr, sim, lane_width) -> float:
    """Largest |Y| of an outer tyre edge minus half the lane width [m] (<= 0: in the lane)."""
    _, Yc = contact_points(tr, sim.vehicle)
    w = sim.tyre.width if sim.tyre.width > 0 else 0.235
    return float(np.max(np.abs(Yc)) + 0.5 * w - 0.5 * lane_width)


def _cycling_before(tr, t_cross) -> bool:
    """Did a front channel release (valve -1) before ``t_cross``?"""
    m = (tr["t"] < t_cross) & (tr["t"] > T_BRAKE)
    return bool(np.any(tr["cmd"][m, :2] < -0.5))


def _crossing_time(tr, sim, x0, wheel) -> float:
    Xc, _ = contact_points(tr, sim.vehicle)
    idx = np.nonzero(Xc[:, wheel] >= x0)[0]
    return float(tr["t"][idx[0]]) if idx.size else math.nan


def _decel_recovery(tr, t_from, target) -> float:
    """Time [s] after ``t_from`` until the deceleration (0.1 s central difference of the
    speed) first reaches ``target`` [m/s^2]; nan if never."""
    t = tr["t"]
    v = tr["speed"]
    dt = t[1] - t[0]
    k = max(1, int(round(0.05 / dt)))
    a = np.full(t.size, np.nan)
    a[k:-k] = -(v[2 * k :] - v[: -2 * k]) / (t[2 * k :] - t[: -2 * k])
    idx = np.nonzero((t >= t_from) & (a >= target))[0]
    return float(t[idx[0]] - t_from) if idx.size else math.nan
