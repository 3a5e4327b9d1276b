"""Python front end of the controllers (the core logic lives once, in the numba kernels).

:class:`BoschAbs` wraps :func:`abs_gym.physics.abs_bosch.bosch_step`: the simulator's numba
closed loop calls ``bosch_step`` directly with ``BoschAbs.packed`` and a state array of
``ABS_N_STATE`` slots; the agents' baseline policy calls :meth:`BoschAbs.step`, which runs the
very same kernel on its own state. Both therefore give identical commands for identical inputs.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from abs_gym.params.abs import BoschAbsParams, default_bosch_abs
from abs_gym.params.loading import load
from abs_gym.physics import abs_bosch as _k

PHASE_NAMES = {
    0: "off (low speed)",
    1: "follow master",
    2: "hold (-a passed)",
    3: "release",
    4: "hold (apply delay)",
    5: "build-up (+A)",
    6: "hold (+a)",
    7: "pulse build-up",
}


class BoschAbs:
    """The paper's Bosch-style 8-phase ABS (section 3, Fig. 2) for one vehicle.

    Args:
        params: a :class:`BoschAbsParams`; default ``configs/abs/bosch.yaml``.

    Call :meth:`step` once per :attr:`period` seconds with the four measured wheel speeds
    [rad/s] (FL FR RL RR) and the master-cylinder pressure [Pa]; it returns the four valve
    commands (-1 release, 0 hold, +1 apply) for the modulators in valve mode (mode 0). The rear
    axle is select-low: ``cmd[2] == cmd[3]``.
    """

    def __init__(self, params: BoschAbsParams | None = None):
        if params is None:
            params = default_bosch_abs()
        if not isinstance(params, BoschAbsParams):
            raise TypeError(f"params must be a BoschAbsParams, got {type(params).__name__}")
        self._params = params
        self._packed = params.pack()
        self._cs = np.zeros(_k.ABS_N_STATE, dtype=np.float64)
        self._cmd = np.zeros(4, dtype=np.float64)
        self.reset()

    @classmethod
    def from_yaml(cls, path: str | Path) -> BoschAbs:
        return cls(load(BoschAbsParams, path))

    # ---- properties ------------------------------------------------------------------------------

    @property
    def params(self) -> BoschAbsParams:
        return self._params

    @property
    def packed(self) -> np.ndarray:
        """A fresh copy of ``params.pack()``, the ``qa`` argument of the kernels.

        A writable float64 array on purpose: numba compiles a separate specialisation of every
        kernel for read-only arrays, so handing out a read-only view would double the compile
        time of the simulator's kernels.
        """
        return self._packed.copy()

    @property
    def period(self) -> float:
        """The ECU period [s]: call :meth:`step` once per period."""
        return self._params.ecu_period

    @property
    def state(self) -> np.ndarray:
        """A copy of the controller state (``ABS_N_STATE`` slots, layout in abs_bosch)."""
        return self._cs.copy()

    @property
    def phase(self) -> np.ndarray:
        """Phase (0..7) per channel: FL, FR, rear (select-low)."""
        return np.array(
            [int(self._cs[_k.CS_CH + ch * _k.CH_N + _k.CH_PHASE]) for ch in range(_k.N_CHANNELS)]
        )

    @property
    def phase_per_wheel(self) -> np.ndarray:
        """Phase per wheel FL FR RL RR (the rear wheels share the rear channel)."""
        ph = self.phase
        return np.array([ph[0], ph[1], ph[2], ph[2]])

    @property
    def cycles(self) -> np.ndarray:
        """Completed control cycles per channel (phase 7 -> 3, the paper's phase 8)."""
        return np.array([int(self._cs[_k.CS_CH + ch * _k.CH_N + _k.CH_CYCLES]) for ch in range(3)])

    @property
    def v_ref(self) -> float:
        """The controller's own vehicle-speed estimate [m/s]."""
        return float(self._cs[_k.CS_VVEH])

    # ---- operation -------------------------------------------------------------------------------

    def reset(self) -> None:
        _k.bosch_reset(self._cs, self._packed)
        self._cmd[:] = 1.0

    def step(self, omega, p_master: float) -> np.ndarray:
        """One ECU period: returns the valve commands (4,) as a new float64 array."""
        w = np.asarray(omega, dtype=np.float64)
        if w.shape != (4,):
            raise ValueError(f"omega must have shape (4,) (FL FR RL RR), got {w.shape}")
        if not np.all(np.isfinite(w)):
            raise ValueError(f"omega contains non-finite wheel speeds: {w.tolist()}")
        try:
            pm = float(p_master)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"p_master must be a number [Pa], got {p_master!r}") from exc
        if not math.isfinite(pm):
            raise ValueError(f"p_master must be finite [Pa], got {pm!r}")
        _k.bosch_step(self._cs, self._packed, self.period, np.ascontiguousarray(w), pm, self._cmd)
        return self._cmd.copy()

    def __repr__(self) -> str:
        return f"BoschAbs(period={self.period}, phase={self.phase.tolist()})"
