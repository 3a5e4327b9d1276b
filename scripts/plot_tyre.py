"""Plots of the tyre layer for the README.

Writes (relative to the repository root, or ``--out``):

* ``docs/figures/tyre_curves.png``: steady-state Fx-kappa and Fy-alpha curves of the default tyre
  at Fz = FNOMIN on the three surfaces of the paper's Table 1 (dry/wet/snow, friction scaled with
  ``friction_scale``);
* ``docs/figures/tyre_step_responses.png``: step responses of the three transient tyre models on
  the single-wheel rig at 70 km/h (slip steps, a slip-angle step and a brake-torque step on a free
  wheel).

Usage: ``python scripts/plot_tyre.py [--out DIR]``
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from abs_gym._png import save_png
from abs_gym.params.enums import TYRE_MODELS
from abs_gym.params.surface import (  # noqa: E402
    DEFAULT_FRICTION_SCALING,
    friction_scale,
    load_surface,
    packed_for_scaling,
)
from abs_gym.params.tir import default_tyre  # noqa: E402
from abs_gym.physics.magic_formula import mf_forces  # noqa: E402
from abs_gym.tyre.rig import run_rig  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
MODELS = TYRE_MODELS
LABELS = {"stretched_string": "stretched string", "modified_string": "modified string",
          "contact_mass": "contact mass"}  # fmt: skip
U70 = 70.0 / 3.6


def plot_curves(path: Path) -> None:
    tp = default_tyre()
    p = packed_for_scaling(tp.pack(), DEFAULT_FRICTION_SCALING)
    fz = tp.fnomin
    kappa = np.linspace(-1.0, 1.0, 401)
    alpha = np.radians(np.linspace(-20.0, 20.0, 401))
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for name, color in (("dry", "C0"), ("wet", "C1"), ("snow", "C2")):
        surf = load_surface(name)
        mux, muy = friction_scale(tp, surf, None, DEFAULT_FRICTION_SCALING)
        fx = [mf_forces(p, fz, k, 0.0, 0.0, mux, muy)[0] for k in kappa]
        fy = [mf_forces(p, fz, 0.0, a, 0.0, mux, muy)[1] for a in alpha]
        lab = f"{name} (mu = {surf.mu:g})"
        ax[0].plot(kappa, np.array(fx) / 1e3, color, label=lab)
        ax[1].plot(np.degrees(alpha), np.array(fy) / 1e3, color, label=lab)
    ax[0].set(xlabel="longitudinal slip kappa [-]", ylabel="Fx [kN]",
              title=f"Fx(kappa), alpha = 0, Fz = {fz:.0f} N")  # fmt: skip
    ax[1].set(xlabel="slip angle alpha [deg]", ylabel="Fy [kN]",
              title=f"Fy(alpha), kappa = 0, Fz = {fz:.0f} N (ISO-W)")  # fmt: skip
    for a in ax:
        a.grid(alpha=0.3)
        a.axhline(0, color="k", lw=0.5)
        a.axvline(0, color="k", lw=0.5)
        a.legend()
    fig.suptitle(f"Steady-state Magic Formula, {tp.name} (surfaces: friction scaling "
                 f"'{DEFAULT_FRICTION_SCALING}')")  # fmt: skip
    fig.tight_layout()
    save_png(fig, path, 110)
    plt.close(fig)


def plot_steps(path: Path) -> None:
    fz = 4000.0
    t0 = 0.02
    fig, ax = plt.subplots(2, 2, figsize=(11, 7.5))
    cases = [
        (ax[0, 0], "kappa step 0 -> -0.05 (linear range)", dict(kappa=lambda t: np.where(t >= t0, -0.05, 0.0)), "fx", 0.15),
        (ax[0, 1], "kappa step 0 -> -0.5 (beyond the peak)", dict(kappa=lambda t: np.where(t >= t0, -0.5, 0.0)), "fx", 0.15),
        (ax[1, 0], "slip-angle step 0 -> 3 deg, kappa = 0", dict(kappa=0.0, vw=lambda t: np.where(t >= t0, U70 * math.tan(math.radians(3)), 0.0)), "fy", 0.15),
        (ax[1, 1], "brake-torque step 0 -> 800 N m (free wheel, 1.7 kg m^2)", dict(brake_torque=lambda t: np.where(t >= t0, 800.0, 0.0)), "fx", 0.3),
    ]  # fmt: skip
    for a, title, kw, comp, t_end in cases:
        for i, model in enumerate(MODELS):
            res = run_rig(model, t_end, 1e-4, uw=U70, fz=fz, **kw)
            a.plot(res.t * 1e3, getattr(res, comp) / 1e3, f"C{i}", label=LABELS[model])
        a.plot(res.t * 1e3, getattr(res, comp + "_steady") / 1e3, "k--", lw=1,
               label="steady state at the kinematic slip")  # fmt: skip
        a.set(title=title, xlabel="t [ms]", ylabel=f"{'Fx' if comp == 'fx' else 'Fy'} [kN]")
        a.grid(alpha=0.3)
    ax[0, 0].legend(fontsize=8)
    fig.suptitle(f"Transient tyre models on the rig: U_w = 70 km/h, Fz = {fz:.0f} N, dt = 0.1 ms")
    fig.tight_layout()
    save_png(fig, path, 110)
    plt.close(fig)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "figures")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    plot_curves(args.out / "tyre_curves.png")
    plot_steps(args.out / "tyre_step_responses.png")
    print(f"wrote {args.out / 'tyre_curves.png'} and {args.out / 'tyre_step_responses.png'}")


if __name__ == "__main__":
    main()
