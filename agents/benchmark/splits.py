"""The benchmark's splits: named cells with fixed seeds.

A :class:`BenchCell` is one episode: the env's constructor options (plant: tyre file, vehicle,
sensors, ...) on top of a policy's own saved env options, the ``reset(options=...)`` of the
episode and its seed. Every cell is built from :data:`abs_gym.envs.PLANT_ID` (the current
plant with no task defaults), as :func:`agents.evaluate.make_eval_env` builds its envs.

* ``test_in``: the paper's 18 cells (3 tyre models x dry / wet / snow x straight / turn,
  70 km/h, flat road, ideal sensors), seed 1000 (the final table of ``python train.py``).
"""

from __future__ import annotations

import dataclasses

from abs_gym.errors import ConfigError
from agents.suite import MANOEUVRES, SURFACES, TYRE_MODELS, Case

SPLITS = ("train", "test_in", "test_out")
#: the reset seed of the test_in cells (that of ``python train.py``'s final table)
TEST_IN_SEED = 1000


@dataclasses.dataclass(frozen=True)
class BenchCell:
    """One benchmark episode.

    ``split``: one of :data:`SPLITS`; ``label``: unique in its split (``tyre/surface/manoeuvre``
    for the paper's cells); ``kind``: the kind of condition (``paper``, ``tyre_size``, ...);
    ``options``: the episode's ``reset(options=...)``; ``env_kwargs``: constructor options over
    the policy's own; ``seed``: the reset seed."""

    split: str
    label: str
    kind: str
    options: dict
    env_kwargs: dict = dataclasses.field(default_factory=dict)
    seed: int = TEST_IN_SEED

    def __post_init__(self):
        if self.split not in SPLITS:
            raise ConfigError(f"unknown split {self.split!r}; valid: {', '.join(SPLITS)}")

    @property
    def key(self) -> str:
        """``split:label``, unique over the benchmark."""
        return f"{self.split}:{self.label}"

    def case(self) -> Case:
        """The :class:`agents.suite.Case` of the episode (for :func:`agents.evaluate.run_episode`)."""
        o = self.options
        surf = o.get("surface")
        surf = surf if isinstance(surf, str) or surf is None else surf.name
        return Case(o.get("tyre_model"), surf, o.get("manoeuvre"), self.seed, dict(o))


def test_in_cells() -> list[BenchCell]:
    """The paper's 18 cells at 70 km/h, seed :data:`TEST_IN_SEED`."""
    return [
        BenchCell(
            "test_in",
            f"{t}/{s}/{m}",
            "paper",
            {"tyre_model": t, "surface": s, "manoeuvre": m},
        )
        for t in TYRE_MODELS
        for s in SURFACES
        for m in MANOEUVRES
    ]


def split_cells(name: str) -> list[BenchCell]:
    """The cells of split ``name``."""
    if name == "test_in":
        return test_in_cells()
    if name in SPLITS:
        raise ConfigError(f"split {name!r} has no cells yet")
    raise ConfigError(f"unknown split {name!r}; valid: {', '.join(SPLITS)}")
