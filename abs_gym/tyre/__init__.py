"""Public tyre API: `.tir` reading, the steady-state Magic Formula, relaxation lengths, surfaces,
the three transient models and the single-wheel test rig.

External validation scripts call exactly these names::

    from abs_gym.tyre import read_tir, steady_state, relaxation_lengths, TyreModel, run_rig

Conventions (see docs/architecture.md): ISO-W / TYDEX-W wheel axes as `.tir` files define them,
``kappa = -V_sx/|U_w|`` (negative when braking, eq 32), ``tan(alpha) = V_sy/|U_w|`` (eq 33),
positive alpha gives negative Fy; SI units.
"""

from abs_gym.params.enums import TyreModel
from abs_gym.params.surface import Surface, friction_scale, load_surface
from abs_gym.params.tir import default_tyre, read_tir
from abs_gym.params.transient import TransientParams, default_transient
from abs_gym.params.tyre import TyreParams
from abs_gym.tyre.rig import RigResult, run_rig
from abs_gym.tyre.steady import (
    carcass_stiffness,
    cornering_stiffness,
    effective_radius,
    relaxation_lengths,
    slip_stiffness,
    steady_state,
)

__all__ = [
    "RigResult",
    "Surface",
    "TransientParams",
    "TyreModel",
    "TyreParams",
    "carcass_stiffness",
    "cornering_stiffness",
    "default_transient",
    "default_tyre",
    "effective_radius",
    "friction_scale",
    "load_surface",
    "read_tir",
    "relaxation_lengths",
    "run_rig",
    "slip_stiffness",
    "steady_state",
]
