"""Bit-identity guard for performance work on the tyre kernels.

    python scripts/perf_golden.py record GOLDEN.npz   # outputs of the current code
    python scripts/perf_golden.py compare GOLDEN.npz  # fails (exit 1) on ANY difference

Covers: ``tyre_step`` (single steps and 5-step chains), ``tyre_rhs``, ``tyre_init`` and
``transient_slips`` of the three models on random states and inputs (speeds 0..40 m/s with 0 and
0.1, negative, slips up to +-1, loads 0..12 kN and <= 0, mu 0.2..1.2, camber, dt 0.5 and 1 ms);
every public ``mf_*`` kernel on random inputs for the PAC2002 sample and two variants of it (MF 6.1
equations, no PTX/PTY); full ``abs_gym.simulate`` traces for straight / turn / step_pressure x 3
tyre models x dry / snow x controller None / "bosch". Arrays are compared with
``np.array_equal`` (NaN-aware) and, in addition, byte for byte (so that -0.0 vs 0.0 shows up).

Delete stale numba caches before a comparison: ``cache=True`` does not notice changes of kernels
imported from other modules.
"""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np

from abs_gym import simulate
from abs_gym.params.transient import default_transient
from abs_gym.params.tyre import default_tyre
from abs_gym.physics import magic_formula as mf
from abs_gym.physics import transient as tr
from abs_gym.physics.tyre_layout import I_FNOMIN, I_FORMAT, I_HAS_PT

N_TYRE = 2000
N_MF = 20000
WATCHED = "abs_gym configs"  # git paths whose last commit is stored with the golden outputs


def _params():
    tyre = default_tyre()
    p = np.ascontiguousarray(tyre.pack(), dtype=np.float64)
    q = np.ascontiguousarray(default_transient().pack(tyre), dtype=np.float64)
    p61 = p.copy()
    p61[I_FORMAT] = 1.0
    pnopt = p.copy()
    pnopt[I_HAS_PT] = 0.0
    return {"pac": p, "mf61": p61, "nopt": pnopt}, q


def _tyre_inputs(rng, n):
    uw = rng.uniform(0.0, 40.0, n)
    uw[: n // 20] = 0.0
    uw[n // 20 : n // 10] = 0.1
    uw[n // 10 : n // 8] *= -1.0
    uw[n // 8 : n // 6] = rng.uniform(0.0, 3.0, n // 6 - n // 8)  # below v_low
    kap = rng.uniform(-1.0, 1.0, n)
    kap[::7] = rng.uniform(-0.05, 0.05, kap[::7].shape)
    alp = rng.uniform(-0.3, 0.3, n)
    vsx = -kap * np.abs(uw)
    vsx[: n // 20] = rng.uniform(-3.0, 3.0, n // 20)  # slipping at standstill
    vw = np.tan(alp) * np.abs(uw)
    vw[: n // 40] = rng.uniform(-0.5, 0.5, n // 40)
    fz = rng.uniform(0.0, 12000.0, n)
    fz[::50] = 0.0
    fz[1::50] = -10.0
    fz[2::50] = 1.0
    gamma = rng.uniform(-0.05, 0.05, n)
    gamma[::3] = 0.0
    mux = rng.uniform(0.2, 1.2, n)
    muy = rng.uniform(0.2, 1.2, n)
    dt = np.where(rng.uniform(size=n) < 0.5, 0.5e-3, 1.0e-3)
    return uw, vw, vsx, fz, gamma, mux, muy, dt


def _tyre_states(rng, model, n):
    s = np.zeros((n, tr.N_TYRE_STATE))
    if model == 2:
        s[:, 0] = rng.normal(0.0, 0.01, n)
        s[:, 1] = rng.normal(0.0, 0.01, n)
        s[:, 2] = rng.normal(0.0, 3.0, n)
        s[:, 3] = rng.normal(0.0, 1.0, n)
        s[:, 4] = rng.uniform(-1.0, 1.0, n)
        s[:, 5] = rng.uniform(-0.4, 0.4, n)
    else:
        s[:, 0] = rng.normal(0.0, 0.05, n)
        s[:, 1] = rng.normal(0.0, 0.05, n)
    s[::25] = 0.0
    return s


def _record_tyre(out, ps, q):
    rng = np.random.default_rng(12345)
    for pname, p in ps.items():
        for model in range(3):
            key = f"{pname}_m{model}"
            uw, vw, vsx, fz, gamma, mux, muy, dt = _tyre_inputs(rng, N_TYRE)
            s0 = _tyre_states(rng, model, N_TYRE)
            step_f = np.empty((N_TYRE, 3))
            step_s = np.empty_like(s0)
            chain_f = np.empty((N_TYRE, 5, 3))
            chain_s = np.empty((N_TYRE, 5, tr.N_TYRE_STATE))
            rhs_f = np.empty((N_TYRE, 3))
            rhs_d = np.empty_like(s0)
            slips = np.empty((N_TYRE, 2))
            init_s = np.empty_like(s0)
            ds = np.empty(tr.N_TYRE_STATE)
            for i in range(N_TYRE):
                a = (uw[i], vw[i], vsx[i], fz[i], gamma[i], mux[i], muy[i], p, q)
                s = s0[i].copy()
                rhs_f[i] = tr.tyre_rhs(model, s, *a, ds)
                rhs_d[i] = ds
                slips[i] = tr.transient_slips(model, s, *a)
                step_f[i] = tr.tyre_step(model, s, *a, dt[i])
                step_s[i] = s
                s = s0[i].copy()
                for k in range(5):
                    chain_f[i, k] = tr.tyre_step(model, s, *a, dt[i])
                    chain_s[i, k] = s
                s = np.full(tr.N_TYRE_STATE, np.nan)
                tr.tyre_init(model, s, *a)
                init_s[i] = s
            for name, arr in (
                ("step_f", step_f),
                ("step_s", step_s),
                ("chain_f", chain_f),
                ("chain_s", chain_s),
                ("rhs_f", rhs_f),
                ("rhs_d", rhs_d),
                ("slips", slips),
                ("init_s", init_s),
            ):
                out[f"tyre/{key}/{name}"] = arr


def _record_mf(out, ps, q):
    rng = np.random.default_rng(54321)
    n = N_MF
    for pname, p in ps.items():
        fz = rng.uniform(0.0, 12000.0, n)
        fz[::100] = 0.0
        fz[1::100] = -5.0
        fz[2::100] = 30.0
        fz[3::100] = 20000.0
        kap = rng.uniform(-1.2, 1.2, n)
        kap[::5] = 0.0
        alp = rng.uniform(-0.6, 0.6, n)
        alp[1::5] = 0.0
        gam = rng.uniform(-0.1, 0.1, n)
        gam[::2] = 0.0
        mux = rng.uniform(0.2, 1.2, n)
        muy = rng.uniform(0.2, 1.2, n)
        forces = np.empty((n, 3))
        misc = np.empty((n, 7))
        for i in range(n):
            forces[i] = mf.mf_forces(p, fz[i], kap[i], alp[i], gam[i], mux[i], muy[i])
            sk, sa = mf.mf_relaxation_lengths(p, fz[i], gam[i])
            misc[i] = (
                mf.mf_slip_stiffness(p, fz[i]),
                mf.mf_cornering_stiffness(p, fz[i], gam[i]),
                sk,
                sa,
                mf.mf_effective_radius(p, fz[i]),
                tr.contact_half_length(p, q, fz[i]),
                0.0,
            )
        peak = np.array([mf.mf_peak_friction(p, f, 1.0, 0.8) for f in (0.0, 800.0, 4000.0, 9000.0)])
        const = np.array(
            [
                *mf.mf_carcass_stiffness(p, p[I_FNOMIN]),
                mf.mf_vertical_stiffness(p),
                mf.mf_unloaded_radius(p),
            ]
        )
        out[f"mf/{pname}/forces"] = forces
        out[f"mf/{pname}/misc"] = misc
        out[f"mf/{pname}/peak"] = peak
        out[f"mf/{pname}/const"] = const


def _record_sim(out):
    for scen in ("straight", "turn", "step_pressure"):
        for model in ("stretched_string", "modified_string", "contact_mass"):
            for surf in ("dry", "snow"):
                for ctrl in (None, "bosch"):
                    r = simulate(scen, model, surf, ctrl)
                    key = f"sim/{scen}/{model}/{surf}/{ctrl}"
                    for name, arr in r.traces.items():
                        out[f"{key}/{name}"] = np.asarray(arr)
                    out[f"{key}/metrics"] = np.array(
                        [float(v) for _, v in sorted(r.metrics.items())]
                    )


def collect() -> dict:
    ps, q = _params()
    out: dict = {}
    t0 = time.perf_counter()
    _record_tyre(out, ps, q)
    _record_mf(out, ps, q)
    t1 = time.perf_counter()
    _record_sim(out)
    t2 = time.perf_counter()
    print(f"kernels {t1 - t0:.1f} s, simulations {t2 - t1:.1f} s, {len(out)} arrays")
    return out


def _git_rev() -> str:
    cmd = ["git", "log", "-1", "--format=%H", "--", *WATCHED.split()]
    return subprocess.run(cmd, capture_output=True, text=True).stdout.strip()


def main(argv: list[str]) -> int:
    if len(argv) != 2 or argv[0] not in ("record", "compare"):
        print(__doc__)
        return 2
    mode, path = argv
    out = collect()
    if mode == "record":
        np.savez_compressed(path, **out)
        print(f"recorded {len(out)} arrays to {path}")
        return 0
    gold = np.load(path)
    bad = []
    missing = sorted(set(gold.files) ^ set(out))
    for k in gold.files:
        if k not in out:
            continue
        a, b = gold[k], out[k]
        same = a.shape == b.shape and a.dtype == b.dtype
        same = same and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
        same = same and a.tobytes() == b.tobytes()
        if not same:
            bad.append(k)
    for k in bad[:40]:
        a, b = gold[k], out[k]
        if a.shape == b.shape and a.dtype.kind == "f":
            d = np.nanmax(np.abs(a - b)) if a.size else 0.0
            print(f"DIFF {k}: max |diff| {d:.3e}, {np.sum(a != b)} of {a.size} differ")
        else:
            print(f"DIFF {k}: shape {a.shape} vs {b.shape}")
    if missing:
        print(f"keys present in only one side: {missing[:10]}")
    if bad or missing:
        print(f"FAIL: {len(bad)} of {len(gold.files)} arrays differ")
        return 1
    print(f"OK: all {len(gold.files)} arrays bit-identical")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
