"""Diagnostics for the ABS calibration: one closed-loop run with the controller state traced.

``run(scenario, model, surface, ctrl=None, abs_on=True, dt=1e-3, **scen_kw)`` -> (traces,
metrics), the traces of ``Simulator.run`` plus the ABS controller's phases (n, 3), filtered
wheel accelerations (n, 5), speed estimate (n,) and cycle counts (n, 3), read from the recorded
states (``Simulator.run(..., keep_states=True)``).
"""

from __future__ import annotations

import sys

import numpy as np

from abs_gym.params.enums import TYRE_MODELS
from abs_gym.physics import abs_bosch as K
from abs_gym.physics import state as S
from abs_gym.sim.controllers import BoschAbs
from abs_gym.sim.scenarios import get_scenario
from abs_gym.sim.simulator import Simulator

_SIMS: dict = {}


def run(scenario, model, surface, ctrl=None, abs_on=True, dt=1e-3, **scen_kw):
    sim = _SIMS.get(dt)
    if sim is None:
        sim = _SIMS[dt] = Simulator(dt=dt)
    scen = get_scenario(scenario, **scen_kw)
    ctrl = ctrl if ctrl is not None else BoschAbs()
    r = sim.run(scen, model, surface, ctrl if abs_on else None, keep_states=True)
    tr, m, rec = r.traces, r.metrics, r.states
    a = rec[:, S.S_ABS : S.S_ABS + K.ABS_N_STATE]
    tr["phase"] = np.stack([a[:, K.CS_CH + c * K.CH_N + K.CH_PHASE] for c in range(3)], axis=1)
    tr["abs_alpha"] = np.concatenate(
        [a[:, K.CS_ALPHA : K.CS_ALPHA + 4], a[:, K.CS_ALPHA_SL : K.CS_ALPHA_SL + 1]], axis=1
    )
    tr["vveh"] = a[:, K.CS_VVEH]
    tr["cycles"] = np.stack([a[:, K.CS_CH + c * K.CH_N + K.CH_CYCLES] for c in range(3)], axis=1)
    return tr, m


def summary(tr, m, t_brake):
    ib = np.searchsorted(tr["t"], t_brake)
    kap = tr["kappa"][ib:]
    sp = tr["speed"][ib:]
    locked = (kap < -0.9) & (sp[:, None] > 3.0)
    low = sp < 5.0
    pos = [(np.diff(np.sign(kap[low, w])) != 0).sum() for w in range(4)]
    return (
        f"dist {m['braking_distance_m']:.2f} t {m['stopping_time_s']:.2f} "
        f"latdev {m['max_lateral_deviation_m']:.2f} lock_s {locked.sum(0) * 1e-3} "
        f"cyc {tr['cycles'][-1]} slipsign<5 {pos} "
        f"F {[round(m[f'avg_brake_force_{w}_N']) for w in ('FL', 'FR', 'RL', 'RR')]}"
    )


if __name__ == "__main__":
    scen = sys.argv[1] if len(sys.argv) > 1 else "straight"
    for model in TYRE_MODELS:
        for surf in ("dry", "wet", "snow"):
            tr, m = run(scen, model, surf)
            print(model, surf, summary(tr, m, get_scenario(scen).t_brake), flush=True)


def plot(tr, path, wheels=(0, 2), t0=None, t1=None, title=""):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = tr["t"]
    sel = np.ones_like(t, dtype=bool)
    if t0 is not None:
        sel &= t >= t0
    if t1 is not None:
        sel &= t <= t1
    fig, ax = plt.subplots(6, 1, figsize=(12, 14), sharex=True)
    for w in wheels:
        ax[0].plot(t[sel], tr["wheel_speed"][sel, w], label=f"wheel {w}")
        ax[0].plot(t[sel], tr["uw"][sel, w], "--", label=f"uw {w}")
        ax[1].plot(t[sel], tr["kappa"][sel, w], label=f"kappa {w}")
        ax[1].plot(t[sel], tr["kappa_t"][sel, w], ":", label=f"kappa_t {w}")
        ax[2].plot(t[sel], tr["p_caliper"][sel, w] / 1e5, label=f"p {w}")
        ax[3].plot(t[sel], -tr["fx"][sel, w], label=f"-fx {w}")
        ax[3].plot(t[sel], tr["fz"][sel, w], "--", label=f"fz {w}")
        ch = min(w, 2)
        ax[4].plot(t[sel], tr["phase"][sel, ch], label=f"phase ch{ch}")
        ax[5].plot(t[sel], tr["abs_alpha"][sel, w if w < 2 else 4], label=f"alpha {w}")
    ax[0].plot(t[sel], tr["vveh"][sel], "k:", label="vveh")
    ax[2].plot(t[sel], tr["p_master"][sel] / 1e5, "k:", label="pm")
    ax[1].set_ylim(-0.6, 0.2)
    for a in ax:
        a.legend(fontsize=7, loc="upper right")
        a.grid(alpha=0.3)
    ax[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=70)
    plt.close(fig)
