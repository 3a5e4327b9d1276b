"""The run's health: the SimulationError of a state slot that left its bounds
(:func:`health_error`; the bounds are the kernel's, ``abs_gym.physics.integrate``)."""

from __future__ import annotations

import math

import numpy as np

from abs_gym.errors import SimulationError
from abs_gym.params.tir import default_tyre
from abs_gym.params.vehicle import default_vehicle
from abs_gym.physics import state as S
from abs_gym.physics.integrate import (
    MAX_AIR,
    MAX_ANGLE,
    MAX_OMEGA,
    MAX_RATE,
    MAX_SPEED,
    MAX_W,
    STOP_OVERTRAVEL,
)

_BOUNDS = {
    S.S_U: MAX_SPEED,
    S.S_V: MAX_SPEED,
    S.S_W: MAX_W,
    S.S_P: MAX_RATE,
    S.S_Q: MAX_RATE,
    S.S_R: MAX_RATE,
    S.S_PHI: MAX_ANGLE,
    S.S_THETA: MAX_ANGLE,
}
for _i in range(4):
    _BOUNDS[S.S_OMEGA + _i] = MAX_OMEGA


def health_error(
    x: np.ndarray, bad: int, context: str = "", pv: np.ndarray | None = None,
    p: np.ndarray | None = None,
) -> SimulationError:  # fmt: skip
    """The SimulationError for slot ``bad`` of state ``x`` (names the state, the bound, the
    time and, for the bounds relative to the road, what happened); ``pv``, ``p``: the packed
    vehicle and tyre the run used (their stops and rim give the bounds' values)."""
    names = S.state_names()
    name = names[bad] if 0 <= bad < len(names) else f"slot {bad}"
    v = x[bad]
    t = x[S.S_T]
    where = f" ({context})" if context else ""
    if not math.isfinite(v):
        return SimulationError(f"state {name!r} became non-finite ({v}) at t = {t:.4f} s{where}")
    if S.O_SUSP <= bad < S.O_SUSP + 4 or S.O_DEFL <= bad < S.O_DEFL + 4:
        msg = _road_bound_message(bad, v, x[S.S_PHI], x[S.S_THETA], pv, p)
        return SimulationError(msg + f" at t = {t:.4f} s{where}")
    bound = _BOUNDS.get(bad, float("nan"))
    return SimulationError(
        f"state {name!r} ran away: |{name}| = {abs(v):.4g} exceeds {bound:g} at t = {t:.4f} s{where}"
    )


def _road_bound_message(bad: int, v: float, roll: float, pitch: float, pv, p) -> str:
    """What a suspension travel or tyre deflection outside its bound means (health_error)."""
    from abs_gym.physics import body as B
    from abs_gym.physics.integrate import rim_deflection

    if pv is None or p is None:
        pv = default_vehicle().pack()
        p = default_tyre().pack()
    if S.O_SUSP <= bad < S.O_SUSP + 4:
        i = bad - S.O_SUSP
        base = B.PV_CORNER + i * B.PV_CORNER_STRIDE
        if v > 0:
            clr = pv[base + B.C_BS_CLR]
            return (
                f"suspension {S.WHEELS[i]} went through its bump stop: travel {v:.4g} m exceeds "
                f"the stop's clearance {clr:g} m + {STOP_OVERTRAVEL:g} m (suspension travel = "
                "body corner minus wheel)"
            )
        clr = pv[base + B.C_RS_CLR]
        return (
            f"suspension {S.WHEELS[i]} went through its rebound stop: travel {v:.4g} m exceeds "
            f"-({clr:g} m + {STOP_OVERTRAVEL:g} m) (suspension travel = body corner minus wheel)"
        )
    i = bad - S.O_DEFL
    if v > 0:
        d_rim = float(rim_deflection(p))
        return (
            f"tyre {S.WHEELS[i]} bottomed out: deflection {v:.4g} m exceeds {d_rim:.4g} m, where "
            "the rim reaches the road (unloaded radius minus rim radius; tyre deflection = wheel "
            "minus road height under it)"
        )
    return (
        f"tyre {S.WHEELS[i]} is {-v:.4g} m above the road under it (more than {MAX_AIR:g} m, "
        f"body roll {math.degrees(roll):.0f} deg, pitch {math.degrees(pitch):.0f} deg): the car "
        + ("is rolling over" if abs(roll) > 0.35 else "was launched off the road")
    )
