"""The slip of the largest braking force of the steady-state Magic Formula (the privileged
ideal-slip oracle's target and the training's peak-slip signal, ``BrakingCore.kappa_peak``)."""

from __future__ import annotations

from abs_gym.physics.jit import entry
from abs_gym.physics.magic_formula import mf_fx_fy


@entry(cache=True)
def peak_slip(p, fz, mu_x, mu_y):
    """Longitudinal slip (negative) of the largest braking force of the steady-state Magic
    Formula at load ``fz`` (pure slip), found on a 0.001 grid over [-0.6, 0] and refined
    parabolically. Used by the privileged ideal-slip oracle."""
    best_k = -0.1
    best_f = 0.0
    n = 600
    for j in range(1, n + 1):
        k = -0.6 * j / n
        fx, _ = mf_fx_fy(p, fz, k, 0.0, 0.0, mu_x, mu_y)
        if fx < best_f:
            best_f = fx
            best_k = k
    h = 0.001
    f0, _ = mf_fx_fy(p, fz, best_k - h, 0.0, 0.0, mu_x, mu_y)
    f1 = best_f
    f2, _ = mf_fx_fy(p, fz, best_k + h, 0.0, 0.0, mu_x, mu_y)
    den = f0 - 2.0 * f1 + f2
    if den > 0.0:
        best_k = best_k + 0.5 * h * (f0 - f2) / den
    return best_k
