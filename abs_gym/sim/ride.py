"""Validity limits of a rough road: the road-holding limit of the car on an ISO 8608 profile.

The 14-DOF model follows any road height (its health bounds are relative to the road under each
wheel, :mod:`abs_gym.physics.integrate`) and lets a tyre leave the ground (zero vertical force,
free flight). What it cannot represent is a tyre that is off the ground much of the time and
lands on its rim, or a car thrown over by the road: the tyre is a point-contact linear spring,
the rim and the tyre's load range are not modelled, and an ABS on such a road brakes wheels in
the air. The limit used here is the classic road-holding measure of ride analysis (Mitschke &
Wallentowitz, *Dynamik der Kraftfahrzeuge*, ch. on vertical dynamics): the standard deviation
of the dynamic tyre load over the static wheel load,

    ratio = sigma(F_z,dyn) / F_z,static  <=  1,

computed for each axle from the linear quarter car of the car's own parameters (sprung mass of
the corner, unsprung mass, wheel rate and mean damping at design, tyre vertical stiffness and
damping) driven by the profile's displacement PSD at the speed:

    sigma^2 = int |(k_t + c_t s)(H_u(s) - 1)|^2 Gd(n) dn,  s = i 2 pi n v,  n in [n_min, n_max]

with H_u the wheel's response to the road height. At ratio 1 a Gaussian load leaves the tyre
unloaded about 16 % of the time (measured with the 14-DOF model: 11-17 % of the time on the
most lifted wheel); the first rim contacts (tyre deflection beyond the rim) appear at ratios of
about 1.2-1.5 (docs/road.md, "Validity limits"). The ratio grows with speed, so each profile has
a speed limit (:func:`ride_speed_limit`).

The second limit does not depend on speed: with independent (or weakly correlated) wheel
tracks, the road's cross-slope between the left and right track tilts the car. Its standard
deviation, ``sigma(h_left - h_right) / track = sigma_h sqrt(2 (1 - c)) / track`` (c the track
correlation, sigma_h the height's standard deviation over the band), must stay below a quarter
of the car's static rollover angle ``atan(track / (2 h_G))`` (49 deg for the default car, h_G the
sprung mass's cg height: conservative, the whole car's is lower): the car's rest position on the
road then reaches the angle at which it tips over by itself only beyond 4 sigma (measured: the
first rollovers appear at 3.5 sigma, class G). Both limits: :func:`check_road_speed`, which
refuses a run or env episode beyond them with a ConfigError naming the reason.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from abs_gym.errors import ConfigError
from abs_gym.params.road import N0, RoadProfile
from abs_gym.params.vehicle import VehicleParams
from abs_gym.units import G

#: the road-holding limit: sigma of the dynamic tyre load over the static load, each axle
RATIO_MAX = 1.0
#: the cross-slope limit: sigma of the road's tilt between the tracks times this factor must stay
#: below the car's static rollover angle
TILT_SIGMAS = 4.0
_N_GRID = 2000  # log-spaced spatial frequencies of the integral
_V_HI = 250.0  # [m/s] the speed-limit search stops here ("no limit")


def _axles(vehicle: VehicleParams) -> tuple[tuple[float, ...], ...]:
    """(static load, sprung mass, unsprung mass, wheel rate, damping) of a front and a rear
    corner."""
    loads = vehicle.static_wheel_loads
    out = []
    for ax, fz in ((vehicle.front, float(loads[0])), (vehicle.rear, float(loads[2]))):
        m_u = ax.unsprung_mass
        c_s = 0.5 * (ax.damping_bump + ax.damping_rebound)
        out.append((fz, fz / G - m_u, m_u, ax.wheel_rate, c_s))
    return tuple(out)


@functools.lru_cache(maxsize=256)
def _ratios(psd: tuple, car: tuple, speed: float) -> tuple[float, float]:
    gd0, w, n_min, n_max = psd
    axles, k_t, c_t = car
    n = np.geomspace(n_min, n_max, _N_GRID)
    gd = gd0 * (n / N0) ** (-w)
    s = 2j * math.pi * n * speed
    out = []
    for fz, m_s, m_u, k_s, c_s in axles:
        zs = m_s * s * s + c_s * s + k_s
        zu = m_u * s * s + (c_s + c_t) * s + k_s + k_t
        cpl = c_s * s + k_s
        tyre = c_t * s + k_t
        h_u = zs * tyre / (zs * zu - cpl * cpl)  # wheel height / road height
        f = tyre * (h_u - 1.0)  # dynamic tyre load / road height
        y = np.abs(f) ** 2 * gd
        var = float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(n)))  # trapezoid rule
        out.append(math.sqrt(var) / fz)
    return out[0], out[1]


def _keys(profile: RoadProfile, vehicle: VehicleParams) -> tuple[tuple, tuple]:
    psd = (profile.gd_n0, profile.waviness, profile.n_min, profile.n_max)
    car = (_axles(vehicle), vehicle.tyre_vertical_stiffness, vehicle.tyre_vertical_damping)
    return psd, car


def road_holding_ratio(profile: RoadProfile, vehicle: VehicleParams, speed: float):
    """(front, rear) sigma of the dynamic tyre load over the static load at ``speed`` [m/s]
    on ``profile`` (module docstring). The seed and the track correlation do not enter."""
    psd, car = _keys(profile, vehicle)
    return _ratios(psd, car, float(speed))


@functools.lru_cache(maxsize=256)
def _limit(psd: tuple, car: tuple) -> float:
    if max(_ratios(psd, car, _V_HI)) <= RATIO_MAX:
        return math.inf
    lo, hi = 0.0, _V_HI
    for _ in range(40):  # bisection to ~2e-10 of 250 m/s
        mid = 0.5 * (lo + hi)
        if max(_ratios(psd, car, mid)) <= RATIO_MAX:
            lo = mid
        else:
            hi = mid
    return lo


def ride_speed_limit(profile: RoadProfile, vehicle: VehicleParams) -> float:
    """The highest speed [m/s] at which ``profile`` keeps both axles within the road-holding
    limit (``inf`` if above 250 m/s)."""
    return _limit(*_keys(profile, vehicle))


def cross_slope(profile: RoadProfile, vehicle: VehicleParams) -> tuple[float, float]:
    """(sigma of the road's cross-slope between the wheel tracks, its limit) [rad] (module
    docstring): ``sigma_h sqrt(2 (1 - c)) / track`` and ``atan(track / (2 h_G)) / 4``."""
    track = 0.5 * (vehicle.front.track + vehicle.rear.track)
    n = np.geomspace(profile.n_min, profile.n_max, _N_GRID)
    y = profile.gd_n0 * (n / N0) ** (-profile.waviness)
    var_h = float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(n)))
    c = profile.track_correlation
    sigma = math.sqrt(2.0 * max(0.0, 1.0 - c) * var_h) / track
    return sigma, math.atan(track / (2.0 * vehicle.h_G)) / TILT_SIGMAS


def _describe(profile: RoadProfile, vehicle: VehicleParams) -> str:
    nominal = RoadProfile(profile.iso_class)
    if _keys(profile, vehicle)[0] == _keys(nominal, vehicle)[0]:
        return f"ISO 8608 road class {profile.iso_class!r}"
    return (
        f"the road profile (Gd(n0) {profile.gd_n0:.3g} m^3, waviness {profile.waviness:g}, "
        f"{profile.n_min:g}-{profile.n_max:g} cycles/m)"
    )


def check_road_speed(
    profile: RoadProfile | None, vehicle: VehicleParams, speed: float, context: str = ""
) -> None:
    """ConfigError if ``profile`` is beyond its validity limits for ``vehicle`` (module
    docstring): its cross-slope between the tracks, or its road-holding limit at ``speed``
    [m/s]; the message names every limit exceeded. A flat road (None) is always valid."""
    if profile is None:
        return
    why = []
    sigma, limit = cross_slope(profile, vehicle)
    if sigma > limit:
        c = profile.track_correlation
        why.append(
            f"with track correlation {c:g} its cross-slope between the wheel tracks has a "
            f"standard deviation of {math.degrees(sigma):.1f} deg; {TILT_SIGMAS:g} of them "
            f"({math.degrees(TILT_SIGMAS * sigma):.0f} deg) exceed the car's static rollover angle "
            f"atan(track / (2 h_G)) = {math.degrees(limit * TILT_SIGMAS):.0f} deg: the road itself "
            f"would tip the car over (the limit is {math.degrees(limit):.1f} deg; correlated "
            "tracks tilt it less: RoadProfile(track_correlation=...))"
        )
    v_lim = ride_speed_limit(profile, vehicle)
    if speed > v_lim * (1.0 + 1e-12):
        front, rear = road_holding_ratio(profile, vehicle, speed)
        axle, ratio = ("front", front) if front >= rear else ("rear", rear)
        why.append(
            f"at {speed:.3g} m/s the dynamic tyre load on the {axle} axle would be {ratio:.2f} "
            f"times the static load (linear quarter car; the road-holding limit is "
            f"{RATIO_MAX:g}): the tyres would be off the ground much of the time and land on "
            f"their rims; this road is valid up to {v_lim:.3g} m/s"
        )
    if why:
        where = f" ({context})" if context else ""
        raise ConfigError(
            f"{_describe(profile, vehicle)} cannot be simulated meaningfully with this car"
            f"{where}: " + "; and ".join(why) + ". Lower the speed or choose a smoother road "
            "(docs/road.md, 'Validity limits')"
        )
