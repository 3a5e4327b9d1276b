"""The Bosch ABS's lateral deviation in the turn, as a reference for a training-only term.

The benchmark's lateral goal is relative: a learned ABS may stop shorter than the Bosch ABS but
must stay within 1.1 x its lateral deviation in the 20 deg turn. That deviation spans three
orders of magnitude over the training conditions (0.02 m at 40 km/h on a dry road, 39 m at
90 km/h on mu 0.2, where nothing holds the path), so no fixed lateral weight fits all of them:
one that matters on a dry road dominates the return on snow (and PPO then learns to brake less
in snow turns), one that is harmless on snow does nothing on a dry road.
:class:`LateralReference` is the Bosch ABS's maximum lateral deviation as a table over friction
and initial speed (the default car and tyre, contact-mass model, 20 deg turn), interpolated
log-linearly; ``agents.learner_env.LearnerVecEnv`` penalises only the excess of the learned
controller's deviation over a fraction of it (``learner.lateral_excess``).

Regenerate the table of a config: ``python -m agents.benchmark.lateral`` (prints the YAML
block; about 15 s).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from abs_gym.errors import ConfigError


@dataclasses.dataclass(frozen=True)
class LateralReference:
    """``m[i][j]``: the Bosch ABS's max lateral deviation [m] at friction ``mu[i]`` and initial
    speed ``kmh[j]``; :meth:`__call__` interpolates ``log(m)`` bilinearly (clamped to the grid)
    and returns at least ``floor`` [m] (deviations below it are not worth a penalty)."""

    mu: tuple[float, ...]
    kmh: tuple[float, ...]
    m: tuple[tuple[float, ...], ...]
    floor: float = 0.25

    def __post_init__(self):
        mu, kmh = np.asarray(self.mu, float), np.asarray(self.kmh, float)
        m = np.asarray(self.m, float)
        if mu.ndim != 1 or kmh.ndim != 1 or len(mu) < 2 or len(kmh) < 2:
            raise ConfigError("lateral_reference: mu and kmh need at least two values each")
        if np.any(np.diff(mu) <= 0) or np.any(np.diff(kmh) <= 0):
            raise ConfigError("lateral_reference: mu and kmh must be increasing")
        if m.shape != (len(mu), len(kmh)):
            raise ConfigError(
                f"lateral_reference: m must be {len(mu)} rows of {len(kmh)} values, got {m.shape}"
            )
        if not (np.all(np.isfinite(m)) and np.all(m > 0)):
            raise ConfigError("lateral_reference: every deviation in m must be finite and > 0")
        if not (math.isfinite(self.floor) and self.floor > 0):
            raise ConfigError(f"lateral_reference: floor must be > 0, got {self.floor!r}")

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any]) -> LateralReference:
        unknown = set(d) - {"mu", "kmh", "m", "floor"}
        if unknown:
            raise ConfigError(f"lateral_reference: unknown keys {sorted(unknown)}")
        try:
            return cls(
                tuple(float(x) for x in d["mu"]),
                tuple(float(x) for x in d["kmh"]),
                tuple(tuple(float(x) for x in row) for row in d["m"]),
                float(d.get("floor", cls.floor)),
            )
        except KeyError as exc:
            raise ConfigError(f"lateral_reference needs mu, kmh and m (missing {exc})") from None

    def __call__(self, mu: np.ndarray, speed: np.ndarray) -> np.ndarray:
        """The reference deviation [m] at friction ``mu`` and initial speed ``speed`` [m/s]."""
        gm, gv = np.asarray(self.mu), np.asarray(self.kmh)
        lm = np.log(np.asarray(self.m))
        x = np.clip(np.asarray(mu, float), gm[0], gm[-1])
        y = np.clip(np.asarray(speed, float) * 3.6, gv[0], gv[-1])
        i = np.clip(np.searchsorted(gm, x, side="right") - 1, 0, len(gm) - 2)
        j = np.clip(np.searchsorted(gv, y, side="right") - 1, 0, len(gv) - 2)
        tx = (x - gm[i]) / (gm[i + 1] - gm[i])
        ty = (y - gv[j]) / (gv[j + 1] - gv[j])
        v = (
            (1 - tx) * (1 - ty) * lm[i, j]
            + tx * (1 - ty) * lm[i + 1, j]
            + (1 - tx) * ty * lm[i, j + 1]
            + tx * ty * lm[i + 1, j + 1]
        )
        return np.maximum(np.exp(v), self.floor)

    def to_dict(self) -> dict[str, Any]:
        return {
            "mu": list(self.mu),
            "kmh": list(self.kmh),
            "m": [list(r) for r in self.m],
            "floor": self.floor,
        }


#: the Bosch ABS's max lateral deviation [m] in the 20 deg turn, default car and tyre, contact
#: mass, reset seed 5: ``python -m agents.benchmark.lateral`` (``learner.lateral_reference:
#: bosch`` in a training config)
BOSCH_TURN = LateralReference(
    mu=(0.2, 0.3, 0.45, 0.6, 0.8, 0.95),
    kmh=(40.0, 55.0, 70.0, 90.0),
    m=(
        (0.4287, 2.6965, 11.2088, 39.3419),
        (0.1288, 0.6749, 2.6317, 12.8049),
        (0.0699, 0.5555, 2.3904, 4.0008),
        (0.0173, 0.2786, 1.1401, 4.9063),
        (0.043, 0.0652, 0.4368, 2.0732),
        (0.0534, 0.029, 0.1944, 1.0747),
    ),
)


def resolve_reference(value) -> LateralReference:
    """``"bosch"`` (:data:`BOSCH_TURN`), a mapping of the fields, or a LateralReference."""
    if isinstance(value, LateralReference):
        return value
    if value == "bosch":
        return BOSCH_TURN
    if isinstance(value, Mapping):
        return LateralReference.from_mapping(value)
    raise ConfigError(
        f"lateral_reference must be 'bosch' or a mapping of mu, kmh, m, floor; got {value!r}"
    )
