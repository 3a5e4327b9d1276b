"""The traces of a run: named columns of the recorded state rows (:func:`traces_from_record`),
the contact points and the road under them."""

from __future__ import annotations

import numpy as np

from abs_gym.params.road import FrictionMap
from abs_gym.params.vehicle import VehicleParams
from abs_gym.physics import road as RD
from abs_gym.physics import state as S

_TRACE_SCALARS = {
    "t": S.S_T,
    "X": S.S_X,
    "Y": S.S_Y,
    "Z": S.S_Z,
    "phi": S.S_PHI,
    "theta": S.S_THETA,
    "psi": S.S_PSI,
    "U": S.S_U,
    "V": S.S_V,
    "W": S.S_W,
    "p": S.S_P,
    "q": S.S_Q,
    "r": S.S_R,
    "ax": S.O_AX,
    "ay": S.O_AY,
    "distance": S.S_DIST,
    "p_master": S.O_PM,
    "hand_wheel": S.O_HW,
    "delta_FL": S.O_DELTA,
    "delta_FR": S.O_DELTA + 1,
}
_TRACE_WHEELS = {
    "omega": S.S_OMEGA,
    "uw": S.O_UW,
    "kappa": S.O_KAPPA,
    "alpha": S.O_ALPHA,
    "kappa_t": S.O_KAPPA_T,
    "alpha_t": S.O_ALPHA_T,
    "fx": S.O_FX,
    "fy": S.O_FY,
    "mz": S.O_MZ,
    "fz": S.O_FZ,
    "p_caliper": S.O_PCAL,
    "brake_torque": S.O_TB,
    "r_e": S.O_RE,
    "susp_travel": S.O_SUSP,
    "tyre_deflection": S.O_DEFL,
    "z_unsprung": S.S_ZU,
    "cmd": S.S_CMD,
    "omega_measured": S.S_WSS,
}
TRACE_SLOTS = np.array(
    list(_TRACE_SCALARS.values()) + [b + i for b in _TRACE_WHEELS.values() for i in range(4)],
    dtype=np.int64,
)
"""The state slots the traces are made of (``traces_from_slots``): what ``Simulator.run``
records per step unless the states are kept."""


def traces_from_record(rec: np.ndarray) -> dict:
    """Trace dict from recorded state rows (n, N_STATE). Units SI; angles rad; pressures Pa.

    Scalars: t, X, Y, Z, phi, theta, psi, U, V, W, p, q, r, speed (hypot(U, V)), ax, ay,
    distance (path length), p_master, hand_wheel, delta_FL, delta_FR.
    Per wheel (n, 4): omega [rad/s], wheel_speed (omega * r_e) [m/s], uw (U_w), kappa, alpha
    (kinematic slips, eqs 32-33), kappa_t, alpha_t (transient slips), fx, fy, mz (ISO-W rim
    forces), fz, p_caliper, brake_torque, r_e, susp_travel (body corner minus wheel, bump
    positive), tyre_deflection (from the unloaded tyre, relative to the road under the wheel;
    negative: the tyre is off the ground by that much), z_unsprung, cmd (valve command),
    omega_measured (the wheel speeds the ECU reads: the sensor model's output) [rad/s].
    """
    return traces_from_slots(np.asarray(rec)[:, TRACE_SLOTS])


def traces_from_slots(rec: np.ndarray) -> dict:
    """:func:`traces_from_record` of rows that hold only the slots ``TRACE_SLOTS`` (n, K)."""
    cols = np.ascontiguousarray(rec.T)  # one transpose: every trace is then a contiguous copy
    tr = {}
    for j, name in enumerate(_TRACE_SCALARS):
        tr[name] = cols[j].copy()
    tr["speed"] = np.hypot(tr["U"], tr["V"])
    j = len(_TRACE_SCALARS)
    for name in _TRACE_WHEELS:
        tr[name] = np.ascontiguousarray(cols[j : j + 4].T)
        j += 4
    tr["wheel_speed"] = tr["omega"] * tr["r_e"]
    return tr


def contact_points(traces: dict, vehicle: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """Global (X, Y) of the four contact points (n, 4) from the traces (the kernel's rule:
    body position, yaw and the corner offsets)."""
    c = np.cos(traces["psi"])[:, None]
    s_ = np.sin(traces["psi"])[:, None]
    xc = vehicle.corner_x[None, :]
    yc = vehicle.corner_y[None, :]
    return traces["X"][:, None] + c * xc - s_ * yc, traces["Y"][:, None] + s_ * xc + c * yc


def add_road_traces(traces: dict, vehicle: VehicleParams, surface, road_arr) -> None:
    """Add ``mu_contact`` (n, 4), the mu under each contact point, and ``road_height`` (n, 4)
    [m] to the traces of a run on a map or a rough road."""
    Xc, Yc = contact_points(traces, vehicle)
    if isinstance(surface, FrictionMap):
        traces["mu_contact"] = surface.mu_at(Xc, Yc)
    else:
        traces["mu_contact"] = np.full(Xc.shape, float(surface.mu))
    hh = np.zeros(Xc.shape)
    if road_arr[RD.R_PROF_N] > 0:
        for i in range(4):
            hh[:, i] = road_heights(road_arr, i % 2, Xc[:, i])
    traces["road_height"] = hh


def road_heights(road_arr: np.ndarray, track: int, X) -> np.ndarray:
    """NumPy version of :func:`abs_gym.physics.road.road_height` (heights only)."""
    X = np.asarray(X, dtype=float)
    n = int(road_arr[RD.R_PROF_N])
    if n == 0:
        return np.zeros(X.shape)
    dx = road_arr[RD.R_PROF_DX]
    base = RD.R_HEADER + track * int(road_arr[RD.R_PROF_STRIDE])
    tr = road_arr[base : base + n]
    xp = np.arange(n + 1) * dx
    g = np.interp(np.mod(X, n * dx), xp, np.append(tr, tr[0]))
    f = np.clip((X - road_arr[RD.R_FADE_X0]) / road_arr[RD.R_FADE_LEN], 0.0, 1.0)
    return f * g
