"""Single-wheel tyre test rig for the three transient tyre models (paper section 4).

The wheel centre moves with prescribed velocities U_w(t) (along wheel x) and V_w(t) (ISO-W y, left
positive) at a fixed vertical load. The wheel spin is either

* prescribed: ``omega`` [rad/s] or the longitudinal slip ``kappa`` (then
  V_sx = -kappa |U_w|, omega = (U_w - V_sx)/r_e, eqs 30, 32), or
* free: a wheel of inertia ``i_w`` driven by a prescribed ``brake_torque`` (>= 0, acting against
  the rolling direction), ``i_w domega/dt = -r_e F_x - T_b``, coupled to the tyre by symmetric
  splitting (half wheel step with the old rim force, ``tyre_step`` at the half-step slip
  velocity, half wheel step with the new rim force). A braked wheel stops at omega = 0 and is held
  there (the rig's wheel does not roll backwards).

Each time input may be a constant, a callable of time (vectorised or scalar) or an array over the
time grid ``t = 0, dt, ..., t_end`` (``n + 1`` samples). The tyre model is integrated with
``abs_gym.physics.transient.tyre_step`` at step ``dt`` with the inputs held over each step.

Kinematic slips reported in the traces (``kappa``, ``alpha``, and the steady-state forces
``fx_steady``... computed from them) use |U_w| floored at ``1e-3`` m/s, for the trace only: at
standstill the kinematic slip is undefined; the transient models themselves need no such floor.

Conventions: ISO-W, SI, docs/architecture.md.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from abs_gym.errors import SimulationError
from abs_gym.params.enums import TyreModel
from abs_gym.physics.jit import entry, njit
from abs_gym.physics.magic_formula import mf_effective_radius, mf_forces
from abs_gym.physics.transient import (
    N_TYRE_STATE,
    transient_slips,
    tyre_init,
    tyre_rhs,
    tyre_step,
)

__all__ = ["RigResult", "run_rig", "slip_frequency_response", "torque_frequency_response"]

U_TRACE_FLOOR = 1.0e-3  # |U_w| floor for the kinematic-slip traces only [m/s]
MAX_STEPS = 20_000_000


@dataclasses.dataclass(frozen=True)
class RigResult:
    """Time series of a rig run (arrays of length n + 1 over ``t``), ISO-W, SI.

    ``u``, ``v``: deflections (string models: u1, v1; contact mass: carcass u, v) [m];
    ``fx``, ``fy``, ``mz``: forces/moment on the rim; ``kappa_transient``, ``alpha_transient``
    [-, rad]: the slips the Magic Formula is evaluated at; ``*_steady``: the plain steady-state
    Magic Formula at the kinematic slip (below v_low the transient models fade out the zero-slip
    offsets, so there the steady value of ``fx`` differs from ``fx_steady`` by w MF(0, 0));
    ``omega`` [rad/s], ``vsx`` [m/s] (eq 30); ``states``: the full tyre state
    (n + 1, N_TYRE_STATE); ``re``: effective rolling radius used [m].
    """

    model: TyreModel
    t: np.ndarray
    uw: np.ndarray
    vw: np.ndarray
    omega: np.ndarray
    vsx: np.ndarray
    kappa: np.ndarray
    alpha: np.ndarray
    kappa_transient: np.ndarray
    alpha_transient: np.ndarray
    u: np.ndarray
    v: np.ndarray
    fx: np.ndarray
    fy: np.ndarray
    mz: np.ndarray
    fx_steady: np.ndarray
    fy_steady: np.ndarray
    mz_steady: np.ndarray
    states: np.ndarray
    fz: float
    re: float
    dt: float


def _series(name: str, value, t: np.ndarray) -> np.ndarray:
    """Constant / callable / array -> float64 array over the grid t; NaN -> ValueError."""
    n = t.shape[0]
    if callable(value):
        try:
            out = np.asarray(value(t), dtype=np.float64)
        except Exception:  # noqa: BLE001 - fall back to a scalar callable
            out = None
        if out is None or out.shape != (n,):
            if out is not None and out.ndim == 0:
                out = np.full(n, float(out))
            else:
                out = np.array([float(value(float(ti))) for ti in t], dtype=np.float64)
    else:
        arr = np.asarray(value, dtype=np.float64)
        if arr.ndim == 0:
            out = np.full(n, float(arr))
        elif arr.shape == (n,):
            out = arr.copy()
        else:
            raise ValueError(
                f"run_rig: {name} must be a constant, a callable of time or an array of length "
                f"{n} (the time grid 0..t_end step dt), got shape {arr.shape}"
            )
    if not np.all(np.isfinite(out)):
        i = int(np.flatnonzero(~np.isfinite(out))[0])
        raise ValueError(f"run_rig: {name} is not finite (value {out[i]!r} at t = {t[i]:.6g} s)")
    return np.ascontiguousarray(out)


def _finite_positive(name: str, x, allow_zero: bool = False) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"run_rig: {name} must be a number, got {x!r}") from exc
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        cond = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"run_rig: {name} must be finite and {cond}, got {x!r}")
    return v


@njit(cache=True)
def _wheel_half(om, f_x, t_b, re, i_w, h):
    """Wheel spin i_w domega/dt = -r_e F_x - T_b over h; a braked forward wheel stops at 0."""
    om_new = om + h * (-re * f_x - t_b) / i_w
    if om >= 0.0 and om_new < 0.0 and t_b > 0.0:
        om_new = 0.0
    return om_new


@entry(cache=True)
def _rig_loop(model, p, q, uw, vw, vsx_in, tb, free, fz, gamma, mu_x, mu_y, re, i_w, om0, dt,
              s, omega, vsx, fx, fy, mz, kt, at, states):  # fmt: skip
    n = uw.shape[0]
    ds = np.empty(N_TYRE_STATE)
    om = om0
    for k in range(n):
        if free:
            vsx[k] = uw[k] - re * om  # eq (30)
            omega[k] = om
        else:
            vsx[k] = vsx_in[k]
            omega[k] = (uw[k] - vsx[k]) / re
        if k > 0:
            j = k - 1
            if free:
                # symmetric splitting: half wheel step with the old rim force, tyre step at the
                # half-step slip velocity, half wheel step with the new rim force
                om_h = _wheel_half(om, fx[j], tb[j], re, i_w, 0.5 * dt)
                vs_h = uw[j] - re * om_h
                f_x, _, _ = tyre_step(model, s, uw[j], vw[j], vs_h, fz, gamma, mu_x, mu_y, p, q, dt)
                om = _wheel_half(om_h, f_x, tb[j], re, i_w, 0.5 * dt)
                vsx[k] = uw[k] - re * om
                omega[k] = om
            else:
                tyre_step(model, s, uw[j], vw[j], vsx[j], fz, gamma, mu_x, mu_y, p, q, dt)
        a, b, c = tyre_rhs(model, s, uw[k], vw[k], vsx[k], fz, gamma, mu_x, mu_y, p, q, ds)
        fx[k] = a
        fy[k] = b
        mz[k] = c
        x1, x2 = transient_slips(model, s, uw[k], vw[k], vsx[k], fz, gamma, mu_x, mu_y, p, q)
        kt[k] = x1
        at[k] = x2
        for i in range(N_TYRE_STATE):
            states[k, i] = s[i]


@entry(cache=True)
def _steady_trace(p, fz, gamma, mu_x, mu_y, kap, alp, fx, fy, mz):
    for k in range(kap.shape[0]):
        a, b, c = mf_forces(p, fz, kap[k], alp[k], gamma, mu_x, mu_y)
        fx[k] = a
        fy[k] = b
        mz[k] = c


def _resolve_surface(surface, params, mu, scaling):
    if mu is not None:
        mux, muy = (mu, mu) if np.ndim(mu) == 0 else tuple(mu)
        return _finite_positive("mu_x", mux), _finite_positive("mu_y", muy)
    if surface is None:
        return 1.0, 1.0
    from abs_gym.params import surface as surf_mod

    if isinstance(surface, str):
        surface = surf_mod.load_surface(surface)
    scale = surf_mod.friction_scale(params, surface, None, scaling)
    if np.ndim(scale) == 0:
        return float(scale), float(scale)
    mux, muy = scale
    return float(mux), float(muy)


def run_rig(
    tyre_model: TyreModel | str | int,
    t_end: float,
    dt: float,
    *,
    uw: float | Callable | np.ndarray,
    vw: float | Callable | np.ndarray = 0.0,
    omega: float | Callable | np.ndarray | None = None,
    kappa: float | Callable | np.ndarray | None = None,
    fz: float,
    gamma: float = 0.0,
    surface=None,
    params=None,
    transient=None,
    brake_torque: float | Callable | np.ndarray | None = None,
    i_w: float = 1.7,
    omega0: float | None = None,
    mu: float | tuple[float, float] | None = None,
    init: str = "zero",
    friction_scaling: str | None = None,
) -> RigResult:
    """Run the single-wheel rig with one transient tyre model; see the module docstring.

    Arguments:
        tyre_model: ``TyreModel``, its name or code (``stretched_string``, ``modified_string``,
            ``contact_mass``).
        t_end, dt: duration and time step [s]; the grid is ``t = 0, dt, ..., t_end``.
        uw, vw: wheel-centre velocities [m/s] along wheel x and ISO-W y.
        omega | kappa | brake_torque: exactly one: prescribed wheel speed [rad/s], prescribed
            longitudinal slip [-], or the brake torque [N m] on a free wheel of inertia
            ``i_w`` [kg m^2] (default 1.7, the BMW 320i of CommonRoad) starting at ``omega0``
            (default free rolling, U_w(0)/r_e).
        fz: fixed vertical load [N] (>= 0); gamma: camber [rad].
        surface: None (friction as the tyre file), a ``Surface`` or a surface name; the friction
            multipliers come from ``friction_scale``. ``mu`` overrides with (mu_x, mu_y).
        friction_scaling: how the multipliers act (``abs_gym.params.surface``; default the
            package's, ``"curve"``: with mu 1 it makes no difference).
        params: ``TyreParams`` (default ``default_tyre()``); transient: ``TransientParams``
            (default ``default_transient()``).
        init: ``"zero"`` (undeflected tyre) or ``"steady"`` (``tyre_init`` at the t = 0 inputs).

    Returns a :class:`RigResult`. Raises ``ConfigError`` for an unknown model (naming the valid
    ones), ``ValueError`` for bad or non-finite inputs, ``SimulationError`` if the integration
    produced non-finite values.
    """
    model = TyreModel.parse(tyre_model)
    t, dt = _time_grid(t_end, dt)
    fz, gamma = _check_rig_inputs(fz, gamma, omega, kappa, brake_torque, init)
    params, p, q, scaling = _packed_tyre(params, transient, friction_scaling)
    mux, muy = _resolve_surface(surface, params, mu, scaling)
    re = float(mf_effective_radius(p, fz))
    if not (math.isfinite(re) and re > 0):
        raise ValueError(f"run_rig: effective rolling radius at fz = {fz} N is {re}")

    uw_s = _series("uw", uw, t)
    vw_s = _series("vw", vw, t)
    free = brake_torque is not None
    vsx_in, tb, i_w, om0 = _wheel_inputs(t, re, uw_s, omega, kappa, brake_torque, i_w, omega0)

    s = np.zeros(N_TYRE_STATE)
    if init == "steady":
        vsx0 = uw_s[0] - re * om0 if free else vsx_in[0]
        tyre_init(model.code, s, uw_s[0], vw_s[0], vsx0, fz, gamma, mux, muy, p, q)
    n = t.shape[0]
    omega_o, vsx_o, fx, fy, mz, kt, at = (np.empty(n) for _ in range(7))
    states = np.empty((n, N_TYRE_STATE))
    _rig_loop(model.code, p, q, uw_s, vw_s, vsx_in, tb, free, fz, gamma, mux, muy, re,
              float(i_w), om0, dt, s, omega_o, vsx_o, fx, fy, mz, kt, at, states)  # fmt: skip
    _check_finite_outputs(model, t, dt, (("fx", fx), ("fy", fy), ("mz", mz), ("states", states)))
    kap, alp, fxs, fys, mzs = _steady_traces(p, fz, gamma, mux, muy, uw_s, vw_s, vsx_o)
    return RigResult(
        model=model, t=t, uw=uw_s, vw=vw_s, omega=omega_o, vsx=vsx_o, kappa=kap, alpha=alp,
        kappa_transient=kt, alpha_transient=at, u=states[:, 0].copy(), v=states[:, 1].copy(),
        fx=fx, fy=fy, mz=mz, fx_steady=fxs, fy_steady=fys, mz_steady=mzs, states=states,
        fz=fz, re=re, dt=dt,
    )  # fmt: skip


def _steady_traces(p, fz, gamma, mux, muy, uw_s, vw_s, vsx_o):
    """(kappa, alpha, fx, fy, mz): the kinematic slips of the run and the steady-state forces
    at them."""
    n = uw_s.shape[0]
    au = np.maximum(np.abs(uw_s), U_TRACE_FLOOR)
    kap = -vsx_o / au  # eq (32)
    alp = np.arctan(vw_s / au)  # eq (33)
    fxs = np.empty(n)
    fys = np.empty(n)
    mzs = np.empty(n)
    _steady_trace(p, fz, gamma, mux, muy, kap, alp, fxs, fys, mzs)
    return kap, alp, fxs, fys, mzs


def _wheel_inputs(t, re, uw_s, omega, kappa, brake_torque, i_w, omega0):
    """(vsx_in, tb, i_w, om0): the prescribed slip velocity (from ``omega`` or ``kappa``), or for
    a free wheel the brake torque series, the inertia and the initial wheel speed."""
    tb = np.zeros_like(t)
    vsx_in = np.zeros_like(t)
    om0 = 0.0
    if omega is not None:
        vsx_in = uw_s - re * _series("omega", omega, t)  # eq (30)
    elif kappa is not None:
        vsx_in = -_series("kappa", kappa, t) * np.abs(uw_s)  # eq (32)
    else:
        tb = _series("brake_torque", brake_torque, t)
        if np.any(tb < 0):
            raise ValueError("run_rig: brake_torque must be >= 0 (it acts against rolling)")
        i_w = _finite_positive("i_w", i_w)
        om0 = uw_s[0] / re if omega0 is None else float(omega0)
        if not math.isfinite(om0):
            raise ValueError(f"run_rig: omega0 must be finite, got {omega0!r}")
    return vsx_in, tb, i_w, om0


def _time_grid(t_end, dt) -> tuple[np.ndarray, float]:
    """The rig's time grid ``t = 0, dt, ..., t_end`` and the validated ``dt``."""
    t_end = _finite_positive("t_end", t_end)
    dt = _finite_positive("dt", dt)
    if dt > t_end:
        raise ValueError(f"run_rig: dt = {dt} must not exceed t_end = {t_end}")
    n_steps = int(round(t_end / dt))
    if n_steps > MAX_STEPS:
        raise ValueError(f"run_rig: {n_steps} steps exceed the limit {MAX_STEPS}")
    return np.arange(n_steps + 1, dtype=np.float64) * dt, dt


def _check_rig_inputs(fz, gamma, omega, kappa, brake_torque, init) -> tuple[float, float]:
    """The validated load and camber; exactly one wheel input; a known ``init``."""
    fz = _finite_positive("fz", fz, allow_zero=True)
    try:
        gamma = float(gamma)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"run_rig: gamma must be a number, got {gamma!r}") from exc
    if not math.isfinite(gamma):
        raise ValueError(f"run_rig: gamma must be finite, got {gamma!r}")
    given = [n for n, v in (("omega", omega), ("kappa", kappa), ("brake_torque", brake_torque))
             if v is not None]  # fmt: skip
    if len(given) != 1:
        raise ValueError(
            "run_rig: give exactly one of omega (prescribed wheel speed), kappa (prescribed "
            f"slip) or brake_torque (free wheel); got {given or 'none'}"
        )
    if init not in ("zero", "steady"):
        raise ValueError(f"run_rig: init must be 'zero' or 'steady', got {init!r}")
    return fz, gamma


def _packed_tyre(params, transient, friction_scaling):
    """(params, p, q, scaling): the tyre (default ``default_tyre()``), its packed arrays for the
    friction scaling and the packed transient parameters (default ``default_transient()``)."""
    if params is None:
        from abs_gym.params.tir import default_tyre

        params = default_tyre()
    if transient is None:
        from abs_gym.params.transient import default_transient

        transient = default_transient()
    from abs_gym.params import surface as surf_mod

    scaling = surf_mod.check_friction_scaling(
        surf_mod.DEFAULT_FRICTION_SCALING if friction_scaling is None else friction_scaling
    )
    p = np.ascontiguousarray(surf_mod.packed_for_scaling(params.pack(), scaling), np.float64)
    q = np.ascontiguousarray(transient.pack(params), dtype=np.float64)
    return params, p, q, scaling


def _check_finite_outputs(model, t: np.ndarray, dt: float, outputs) -> None:
    """SimulationError naming the first non-finite output and its time."""
    n = t.shape[0]
    for name, arr in outputs:
        if not np.all(np.isfinite(arr)):
            i = int(np.flatnonzero(~np.all(np.isfinite(arr.reshape(n, -1)), axis=1))[0])
            raise SimulationError(
                f"run_rig: {model.value} produced non-finite {name} at t = {t[i]:.6g} s "
                f"(dt = {dt}); reduce dt or check the inputs"
            )


def _harmonic(t: np.ndarray, x: np.ndarray, f: float) -> complex:
    """Complex amplitude of x at frequency f by least squares on [1, cos, sin]."""
    w = 2 * np.pi * f
    a = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
    c, *_ = np.linalg.lstsq(a, x, rcond=None)
    return complex(c[1], -c[2])  # x ~ Re(X e^{i w t})


def slip_frequency_response(
    tyre_model,
    freqs,
    *,
    uw: float,
    fz: float,
    kappa0: float = -0.02,
    amplitude: float = 0.005,
    dt: float = 2.0e-4,
    periods: int = 8,
    settle: float | None = None,
    **rig_kwargs,
) -> tuple[np.ndarray, np.ndarray]:
    """Gain |F_x(f)/kappa(f)| [N] and phase [rad] of the rim force to a sinusoidal slip input.

    kappa(t) = kappa0 + amplitude sin(2 pi f t) on the rig at constant ``uw``, ``fz``; the
    harmonic is fitted over the last ``periods`` periods after ``settle`` seconds (default: 20
    relaxation times sigma_kappa/|U| bounded to 0.5..3 s, approximated by 0.5 s + 2 periods).
    """
    gains, phases = [], []
    for f in np.atleast_1d(np.asarray(freqs, dtype=float)):
        t_set = (0.5 if settle is None else settle) + 2.0 / f
        t_end = t_set + periods / f
        res = run_rig(tyre_model, t_end, dt, uw=uw, fz=fz, init="steady",
                      kappa=lambda t, f=f: kappa0 + amplitude * np.sin(2 * np.pi * f * t),
                      **rig_kwargs)  # fmt: skip
        m = res.t >= t_set
        x = _harmonic(res.t[m], res.fx[m], f)
        u = _harmonic(res.t[m], res.kappa[m], f)
        h = x / u
        gains.append(abs(h))
        phases.append(np.angle(h))
    return np.array(gains), np.array(phases)


def torque_frequency_response(
    tyre_model,
    freqs,
    *,
    uw: float,
    fz: float,
    t_mean: float,
    t_amp: float,
    i_w: float = 1.7,
    dt: float = 2.0e-4,
    periods: int = 8,
    settle: float = 0.5,
    **rig_kwargs,
) -> tuple[np.ndarray, np.ndarray]:
    """Gain |F_x(f)/T_b(f)| [1/m] and phase of the rim force to a sinusoidal brake torque on a
    free wheel (the wheel-tyre system with its rotational resonance)."""
    gains, phases = [], []
    for f in np.atleast_1d(np.asarray(freqs, dtype=float)):
        t_set = settle + 2.0 / f
        t_end = t_set + periods / f
        res = run_rig(tyre_model, t_end, dt, uw=uw, fz=fz, i_w=i_w, init="zero",
                      brake_torque=lambda t, f=f: t_mean + t_amp * np.sin(2 * np.pi * f * t),
                      **rig_kwargs)  # fmt: skip
        m = res.t >= t_set
        x = _harmonic(res.t[m], res.fx[m], f)
        tb = t_mean + t_amp * np.sin(2 * np.pi * f * res.t[m])
        u = _harmonic(res.t[m], tb, f)
        h = x / u
        gains.append(abs(h))
        phases.append(np.angle(h))
    return np.array(gains), np.array(phases)
