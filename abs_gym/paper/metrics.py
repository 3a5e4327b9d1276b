"""The study's measures of a run's traces: low-speed oscillation and the step test's decay
(definitions: :mod:`abs_gym.paper`)."""

from __future__ import annotations

import math

import numpy as np

V_OSC = (2.0, 5.0)  # speed window of the low-speed oscillation count [m/s]
KAPPA_POS = 0.01  # positive-slip excursion threshold
STEP_SETTLE_BAND = 0.1  # settling band, fraction of the first deviation
STEP_REF_WINDOW = 0.1  # [s] window for the settled force level before the next step
STEP_WHEEL = 0  # FL


def low_speed_oscillation(traces: dict, t_brake: float) -> dict:
    """Positive-slip excursions of the front wheels at low speed (module docstring)."""
    t = traces["t"]
    sel = (t >= t_brake) & (traces["speed"] > V_OSC[0]) & (traces["speed"] < V_OSC[1])
    counts = []
    kmax = []
    fluct = []
    for w in (0, 1):
        k = traces["kappa"][sel, w]
        if k.size < 2:
            counts.append(0)
            kmax.append(0.0)
            continue
        up = (k[1:] > KAPPA_POS) & (k[:-1] <= KAPPA_POS)
        # only crossings inside one contiguous window (the mask can have gaps)
        idx = np.nonzero(sel)[0]
        contiguous = np.diff(idx) == 1
        counts.append(int(np.sum(up & contiguous)))
        kmax.append(float(np.max(k)))
        if "uw" in traces and "wheel_speed" in traces:
            dv = traces["uw"][sel, w] - traces["wheel_speed"][sel, w]
            fluct.append(float(np.std(dv)))
    return {
        "pos_slip_excursions": max(counts),
        "max_pos_slip": max(kmax),
        "speed_fluctuation": max(fluct) if fluct else math.nan,
    }


def step_decay(traces: dict, n_steps: int, t_pulse: float, period: float, t0: float):
    """(mean settling time [s], mean decay ratio, per-step lists) of the step test."""
    t = traces["t"]
    f = -traces["fx"][:, STEP_WHEEL]
    settle, ratio = [], []
    for k in range(n_steps):
        tk = t0 + k * period
        a = tk + t_pulse
        b = tk + period
        if b > t[-1] or traces["speed"][np.searchsorted(t, b) - 1] < 1.0:
            break
        ref = (t >= b - STEP_REF_WINDOW) & (t < b)
        f_ref = float(np.mean(f[ref]))
        win = (t >= a) & (t < b)
        tw = t[win]
        e = np.abs(f[win] - f_ref)
        e0 = float(np.max(e))
        if e0 <= 0.0:
            continue
        above = np.nonzero(e > STEP_SETTLE_BAND * e0)[0]
        settle.append(float(tw[above[-1]] - a) if above.size else 0.0)
        # local maxima of e after the first maximum
        i0 = int(np.argmax(e))
        rest = e[i0 + 1 :]
        if rest.size > 2:
            pk = np.nonzero((rest[1:-1] > rest[:-2]) & (rest[1:-1] >= rest[2:]))[0] + 1
            ratio.append(float(np.max(rest[pk]) / e0) if pk.size else 0.0)
        else:
            ratio.append(0.0)
    return (
        float(np.mean(settle)) if settle else math.nan,
        float(np.mean(ratio)) if ratio else math.nan,
        settle,
        ratio,
    )
