"""Plots of the three open-loop manoeuvres of section 5 (no ABS) -> docs/figures/open_loop_*.png.

    python scripts/plot_manoeuvres.py [--out docs/figures] [--surface dry]

* ``open_loop_straight.png``: 70 km/h straight braking (120 bar from 1 s): vehicle and front
  wheel peripheral speeds, front longitudinal slip (kinematic and transient), caliper pressure,
  front F_x, per tyre model;
* ``open_loop_turn.png``: 70 km/h, 90 deg counter-clockwise hand wheel at 0.2 s, braking at
  1.2 s: path (X forward, Y right: a left turn goes to negative Y), yaw rate, wheel speeds,
  lateral forces;
* ``open_loop_step_pressure.png``: 34 km/h, pressure ramp from 0.5 s and steps with pulses
  from 1.5 s (Fig. 18): master pressure, front F_x per tyre model, front slip.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from abs_gym._png import save_png
from abs_gym.params.enums import TyreModel  # noqa: E402
from abs_gym.sim.api import simulate  # noqa: E402

COLORS = {"stretched_string": "tab:red", "modified_string": "tab:blue", "contact_mass": "tab:green"}


def _runs(scenario, surface):
    return {m.value: simulate(scenario, m, surface) for m in TyreModel}


def plot_straight(out: Path, surface: str) -> Path:
    runs = _runs("straight", surface)
    fig, ax = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for name, r in runs.items():
        tr, c = r.traces, COLORS[name]
        d = r.metrics["braking_distance_m"]
        ax[0, 0].plot(tr["t"], tr["wheel_speed"][:, 0], c, label=f"{name} FL ({d:.1f} m)")
        ax[0, 0].plot(tr["t"], tr["speed"], c, ls=":", lw=1)
        ax[0, 1].plot(tr["t"], tr["kappa"][:, 0], c, label=f"{name} kappa FL")
        ax[0, 1].plot(tr["t"], tr["kappa_t"][:, 0], c, ls="--", lw=1, label=f"{name} kappa' FL")
        ax[1, 0].plot(tr["t"], tr["p_caliper"][:, 0] / 1e5, c, label=f"{name} FL")
        ax[1, 0].plot(tr["t"], tr["p_caliper"][:, 2] / 1e5, c, ls="--", lw=1, label=f"{name} RL")
        ax[1, 1].plot(tr["t"], tr["fx"][:, 0], c, label=f"{name} FL")
        ax[1, 1].plot(tr["t"], tr["fx"][:, 2], c, ls="--", lw=1, label=f"{name} RL")
    ax[0, 0].set_ylabel("speed [m/s] (dotted: vehicle)")
    ax[0, 1].set_ylabel("longitudinal slip [-]")
    ax[1, 0].set_ylabel("caliper pressure [bar]")
    ax[1, 1].set_ylabel("F_x [N]")
    for a in ax.flat:
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    for a in ax[1]:
        a.set_xlabel("t [s]")
    fig.suptitle(f"Open-loop straight-line braking, 70 km/h, {surface} (no ABS, 120 bar at 1 s)")
    fig.tight_layout()
    p = out / "open_loop_straight.png"
    save_png(fig, p, 110)
    plt.close(fig)
    return p


def plot_turn(out: Path, surface: str) -> Path:
    runs = _runs("turn", surface)
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    for name, r in runs.items():
        tr, c = r.traces, COLORS[name]
        d = r.metrics["braking_distance_m"]
        ax[0, 0].plot(tr["X"], tr["Y"], c, label=f"{name} ({d:.1f} m)")
        ax[0, 1].plot(tr["t"], tr["r"], c, label=name)
        for w, ls in ((0, "-"), (1, "--")):
            ax[1, 0].plot(
                tr["t"],
                tr["wheel_speed"][:, w],
                c,
                ls=ls,
                lw=1,
                label=f"{name} {'FL' if w == 0 else 'FR'}",
            )
            ax[1, 1].plot(
                tr["t"], tr["fy"][:, w], c, ls=ls, lw=1, label=f"{name} {'FL' if w == 0 else 'FR'}"
            )
        ax[1, 0].plot(tr["t"], tr["speed"], c, ls=":", lw=1)
    ax[0, 0].set_xlabel("X [m]")
    ax[0, 0].set_ylabel("Y [m] (right positive)")
    ax[0, 0].invert_yaxis()
    ax[0, 0].set_aspect("equal", adjustable="datalim")
    ax[0, 1].set_ylabel("yaw rate r [rad/s] (SAE)")
    ax[1, 0].set_ylabel("wheel speed [m/s] (dotted: vehicle)")
    ax[1, 1].set_ylabel("F_y (ISO-W, left +) [N]")
    for a in (ax[0, 1], ax[1, 0], ax[1, 1]):
        a.set_xlabel("t [s]")
    for a in ax.flat:
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle(f"Open-loop braking in a turn, 70 km/h, 90 deg CCW hand wheel, {surface}")
    fig.tight_layout()
    p = out / "open_loop_turn.png"
    save_png(fig, p, 110)
    plt.close(fig)
    return p


def plot_step(out: Path, surface: str) -> Path:
    runs = _runs("step_pressure", surface)
    fig, ax = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    first = next(iter(runs.values())).traces
    ax[0].plot(first["t"], first["p_master"] / 1e5, "k", label="master cylinder")
    ax[0].set_ylabel("master pressure [bar]")
    for name, r in runs.items():
        tr, c = r.traces, COLORS[name]
        ax[1].plot(tr["t"], tr["fx"][:, 0], c, lw=1, label=f"{name} FL")
        ax[2].plot(tr["t"], tr["kappa"][:, 0], c, lw=1, label=f"{name} FL")
    ax[1].set_ylabel("F_x FL [N]")
    ax[2].set_ylabel("slip FL [-]")
    ax[2].set_ylim(-0.3, 0.3)
    ax[2].set_xlabel("t [s]")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(f"Open-loop step brake pressure with pulses, 34 km/h, {surface} (Fig. 18 set-up)")
    fig.tight_layout()
    p = out / "open_loop_step_pressure.png"
    save_png(fig, p, 110)
    plt.close(fig)
    return p


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/figures")
    ap.add_argument("--surface", default="dry")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for f in (plot_straight, plot_turn, plot_step):
        print(f(out, args.surface))


if __name__ == "__main__":
    main()
