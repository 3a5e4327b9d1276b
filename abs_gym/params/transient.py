"""Parameters of the transient tyre models (paper section 4): `TransientParams`.

Loaded from ``configs/tyre/transient.yaml`` (``default_transient()``), where every value cites its
source or rationale. ``pack(tyre_params)`` resolves the values that default to the tyre file and
returns the float64 array ``q`` read by ``abs_gym.physics.transient`` (layout: its ``Q_*``
constants).

Fields (SI):

* ``m_c`` [kg]: contact-patch mass of the contact mass model, eqs (24)-(25).
* ``k_cx``, ``k_cy`` [N/m]: carcass stiffnesses; ``None`` -> from the tyre file (see
  ``carcass``): MF 6.1 files: the load- and pressure-dependent carcass stiffness Cx(Fz), Cy(Fz)
  of ``mf_carcass_stiffness`` (PCFX*/PCFY*), evaluated at the current load, the same carcass as
  the string models' relaxation lengths sigma = Kxk/Cx, |Kya|/Cy at every load; PAC2002 / MF 5.2:
  the file's LONGITUDINAL_STIFFNESS / LATERAL_STIFFNESS where it gives them, else Kxk/sigma_kappa
  and |Kya|/sigma_alpha at FNOMIN (eqs 15, 18), constant.
* ``c_cx``, ``c_cy`` [N s/m]: carcass damping coefficients of eqs (24), (25), (34), (35)
  (the paper calls them "damping ratios" but uses them as coefficients); ``None`` ->
  ``damp_residual * k_c`` (stiffness-proportional damping, as MF-Swift's DAMP_RESIDUAL).
* ``damp_residual`` [s]: see above.
* ``sigma_c`` [m]: contact relaxation length of eqs (26)-(27); ``None`` -> the half contact length
  a(Fz) = r0 (q_ra2 rho/r0 + q_ra1 sqrt(rho/r0)), rho = Fz/c_z (MF 6.1 contact length, with the
  file's UNLOADED_RADIUS r0 and VERTICAL_STIFFNESS c_z), evaluated at the current load -- the
  paper's "half the contact length".
* ``q_ra1``, ``q_ra2`` [-]: the contact length coefficients above (Q_RA1, Q_RA2 of MF 6.1).
* ``eps_f`` [-]: eps_F of the modified string's relaxation lengths, eqs (14), (17).
* ``v_low`` [m/s]: below this speed the string models get a low-speed carcass damper (VXLOW).
* ``damp_vlow`` [s]: that damper as a fraction of the carcass stiffness (c = damp_vlow * C).
* ``sigma_star``: how the modified string's implicit eqs (17)/(20) and (14)/(19) are closed:
  ``"explicit"`` evaluates sigma* at the linear string's slip u1/sigma0 (one fixed-point pass),
  ``"implicit"`` solves the fixed point sigma*(kappa') kappa' = u1 exactly (Newton), so that a
  deflection the friction cannot hold makes the contact slide (``abs_gym.physics.transient``);
  ``"kinematic"`` evaluates sigma* at the kinematic slip of eqs (32)-(33) and its steady-state
  force (the relaxation equation is then linear in u1 for given inputs).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from abs_gym._paths import config_path
from abs_gym.errors import ConfigError
from abs_gym.params.loading import load, require_nonnegative, require_positive

if TYPE_CHECKING:  # pragma: no cover
    from abs_gym.params.tyre import TyreParams

__all__ = [
    "DAMP_RESIDUAL_V1",
    "SIGMA_STAR_MODES",
    "TransientParams",
    "default_transient",
    "load_transient",
]

SIGMA_STAR_MODES = ("explicit", "implicit", "kinematic")

DAMP_RESIDUAL_V1 = 0.002
"""The contact mass's carcass damping of the env's ``-v0`` and ``-v1`` plants [s] (MF-Swift's
DAMP_RESIDUAL of the MF 6.1 reference set); the package default since ``-v2`` is
configs/tyre/transient.yaml's 0.0045 s (TMeasy's xi = 0.5 estimate, cited there)."""


def _optional_positive(obj, *names):
    for n in names:
        v = getattr(obj, n)
        if v is None:
            continue
        if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ConfigError(
                f"{type(obj).__name__}.{n} must be a finite positive number or null "
                f"(null = from the tyre), got {v!r}"
            )


@dataclasses.dataclass(frozen=True)
class TransientParams:
    """Parameters of the three transient tyre models (see the module docstring for units)."""

    m_c: float = 1.0
    k_cx: float | None = None
    k_cy: float | None = None
    c_cx: float | None = None
    c_cy: float | None = None
    damp_residual: float = 0.002
    sigma_c: float | None = None
    q_ra1: float = 0.6696
    q_ra2: float = 0.7591
    eps_f: float = 0.05
    v_low: float = 1.0
    damp_vlow: float = 0.001
    sigma_star: str = "explicit"

    def __post_init__(self):
        if self.sigma_star not in SIGMA_STAR_MODES:
            raise ConfigError(
                f"TransientParams.sigma_star must be one of {', '.join(SIGMA_STAR_MODES)}, "
                f"got {self.sigma_star!r}"
            )
        for f in dataclasses.fields(self):
            if isinstance(getattr(self, f.name), bool):
                raise ConfigError(f"TransientParams.{f.name} must be a number, got a bool")
        require_positive(self, "m_c", "eps_f")
        require_nonnegative(self, "damp_residual", "v_low", "damp_vlow", "q_ra2")
        require_positive(self, "q_ra1")
        _optional_positive(self, "k_cx", "k_cy", "sigma_c")
        for n in ("c_cx", "c_cy"):
            v = getattr(self, n)
            if v is not None and (
                isinstance(v, bool)
                or not (isinstance(v, (int, float)) and math.isfinite(v))
                or v < 0
            ):
                raise ConfigError(
                    f"TransientParams.{n} must be a finite number >= 0 or null "
                    f"(null = damp_residual * k), got {v!r}"
                )

    def carcass(self, tyre_params: TyreParams) -> tuple[float, float, float, float]:
        """Resolved (k_cx, k_cy, c_cx, c_cy) for this tyre [N/m, N/m, N s/m, N s/m].

        ``k_c* = None``: MF 6.1 files: ``mf_carcass_stiffness`` at FNOMIN (the file's
        LONGITUDINAL_STIFFNESS / LATERAL_STIFFNESS, or MFeval's 3e5 / 1e5 N/m, with the pressure
        term PCFX3 / PCFY3 and the load terms at FNOMIN); the kernel then follows the load terms
        PCFX1, PCFX2 / PCFY1, PCFY2 at the current load (``q[Q_K_LOAD]``, see
        :func:`abs_gym.physics.transient._carcass`), and a default damping (``c_c* = None``)
        scales with it. PAC2002 / MF 5.2 files: the file's LONGITUDINAL_STIFFNESS /
        LATERAL_STIFFNESS when it gives them; otherwise (e.g. the PAC2002 sample, whose reader
        default would be MFeval's 3e5 / 1e5 N/m) the carcass stiffness implied by the file's
        relaxation lengths at the nominal load, eqs (15), (18) inverted:
        ``k_cx = Kxk(Fz0)/sigma_kappa(Fz0)``, ``k_cy = |Kya(Fz0)|/sigma_alpha(Fz0)``, so that the
        contact mass model has the stretched string's low-frequency lag at Fz0. The values
        returned are those at FNOMIN.
        """
        from abs_gym.physics.magic_formula import (
            mf_carcass_stiffness,
            mf_cornering_stiffness,
            mf_relaxation_lengths,
            mf_slip_stiffness,
        )

        p = np.ascontiguousarray(tyre_params.pack(), np.float64)
        given = getattr(tyre_params, "given", frozenset())
        kx, ky = self.k_cx, self.k_cy
        if kx is None or ky is None:
            fz0 = float(tyre_params.fnomin)
            fx, fy = mf_carcass_stiffness(p, fz0)
            sk, sa = mf_relaxation_lengths(p, fz0, 0.0)
            mf61 = tyre_params.is_mf61
            if kx is None:
                kx = float(fx)
                if not mf61 and "LONGITUDINAL_STIFFNESS" not in given:
                    kx = abs(float(mf_slip_stiffness(p, fz0))) / float(sk)
            if ky is None:
                ky = float(fy)
                if not mf61 and "LATERAL_STIFFNESS" not in given:
                    ky = abs(float(mf_cornering_stiffness(p, fz0, 0.0))) / float(sa)
        if not (math.isfinite(kx) and kx > 0 and math.isfinite(ky) and ky > 0):
            raise ConfigError(
                f"carcass stiffness from the tyre file is not positive (k_cx={kx}, k_cy={ky}); "
                "set TransientParams.k_cx / k_cy"
            )
        cx = self.damp_residual * kx if self.c_cx is None else float(self.c_cx)
        cy = self.damp_residual * ky if self.c_cy is None else float(self.c_cy)
        return float(kx), float(ky), float(cx), float(cy)

    def pack(self, tyre_params: TyreParams) -> np.ndarray:
        """The float64 array ``q`` of ``abs_gym.physics.transient`` (layout ``Q_*``)."""
        from abs_gym.physics import transient as tr

        kx, ky, cx, cy = self.carcass(tyre_params)
        q = np.zeros(tr.Q_N, dtype=np.float64)
        q[tr.Q_M_C] = self.m_c
        q[tr.Q_K_CX] = kx
        q[tr.Q_K_CY] = ky
        q[tr.Q_C_CX] = cx
        q[tr.Q_C_CY] = cy
        q[tr.Q_SIGMA_C] = -1.0 if self.sigma_c is None else self.sigma_c
        q[tr.Q_Q_RA1] = self.q_ra1
        q[tr.Q_Q_RA2] = self.q_ra2
        q[tr.Q_EPS_F] = self.eps_f
        q[tr.Q_V_LOW] = self.v_low
        q[tr.Q_DAMP_VLOW] = self.damp_vlow
        q[tr.Q_SIGMA_STAR] = float(SIGMA_STAR_MODES.index(self.sigma_star))
        # MF 6.1 carcass at the current load (only when both stiffnesses come from the file)
        load = tyre_params.is_mf61 and self.k_cx is None and self.k_cy is None
        q[tr.Q_K_LOAD] = 1.0 if load else 0.0
        q[tr.Q_C_LOAD] = 1.0 if load and self.c_cx is None and self.c_cy is None else 0.0
        return q


def load_transient(path: str | Path) -> TransientParams:
    """Load `TransientParams` strictly from a YAML file."""
    return load(TransientParams, path)


def default_transient() -> TransientParams:
    """The package default, ``configs/tyre/transient.yaml``."""
    return load_transient(config_path("tyre", "transient.yaml"))
