"""Road surfaces (paper Table 1) and the friction scaling of the Magic Formula peak factor.

The paper (section 5) models a road surface by scaling the peak factor D of the Magic Formula so
that the peak friction coefficient under the static wheel load equals the surface's braking
friction coefficient of Table 1 (dry asphaltic concrete 0.85, wet 0.5, dry packed snow 0.25, for a
vehicle speed of 20 m/s). :func:`friction_scale` computes the multipliers of LMUX and LMUY that do
this for a given tyre and static load; the kernels take them as ``mu_x``, ``mu_y``.

The friction coefficient does not vary with speed in this model; ``v_ref`` records the speed the
value refers to (Table 1).

Three readings of "the peak factor D is modified" (``FRICTION_SCALINGS``):

* ``"peak"`` (the default everywhere): only LMUX/LMUY change. The slip stiffness Kxk, Kya of
  PAC2002 does not contain LMUX, so B = K/(C D) grows as D shrinks and the slip of the force peak
  falls in proportion to mu (this tyre at 2700-4000 N: 0.16-0.17 as written, 0.11 dry,
  0.07 wet, 0.034 snow at 0.85/0.5/0.25).
* ``"curve"`` (:func:`curve_scaled_tyre`): the whole force-slip curve scales with mu, i.e. the
  slip stiffnesses (LKX, LKY) scale with LMUX, LMUY, and the relaxation lengths (LSGKP, LSGAL)
  with them, so that the carcass stiffness sigma0 = C_F/k of eqs (15)/(18) -- a property of the
  tyre, not of the road -- stays that of the file. The peak slip is then the same on every
  surface. Measured mu-slip curves lie between the two: Burckhardt's (``../shared/refdata/abs``)
  peak slips are 0.17 dry asphalt, 0.13 wet asphalt, 0.06 snow (mu 1.17/0.80/0.19).
* ``"curve_file_sigma"`` (:func:`curve_scaled_tyre` with ``relaxation="file"``): the force-slip
  curve scales as in ``"curve"``, but the relaxation lengths are those of the file on every
  surface: PAC2002's sigma_kappa, sigma_alpha (PTX1-3, PTY1-2, the paper's eqs 9-10) contain no
  friction scaling, and the paper reads its stretched string's relaxation length as a tyre
  constant that stays "unrealistically high" on snow (section 5.1). The contact mass keeps the
  file's carcass stiffness and damping (they are given to it explicitly, see
  ``abs_gym.paper.study_simulators``); the string models' implied carcass stiffness C_F/sigma
  then falls with mu. ``"curve"`` and ``"curve_file_sigma"`` differ only in the string models'
  relaxation lengths (and so their implied carcass); the contact mass gets the same tyre.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from abs_gym._paths import config_dir
from abs_gym.errors import ConfigError
from abs_gym.params.loading import load, require_positive, require_range
from abs_gym.params.tyre import TyreParams
from abs_gym.physics.magic_formula import mf_peak_friction

MU_MAX = 1.5
"""Largest friction coefficient accepted for a surface."""

FRICTION_SCALINGS = ("peak", "curve", "curve_file_sigma")
"""How a surface scales the Magic Formula: see the module docstring."""


@dataclasses.dataclass(frozen=True)
class Surface:
    """A road surface.

    name : str     label
    mu : float     peak (braking) friction coefficient at the static wheel load, in (0, 1.5]
    v_ref : float  [m/s] speed the coefficient refers to (Table 1: 20 m/s); informative only
    note : str     free text (source)
    """

    name: str
    mu: float
    v_ref: float = 20.0
    note: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ConfigError(f"Surface.name must be a non-empty string, got {self.name!r}")
        require_range(self, "mu", 0.0, MU_MAX, lo_open=True)
        require_positive(self, "v_ref")
        if not isinstance(self.note, str):
            raise ConfigError(f"Surface.note must be a string, got {self.note!r}")

    @classmethod
    def custom(cls, mu: float, name: str | None = None, v_ref: float = 20.0) -> Surface:
        """A surface with any friction coefficient ``mu`` in (0, 1.5]."""
        if name is None:
            name = f"mu={mu!r}"
        return cls(name=name, mu=mu, v_ref=v_ref, note="custom surface")


def surface_names() -> tuple[str, ...]:
    """Names of the packaged surfaces (``configs/surface/*.yaml``)."""
    return tuple(sorted(p.stem for p in (config_dir() / "surface").glob("*.yaml")))


def load_surface(name_or_path: str | Path) -> Surface:
    """A packaged surface by name (``"dry"``, ``"wet"``, ``"snow"``) or a YAML file path."""
    if isinstance(name_or_path, Surface):
        return name_or_path
    s = str(name_or_path)
    packaged = config_dir() / "surface" / f"{s.lower()}.yaml"
    if not s.endswith((".yaml", ".yml")) and packaged.is_file():
        return load(Surface, packaged)
    path = Path(s)
    if path.is_file():
        return load(Surface, path)
    raise ConfigError(
        f"unknown surface {s!r}: not a packaged surface ({', '.join(surface_names())}) "
        f"nor a YAML file"
    )


def friction_scale(
    params: TyreParams, surface: Surface, fz_static: float | None = None
) -> tuple[float, float]:
    """Multipliers ``(mu_x, mu_y)`` of LMUX, LMUY for ``surface`` (paper section 5, Table 1).

    Chosen so that the pure-slip peak friction coefficients, max |Fx0|/Fz over kappa (alpha = 0)
    and max |Fy0|/Fz over alpha (kappa = 0), at gamma = 0 and the static wheel load ``fz_static``
    [N] (default FNOMIN), both equal ``surface.mu``. Solved by fixed-point iteration on the peak
    (the peak is D plus a small vertical shift, nearly proportional to the multiplier) to a
    relative accuracy of 1e-10; a failure to converge raises ConfigError.
    """
    if not isinstance(surface, Surface):
        raise ConfigError(f"surface must be a Surface, got {type(surface).__name__}")
    fz = params.fnomin if fz_static is None else fz_static
    if isinstance(fz, bool) or not isinstance(fz, (int, float)) or not math.isfinite(fz) or fz <= 0:
        raise ConfigError(f"fz_static must be a finite positive load [N], got {fz_static!r}")
    fz = float(fz)
    p = params.pack()
    mu = surface.mu
    m = [1.0, 1.0]
    for axis in range(2):
        done = False
        for _ in range(100):
            peaks = mf_peak_friction(p, fz, m[0], m[1])
            pk = peaks[axis]
            if not (math.isfinite(pk) and pk > 0.0):
                break
            if abs(pk - mu) <= 1e-10 * mu:
                done = True
                break
            m[axis] *= mu / pk
        if not done:
            which = "LMUX" if axis == 0 else "LMUY"
            raise ConfigError(
                f"friction_scale: cannot scale {which} of {params.name} to mu = {mu} at "
                f"Fz = {fz} N (peak friction did not converge)"
            )
    return m[0], m[1]


RELAXATION_SCALINGS = ("scaled", "file")
"""``relaxation`` of :func:`curve_scaled_tyre`."""


def curve_scaled_tyre(
    params: TyreParams,
    surface: Surface,
    fz_static: float | None = None,
    relaxation: str = "scaled",
) -> TyreParams:
    """``params`` with the force-slip curve scaled as a whole for ``surface`` (``"curve"``).

    Multiplies LKX and LSGKP by the LMUX multiplier ``mu_x`` and LKY and LSGAL by ``mu_y`` of
    :func:`friction_scale` at ``fz_static`` (default FNOMIN). The kernels then apply the same
    multipliers to LMUX, LMUY (``friction_scale`` of the returned tyre gives them again, to the
    tolerance of the peak search), so that F(kappa, alpha) = mu/mu_file * F_file(kappa, alpha):
    B, C, E and the slip of the peak are those of the file, the slip stiffnesses and relaxation
    lengths scale with mu, and the carcass stiffness C_F/sigma (eqs 15, 18) is unchanged.

    ``relaxation="file"`` (``"curve_file_sigma"``) leaves LSGKP, LSGAL as they are: the relaxation
    lengths are the file's, and C_F/sigma of the returned tyre is mu_x (mu_y) times the file's.
    """
    if relaxation not in RELAXATION_SCALINGS:
        raise ConfigError(
            f"relaxation must be one of {', '.join(RELAXATION_SCALINGS)}, got {relaxation!r}"
        )
    mx, my = friction_scale(params, surface, fz_static)
    c = params.coefficients
    over = {"LKX": c["LKX"] * mx, "LKY": c["LKY"] * my}
    if relaxation == "scaled":
        over.update(LSGKP=c["LSGKP"] * mx, LSGAL=c["LSGAL"] * my)
    return params.with_overrides(**over)
