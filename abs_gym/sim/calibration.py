"""The ECU's rolling-radius calibration for the tyre a vehicle is given (docs/sensors.md).

An ABS/ESC ECU turns wheel speeds [rad/s] into peripheral speeds [m/s] (speed estimate, slip
estimates) with one rolling radius. Production ECUs are calibrated for the fitted tyre size and
learn the remaining deviation while driving (tyre tolerance, wear, inflation pressure, a tyre
change; the online part: ``radius_adaptation`` of the env, :mod:`abs_gym.envs.kernel`).

:func:`ecu_rolling_radius` is the calibration used when the user gives no ``r_nominal``: the
package's calibrated radius for its default tyre (``configs/abs/bosch.yaml`` ``r_nominal``,
0.334 m, the radius the Bosch ABS and the shipped policy were calibrated and trained with),
scaled by the ratio of the effective rolling radii of the given and the default tyre at the
vehicle's static wheel loads::

    r_ecu = r_cal * mean_i r_e(tyre, Fz_i) / mean_i r_e(default tyre, Fz_i)

with ``r_e`` the PAC2002 effective rolling radius (:func:`abs_gym.physics.magic_formula.
mf_effective_radius`) and ``Fz_i`` the static wheel loads of the four wheels. For the default
tyre the ratio is exactly 1, so every result with the default tyre is what it was before the
calibration existed. For the default tyre and car ``r_e`` itself is 0.33464 m, 0.19 % above
0.334 m; the scaling keeps that offset of the calibrated value (derived directly, the 18 paper
cells would move by -0.71 to +0.16 % for the Bosch ABS and up to +1.14 % for the shipped
policy: docs/sensors.md, "ECU calibration").
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from abs_gym.params.abs import default_bosch_abs
from abs_gym.params.tir import default_tyre
from abs_gym.params.tyre import TyreParams
from abs_gym.params.vehicle import VehicleParams
from abs_gym.physics.jit import entry
from abs_gym.physics.magic_formula import mf_effective_radius


@functools.lru_cache(maxsize=1)
def _default_tyre() -> TyreParams:
    return default_tyre()


@functools.lru_cache(maxsize=1)
def calibrated_r_nominal() -> float:
    """[m] the calibrated ECU radius of the default tyre (``configs/abs/bosch.yaml``)."""
    return float(default_bosch_abs().r_nominal)


@entry(cache=True)
def _effective_radii(p, loads):
    """The Magic Formula's effective rolling radius at each load (a cached entry kernel: a
    helper called from Python would compile an uncached twin in every process)."""
    out = np.empty(loads.shape[0])
    for i in range(loads.shape[0]):
        out[i] = mf_effective_radius(p, loads[i])
    return out


def static_rolling_radius(tyre: TyreParams, vehicle: VehicleParams) -> float:
    """[m] the mean over the four wheels of the tyre's effective rolling radius at the
    vehicle's static wheel loads."""
    p = np.ascontiguousarray(tyre.pack(), dtype=np.float64)
    loads = np.ascontiguousarray(vehicle.static_wheel_loads, dtype=np.float64)
    return float(np.mean(_effective_radii(p, loads)))


def ecu_rolling_radius(tyre: TyreParams, vehicle: VehicleParams) -> float:
    """[m] the ECU's rolling radius for ``tyre`` on ``vehicle`` (module docstring)."""
    r_cal = calibrated_r_nominal()
    default = _default_tyre()
    if tyre is default or np.array_equal(tyre.pack(), default.pack()):
        return r_cal
    return r_cal * static_rolling_radius(tyre, vehicle) / static_rolling_radius(default, vehicle)


def calibrated_controller(controller, sim):
    """``"bosch"``: the default Bosch ABS with its rolling radius calibrated for the simulator
    ``sim``'s tyre (:func:`ecu_rolling_radius`; the very string ``"bosch"`` for the default
    tyre, so nothing changes there); anything else unchanged. ``simulate`` and ``run_r13h``
    call it."""
    if not (isinstance(controller, str) and controller.lower() == "bosch"):
        return controller
    from abs_gym.sim.controllers import BoschAbs

    r = ecu_rolling_radius(sim.tyre, sim.vehicle)
    params = default_bosch_abs()
    if r == params.r_nominal:
        return controller
    return BoschAbs(dataclasses.replace(params, r_nominal=r))
