"""``VehicleBatch``: N independent vehicles advanced by one numba call (the env's plant).

Contract for the Gymnasium env (which adds no physics of its own):

* State ``X[n_envs, N_STATE]`` (layout :mod:`abs_gym.physics.state`) and per-row settings
  ``RS[n_envs, RS_N]`` (tyre model code, per-wheel surface multipliers mu_x/mu_y, cruise speed,
  brake time, ABS on/off, modulator command mode, the surface's peak mu, the intended path),
  per-row hand-wheel programs ``ST, SV`` and master-pressure programs ``PT, PVV``
  (``PROGRAM_LEN`` points, piecewise linear in time).
* :meth:`configure` sets a row's scenario, tyre model, surface, ABS use and command mode;
  :meth:`reset` brings rows to the scenario's **brake-application state**: it runs the lead-in
  (cruise at v0, steering into the turn, no brake) from t = 0 to ``t_brake`` and stores the
  intended path (line or arc at the brake point) in ``RS_REF_*``. Lead-ins are cached per
  configuration (deterministic), so repeated resets cost a copy.
* :meth:`step` advances all rows by ``n_sub`` physics steps of ``dt`` in one call of
  :func:`abs_gym.physics.integrate.step_batch` (``prange`` over rows, which calls ``step_one``):
  per-row per-channel modulator commands ``cmd[n, 4]`` (valve mode: -1 release, 0 hold, +1
  apply; continuous mode: pressure-rate fraction in [-1, 1]; held over the substeps) and the
  driver's master pressure ``p_master[n]`` [Pa] (None: each row's scenario programme). Rows
  whose ABS flag is on ignore ``cmd`` (the Bosch kernel drives them). A NaN/runaway raises
  SimulationError naming the row, the state and the time. Batches below
  ``parallel_min_rows`` (default :data:`PARALLEL_MIN_ROWS`) run ``step_batch_serial`` (same
  row kernel, one thread; the results are bit-identical either way).
  A fused kernel (physics + task) should call :func:`abs_gym.physics.integrate.step_row`
  per row, the one copy of the row loop (programmes sampled at mid-step).
* Accessors return fresh float64 arrays (vectorised over rows). Measured signals (what an ECU
  sees): :meth:`wheel_speeds` [rad/s] (n, 4), :meth:`caliper_pressures` [Pa] (n, 4),
  :meth:`master_pressure` [Pa], :meth:`ax`, :meth:`ay` [m/s^2] (body axes), :meth:`yaw_rate`
  [rad/s] (SAE: right positive), :meth:`steer_angle` (hand wheel [rad]). Truth:
  :meth:`speed` [m/s], :meth:`slips` (kinematic kappa, eq 32, (n, 4)), :meth:`slip_angles`,
  :meth:`mu_peak`, :meth:`position` (X, Y) [m], :meth:`lateral_deviation` [m, right positive]
  from the intended path, :meth:`heading` psi [rad], :meth:`heading_error` psi minus the
  intended path's heading, :meth:`braking_distance` (path length since t_brake), :meth:`time`,
  :meth:`stopped`, :meth:`wheel_forces` (n, 4, 3: Fx, Fy, Fz).

Units SI; pressures in Pa; wheel order FL FR RL RR.
"""

from __future__ import annotations

import math

import numpy as np

from abs_gym.errors import ConfigError, SimulationError
from abs_gym.params.enums import TyreModel
from abs_gym.params.road import FrictionMap
from abs_gym.params.sensors import SensorParams, pack_row, parse_faults, resolve_sensor
from abs_gym.params.surface import DEFAULT_FRICTION_SCALING
from abs_gym.physics import state as S
from abs_gym.physics.integrate import (
    first_bad,
    init_state,
    pressures_ok,
    step_batch,
    step_batch_serial,
)
from abs_gym.physics.road import R_HEADER
from abs_gym.physics.sensors import QS_N
from abs_gym.sim.metrics import reference_path
from abs_gym.sim.ride import check_road_speed
from abs_gym.sim.scenarios import PROGRAM_LEN, Scenario, get_scenario
from abs_gym.sim.simulator import (
    DEFAULT_DT,
    Simulator,
    check_ecu_period,
    check_sensor_period,
    health_error,
    resolve_controller,
)
from abs_gym.sim.spec import RunSpec

#: Fewest rows that run under ``prange`` (the one threshold of the serial/parallel choice, used
#: by :meth:`VehicleBatch.step` and by the env's task kernel, ``abs_gym.envs.core``). A prange
#: launch costs ~5 us on an idle machine but ~200 us when another process (e.g. the learner's
#: torch threads) holds a core, more than the physics of a few dozen rows.
PARALLEL_MIN_ROWS = 64


class VehicleBatch:
    """N vehicles sharing one car (vehicle, tyre, transient, brakes, ABS parameters).

    Args:
        n_envs: number of rows.
        dt: physics step [s] (default 1 ms, docs/convergence.md).
        vehicle, tyre, transient, brakes: parameter objects or YAML paths (defaults if None).
        controller: the ABS used by rows configured with ``abs_on=True`` (``"bosch"`` or a
            BoschAbs; its ECU period must be a multiple of ``dt`` for exact sampling).
        friction_scaling: how a surface scales the tyre (``abs_gym.params.surface``).
        sensor: the rows' default wheel-speed sensors (``"ideal"`` default, ``"tone_ring"``, a
            SensorParams; :meth:`configure` may set another per row).
    """

    def __init__(
        self,
        n_envs: int,
        dt: float = DEFAULT_DT,
        vehicle=None,
        tyre=None,
        transient=None,
        brakes=None,
        controller="bosch",
        friction_scaling: str = DEFAULT_FRICTION_SCALING,
        sensor=None,
    ):
        if isinstance(n_envs, bool) or not isinstance(n_envs, int) or n_envs < 1:
            raise ConfigError(f"n_envs must be a positive int, got {n_envs!r}")
        self.sim = Simulator(vehicle, tyre, transient, brakes, dt, friction_scaling)
        self.dt = self.sim.dt
        _, self.qa, _ = resolve_controller(controller)
        check_ecu_period(self.qa, self.dt)
        self.sensor: SensorParams = resolve_sensor(sensor)
        check_sensor_period(self.sensor, self.dt)
        self.n = n_envs
        self.X = np.zeros((n_envs, S.N_STATE))
        self.RS = np.zeros((n_envs, S.RS_N))
        self.QS = np.zeros((n_envs, QS_N))  # packed sensors and faults per row
        self._faults: list[tuple] = [()] * n_envs
        self._sensors: list[SensorParams] = [self.sensor] * n_envs
        # packed road per row (abs_gym.physics.road); widened when a row gets a rough road
        self.ROAD = np.zeros((n_envs, R_HEADER))
        self._road_key: list = [None] * n_envs
        self.ST = np.zeros((n_envs, PROGRAM_LEN))
        self.SV = np.zeros((n_envs, PROGRAM_LEN))
        self.PT = np.zeros((n_envs, PROGRAM_LEN))
        self.PVV = np.zeros((n_envs, PROGRAM_LEN))
        self.BAD = np.full(n_envs, -1, dtype=np.int64)
        # below this many rows step() runs step_batch_serial (a parallel launch costs more)
        self.parallel_min_rows = PARALLEL_MIN_ROWS
        self._pm_prog = np.full(n_envs, -1.0)
        self._scen: list[Scenario | None] = [None] * n_envs
        self._lead_cache: dict = {}
        #: the kernel of the lead-ins, with ``step_batch_serial``'s arguments (the env gives its
        #: own step kernel, ``abs_gym.envs.lead_in.LeadIn``: one compiled vehicle step, not two)
        self.lead_in_kernel = step_batch_serial
        #: [s] with > 0, each lead-in also measures the front wheels' free-rolling radius over
        #: its last ``radius_window`` seconds (:attr:`free_radius`; the ECU's rolling-radius
        #: adaptation, ``abs_gym.envs`` ``radius_adaptation``); 0: not measured (NaN)
        self.radius_window = 0.0
        #: per row: the mean over the window's ECU periods and the two front wheels of
        #: ``(U - r y_w) / omega_w`` (the sensor's reading) in the last lead-in [m], or NaN
        self.free_radius = np.full(n_envs, np.nan)
        default = get_scenario("straight")
        for i in range(n_envs):
            self.configure(i, default, TyreModel.CONTACT_MASS, "dry")

    # ---- configuration and reset -------------------------------------------------------------

    def configure(
        self,
        row: int,
        scenario,
        tyre_model,
        surface,
        abs_on: bool = False,
        cmd_mode: int = 0,
        v0: float | None = None,
        road=None,
        sensor=None,
        faults=None,
        rng: np.random.Generator | None = None,
    ) -> None:
        """Set row ``row``'s scenario (name or Scenario), tyre model, surface (a Surface, its
        name or a FrictionMap), ABS flag and modulator command mode (0 valve, 1 continuous);
        ``v0`` overrides the scenario speed; ``road`` the road profile (None flat, an ISO 8608
        class letter or a RoadProfile); ``sensor`` (None: the batch's), ``faults`` (FaultSpecs,
        onsets after the brake application) and ``rng`` (the tone ring's noise draws; None:
        fixed phases). Takes effect at the next :meth:`reset` of the row. The tyre model,
        surface and road are resolved here, once (:meth:`configure_spec`)."""
        scen = get_scenario(scenario)
        if v0 is not None:
            scen = scen.replace(v0=float(v0))
        self.configure_spec(
            row, scen, RunSpec.of(tyre_model, surface, road), abs_on=abs_on, cmd_mode=cmd_mode,
            sensor=sensor, faults=faults, rng=rng,
        )  # fmt: skip

    def configure_spec(
        self,
        row: int,
        scen: Scenario,
        spec: RunSpec,
        abs_on: bool = False,
        cmd_mode: int = 0,
        sensor=None,
        faults=None,
        rng: np.random.Generator | None = None,
    ) -> None:
        """:meth:`configure` with a Scenario (its initial speed final) and the resolved tyre
        model, surface and road of ``spec`` (:class:`~abs_gym.sim.spec.RunSpec`)."""
        surface = spec.surface
        rs = self.sim.row_settings_of(scen, spec, abs_on, cmd_mode)
        sens = self.sensor if sensor is None else resolve_sensor(sensor)
        if sens is not self.sensor:
            check_sensor_period(sens, self.dt)
        fl = parse_faults(faults)
        self.QS[row] = pack_row(sens, fl, scen.t_brake, rng)
        self._sensors[row] = sens
        self._faults[row] = fl
        prof = spec.road
        check_road_speed(prof, self.sim.vehicle, scen.v0, f"row {row}")
        key = (surface if isinstance(surface, FrictionMap) else None, prof)
        if key != self._road_key[row] or key == (None, None):
            packed = self.sim.road_of(spec)
            if packed.size > self.ROAD.shape[1]:
                wider = np.zeros((self.n, packed.size))
                wider[:, : self.ROAD.shape[1]] = self.ROAD
                self.ROAD = wider
            self.ROAD[row] = 0.0
            self.ROAD[row, : packed.size] = packed
            self._road_key[row] = key
        self.RS[row] = rs
        self.ST[row], self.SV[row] = scen.steer_program()
        self.PT[row], self.PVV[row] = scen.pressure_program()
        self._scen[row] = scen

    def scenario(self, row: int) -> Scenario:
        return self._scen[row]

    def faults(self, row: int) -> tuple:
        """The row's FaultSpecs (as configured)."""
        return self._faults[row]

    def row_sensor(self, row: int) -> SensorParams:
        return self._sensors[row]

    def reset(self, rows=None, on_error: str = "raise") -> dict[int, str]:
        """Bring ``rows`` (default all) to their scenario's brake-application state.

        A lead-in that fails numerically raises SimulationError (``on_error="raise"``), or with
        ``on_error="report"`` leaves that row as it was, goes on with the other rows and is
        returned: ``{row: the error message}`` (empty when every row is healthy)."""
        if on_error not in ("raise", "report"):
            raise ConfigError(f"on_error must be 'raise' or 'report', got {on_error!r}")
        rows = range(self.n) if rows is None else np.atleast_1d(rows)
        failed: dict[int, str] = {}
        for i in rows:
            i = int(i)
            scen = self._scen[i]
            key = self._key(i)
            hit = self._lead_cache.get(key)
            if hit is None:
                try:
                    hit = self._lead_in(i, scen)
                except SimulationError as e:
                    if on_error == "raise":
                        raise
                    failed[i] = str(e)
                    continue
                if len(self._lead_cache) > 256:
                    self._lead_cache.clear()
                self._lead_cache[key] = hit
            x, self.free_radius[i] = hit
            self.X[i] = x
            self.RS[i, S.RS_REF_X] = x[S.S_X]
            self.RS[i, S.RS_REF_Y] = x[S.S_Y]
            ref = reference_path(x[S.S_X], x[S.S_Y], x[S.S_PSI], x[S.S_U], x[S.S_R])
            self.RS[i, S.RS_REF_PSI] = ref[2]
            self.RS[i, S.RS_REF_CURV] = ref[3]
            self.RS[i, S.RS_DIST0] = x[S.S_DIST]
        return failed

    def _key(self, i: int):
        rs = self.RS[i].copy()
        rs[[S.RS_REF_X, S.RS_REF_Y, S.RS_REF_PSI, S.RS_REF_CURV, S.RS_DIST0]] = 0.0
        return (
            self._scen[i], rs.tobytes(), self._road_key[i], self.QS[i].tobytes(),
            self.radius_window,
        )  # fmt: skip

    def _lead_in(self, i: int, scen: Scenario) -> tuple[np.ndarray, float]:
        """The state at brake application, and (``radius_window`` > 0) the front wheels'
        mean free-rolling radius over the lead-in's last ``radius_window`` seconds, sampled
        every ECU period of the row's sensor (NaN when not measured). The window is the same
        physics steps as one call (each call is ``n`` step_one calls on the state), so the
        state at brake application does not depend on it."""
        sim = self.sim
        X = np.zeros((1, S.N_STATE))
        RS = self.RS[i : i + 1].copy()
        init_state(X[0], RS[0], sim.pv, sim.p, sim.q, self.qa, self.QS[i], scen.v0)
        n_steps = int(round(scen.t_brake / self.dt))
        r_free = math.nan
        if n_steps > 0:
            cmd = np.ones((1, 4))
            pm = np.full(1, -1.0)
            bad = np.full(1, -1, dtype=np.int64)
            args = self.plant_args(slice(i, i + 1))
            k = max(1, int(round(self._sensors[i].ecu_period / self.dt)))
            m = min(n_steps // k, int(round(self.radius_window / (k * self.dt)))) * k
            chunks = [n_steps - m] + [k] * (m // k)  # the window: one ECU period per call
            total, count = 0.0, 0
            for j, n in enumerate(chunks):
                if n > 0:
                    self.lead_in_kernel(X, RS, *args, cmd, pm, self.dt, n, bad)
                    if bad[0] >= 0:
                        raise health_error(X[0], int(bad[0]), f"lead-in of row {i}", sim.pv, sim.p)
                if j > 0:
                    total, count = self._free_radius_sample(X[0], total, count)
            if count:
                r_free = total / count
        return X[0].copy(), r_free

    def _free_radius_sample(self, x: np.ndarray, total: float, count: int) -> tuple[float, int]:
        """Add the two front wheels' ``(U - r y_w) / omega_w`` (a wheel reading 0: skipped)."""
        y = self.sim.vehicle.corner_y
        for w in (0, 1):
            om = x[S.S_WSS + w]
            if om > 0.0:
                total += (x[S.S_U] - x[S.S_R] * y[w]) / om
                count += 1
        return total, count

    def plant_args(self, rows: slice | None = None) -> tuple:
        """The kernel arguments that describe the plant, in the order every batch kernel takes
        them after the state and row settings (``step_batch``, ``step_batch_serial``, the env
        kernels): ``pv, p, q, qb, qa, ROAD, QS, ST, SV, PT, PVV``. The one place where that list
        is spelled out; ``rows`` takes a slice of the per-row arrays (e.g. one row's lead-in).

        Built on each call (a tuple of references, no copies), so it always names the current
        arrays even after :meth:`set_row` widened ``ROAD``.
        """
        s = self.sim
        if rows is None:  # the whole batch: the arrays themselves (no slicing per env step)
            return (
                s.pv, s.p, s.q, s.qb, self.qa,
                self.ROAD, self.QS, self.ST, self.SV, self.PT, self.PVV,
            )  # fmt: skip
        r = rows
        return (
            s.pv, s.p, s.q, s.qb, self.qa,
            self.ROAD[r], self.QS[r], self.ST[r], self.SV[r], self.PT[r], self.PVV[r],
        )  # fmt: skip

    # ---- stepping ----------------------------------------------------------------------------

    def step(self, cmd, p_master=None, n_sub: int = 1) -> None:
        """Advance all rows by ``n_sub`` physics steps (module docstring)."""
        if not (type(cmd) is np.ndarray and cmd.dtype == np.float64 and cmd.flags.c_contiguous):
            cmd = np.ascontiguousarray(cmd, dtype=np.float64)
        if cmd.shape != (self.n, 4):
            raise ConfigError(f"cmd must have shape ({self.n}, 4), got {cmd.shape}")
        if p_master is None:
            pm = self._pm_prog
        else:
            pm = p_master
            if not (
                type(pm) is np.ndarray
                and pm.shape == (self.n,)
                and pm.dtype == np.float64
                and pm.flags.c_contiguous
            ):
                pm = np.ascontiguousarray(np.broadcast_to(p_master, (self.n,)), dtype=np.float64)
            if not pressures_ok(pm):
                raise ConfigError("p_master must be finite and >= 0 Pa")
        if isinstance(n_sub, bool) or not isinstance(n_sub, (int, np.integer)) or n_sub < 1:
            raise ConfigError(f"n_sub must be a positive int, got {n_sub!r}")
        kernel = step_batch if self.n >= self.parallel_min_rows else step_batch_serial
        kernel(self.X, self.RS, *self.plant_args(), cmd, pm, self.dt, int(n_sub), self.BAD)
        i = first_bad(self.BAD)
        if i >= 0:
            raise health_error(self.X[i], int(self.BAD[i]), f"row {i}", self.sim.pv, self.sim.p)

    # ---- measured signals ----------------------------------------------------------------------

    def wheel_speeds(self) -> np.ndarray:
        """The wheel speeds the ECU reads (the sensor model's output) [rad/s]."""
        return self.X[:, S.S_WSS : S.S_WSS + 4].copy()

    def caliper_pressures(self) -> np.ndarray:
        return self.X[:, S.O_PCAL : S.O_PCAL + 4].copy()

    def master_pressure(self) -> np.ndarray:
        return self.X[:, S.O_PM].copy()

    def ax(self) -> np.ndarray:
        return self.X[:, S.O_AX].copy()

    def ay(self) -> np.ndarray:
        return self.X[:, S.O_AY].copy()

    def yaw_rate(self) -> np.ndarray:
        return self.X[:, S.S_R].copy()

    def steer_angle(self) -> np.ndarray:
        """Hand-wheel angle [rad, SAE]."""
        return self.X[:, S.O_HW].copy()

    # ---- truth ---------------------------------------------------------------------------------

    def time(self) -> np.ndarray:
        return self.X[:, S.S_T].copy()

    def speed(self) -> np.ndarray:
        return np.hypot(self.X[:, S.S_U], self.X[:, S.S_V])

    def slips(self) -> np.ndarray:
        return self.X[:, S.O_KAPPA : S.O_KAPPA + 4].copy()

    def slip_angles(self) -> np.ndarray:
        return self.X[:, S.O_ALPHA : S.O_ALPHA + 4].copy()

    def rolling_radii(self) -> np.ndarray:
        """Effective rolling radius per wheel [m] (the tyre's r_e, not the ECU's nominal one)."""
        return self.X[:, S.O_RE : S.O_RE + 4].copy()

    def wheel_forces(self) -> np.ndarray:
        out = np.empty((self.n, 4, 3))
        out[:, :, 0] = self.X[:, S.O_FX : S.O_FX + 4]
        out[:, :, 1] = self.X[:, S.O_FY : S.O_FY + 4]
        out[:, :, 2] = self.X[:, S.O_FZ : S.O_FZ + 4]
        return out

    def mu_peak(self) -> np.ndarray:
        return self.RS[:, S.RS_MU_PEAK].copy()

    def position(self) -> np.ndarray:
        return self.X[:, S.S_X : S.S_Y + 1].copy()

    def heading(self) -> np.ndarray:
        return self.X[:, S.S_PSI].copy()

    def lateral_deviation(self) -> np.ndarray:
        """Signed distance from the intended path (right positive) [m]."""
        X = self.X[:, S.S_X]
        Y = self.X[:, S.S_Y]
        X0 = self.RS[:, S.RS_REF_X]
        Y0 = self.RS[:, S.RS_REF_Y]
        psi0 = self.RS[:, S.RS_REF_PSI]
        curv = self.RS[:, S.RS_REF_CURV]
        line = -(X - X0) * np.sin(psi0) + (Y - Y0) * np.cos(psi0)
        safe = np.where(curv == 0.0, 1.0, curv)
        cx = X0 - np.sin(psi0) / safe
        cy = Y0 + np.cos(psi0) / safe
        arc = np.sign(safe) * (1.0 / np.abs(safe) - np.hypot(X - cx, Y - cy))
        return np.where(curv == 0.0, line, arc)

    def path_curvature(self) -> np.ndarray:
        """The intended path's curvature per row [1/m] (0: the straight stop)."""
        return self.RS[:, S.RS_REF_CURV].copy()

    def heading_error(self) -> np.ndarray:
        """psi minus the intended path's heading at the current position [rad]."""
        psi = self.X[:, S.S_PSI]
        psi0 = self.RS[:, S.RS_REF_PSI]
        curv = self.RS[:, S.RS_REF_CURV]
        s = self.X[:, S.S_DIST] - self.RS[:, S.RS_DIST0]
        return psi - (psi0 + curv * s)

    def braking_distance(self) -> np.ndarray:
        """Path length since the brake application [m]."""
        return self.X[:, S.S_DIST] - self.RS[:, S.RS_DIST0]

    def stopped(self, v_stop: float = 0.1) -> np.ndarray:
        return self.speed() < v_stop

    def __repr__(self) -> str:
        return f"VehicleBatch(n_envs={self.n}, dt={self.dt})"
