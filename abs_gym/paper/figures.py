"""The study's figures (paper Figs 5-18 style), written with matplotlib's Agg backend."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from abs_gym._png import save_png
from abs_gym.paper.reference import MODEL_LABEL, MODELS, SURFACES, WHEELS


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _after(res, pad=0.2):
    t = res.traces["t"]
    return t >= res.scenario.t_brake - pad


def fig_straight(study: dict, surface: str, path: Path) -> None:
    """Figs 5-10: front wheel of each model: speeds, slip, pressure, longitudinal force."""
    plt = _plt()
    fig, ax = plt.subplots(4, 3, figsize=(12, 9), sharex="col")
    for j, mo in enumerate(MODELS):
        r = study["runs"][("straight", mo, surface, True)]
        tr = r.traces
        s = _after(r)
        t = tr["t"][s]
        ax[0, j].plot(t, tr["wheel_speed"][s, 0], lw=0.8, label="wheel (FL)")
        ax[0, j].plot(t, tr["uw"][s, 0], "k--", lw=0.8, label="vehicle at wheel")
        ax[1, j].plot(t, tr["kappa"][s, 0], lw=0.8)
        ax[2, j].plot(t, tr["p_caliper"][s, 0] / 1e5, lw=0.8, label="FL")
        ax[2, j].plot(t, tr["p_caliper"][s, 2] / 1e5, lw=0.8, label="rear")
        ax[3, j].plot(t, tr["fx"][s, 0], lw=0.8)
        ax[0, j].set_title(f"{MODEL_LABEL[mo]}: {r.metrics['braking_distance_m']:.1f} m")
        ax[1, j].set_ylim(-0.6, 0.3)
        ax[3, j].set_xlabel("t [s]")
    ax[0, 0].set_ylabel("speed [m/s]")
    ax[1, 0].set_ylabel("slip kappa [-]")
    ax[2, 0].set_ylabel("pressure [bar]")
    ax[3, 0].set_ylabel("Fx FL [N]")
    ax[0, 0].legend(fontsize=7)
    ax[2, 0].legend(fontsize=7)
    for a in ax.flat:
        a.grid(alpha=0.3)
    fig.suptitle(f"Straight-line ABS braking from 70 km/h, {surface} (paper Figs 5-10 style)")
    fig.tight_layout()
    save_png(fig, path, 60)
    plt.close(fig)


def fig_turn(study: dict, model: str, surface: str, path: Path) -> None:
    """Figs 11-16: four wheels in the turn: speed, slip, pressure, Fx, lateral slip, Fy."""
    plt = _plt()
    r = study["runs"][("turn", model, surface, True)]
    tr = r.traces
    s = _after(r)
    t = tr["t"][s]
    fig, ax = plt.subplots(3, 2, figsize=(12, 9), sharex=True)
    for w, name in enumerate(WHEELS):
        ax[0, 0].plot(t, tr["wheel_speed"][s, w], lw=0.7, label=name)
        ax[1, 0].plot(t, tr["kappa"][s, w], lw=0.7, label=name)
        ax[2, 0].plot(t, tr["fx"][s, w], lw=0.7, label=name)
        ax[1, 1].plot(t, np.degrees(tr["alpha"][s, w]), lw=0.7, label=name)
        ax[2, 1].plot(t, tr["fy"][s, w], lw=0.7, label=name)
        if w < 3:
            ax[0, 1].plot(t, tr["p_caliper"][s, w] / 1e5, lw=0.7, label=name if w < 2 else "rear")
    ax[0, 0].plot(t, tr["speed"][s], "k--", lw=0.8, label="vehicle")
    ax[0, 1].plot(t, tr["p_master"][s] / 1e5, "k:", lw=0.8, label="master")
    ax[0, 0].set_ylabel("speed [m/s]")
    ax[1, 0].set_ylabel("slip kappa [-]")
    ax[1, 0].set_ylim(-0.6, 0.3)
    ax[2, 0].set_ylabel("Fx (ISO-W) [N]")
    ax[0, 1].set_ylabel("pressure [bar]")
    ax[1, 1].set_ylabel("slip angle [deg]")
    ax[2, 1].set_ylabel("Fy (ISO-W, left +) [N]")
    for a in ax.flat:
        a.grid(alpha=0.3)
        a.legend(fontsize=6, loc="upper right")
    ax[2, 0].set_xlabel("t [s]")
    ax[2, 1].set_xlabel("t [s]")
    fig.suptitle(
        f"ABS braking in the left turn, {MODEL_LABEL[model]}, {surface}: "
        f"{r.metrics['braking_distance_m']:.1f} m (paper Figs 11-16 style)"
    )
    fig.tight_layout()
    save_png(fig, path, 60)
    plt.close(fig)


def fig_paths(study: dict, path: Path) -> None:
    """Fig. 17: vehicle paths in the turn, ABS (three models) and no ABS, per surface."""
    plt = _plt()
    surfaces = [s for s in SURFACES if ("turn", MODELS[0], s, True) in study["runs"]]
    fig, ax = plt.subplots(1, len(surfaces), figsize=(4.5 * len(surfaces), 4.5), squeeze=False)
    for j, su in enumerate(surfaces):
        a = ax[0, j]
        for mo in MODELS:
            tr = study["runs"][("turn", mo, su, True)].traces
            a.plot(tr["Y"], tr["X"], lw=1.0, label=f"{MODEL_LABEL[mo]}, ABS")
        key = ("turn", "contact_mass", su, False)
        if key in study["runs"] and study["runs"][key].traces:
            tr = study["runs"][key].traces
            a.plot(tr["Y"], tr["X"], "k--", lw=0.8, label="contact mass, no ABS")
        a.set_xlabel("Y [m] (right +)")
        a.set_ylabel("X [m]")
        a.set_aspect("equal", adjustable="datalim")
        a.set_title(f"turn, {su}")
        a.grid(alpha=0.3)
        a.legend(fontsize=6)
    fig.suptitle("Vehicle paths, ABS braking while cornering from 70 km/h (paper Fig. 17 style)")
    fig.tight_layout()
    save_png(fig, path, 60)
    plt.close(fig)


def fig_step(study: dict, path: Path) -> None:
    """Fig. 18: step pressure input and the longitudinal force of each model."""
    plt = _plt()
    fig, ax = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    r0 = study["step"][MODELS[0]]
    ax[0].plot(r0.traces["t"], r0.traces["p_caliper"][:, 0] / 1e5, label="caliper FL")
    ax[0].plot(r0.traces["t"], r0.traces["p_master"] / 1e5, "k:", label="master")
    ax[0].set_ylabel("pressure [bar]")
    ax[0].legend(fontsize=7)
    for j, mo in enumerate(MODELS):
        tr = study["step"][mo].traces
        ax[j + 1].plot(tr["t"], -tr["fx"][:, 0], lw=0.8)
        ax[j + 1].set_ylabel("-Fx FL [N]")
        ax[j + 1].set_title(MODEL_LABEL[mo], fontsize=9)
    for a in ax:
        a.grid(alpha=0.3)
    ax[-1].set_xlabel("t [s]")
    fig.suptitle("Step brake pressure, 34 km/h, dry, straight (paper Fig. 18 style)")
    fig.tight_layout()
    save_png(fig, path, 60)
    plt.close(fig)


def write_figures(study: dict, out: Path) -> list:
    out.mkdir(parents=True, exist_ok=True)
    files = []
    surfaces = [s for s in SURFACES if ("straight", MODELS[0], s, True) in study["runs"]]
    for su in surfaces:
        p = out / f"fig_straight_{su}.png"
        fig_straight(study, su, p)
        files.append(p)
    for mo in MODELS:
        p = out / f"fig_turn_{mo}_dry.png"
        fig_turn(study, mo, "dry", p)
        files.append(p)
    p = out / "fig_paths.png"
    fig_paths(study, p)
    files.append(p)
    p = out / "fig_step.png"
    fig_step(study, p)
    files.append(p)
    return files
