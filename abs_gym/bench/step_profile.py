"""Profile of one physics step per part: ``python -m abs_gym.bench profile [--repeats R]``.

Method (docs/performance.md): the states of an open-loop straight stop from 70 km/h on dry
(``Simulator.run(..., keep_states=True)``, every step from the brake application to the stop)
are the inputs. For each part of ``integrate.step_one`` a numba loop calls that part's kernels
on every recorded state, as ``step_one`` calls them (four wheels per step), and the time per
step is the best of ``R`` passes over the states divided by their number. The whole step
(``step_one`` on a copy of each recorded state) is timed the same way, minus the cost of the
copy. The parts are timed in isolation, so their sum differs from the whole step by the glue
(inlining, shared sub-expressions, loads/stores of the state) reported as "rest".

Parts: tyre forces = the Magic Formula (load terms + one combined-slip Fx, Fy, Mz evaluation,
times the evaluations per step of the model); transient states = ``tyre_step`` minus those
MF evaluations; suspension = corner kinematics, spring/damper/stops, anti-roll bar, tyre vertical
load, effective rolling radius; brakes = modulator + brake torque + the two wheel-spin updates;
ABS = ``bosch_step`` divided by the ECU period in steps; body = eqs (1)-(6), Euler rates, global
velocity, the frame conversions of the contact-patch velocities and forces; bookkeeping = health
check, the two driver programmes, the slip outputs.

Runs against whatever ``abs_gym`` is importable: ``python -m abs_gym.bench profile --baseline
REF`` (:func:`abs_gym.bench.compare.compare_profiles`) runs this file as a script in
subprocesses with REF's exported tree or the current one first on ``sys.path`` (``--json``
prints the profile as one JSON line), so it imports only kernels that both have and nothing
of :mod:`abs_gym.bench`.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np
from numba import njit

from abs_gym.params.enums import TYRE_MODELS, TyreModel

try:  # trees before the wheel-speed sensors (ac49223): no qs argument
    from abs_gym.params.sensors import SensorParams
except ImportError:  # pragma: no cover - baseline trees
    SensorParams = None
from abs_gym.physics import state as S
from abs_gym.physics.abs_bosch import ABS_N_STATE, QA_ECU_PERIOD, bosch_step
from abs_gym.physics.body import (
    C_ARB,
    C_X,
    C_Y,
    PV_CORNER,
    PV_CORNER_STRIDE,
    PV_IW,
    body_accelerations,
    euler_rates,
    global_velocity,
    iso_to_sae_force,
    level_to_body,
    sae_to_iso_velocity,
)
from abs_gym.physics.brakes import MOD_N_STATE, brake_torque, modulator_step
from abs_gym.physics.integrate import health_check, interp_program, step_one, wheel_spin_update

try:  # the step with a caller's work array and the four-tyre lanes (docs/performance.md)
    from abs_gym.physics.integrate import step_ws as _step_ws
    from abs_gym.physics.transient import Q_V_LOW
    from abs_gym.physics.tyre_lanes import (
        W_FX,
        W_FY,
        W_FZ,
        W_MUX,
        W_MUY,
        W_MZ,
        W_S,
        W_UW,
        W_VSX,
        W_VW,
        lane_wheel,
        lanes_cover,
        tyre_step4,
        work_array,
    )

    HAS_LANES = True
    try:  # the plant's read-only packs as one named tuple (integrate.Plant)
        from abs_gym.physics.integrate import Plant

        @njit(cache=False)
        def step_ws(x, rs, pv, p, q, qb, qa, road, qs, cmd, pm, hw, dt, record, ws):
            plant = Plant(rs, pv, p, q, qb, qa, road, qs)
            return _step_ws(x, plant, cmd, pm, hw, dt, record, ws)

    except ImportError:  # pragma: no cover - trees with the step's 15 positional arguments
        step_ws = _step_ws
    try:  # the slip-stiffness factors beside the friction multipliers (curve^K in the lanes)
        from abs_gym.physics.tyre_lanes import set_friction
    except ImportError:  # pragma: no cover - trees with lanes for exponents 0 and 1 only

        @njit(cache=False)
        def set_friction(ws, i, mu_x, mu_y):
            ws[W_MUX + i] = mu_x
            ws[W_MUY + i] = mu_y

except ImportError:  # pragma: no cover - baseline trees: step_one, scalar tyre_step
    HAS_LANES = False

    @njit(cache=False)
    def work_array(p):
        return np.empty(1)

    if SensorParams is None:  # step_one without road and qs (ac49223)

        @njit(cache=False)
        def step_ws(x, rs, pv, p, q, qb, qa, road, qs, cmd, pm, hw, dt, record, ws):
            return step_one(x, rs, pv, p, q, qb, qa, cmd, pm, hw, dt, record)

    else:

        @njit(cache=False)
        def step_ws(x, rs, pv, p, q, qb, qa, road, qs, cmd, pm, hw, dt, record, ws):
            return step_one(x, rs, pv, p, q, qb, qa, road, qs, cmd, pm, hw, dt, record)


from abs_gym.physics.magic_formula import mf_effective_radius, mf_forces_at, mf_load_terms

try:
    from abs_gym.physics.road import R_HEADER
except ImportError:  # pragma: no cover - baseline trees without roads
    R_HEADER = 1
from abs_gym.physics.suspension import suspension_force, tyre_vertical_force
from abs_gym.physics.transient import N_TYRE_STATE, tyre_step
from abs_gym.sim.simulator import Simulator, resolve_controller

MODELS = TYRE_MODELS
# combined-slip MF evaluations per tyre and step (transient.py): stretched string 1 (forces at
# the new state); modified string 3 (sigma* at u1, at u1 + h and at v1 + h, shared terms) + 1
# + 1 at the new state; contact mass 3 (state + 2 neighbours) + 1 stage + 1 moment
N_MF_BEFORE = {"stretched_string": 1.0, "modified_string": 3.0, "contact_mass": 5.0}


def _states(model):
    sim = Simulator()
    res = sim.run("straight", model, "dry", keep_states=True)
    X = res.states
    t = X[:, S.S_T]
    X = X[(t > 1.0) & (np.hypot(X[:, S.S_U], X[:, S.S_V]) > 0.5)]
    abs_on, qa, _ = resolve_controller("bosch")
    rs = sim.row_settings(res.scenario, TyreModel.parse(model), res.surface, False)
    return sim, np.ascontiguousarray(X), rs, qa


@njit(cache=False)
def _t_step(X, rs, pv, p, q, qb, qa, qs, dt, reps):
    x = np.empty(X.shape[1])
    cmd = np.ones(4)
    road = np.zeros(R_HEADER)  # flat uniform road
    ws = work_array(p)
    acc = 0.0
    for _ in range(reps):
        for k in range(X.shape[0]):
            for m in range(X.shape[1]):
                x[m] = X[k, m]
            step_ws(x, rs, pv, p, q, qb, qa, road, qs, cmd, 100e5, 0.0, dt, False, ws)
            acc += x[S.S_U]
    return acc


@njit(cache=False)
def _t_copy(X, reps):
    x = np.empty(X.shape[1])
    acc = 0.0
    for _ in range(reps):
        for k in range(X.shape[0]):
            for m in range(X.shape[1]):
                x[m] = X[k, m]
            acc += x[S.S_U]
    return acc


@njit(cache=False)
def _tyre_inputs(x, i, side):
    uw = x[S.O_UW + i]
    auw = abs(uw)
    vw = side * math.tan(x[S.O_ALPHA + i]) * auw
    vsx = -x[S.O_KAPPA + i] * auw
    return uw, vw, vsx, x[S.O_FZ + i]


@njit(cache=False)
def _t_tyre(X, rs, p, q, model, dt, reps):
    s = np.empty(N_TYRE_STATE)
    acc = 0.0
    for _ in range(reps):
        for k in range(X.shape[0]):
            x = X[k]
            for i in range(4):
                base = S.S_TYRE + i * N_TYRE_STATE
                for m in range(N_TYRE_STATE):
                    s[m] = x[base + m]
                uw, vw, vsx, fz = _tyre_inputs(x, i, rs[S.RS_TYRE_SIDE + i])
                fx, fy, mz = tyre_step(
                    model, s, uw, vw, vsx, fz, 0.0, rs[S.RS_MUX + i], rs[S.RS_MUY + i], p, q, dt
                )
                acc += fx + fy + mz
    return acc


if HAS_LANES:

    @njit(cache=False)
    def _t_tyre_lanes(X, rs, p, q, model, dt, reps):
        """tyre_step x 4 as the step runs it: the four-tyre lanes where they cover the wheels
        (rolling, loaded), else the scalar tyre_step."""
        s = np.empty(N_TYRE_STATE)
        ws = work_array(p)
        cover = lanes_cover(model, p, q)
        acc = 0.0
        for _ in range(reps):
            for k in range(X.shape[0]):
                x = X[k]
                lanes = cover
                for i in range(4):
                    uw, vw, vsx, fz = _tyre_inputs(x, i, rs[S.RS_TYRE_SIDE + i])
                    ws[W_UW + i] = uw
                    ws[W_VW + i] = vw
                    ws[W_VSX + i] = vsx
                    ws[W_FZ + i] = fz
                    set_friction(ws, i, rs[S.RS_MUX + i], rs[S.RS_MUY + i])
                    if not lane_wheel(fz, uw, q[Q_V_LOW]):
                        lanes = False
                if lanes:
                    for i in range(4):
                        for m in range(N_TYRE_STATE):
                            ws[W_S + 4 * m + i] = x[S.S_TYRE + i * N_TYRE_STATE + m]
                    tyre_step4(model, ws, q, dt)
                    for i in range(4):
                        acc += ws[W_FX + i] + ws[W_FY + i] + ws[W_MZ + i]
                    continue
                for i in range(4):
                    base = S.S_TYRE + i * N_TYRE_STATE
                    for m in range(N_TYRE_STATE):
                        s[m] = x[base + m]
                    fx, fy, mz = tyre_step(
                        model, s, ws[W_UW + i], ws[W_VW + i], ws[W_VSX + i], ws[W_FZ + i], 0.0,
                        ws[W_MUX + i], ws[W_MUY + i], p, q, dt,
                    )  # fmt: skip
                    acc += fx + fy + mz
        return acc


@njit(cache=False)
def _t_mf_load(X, rs, p, reps):
    acc = 0.0
    for _ in range(reps):
        for k in range(X.shape[0]):
            x = X[k]
            for i in range(4):
                ld = mf_load_terms(p, x[S.O_FZ + i], 0.0, rs[S.RS_MUX + i], rs[S.RS_MUY + i])
                acc += ld.bx + ld.by
    return acc


@njit(cache=False)
def _t_mf_eval(X, rs, p, reps):
    acc = 0.0
    for _ in range(reps):
        for k in range(X.shape[0]):
            x = X[k]
            for i in range(4):
                ld = mf_load_terms(p, x[S.O_FZ + i], 0.0, rs[S.RS_MUX + i], rs[S.RS_MUY + i])
                fx, fy, mz = mf_forces_at(p, ld, x[S.O_KAPPA + i], x[S.O_ALPHA + i])
                acc += fx + fy + mz
    return acc


@njit(cache=False)
def _t_susp(X, pv, p, reps):
    acc = 0.0
    for _ in range(reps):
        for k in range(X.shape[0]):
            x = X[k]
            sph = math.sin(x[S.S_PHI])
            cph = math.cos(x[S.S_PHI])
            sth = math.sin(x[S.S_THETA])
            cth = math.cos(x[S.S_THETA])
            for i in range(4):
                base = PV_CORNER + i * PV_CORNER_STRIDE
                xc = pv[base + C_X]
                yc = pv[base + C_Y]
                zc = x[S.S_Z] - xc * sth + yc * cth * sph
                vxc = x[S.S_U] - x[S.S_R] * yc
                vyc = x[S.S_V] + x[S.S_R] * xc
                vzc = x[S.S_W] + x[S.S_P] * yc - x[S.S_Q] * xc
                dzc = -sth * vxc + cth * sph * vyc + cth * cph * vzc
                s = zc - x[S.S_ZU + i]
                sd = dzc - x[S.S_WU + i]
                j = i + 1 if (i % 2) == 0 else i - 1
                f_s = suspension_force(pv, i, s, sd) + pv[base + C_ARB] * (s - x[S.O_SUSP + j])
                fz = tyre_vertical_force(pv, i, x[S.S_ZU + i], x[S.S_WU + i])
                re = mf_effective_radius(p, fz)
                acc += f_s + fz + re
    return acc


@njit(cache=False)
def _t_brakes(X, qb, iw, dt, reps):
    ms = np.empty(MOD_N_STATE)
    acc = 0.0
    for _ in range(reps):
        for k in range(X.shape[0]):
            x = X[k]
            c = 1.0 if (k // 10) % 4 < 2 else (0.0 if (k // 10) % 4 == 2 else -1.0)
            for i in range(4):
                base = S.S_MOD + i * MOD_N_STATE
                for m in range(MOD_N_STATE):
                    ms[m] = x[base + m]
                pc = modulator_step(ms, qb, i, c, 0, 100e5, dt)
                tb = brake_torque(qb, i, pc)
                re = x[S.O_RE + i]
                om = x[S.S_OMEGA + i]
                fz = x[S.O_FZ + i]
                t_fric = tb + 0.01 * fz * re
                om_mid = wheel_spin_update(om, -x[S.O_FX + i] * re, t_fric, iw, 0.5 * dt)
                om_new = wheel_spin_update(om, -x[S.O_FX + i] * re, t_fric, iw, dt)
                acc += om_mid + om_new + pc
    return acc


@njit(cache=False)
def _t_abs(X, qa, period, reps):
    cs = np.empty(ABS_N_STATE)
    cmd = np.empty(4)
    acc = 0.0
    for _ in range(reps):
        for k in range(X.shape[0]):
            x = X[k]
            for m in range(ABS_N_STATE):
                cs[m] = x[S.S_ABS + m]
            bosch_step(cs, qa, period, x[S.S_OMEGA : S.S_OMEGA + 4], 100e5, cmd)
            acc += cmd[0]
    return acc


@njit(cache=False)
def _t_body(X, pv, reps):
    acc = 0.0
    for _ in range(reps):
        for k in range(X.shape[0]):
            x = X[k]
            phi = x[S.S_PHI]
            theta = x[S.S_THETA]
            sph = math.sin(phi)
            cph = math.cos(phi)
            sth = math.sin(theta)
            cth = math.cos(theta)
            Fx = Fy = Fz = Mx = My = Mz = 0.0
            for i in range(4):
                delta = x[S.O_DELTA + i] if i < 2 else 0.0
                uw, vw = sae_to_iso_velocity(x[S.S_U], x[S.S_V], delta)
                fxh, fyh, mzh = iso_to_sae_force(x[S.O_FX + i], x[S.O_FY + i], x[S.O_MZ + i], delta)
                fxb, fyb, fzb = level_to_body(sph, cph, sth, cth, fxh, fyh, 0.0)
                nxb, nyb, _ = level_to_body(sph, cph, sth, cth, 0.0, 0.0, -x[S.O_FZ + i])
                mxb, myb, mzb = level_to_body(sph, cph, sth, cth, 0.0, 0.0, mzh)
                Fx += fxb + nxb + uw
                Fy += fyb + nyb + vw
                Fz += fzb
                Mx += mxb
                My += myb
                Mz += mzb
            a = body_accelerations(
                pv,
                x[S.S_U],
                x[S.S_V],
                x[S.S_W],
                x[S.S_P],
                x[S.S_Q],
                x[S.S_R],
                phi,
                theta,
                Fx,
                Fy,
                Fz,
                Mx,
                My,
                Mz,
            )
            dphi, dtheta, dpsi = euler_rates(phi, theta, x[S.S_P], x[S.S_Q], x[S.S_R])
            dX, dY, dZ = global_velocity(phi, theta, x[S.S_PSI], x[S.S_U], x[S.S_V], x[S.S_W])
            acc += a[0] + a[5] + dphi + dtheta + dpsi + dX + dY + dZ + math.sqrt(dX * dX + dY * dY)
    return acc


@njit(cache=False)
def _t_book(X, st, sv, reps):
    acc = 0.0
    for _ in range(reps):
        for k in range(X.shape[0]):
            x = X[k]
            t = x[S.S_T]
            acc += interp_program(st, sv, t) + interp_program(st, sv, t + 0.1)
            acc += health_check(x)
            for i in range(4):
                auw = abs(x[S.O_UW + i])
                if auw > 1e-3:
                    acc += -x[S.O_KAPPA + i] / auw + math.atan(x[S.O_FY + i] / auw)
    return acc


def _best(f, args, n_states, repeats):
    f(*args[:-1], 1)  # compile
    best = float("inf")
    for _ in range(repeats):
        t0 = time.process_time()
        f(*args)
        best = min(best, time.process_time() - t0)
    return best / (n_states * args[-1]) * 1e6  # us per step


def profile(repeats: int = 5, reps: int = 20) -> dict:
    """``{model: {part: us of CPU time per physics step}}`` (module docstring)."""
    out = {}
    for model in MODELS:
        sim, X, rs, qa = _states(model)
        code = int(rs[S.RS_MODEL])
        n = X.shape[0]
        pv, p, q, qb = sim.pv, sim.p, sim.q, sim.qb
        st = np.array([0.0, 1.0, 2.0, 20.0])
        sv = np.array([0.0, 0.0, 0.1, 0.1])
        period = float(qa[QA_ECU_PERIOD])
        qs = SensorParams().pack() if SensorParams is not None else np.zeros(1)
        r = {}
        r["whole step"] = _best(_t_step, (X, rs, pv, p, q, qb, qa, qs, sim.dt, reps), n, repeats)
        r["whole step"] -= _best(_t_copy, (X, reps), n, repeats)
        t_tyre = _t_tyre_lanes if HAS_LANES else _t_tyre
        r["tyre_step x4"] = _best(t_tyre, (X, rs, p, q, code, sim.dt, reps), n, repeats)
        r["MF load terms x4"] = _best(_t_mf_load, (X, rs, p, reps), n, repeats)
        r["MF load + 1 evaluation x4"] = _best(_t_mf_eval, (X, rs, p, reps), n, repeats)
        r["suspension"] = _best(_t_susp, (X, pv, p, reps), n, repeats)
        r["brakes/modulator + wheel spin"] = _best(
            _t_brakes, (X, qb, float(pv[PV_IW]), sim.dt, reps), n, repeats
        )
        r["ABS (per step)"] = _best(_t_abs, (X, qa, period, reps), n, repeats) * sim.dt / period
        r["body"] = _best(_t_body, (X, pv, reps), n, repeats)
        r["bookkeeping"] = _best(_t_book, (X, st, sv, reps), n, repeats)
        out[model] = r
    return out


def profile_table(out: dict) -> str:
    """Markdown table of :func:`profile` output (or of ratios in the same layout)."""
    keys = list(next(iter(out.values())))
    lines = ["| part [us per step] | " + " | ".join(out) + " |", "|---|" + "---|" * len(out)]
    for k in keys:
        lines.append(f"| {k} | " + " | ".join(f"{out[m][k]:.3f}" for m in out) + " |")
    return "\n".join(lines)


def main(argv=None) -> None:
    """The worker side of ``--baseline`` (and a plain run): ``--json`` prints one JSON line."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--reps", type=int, default=20, help="passes over the states per timing")
    ap.add_argument("--json", action="store_true", help="print the profile as one JSON line")
    args = ap.parse_args(argv)
    out = profile(args.repeats, args.reps)
    print(json.dumps(out) if args.json else profile_table(out))


if __name__ == "__main__":
    main()
