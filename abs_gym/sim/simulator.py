"""The simulator front end: validates, packs, runs the numba loop, returns traces and metrics.

Public API (``simulate`` lives in :mod:`abs_gym.sim.api`, above this module and
:mod:`abs_gym.sim.r13h`, whose tests it dispatches to; ``abs_gym.simulate`` is the same)::

    from abs_gym.sim.api import simulate
    res = simulate("straight", "contact_mass", "dry")              # open loop, wheels may lock
    res = simulate("turn", TyreModel.MODIFIED_STRING, "wet", controller="bosch")
    res.metrics["braking_distance_m"], res.traces["t"], res.traces["omega"][:, 0]

``controller``: ``None`` (no ABS: the modulators stay in apply, caliper pressure follows the
master cylinder through the hydraulics), ``"bosch"`` (the default Bosch-style ABS,
``configs/abs/bosch.yaml``) or a :class:`abs_gym.sim.controllers.BoschAbs`: its numba kernel
runs inside the loop every ECU period.

``surface``: a packaged surface name, a YAML path, a :class:`~abs_gym.params.surface.Surface`
or a :class:`~abs_gym.params.road.FrictionMap` (mu per contact point: split, jump, patches,
checkerboard; each tyre sees the mu under its own contact point every step; the traces then
carry ``mu_contact`` (n, 4)). ``road``: the road profile, None (flat), an ISO 8608 class letter
(seed 0) or a :class:`~abs_gym.params.road.RoadProfile` (traces: ``road_height`` (n, 4)).

Overrides (keyword arguments): ``dt`` [s] physics step (default :data:`DEFAULT_DT`),
``record_every`` (trace decimation), ``vehicle`` / ``tyre`` / ``transient`` / ``brakes``
(parameter objects or YAML paths), ``friction_scaling`` (how a surface scales the tyre,
:data:`abs_gym.params.surface.FRICTION_SCALINGS` or ``"curve^K"``, default ``"curve"``), ``sensor``
(``"ideal"`` default | ``"tone_ring"`` | a SensorParams), ``faults`` (FaultSpecs, onsets after
the brake application) and ``seed`` (the tone ring's noise), and the scenario factory's own arguments (e.g. ``v0``,
``t_brake``, ``p_brake``, see :mod:`abs_gym.sim.scenarios`). Unknown names raise ConfigError
naming the closest valid one.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from abs_gym import _background
from abs_gym.errors import ConfigError
from abs_gym.params import loading
from abs_gym.params.brakes import BrakeParams, default_brakes
from abs_gym.params.enums import TyreModel
from abs_gym.params.road import FrictionMap, pack_road, road_profile
from abs_gym.params.sensors import pack_row, parse_faults, resolve_sensor
from abs_gym.params.surface import (
    DEFAULT_FRICTION_SCALING,
    Surface,
    check_friction_scaling,
    friction_scale,
    packed_for_scaling,
)
from abs_gym.params.tir import default_tyre
from abs_gym.params.transient import TransientParams, default_transient, load_transient
from abs_gym.params.tyre import TyreParams
from abs_gym.params.vehicle import VehicleParams, default_vehicle, load_vehicle
from abs_gym.physics import road as RD
from abs_gym.physics import state as S
from abs_gym.physics.integrate import init_state, run_one
from abs_gym.sim.health import health_error
from abs_gym.sim.metrics import compute_metrics
from abs_gym.sim.ride import check_road_speed
from abs_gym.sim.scenarios import Scenario, get_scenario
from abs_gym.sim.spec import RunSpec, resolve_surface
from abs_gym.sim.traces import (
    TRACE_SLOTS,
    add_road_traces,
    contact_points,
    road_heights,
    traces_from_record,
    traces_from_slots,
)

DEFAULT_DT = 1.0e-3  # [s] physics step chosen by the convergence study (docs/convergence.md)
#: the Simulator constructor arguments that abs_gym.sim.api.simulate() accepts as overrides
SIM_KEYS = ("dt", "record_every", "vehicle", "tyre", "transient", "brakes", "friction_scaling")
#: the Simulator.run arguments that simulate() accepts as overrides (sensors and faults)
RUN_KEYS = ("sensor", "faults", "seed")


# ---- resolution of user inputs -------------------------------------------------------------


def resolve_controller(controller):
    """(abs_on, qa, name) for ``None`` / ``"bosch"`` / a BoschAbs instance.

    ``qa`` is a writable float64 copy of the packed parameters (every caller passes the same
    array type to the kernels, so numba compiles one specialisation).
    """
    from abs_gym.sim.controllers import BoschAbs

    if controller is None or (
        isinstance(controller, str) and controller.lower() in ("none", "off")
    ):
        return False, np.array(BoschAbs().packed, dtype=np.float64), "none"
    if isinstance(controller, str):
        if controller.lower() == "bosch":
            return True, np.array(BoschAbs().packed, dtype=np.float64), "bosch"
        raise ConfigError(f"unknown controller {controller!r}; valid: None, 'bosch' or a BoschAbs")
    if isinstance(controller, BoschAbs):
        return True, np.array(controller.packed, dtype=np.float64), "bosch"
    raise ConfigError(
        f"controller must be None, 'bosch' or a BoschAbs instance, got {type(controller).__name__}"
    )


def check_sensor_period(sensor, dt: float) -> None:
    """A tone ring is read every ``ecu_period``: it must be a whole number of physics steps."""
    if sensor.kind == "ideal":
        return
    k = sensor.ecu_period / dt
    if k < 1.0 - 1e-9 or abs(k - round(k)) > 1e-6:
        raise ConfigError(
            f"the sensor's ecu_period {sensor.ecu_period * 1e3:g} ms is not a whole multiple of "
            f"dt = {dt * 1e3:g} ms"
        )


def check_ecu_period(qa: np.ndarray, dt: float) -> None:
    """The ECU runs every ``ecu_period``: it must be a whole number of physics steps."""
    from abs_gym.physics.abs_bosch import QA_ECU_PERIOD

    period = float(qa[QA_ECU_PERIOD])
    k = period / dt
    if k < 1.0 - 1e-9 or abs(k - round(k)) > 1e-6:
        raise ConfigError(
            f"the ABS ECU period {period * 1e3:g} ms is not a whole multiple of dt = "
            f"{dt * 1e3:g} ms; choose dt = ECU period / n"
        )


def _load_tyre(path):
    from abs_gym.params.tir import read_tir

    return read_tir(path)


def tyre_sides(tyre: TyreParams) -> np.ndarray:
    """+1 for wheels on the side the .tir describes, -1 for mirrored wheels (FL FR RL RR)."""
    side = str(tyre.tyreside).strip().upper()
    if side in ("RIGHT", "R"):
        return np.array([-1.0, 1.0, -1.0, 1.0])
    if side in ("LEFT", "L"):
        return np.array([1.0, -1.0, 1.0, -1.0])
    return np.ones(4)  # SYMMETRIC or unknown: no mirroring


@dataclasses.dataclass
class Result:
    """Outcome of :func:`simulate`.

    ``traces``: NumPy arrays keyed by name, all sampled at ``traces["t"]``; per-wheel arrays
    have shape (n, 4) in the order FL FR RL RR (see :func:`traces_from_record` for the keys
    and units). ``metrics``: floats (and the bool ``stopped``), see :mod:`abs_gym.sim.metrics`.
    ``states``: the recorded state rows (n, N_STATE) of :mod:`abs_gym.physics.state` (e.g. the
    ABS controller's internal state) when ``Simulator.run(..., keep_states=True)``, else None.
    """

    scenario: Scenario
    tyre_model: TyreModel
    surface: Surface
    controller: str
    dt: float
    traces: dict
    metrics: dict
    states: np.ndarray | None = None

    def __repr__(self) -> str:
        m = self.metrics
        return (
            f"Result({self.scenario.name}, {self.tyre_model.value}, {self.surface.name}, "
            f"controller={self.controller}: braking distance {m['braking_distance_m']:.2f} m, "
            f"stopping time {m['stopping_time_s']:.2f} s)"
        )


class Simulator:
    """Packed parameter set of one car (vehicle, tyre, transient, brakes) and a step ``dt``.

    ``row_settings`` builds the per-row settings array (``state.RS_*``) that the kernels read;
    :class:`abs_gym.sim.batch.VehicleBatch` uses the same.
    """

    def __init__(
        self,
        vehicle=None,
        tyre=None,
        transient=None,
        brakes=None,
        dt=DEFAULT_DT,
        friction_scaling: str = DEFAULT_FRICTION_SCALING,
    ):
        # a cold start compiles the vehicle step in a second process meanwhile
        _background.start()
        _background.compile_share()
        self.vehicle: VehicleParams = loading.resolve_params(
            vehicle, VehicleParams, default_vehicle, load_vehicle, "vehicle"
        )
        self.tyre: TyreParams = loading.resolve_params(
            tyre, TyreParams, default_tyre, _load_tyre, "tyre"
        )
        self.transient: TransientParams = loading.resolve_params(
            transient, TransientParams, default_transient, load_transient, "transient"
        )
        self.brakes: BrakeParams = loading.resolve_params(
            brakes, BrakeParams, default_brakes, lambda p: loading.load(BrakeParams, p), "brakes"
        )
        if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not (0 < dt <= 0.01):
            raise ConfigError(f"dt must be a step in (0, 0.01] s, got {dt!r}")
        self.dt = float(dt)
        self.friction_scaling = check_friction_scaling(friction_scaling)
        self.pv = self.vehicle.pack()
        self.p = np.ascontiguousarray(
            packed_for_scaling(self.tyre.pack(), self.friction_scaling), dtype=np.float64
        )
        self.q = np.ascontiguousarray(self.transient.pack(self.tyre), dtype=np.float64)
        self.qb = np.ascontiguousarray(self.brakes.pack(), dtype=np.float64)
        self._mu_cache: dict = {}

    def friction(self, surface: Surface | float) -> tuple[np.ndarray, np.ndarray]:
        """Per-wheel (mu_x, mu_y) multipliers for ``surface`` (or a mu) at each static wheel
        load."""
        if not isinstance(surface, Surface):
            surface = Surface.custom(float(surface))
        key = (surface.mu,)
        if key not in self._mu_cache:
            loads = self.vehicle.static_wheel_loads
            mx = np.empty(4)
            my = np.empty(4)
            for i in range(4):
                mx[i], my[i] = friction_scale(
                    self.tyre, surface, float(loads[i]), self.friction_scaling
                )
            self._mu_cache[key] = (mx, my)
        return self._mu_cache[key]

    def row_settings(
        self, scenario: Scenario, tyre_model, surface, abs_on: bool, cmd_mode: int = 0
    ) -> np.ndarray:
        """The row settings of ``scenario`` with the user's tyre model and surface (resolved
        here: :meth:`row_settings_of` with their :class:`RunSpec`)."""
        return self.row_settings_of(scenario, RunSpec.of(tyre_model, surface), abs_on, cmd_mode)

    def row_settings_of(
        self, scenario: Scenario, spec: RunSpec, abs_on: bool, cmd_mode: int = 0
    ) -> np.ndarray:
        """The per-row settings array (``state.RS_*``) of ``scenario`` with the resolved tyre
        model and surface of ``spec`` (its road is not read)."""
        model, surface = spec.tyre_model, spec.surface
        if cmd_mode not in (0, 1):
            raise ConfigError(f"cmd_mode must be 0 (valve) or 1 (continuous), got {cmd_mode!r}")
        rs = np.zeros(S.RS_N)
        rs[S.RS_MODEL] = model.code
        if isinstance(surface, FrictionMap):
            # the row's multipliers: the mu under each wheel at the start (tyre initial state);
            # the step reads the map (``road``) under every contact point
            mus = surface.mu_at(self.vehicle.corner_x, self.vehicle.corner_y)
            mx = np.empty(4)
            my = np.empty(4)
            for i in range(4):
                fx, fy = self.friction(float(mus[i]))
                mx[i], my[i] = fx[i], fy[i]
        else:
            mx, my = self.friction(surface)
        rs[S.RS_MUX : S.RS_MUX + 4] = mx
        rs[S.RS_MUY : S.RS_MUY + 4] = my
        rs[S.RS_V_SET] = scenario.v0
        rs[S.RS_T_DRIVE_OFF] = scenario.t_brake
        rs[S.RS_ABS_ON] = 1.0 if abs_on else 0.0
        rs[S.RS_CMD_MODE] = cmd_mode
        rs[S.RS_MU_PEAK] = surface.mu
        rs[S.RS_T_BRAKE] = scenario.t_brake
        rs[S.RS_TYRE_SIDE : S.RS_TYRE_SIDE + 4] = tyre_sides(self.tyre)
        return rs

    def road(self, surface, profile=None, n_profile: int | None = None) -> np.ndarray:
        """The packed ``road`` array of the kernels for ``surface`` (a FrictionMap: its regions'
        per-wheel multipliers; a Surface: kind none) and ``profile`` (None, a class letter or a
        RoadProfile; :func:`abs_gym.params.road.road_profile`), resolved here."""
        return self._packed_road(resolve_surface(surface), road_profile(profile), n_profile)

    def road_of(self, spec: RunSpec, n_profile: int | None = None) -> np.ndarray:
        """The packed ``road`` array of the resolved surface and road of ``spec``."""
        return self._packed_road(spec.surface, spec.road, n_profile)

    def _packed_road(self, surface, prof, n_profile: int | None) -> np.ndarray:
        if isinstance(surface, FrictionMap):
            mult = [self.friction(mu) for mu in surface.regions]
            return pack_road(surface, mult, prof, n_profile)
        return pack_road(None, None, prof, n_profile)

    def run(
        self,
        scenario,
        tyre_model,
        surface,
        controller=None,
        record_every: int = 1,
        keep_states: bool = False,
        road=None,
        commands=None,
        driver=None,
        sensor=None,
        faults=None,
        seed: int | None = None,
    ) -> Result:
        """Run one scenario; returns a :class:`Result` (raises SimulationError on NaN/runaway).

        ``keep_states``: also return the recorded state rows as ``Result.states``; ``road``:
        the road profile (None = flat, an ISO 8608 class letter or a RoadProfile); the friction
        map comes with ``surface``. ``commands``: the four constant valve commands of the
        modulators when no ABS runs (default all +1, apply; -1 keeps a wheel unbraked, e.g. for
        single-axle braking). ``driver``: a closed-loop steering driver (an object with
        ``period`` [s], ``reset(x)`` and ``steer(x) -> hand-wheel angle [rad, SAE]``, e.g.
        :class:`abs_gym.sim.driver.LaneKeepingDriver`), called every ``period`` with the state;
        it replaces the scenario's hand-wheel programme (the angle is held over the period).
        ``sensor``: the wheel-speed sensors (``"ideal"``, the default, ``"tone_ring"``, a YAML
        path or a :class:`~abs_gym.params.sensors.SensorParams`); ``faults``: a
        :class:`~abs_gym.params.sensors.FaultSpec`, its mapping or a list of them (onsets after
        the brake application); ``seed``: the tone ring's noise draws (phases, pitch errors).
        The tyre model, surface and road are resolved here, once (:meth:`run_spec`).
        """
        return self.run_spec(
            get_scenario(scenario), RunSpec.of(tyre_model, surface, road), controller,
            record_every=record_every, keep_states=keep_states, commands=commands,
            driver=driver, sensor=sensor, faults=faults, seed=seed,
        )  # fmt: skip

    def run_spec(
        self,
        scenario: Scenario,
        spec: RunSpec,
        controller=None,
        record_every: int = 1,
        keep_states: bool = False,
        commands=None,
        driver=None,
        sensor=None,
        faults=None,
        seed: int | None = None,
    ) -> Result:
        """:meth:`run` of a Scenario with the resolved tyre model, surface and road of
        ``spec`` (:class:`~abs_gym.sim.spec.RunSpec`; the other arguments as :meth:`run`)."""
        model, surface = spec.tyre_model, spec.surface
        check_road_speed(spec.road, self.vehicle, scenario.v0, scenario.name)
        road_arr = self.road_of(spec)
        abs_on, qa, cname = resolve_controller(controller)
        if isinstance(record_every, bool) or not isinstance(record_every, int) or record_every < 1:
            raise ConfigError(f"record_every must be a positive int, got {record_every!r}")
        if abs_on:
            check_ecu_period(qa, self.dt)
        sens, fl, qs = self._sensor_row(sensor, faults, seed, scenario.t_brake)
        rs = self.row_settings_of(scenario, spec, abs_on)
        x = np.zeros(S.N_STATE)
        init_state(x, rs, self.pv, self.p, self.q, qa, qs, scenario.v0)
        st, sv = scenario.steer_program()
        pt, pvv = scenario.pressure_program()
        n_steps = int(math.ceil(scenario.t_max / self.dt - 1e-9))
        # the trace slots only, unless the states are kept
        slots = np.arange(S.N_STATE) if keep_states else TRACE_SLOTS
        rec = np.empty((n_steps // record_every + 2, slots.shape[0]))
        rec[0] = x[slots]
        cmd = _valve_commands(commands)
        args = (self.pv, self.p, self.q, self.qb, qa, road_arr, qs)
        t_stop = scenario.t_brake + 0.05
        if driver is None:
            k, n_rec, bad = run_one(
                x, rs, *args, st, sv, pt, pvv, cmd, self.dt, n_steps, record_every, rec[1:],
                slots, t_stop, scenario.v_stop,
            )  # fmt: skip
        else:
            k, n_rec, bad = self._run_driven(
                driver, x, rs, args, st, sv, pt, pvv, cmd, n_steps, record_every, rec, slots,
                t_stop, scenario.v_stop,
            )  # fmt: skip
        if bad >= 0:
            raise health_error(
                x, int(bad), f"{scenario.name}, {model.value}, {surface.name}", self.pv, self.p
            )
        rec = rec[: n_rec + 1]
        traces = traces_from_record(rec) if keep_states else traces_from_slots(rec)
        if isinstance(surface, FrictionMap) or road_arr[RD.R_PROF_N] > 0:
            add_road_traces(traces, self.vehicle, surface, road_arr)
        metrics = compute_metrics(traces, scenario.t_brake, scenario.v_stop)
        metrics.update(fault_metrics(sens, fl, x if abs_on else None))
        states = rec if keep_states else None
        return Result(scenario, model, surface, cname, self.dt, traces, metrics, states)

    def _sensor_row(self, sensor, faults, seed, t_brake):
        """(sensor, faults, qs): the resolved sensors and faults of :meth:`run` and their packed
        row (``seed``: the tone ring's noise draws)."""
        sens = resolve_sensor(sensor)
        check_sensor_period(sens, self.dt)
        fl = parse_faults(faults)
        rng = None if seed is None else np.random.default_rng(seed)
        return sens, fl, pack_row(sens, fl, t_brake, rng)

    def _run_driven(
        self, driver, x, rs, args, st, sv, pt, pvv, cmd, n_steps, record_every, rec, slots,
        t_stop, v_stop,
    ) -> tuple[int, int, int]:  # fmt: skip
        """``run_one`` in chunks of the driver's period, the driver's hand-wheel angle held over
        each chunk (:meth:`run`'s ``driver``); returns (steps, records, bad slot or -1)."""
        n_chunk = int(round(driver.period / self.dt))
        if n_chunk < 1 or abs(n_chunk * self.dt - driver.period) > 1e-9 or (n_chunk % record_every):
            raise ConfigError(
                f"driver.period ({driver.period} s) must be a whole number of steps dt and "
                f"of record_every ({record_every}) steps"
            )
        driver.reset(x)
        st = np.zeros_like(st)
        sv = np.zeros_like(sv)
        k = n_rec = 0
        bad = -1
        while k < n_steps:
            sv[:] = driver.steer(x)
            n = min(n_chunk, n_steps - k)
            kk, nr, bad = run_one(
                x, rs, *args, st, sv, pt, pvv, cmd, self.dt, n, record_every,
                rec[1 + n_rec :], slots, t_stop, v_stop,
            )  # fmt: skip
            k += kk
            n_rec += nr
            if bad >= 0 or kk < n:
                break
        return k, n_rec, bad


def _valve_commands(commands) -> np.ndarray:
    """The four constant valve commands of :meth:`Simulator.run` (default all +1, apply)."""
    if commands is None:
        return np.ones(4)
    cmd = np.array(commands, dtype=np.float64).reshape(-1)
    if cmd.shape != (4,) or not np.all(np.isin(cmd, (-1.0, 0.0, 1.0))):
        raise ConfigError(
            f"commands must be four valve commands in {{-1, 0, +1}}, got {commands!r}"
        )
    return cmd


def fault_metrics(sensor, faults, x_end) -> dict:
    """The sensor, the faults and (with the Bosch ABS: ``x_end`` its final state) the wheels
    whose sensor its plausibility check rejected and the channels it switched to plain braking
    (:mod:`abs_gym.physics.abs_bosch`, "Sensor plausibility")."""
    from abs_gym.physics import abs_bosch as ka

    out = {"sensor": sensor.kind, "faults": [f.describe() for f in faults]}
    if x_end is not None:
        cs = x_end[S.S_ABS : S.S_ABS + ka.ABS_N_STATE]
        out["abs_sensor_rejected"] = [S.WHEELS[w] for w in range(4) if cs[ka.CS_SENS_BAD + w] > 0.5]
        out["abs_fallback_channels"] = [
            name for ch, name in enumerate(ka.CHANNEL_NAMES) if cs[ka.CS_FALLBACK + ch] > 0.5
        ]
    return out


__all__ = [
    "DEFAULT_DT",
    "RUN_KEYS",
    "SIM_KEYS",
    "TRACE_SLOTS",
    "Result",
    "RunSpec",
    "Simulator",
    "add_road_traces",
    "check_ecu_period",
    "check_sensor_period",
    "contact_points",
    "fault_metrics",
    "health_error",
    "resolve_controller",
    "resolve_surface",
    "road_heights",
    "traces_from_record",
    "traces_from_slots",
    "tyre_sides",
]
