"""Plots of evaluation results: braking distances per cell, traces of single episodes.

matplotlib is imported inside the functions (with the non-interactive Agg backend) so that
importing :mod:`agents.evaluate` neither costs the import nor changes the user's backend.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from abs_gym._png import save_png
from agents.scores import summarise


def _pyplot():
    """matplotlib.pyplot with the non-interactive Agg backend (imported on first use)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_scores(rows: Sequence[dict], path: str | Path) -> None:
    """Bar chart of braking distance per tyre model x surface (one bar per policy)."""
    plt = _pyplot()
    summ = summarise(rows)
    policies = list(dict.fromkeys(r["policy"] for r in summ))
    mans = list(dict.fromkeys(r["manoeuvre"] for r in summ))
    fig, axes = plt.subplots(1, len(mans), figsize=(6 * len(mans), 4), squeeze=False)
    for ax, man in zip(axes[0], mans, strict=True):
        cells = list(
            dict.fromkeys((r["tyre_model"], r["surface"]) for r in summ if r["manoeuvre"] == man)
        )
        x = np.arange(len(cells))
        w = 0.8 / max(1, len(policies))
        for i, p in enumerate(policies):
            vals = [
                next(
                    (
                        r["braking_distance_m"]
                        for r in summ
                        if (r["policy"], r["tyre_model"], r["surface"], r["manoeuvre"])
                        == (p, *c, man)
                    ),
                    np.nan,
                )
                for c in cells
            ]
            ax.bar(x + i * w, vals, w, label=p)
        ax.set_xticks(x + 0.4 - w / 2, [f"{t.split('_')[0]}\n{s}" for t, s in cells], fontsize=7)
        ax.set_ylabel("braking distance [m]")
        ax.set_title(man)
        ax.legend(fontsize=7)
    fig.tight_layout()
    save_png(fig, path, 110)
    plt.close(fig)


def plot_traces(traces: Sequence[dict], path: str | Path, title: str = "") -> None:
    """Speed / wheel speeds, slips and caliper pressures of one episode per policy."""
    plt = _pyplot()
    n = len(traces)
    fig, axes = plt.subplots(3, n, figsize=(5.5 * n, 7.5), squeeze=False, sharex="col")
    wheels = ("FL", "FR", "RL", "RR")
    for j, tr in enumerate(traces):
        t = tr["t"]
        ax = axes[0, j]
        ax.plot(t, tr["speed"], "k", lw=1.6, label="vehicle")
        for w in range(4):
            ax.plot(t, tr["wheel_speed"][:, w], lw=0.8, label=wheels[w])
        ax.set_ylabel("speed [m/s]")
        ax.set_title(f"{tr['name']}: {tr['braking_distance_m']:.2f} m")
        ax.legend(fontsize=7)
        ax = axes[1, j]
        for w in range(4):
            ax.plot(t, tr["slip"][:, w], lw=0.8, label=wheels[w])
        ax.set_ylim(-1.05, 0.1)
        ax.set_ylabel("slip kappa [-]")
        ax = axes[2, j]
        for w in range(4):
            ax.plot(t, tr["pressure"][:, w] / 1e5, lw=0.8, label=wheels[w])
        ax.set_ylabel("caliper pressure [bar]")
        ax.set_xlabel("time from brake application [s]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    save_png(fig, path, 100)
    plt.close(fig)
