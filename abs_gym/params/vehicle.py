"""Vehicle parameters of the 14-DOF model (paper section 2), frozen and validated.

Units SI (docs/architecture.md). The default car, ``configs/vehicle/bmw320i.yaml``, is the
CommonRoad / VDANL BMW 320i set with every further value sourced or reasoned in that file.

Geometry convention (SAE body frame, x forward, y right, z down): the body-frame origin O is at
the longitudinal and lateral position of the sprung-mass centre of gravity and, in the static
design position, at ground level (roll and pitch axes at ground level, as CommonRoad's roll-axis
heights h_raf = h_rar = 0). ``a`` and ``b`` are the distances from O to the front and rear axle;
``x_G``, ``y_G``, ``z_G`` the cg offsets of eqs (1)-(6) (``z_G = -h_G``, the cg being above O).

``pack()`` returns the float64 vector read by the numba kernels; its layout is defined by the
``PV_*`` index constants of :mod:`abs_gym.physics.body`. Derived quantities (total mass, axle
loads, static corner loads, spring preloads, the inverse of the 6x6 mass matrix of eqs (1)-(6))
are properties or computed in ``pack()``, never stored fields.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from abs_gym._paths import config_path
from abs_gym.errors import ConfigError
from abs_gym.params import loading
from abs_gym.params.loading import (
    require_finite,
    require_nonnegative,
    require_positive,
    require_range,
)
from abs_gym.units import G


@dataclass(frozen=True)
class AxleParams:
    """One axle's unsprung mass, suspension (paper section 2) and anti-roll bar.

    Wheel-referred values (``wheel_rate``, ``damping_*``) are what the wheel sees at the design
    position; the suspension-ratio treatment (Happian-Smith [17], virtual work as Jaiswal [14])
    maps them to the spring/damper unit through the motion ratio
    ``MR(s) = motion_ratio * (1 + motion_ratio_slope * s)`` (s = wheel bump travel from the design
    position): spring travel ``x = int_0^s MR``, wheel force ``F_w = MR(s) * F_spring(x)``.
    """

    unsprung_mass: float  # [kg] per wheel
    wheel_rate: float  # [N/m] linear wheel rate at the design position
    spring_progression: float  # [1/m] spring rate rises by this fraction per metre of bump
    motion_ratio: float  # [-] spring/damper travel per wheel travel at design
    motion_ratio_slope: float  # [1/m] relative change of the motion ratio per metre of bump
    damping_bump: float  # [N s/m] wheel-referred damping in bump (compression)
    damping_rebound: float  # [N s/m] wheel-referred damping in rebound (extension)
    anti_roll_stiffness: float  # [N m/rad] anti-roll bar roll stiffness of the axle
    bump_stop_clearance: float  # [m] wheel bump travel from design where the bump stop engages
    bump_stop_stiffness: float  # [N/m^2] quadratic bump-stop law F = k (s - clearance)^2
    rebound_stop_clearance: float  # [m] wheel rebound travel from design to the rebound stop
    rebound_stop_stiffness: float  # [N/m^2] quadratic rebound-stop law
    track: float  # [m] track width

    def __post_init__(self) -> None:
        require_positive(
            self,
            "unsprung_mass",
            "wheel_rate",
            "motion_ratio",
            "track",
            "bump_stop_clearance",
            "rebound_stop_clearance",
        )
        require_nonnegative(
            self,
            "spring_progression",
            "damping_bump",
            "damping_rebound",
            "anti_roll_stiffness",
            "bump_stop_stiffness",
            "rebound_stop_stiffness",
        )
        require_finite(self, "motion_ratio_slope")
        require_range(self, "motion_ratio", 0.2, 1.5)
        if (
            abs(self.motion_ratio_slope)
            * max(self.bump_stop_clearance, self.rebound_stop_clearance)
            > 0.5
        ):
            raise ConfigError(
                "AxleParams.motion_ratio_slope: the motion ratio would change by more than 50 % "
                f"within the suspension travel (slope {self.motion_ratio_slope!r} 1/m)"
            )
        if self.unsprung_mass > 500:
            raise ConfigError(f"AxleParams.unsprung_mass {self.unsprung_mass!r} kg is not a wheel")


@dataclass(frozen=True)
class VehicleParams:
    """The 14-DOF vehicle (sprung mass 6 DOF, 4 unsprung vertical, 4 wheel spins)."""

    name: str
    # --- sprung mass and inertia (eqs 1-6) ---
    sprung_mass: float  # [kg] m_s
    # inertias about the cg (as CommonRoad gives them); eqs (4)-(6) use them shifted to O
    # (``inertia_about_O``)
    Ixx: float  # [kg m^2] sprung-mass roll inertia about its cg
    Iyy: float  # [kg m^2] sprung-mass pitch inertia about its cg
    Izz: float  # [kg m^2] yaw inertia of the complete vehicle (paper section 2)
    Ixy: float  # [kg m^2] products of inertia of the sprung mass, I_xy = int x y dm (cg axes)
    Iyz: float
    Izx: float
    x_G: float  # [m] cg offsets from O (eqs 1-6); O is at the cg's x position: x_G = 0 typical
    y_G: float
    h_G: float  # [m] sprung-mass cg height above ground at design (z_G = -h_G)
    # --- geometry ---
    a: float  # [m] O to front axle
    b: float  # [m] O to rear axle
    front: AxleParams
    rear: AxleParams
    # --- tyre vertical (linear spring-damper with lift-off, section 2) ---
    tyre_vertical_stiffness: float  # [N/m]
    tyre_vertical_damping: float  # [N s/m]
    # --- wheels ---
    wheel_inertia: float  # [kg m^2] spin inertia I_w of wheel + tyre (+ brake disc)
    rolling_resistance: float  # [-] coefficient f_r: torque f_r * Fz * r_e against rotation
    # --- aerodynamics ---
    drag_area: float  # [m^2] C_d * A
    air_density: float  # [kg/m^3]
    # --- steering ---
    steering_ratio: float  # [-] hand-wheel angle / road-wheel angle
    ackermann: float  # [-] 0 parallel steer, 1 full Ackermann geometry
    max_road_wheel_angle: float  # [rad]
    # --- driver cruise control (lead-in of the manoeuvres, rear-wheel drive) ---
    cruise_gain: float = 2.0  # [1/s] speed-error gain of the lead-in cruise controller

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ConfigError("VehicleParams.name must be a non-empty string")
        for axle in ("front", "rear"):
            if not isinstance(getattr(self, axle), AxleParams):
                raise ConfigError(f"VehicleParams.{axle} must be an AxleParams mapping")
        require_positive(
            self,
            "sprung_mass",
            "Ixx",
            "Iyy",
            "Izz",
            "h_G",
            "a",
            "b",
            "tyre_vertical_stiffness",
            "wheel_inertia",
            "air_density",
            "steering_ratio",
            "max_road_wheel_angle",
            "cruise_gain",
        )
        require_finite(self, "Ixy", "Iyz", "Izx", "x_G", "y_G")
        require_nonnegative(self, "tyre_vertical_damping", "drag_area", "rolling_resistance")
        require_range(self, "rolling_resistance", 0.0, 0.1)
        require_range(self, "ackermann", 0.0, 1.0)
        require_range(self, "max_road_wheel_angle", 0.0, 1.4, lo_open=True)
        require_range(self, "h_G", 0.05, 3.0)
        if self.sprung_mass > 1.0e5:
            raise ConfigError(f"VehicleParams.sprung_mass {self.sprung_mass!r} kg is not a car")
        if abs(self.x_G) > 0.5 * min(self.a, self.b):
            raise ConfigError("VehicleParams.x_G must lie well between the axles")
        if abs(self.y_G) > 0.25 * min(self.front.track, self.rear.track):
            raise ConfigError("VehicleParams.y_G must lie well inside the track")
        # the inertia tensor about the cg must be positive definite (products of inertia bounded)
        tensor = np.array(
            [
                [self.Ixx, -self.Ixy, -self.Izx],
                [-self.Ixy, self.Iyy, -self.Iyz],
                [-self.Izx, -self.Iyz, self.Izz],
            ]
        )
        if np.min(np.linalg.eigvalsh(tensor)) <= 0.0:
            raise ConfigError(
                "VehicleParams: inertia tensor (Ixx, Iyy, Izz, Ixy, Iyz, Izx) is not positive "
                "definite; the products of inertia are too large"
            )
        if np.min(self.static_corner_loads) <= 0.0:
            raise ConfigError(
                "VehicleParams: a static corner load is not positive (check x_G, y_G)"
            )

    # ---- derived values ---------------------------------------------------------------------

    @property
    def wheelbase(self) -> float:
        return self.a + self.b

    @property
    def total_mass(self) -> float:
        """m_T: sprung mass plus the four unsprung masses."""
        return self.sprung_mass + 2.0 * (self.front.unsprung_mass + self.rear.unsprung_mass)

    @property
    def z_G(self) -> float:
        return -self.h_G

    @property
    def corner_x(self) -> np.ndarray:
        """Body x of the four corners (FL FR RL RR) [m]."""
        return np.array([self.a, self.a, -self.b, -self.b])

    @property
    def corner_y(self) -> np.ndarray:
        """Body y of the four corners (y right) [m]."""
        tf, tr = self.front.track, self.rear.track
        return np.array([-tf / 2, tf / 2, -tr / 2, tr / 2])

    @property
    def static_corner_loads(self) -> np.ndarray:
        """Sprung load carried by each suspension at rest [N] (FL FR RL RR).

        Front/rear split by the lever rule about x_G, left/right by y_G on each axle; this set
        satisfies the three static equilibrium equations of the sprung mass (4 springs, so the
        design corner weights are chosen, as on a real car, to be this one).
        """
        L = self.wheelbase
        W = self.sprung_mass * G
        wf = W * (self.b + self.x_G) / L
        wr = W * (self.a - self.x_G) / L
        tf, tr = self.front.track, self.rear.track
        return np.array(
            [
                wf * (0.5 - self.y_G / tf),
                wf * (0.5 + self.y_G / tf),
                wr * (0.5 - self.y_G / tr),
                wr * (0.5 + self.y_G / tr),
            ]
        )

    @property
    def static_wheel_loads(self) -> np.ndarray:
        """Tyre vertical loads at rest [N]: sprung corner load plus the unsprung weight."""
        mu = np.array([self.front.unsprung_mass] * 2 + [self.rear.unsprung_mass] * 2)
        return self.static_corner_loads + mu * G

    @property
    def cg_to_front_axle(self) -> float:
        """Distance from the complete vehicle's cg to the front axle [m] (lever rule)."""
        mf = 2 * self.front.unsprung_mass
        mr = 2 * self.rear.unsprung_mass
        x_cg = (self.sprung_mass * self.x_G + mf * self.a - mr * self.b) / self.total_mass
        return self.a - x_cg

    @property
    def inertia_about_O(self) -> tuple[float, float, float, float, float, float]:
        """(Ixx, Iyy, Izz, Ixy, Iyz, Izx) about O, the inertias of eqs (4)-(6).

        The equations are moment equations about O with the cg coupling written out
        (m_s y_G (dW ...) - m_s z_G (dV ...) in eq (4), ...), so their inertias are about O:
        parallel-axis shift of the given cg values, I_xx,O = I_xx + m_s (y_G^2 + z_G^2),
        I_xy,O = I_xy + m_s x_G y_G, ...; yaw with m_T, as eq (6) uses m_T.
        """
        ms, mT = self.sprung_mass, self.total_mass
        xG, yG, zG = self.x_G, self.y_G, self.z_G
        return (
            self.Ixx + ms * (yG**2 + zG**2),
            self.Iyy + ms * (xG**2 + zG**2),
            self.Izz + mT * (xG**2 + yG**2),
            self.Ixy + ms * xG * yG,
            self.Iyz + ms * yG * zG,
            self.Izx + ms * zG * xG,
        )

    @property
    def mass_matrix(self) -> np.ndarray:
        """The 6x6 matrix M of eqs (1)-(6): M @ [dU, dV, dW, dp, dq, dr] = rhs."""
        mT, ms = self.total_mass, self.sprung_mass
        xG, yG, zG = self.x_G, self.y_G, self.z_G
        Ixx, Iyy, Izz, Ixy, Iyz, Izx = self.inertia_about_O
        return np.array(
            [
                [mT, 0.0, 0.0, 0.0, ms * zG, -ms * yG],  # eq (1)
                [0.0, mT, 0.0, -ms * zG, 0.0, ms * xG],  # eq (2)
                [0.0, 0.0, ms, ms * yG, -ms * xG, 0.0],  # eq (3)
                [0.0, -ms * zG, ms * yG, Ixx, -Ixy, -Izx],  # eq (4)
                [ms * zG, 0.0, -ms * xG, -Ixy, Iyy, -Iyz],  # eq (5)
                [-mT * yG, mT * xG, 0.0, -Izx, -Iyz, Izz],  # eq (6)
            ]
        )

    def pack(self) -> np.ndarray:
        """Float64 parameter vector for the kernels (layout: ``abs_gym.physics.body.PV_*``)."""
        from abs_gym.physics import body as B

        pv = np.zeros(B.PV_SIZE)
        M = self.mass_matrix
        Minv = np.linalg.inv(M)
        if not np.all(np.isfinite(Minv)) or np.linalg.cond(M) > 1e12:
            raise ConfigError("VehicleParams: the mass matrix of eqs (1)-(6) is singular")
        pv[B.PV_MINV : B.PV_MINV + 36] = Minv.ravel()
        pv[B.PV_MT] = self.total_mass
        pv[B.PV_MS] = self.sprung_mass
        Ixx, Iyy, Izz, Ixy, Iyz, Izx = self.inertia_about_O
        pv[B.PV_IXX] = Ixx
        pv[B.PV_IYY] = Iyy
        pv[B.PV_IZZ] = Izz
        pv[B.PV_IXY] = Ixy
        pv[B.PV_IYZ] = Iyz
        pv[B.PV_IZX] = Izx
        pv[B.PV_XG] = self.x_G
        pv[B.PV_YG] = self.y_G
        pv[B.PV_ZG] = self.z_G
        pv[B.PV_G] = G
        pv[B.PV_A] = self.a
        pv[B.PV_B] = self.b
        pv[B.PV_TF] = self.front.track
        pv[B.PV_TR] = self.rear.track
        pv[B.PV_KT] = self.tyre_vertical_stiffness
        pv[B.PV_CT] = self.tyre_vertical_damping
        pv[B.PV_IW] = self.wheel_inertia
        pv[B.PV_FR] = self.rolling_resistance
        pv[B.PV_DRAG] = 0.5 * self.air_density * self.drag_area
        pv[B.PV_STEER_RATIO] = self.steering_ratio
        pv[B.PV_ACKERMANN] = self.ackermann
        pv[B.PV_MAX_STEER] = self.max_road_wheel_angle
        pv[B.PV_CRUISE_GAIN] = self.cruise_gain
        loads = self.static_corner_loads
        wheel_loads = self.static_wheel_loads
        for i in range(4):
            ax = self.front if i < 2 else self.rear
            base = B.PV_CORNER + i * B.PV_CORNER_STRIDE
            mr0 = ax.motion_ratio
            slope = ax.motion_ratio_slope
            f_sp0 = loads[i] / mr0  # spring preload: MR0 * F_sp0 = static corner load
            # spring rate so that the total wheel rate at design equals wheel_rate:
            # dF_w/ds = MR' F_sp0 + MR0^2 k_s  (virtual work, eq. of the suspension ratio)
            k_s = (ax.wheel_rate - mr0 * slope * f_sp0) / mr0**2
            if k_s <= 0:
                raise ConfigError(
                    "AxleParams.motion_ratio_slope too large: the spring rate would be negative"
                )
            pv[base + B.C_X] = self.corner_x[i]
            pv[base + B.C_Y] = self.corner_y[i]
            pv[base + B.C_MU] = ax.unsprung_mass
            pv[base + B.C_MR0] = mr0
            pv[base + B.C_MR_SLOPE] = slope
            pv[base + B.C_KS] = k_s
            pv[base + B.C_PROG] = ax.spring_progression
            pv[base + B.C_FSP0] = f_sp0
            pv[base + B.C_CB] = ax.damping_bump / mr0**2  # damper coefficient at the damper
            pv[base + B.C_CR] = ax.damping_rebound / mr0**2
            pv[base + B.C_BS_CLR] = ax.bump_stop_clearance
            pv[base + B.C_BS_K] = ax.bump_stop_stiffness
            pv[base + B.C_RS_CLR] = ax.rebound_stop_clearance
            pv[base + B.C_RS_K] = ax.rebound_stop_stiffness
            pv[base + B.C_ARB] = ax.anti_roll_stiffness / ax.track**2
            pv[base + B.C_FZ0] = wheel_loads[i]
            pv[base + B.C_DT0] = wheel_loads[i] / self.tyre_vertical_stiffness
        return pv


def load_vehicle(path: str | Path) -> VehicleParams:
    """Load a vehicle YAML strictly (unknown key -> error naming the closest valid key)."""
    return loading.load(VehicleParams, path)


def default_vehicle() -> VehicleParams:
    """The default car: ``configs/vehicle/bmw320i.yaml``."""
    return load_vehicle(config_path("vehicle", "bmw320i.yaml"))


__all__ = ["G", "AxleParams", "VehicleParams", "default_vehicle", "load_vehicle"]
