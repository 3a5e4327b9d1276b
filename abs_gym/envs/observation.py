"""Observation layout of the braking env: what an ABS/ESC ECU measures, scaled.

Every scale is a power of two, so scaling is exact in float64 and a policy can recover the
measured signals bit for bit (:func:`decode_observation`); this is what lets the Bosch baseline
acting through the env reproduce the simulator's numba closed loop exactly. The observation
dtype is float64; every entry is clipped to ``[-OBS_BOUND, OBS_BOUND]``.

=====  ===============================  ==========  ===========  =================================
index  signal                           unit        scale        note
=====  ===============================  ==========  ===========  =================================
0-3    wheel speed FL FR RL RR          rad/s       1/64         wheel-speed sensors
4-7    wheel angular acceleration       rad/s^2     1/512        differentiated, 15 Hz low-pass
8-11   caliper pressure FL FR RL RR     Pa          1/2^24       pressure sensors (~168 bar -> 1)
12     master-cylinder pressure         Pa          1/2^24       driver's demand
13     longitudinal acceleration ax     m/s^2       1/16         body x (SAE), negative braking
14     lateral acceleration ay          m/s^2       1/16         body y (SAE, right positive)
15     yaw rate r                       rad/s       1/2          SAE (clockwise positive)
16     hand-wheel angle                 rad         1/4          positive = counter-clockwise
17     reference speed estimate         m/s         1/64         from wheel speeds only (ECU)
18-21  previous action per wheel        -           1            in [-1, 1] (valve: -1/0/+1)
22     ECU vehicle-speed estimate       m/s         1/64         accelerometer + wheel speeds
23-26  ECU slip estimate per wheel      -           1            from index 22; clipped [-2, 2]
=====  ===============================  ==========  ===========  =================================

Index 17 is the classic reference speed (the fastest wheel, falling at most 1.2 g): it cannot
see the common slip of four braked wheels. Index 22 is the ECU's fused estimate
(``AbsBrakingEnv`` "Observation Space"): the integrated longitudinal accelerometer, pulled up
towards the fastest wheel's yaw-corrected speed, so that it holds when all four wheels slip.

With ``privileged=True`` (research only; a real ECU has none of these) follow:

=====  ===============================  ==========  ===========
27     true vehicle speed               m/s         1/64
28-31  true longitudinal slip kappa     -           1            (clipped to [-2, 2])
32     surface peak friction mu         -           1
33     lateral deviation from path      m           1/4
34     heading error                    rad         1
=====  ===============================  ==========  ===========
"""

from __future__ import annotations

import numpy as np

#: version of the observation layout above: bumped when an index's meaning or scale changes
#: (a saved policy records it, ``BrakingCore.action_semantics``)
OBS_LAYOUT_VERSION = 1

OBS_BOUND = 8.0

O_OMEGA = 0
O_ALPHA = 4
O_P = 8
O_PM = 12
O_AX = 13
O_AY = 14
O_YAW = 15
O_STEER = 16
O_VEST = 17
O_PREV = 18
O_VHAT = 22
O_KHAT = 23
N_OBS = 27
O_SPEED = 27
O_KAPPA = 28
O_MU = 32
O_LAT = 33
O_HEAD = 34
N_OBS_PRIV = 35

S_OMEGA = 1.0 / 64.0
S_ALPHA = 1.0 / 512.0
S_P = 1.0 / 2.0**24
S_ACC = 1.0 / 16.0
S_YAW = 0.5
S_STEER = 0.25
S_SPEED = 1.0 / 64.0
S_LAT = 0.25


def obs_size(privileged: bool) -> int:
    return N_OBS_PRIV if privileged else N_OBS


def decode_observation(obs: np.ndarray) -> dict[str, np.ndarray | float]:
    """Measured signals in SI units from an observation (exact; see the module docstring)."""
    o = np.asarray(obs, dtype=np.float64)
    if o.ndim != 1 or o.shape[0] not in (N_OBS, N_OBS_PRIV):
        raise ValueError(
            f"observation must have shape ({N_OBS},) or ({N_OBS_PRIV},), got {o.shape}"
        )
    out: dict[str, np.ndarray | float] = {
        "wheel_omega": o[O_OMEGA : O_OMEGA + 4] / S_OMEGA,
        "wheel_alpha": o[O_ALPHA : O_ALPHA + 4] / S_ALPHA,
        "p_caliper": o[O_P : O_P + 4] / S_P,
        "p_master": float(o[O_PM] / S_P),
        "ax": float(o[O_AX] / S_ACC),
        "ay": float(o[O_AY] / S_ACC),
        "yaw_rate": float(o[O_YAW] / S_YAW),
        "steer": float(o[O_STEER] / S_STEER),
        "v_est": float(o[O_VEST] / S_SPEED),
        "prev_action": o[O_PREV : O_PREV + 4].copy(),
        "v_hat": float(o[O_VHAT] / S_SPEED),
        "slip_estimate": o[O_KHAT : O_KHAT + 4].copy(),
    }
    if o.shape[0] == N_OBS_PRIV:
        out["speed"] = float(o[O_SPEED] / S_SPEED)
        out["kappa"] = o[O_KAPPA : O_KAPPA + 4].copy()
        out["mu"] = float(o[O_MU])
        out["lateral_deviation"] = float(o[O_LAT] / S_LAT)
        out["heading_error"] = float(o[O_HEAD])
    return out
