"""Where the Bosch ABS runs on the tyre curve, and why it releases (docs/paper.md, 'Experiments').

python -m studies.abs_slip_diag sigma     # slip and sigma*/sigma0 of the string models per speed band
python -m studies.abs_slip_diag phases    # FL phase shares, what triggers each release, ECU speed error
python -m studies.abs_slip_diag curve     # peak slip and F/F_peak at 0.1/0.2/0.3/locked, per surface

``sigma``: front-left wheel, straight and turn, dry/wet/snow, speed bands 12-20, 5-12, 2-5 m/s
(from 0.2 s after the brake application): kinematic slip (median, 10/90 % quantiles), transient
slip kappa' (median), sigma_kappa0(Fz) of eq (9) and, for the modified string, sigma*/sigma0 of
eq (17) at the recorded kappa' (inverting kappa'(x) = x sigma0/sigma*(x), x = u1/sigma0, on the
Magic Formula at the band's mean load), and the lag sigma/V at the band's mid speed.
``phases``: a release (entry into phase 3) counts as '-a' when the filtered wheel acceleration was
below -a within the 3 ms before it (phase 7 -> 3) or it came from phase 2, else as 'guard'
(the slip guard of configs/abs/bosch.yaml, phases 4-7).
"""

from __future__ import annotations

import sys

import numpy as np

from abs_gym.params.enums import TYRE_MODELS
from abs_gym.params.transient import default_transient  # noqa: E402
from abs_gym.physics.magic_formula import (  # noqa: E402
    mf_fx_fy,
    mf_relaxation_lengths,
    mf_slip_stiffness,
)
from abs_gym.sim.controllers import BoschAbs  # noqa: E402
from abs_gym.sim.scenarios import get_scenario  # noqa: E402
from abs_gym.sim.simulator import Simulator, resolve_surface  # noqa: E402
from studies import abs_diag as D  # noqa: E402

SURF = ("dry", "wet", "snow")


def _ratio_table(p, fz, mux, eps):
    xs = np.linspace(-1.5, 0.3, 20001)
    c = abs(mf_slip_stiffness(p, fz))
    f = np.array([mf_fx_fy(p, fz, x, 0.0, 0.0, mux, mux)[0] for x in xs])
    r = (np.abs(f) + c * eps) / (c * (np.abs(xs) + eps))  # eq (17) / sigma0
    kq = xs / r
    o = np.argsort(kq)
    return kq[o], r[o]


def sigma():
    sim = Simulator()
    ctrl = BoschAbs()
    p = sim.p
    eps = default_transient().eps_f
    for sc in ("straight", "turn"):
        for su in SURF:
            mx, _ = sim.friction(resolve_surface(su))
            for mo in ("stretched_string", "modified_string"):
                r = sim.run(sc, mo, su, ctrl)
                tr = r.traces
                t = tr["t"]
                for lo, hi in ((12, 20), (5, 12), (2, 5)):
                    sel = (t > r.scenario.t_brake + 0.2) & (tr["speed"] > lo) & (tr["speed"] < hi)
                    kt = tr["kappa_t"][sel, 0]
                    k = tr["kappa"][sel, 0]
                    fz = tr["fz"][sel, 0]
                    if mo == "modified_string":
                        kq, rq = _ratio_table(p, float(np.mean(fz)), mx[0], eps)
                        rr = np.interp(kt, kq, rq)
                    else:
                        rr = np.ones_like(kt)
                    s0 = np.mean([mf_relaxation_lengths(p, float(f), 0.0)[0] for f in fz[::20]])
                    print(
                        f"{sc:8s} {su:4s} {mo:16s} v {lo:2d}-{hi:2d} m/s: kappa med "
                        f"{np.median(k):+.3f} p10 {np.percentile(k, 10):+.3f} p90 "
                        f"{np.percentile(k, 90):+.3f}; kappa' med {np.median(kt):+.3f}; sigma0 "
                        f"{s0:.3f} m; sigma*/sigma0 med {np.median(rr):.2f} p10 "
                        f"{np.percentile(rr, 10):.2f} p90 {np.percentile(rr, 90):.2f}; lag "
                        f"{np.median(rr) * s0 / ((lo + hi) / 2) * 1000:.0f} ms",
                        flush=True,
                    )


def phases():
    decel_a = BoschAbs().params.decel_a
    tb = get_scenario("straight").t_brake
    for mo in TYRE_MODELS:
        for su in SURF:
            tr, m = D.run("straight", mo, su)
            t = tr["t"]
            sel = (t > tb) & (tr["speed"] > 2.0)
            ph = tr["phase"][:, 0]
            al = tr["abs_alpha"][:, 0]
            k = tr["kappa"][:, 0]
            share = {int(q): float(np.mean(ph[sel] == q)) for q in np.unique(ph[sel])}
            idx = np.nonzero(sel[1:] & (ph[1:] == 3) & (ph[:-1] != 3))[0] + 1
            by_a = [i for i in idx if al[i - 3 : i + 1].min() <= -decel_a or ph[i - 1] in (1, 2)]
            by_g = [i for i in idx if i not in by_a]
            pc = tr["p_caliper"][:, 0] / 1e5
            drops = []
            for i in idx:
                j = i
                while j < len(ph) - 1 and ph[j] == 3:
                    j += 1
                drops.append(pc[i] - pc[j])
            ka = np.mean(-k[by_a]) if by_a else float("nan")
            kg = np.mean(-k[by_g]) if by_g else float("nan")
            print(
                f"{mo:16s} {su:4s} {m['braking_distance_m']:6.2f} m; FL phase shares "
                + " ".join(f"{q}:{f:.2f}" for q, f in share.items())
                + f" | releases {len(idx)}: {len(by_a)} by -a/phase 2 (|kappa| {ka:.3f}), "
                f"{len(by_g)} by the guard (|kappa| {kg:.3f}); mean drop {np.mean(drops):.1f} bar"
                f" (mean pressure {np.mean(pc[sel]):.1f} bar); ECU speed - true "
                f"{np.mean(tr['vveh'][sel] - tr['speed'][sel]):+.2f} m/s",
                flush=True,
            )


def curve():
    sim = Simulator()
    p = sim.p
    fz = float(sim.vehicle.static_wheel_loads[0])
    ks = np.linspace(0.0, -1.0, 1001)
    for su in SURF:
        mx, _ = sim.friction(resolve_surface(su))
        f = np.array([-mf_fx_fy(p, fz, k, 0.0, 0.0, mx[0], mx[0])[0] for k in ks])
        ip = int(np.argmax(f))
        print(
            f"{su:4s} front static load {fz:.0f} N: peak slip {ks[ip]:.3f}, peak mu "
            f"{f[ip] / fz:.3f}; F/F_peak at kappa -0.1 {f[100] / f[ip]:.3f}, -0.2 "
            f"{f[200] / f[ip]:.3f}, -0.3 {f[300] / f[ip]:.3f}, locked {f[-1] / f[ip]:.3f}"
        )


if __name__ == "__main__":
    {"sigma": sigma, "phases": phases, "curve": curve}[
        sys.argv[1] if len(sys.argv) > 1 else "sigma"
    ]()
