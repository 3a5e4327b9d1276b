"""What a run drives on, resolved once: :class:`RunSpec` (the tyre model, the surface or
friction map, the road profile).

Every public entry (:func:`abs_gym.sim.api.simulate`, :meth:`Simulator.run
<abs_gym.sim.simulator.Simulator.run>`, :meth:`VehicleBatch.configure
<abs_gym.sim.batch.VehicleBatch.configure>`, the env's reset) turns its user inputs into one
:class:`RunSpec` with :meth:`RunSpec.of` -- the one place that calls
:meth:`TyreModel.parse <abs_gym.params.enums.TyreModel.parse>`, :func:`resolve_surface` and
:func:`~abs_gym.params.road.road_profile` on them -- and hands it down; the functions below
the entry (``Simulator.run_spec``, ``row_settings_of``, ``road_of``,
``VehicleBatch.configure_spec``) take the resolved value and parse nothing
(docs/architecture.md, "Resolve once").
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from abs_gym.errors import ConfigError
from abs_gym.params import loading
from abs_gym.params.enums import TyreModel
from abs_gym.params.road import FrictionMap, RoadProfile, load_friction_map, road_profile
from abs_gym.params.surface import Surface, load_surface


def resolve_surface(surface) -> Surface | FrictionMap:
    """A Surface (name, YAML path or Surface) or a non-uniform FrictionMap; a uniform
    FrictionMap becomes the Surface of its mu (the same uniform path)."""
    if isinstance(surface, Surface):
        return surface
    if isinstance(surface, FrictionMap):
        if surface.kind == "uniform":
            return Surface(name=surface.name, mu=surface.mu_a, note="uniform friction map")
        return surface
    if isinstance(surface, (str, Path)):
        p = Path(surface)
        if p.suffix in (".yaml", ".yml") and p.is_file() and "kind" in loading.read_yaml(p):
            return resolve_surface(load_friction_map(p))  # a friction map file
        return load_surface(surface)
    raise ConfigError(
        f"surface must be 'dry', 'wet', 'snow', a YAML path, a Surface or a FrictionMap, "
        f"got {surface!r}"
    )


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """The resolved inputs of a run (module docstring): ``tyre_model`` a TyreModel,
    ``surface`` a Surface or a non-uniform FrictionMap (:func:`resolve_surface`), ``road``
    None (flat) or a RoadProfile. Built by :meth:`of`; the constructor only checks types."""

    tyre_model: TyreModel
    surface: Surface | FrictionMap
    road: RoadProfile | None = None

    def __post_init__(self):
        if not isinstance(self.tyre_model, TyreModel):
            raise TypeError(f"RunSpec.tyre_model must be a TyreModel (RunSpec.of parses one), "
                            f"got {self.tyre_model!r}")  # fmt: skip
        uniform_map = isinstance(self.surface, FrictionMap) and self.surface.kind == "uniform"
        if not isinstance(self.surface, (Surface, FrictionMap)) or uniform_map:
            raise TypeError(f"RunSpec.surface must be resolved (RunSpec.of), got {self.surface!r}")
        if self.road is not None and not isinstance(self.road, RoadProfile):
            raise TypeError(f"RunSpec.road must be None or a RoadProfile, got {self.road!r}")

    @classmethod
    def of(cls, tyre_model, surface, road=None) -> RunSpec:
        """The user's inputs resolved: a TyreModel, its name or code; a surface name, YAML path,
        Surface or FrictionMap; a road (None, an ISO 8608 class letter or a RoadProfile)."""
        return cls(TyreModel.parse(tyre_model), resolve_surface(surface), road_profile(road))

    def on(self, surface) -> RunSpec:
        """The same tyre model and road on another surface (resolved): a test's runs, each on
        its own friction map."""
        return dataclasses.replace(self, surface=resolve_surface(surface))
