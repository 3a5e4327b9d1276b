"""Named episode suites of the braking env: ``paper``, ``robust``, ``r13h``.

A suite is a list of cells; a cell is a label and the ``reset(options=...)`` of its episode
(tyre model, surface, manoeuvre, and optionally road, sensor, faults). The env draws its
episodes from a suite with ``suite=`` (one extra draw per episode from ``np_random``, the cell,
before the usual ones); ``agents.evaluate --suite`` runs every cell with fixed seeds.

* ``paper``: the paper's 18 cells, 3 tyre models x dry / wet / snow x straight / turn (70 km/h).
* ``robust``: the paper's 18 cells, each with the tone-ring wheel-speed sensors
  (:meth:`~abs_gym.params.sensors.SensorParams.tone_ring`: 48 teeth, edge timing at the 2 ms ECU
  period, tooth-pitch noise) on a rough road of ISO 8608 class B or C with the surface's
  friction 20 % lower or higher (4 variants per cell: B -20 %, B +20 %, C -20 %, C +20 %), plus
  per tyre model the UN R13-H mu-jump runs (high -> low at 40 km/h, low -> high at 50 km/h) and
  the split-mu run (flat road, the tone ring): 72 + 9 = 81 cells. Per seed, each rough road is a
  new profile and each tone ring has new phases and pitch errors.
* ``r13h``: every UN R13-H test run as an episode (:func:`abs_gym.sim.r13h.env_episodes`) per
  tyre model, ideal sensors, flat road (for the pass/fail criteria of a policy, ``python -m
  agents.evaluate --suite r13h`` scores these runs with :func:`abs_gym.sim.r13h.run_r13h`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from abs_gym.errors import ConfigError
from abs_gym.params.enums import TYRE_MODELS
from abs_gym.params.loading import closest
from abs_gym.params.surface import load_surface

SURFACES = ("dry", "wet", "snow")
MANOEUVRES = ("straight", "turn")
SUITE_NAMES = ("paper", "robust", "r13h")
ROBUST_ROADS = ("B", "C")
ROBUST_MU_FACTORS = (0.8, 1.2)
#: the R13-H runs of the robust suite (env manoeuvre labels)
ROBUST_R13H_RUNS = ("mu_jump_high_low/jump_hl_40kmh", "mu_jump_low_high", "split_mu")


@dataclasses.dataclass(frozen=True)
class Cell:
    """One cell of a suite: ``label`` (unique in the suite) and the episode's reset options."""

    label: str
    options: dict

    @property
    def tyre_model(self) -> str:
        return self.options["tyre_model"]


def _scaled_surface(name: str, factor: float):
    s = load_surface(name)
    pct = round(100 * (factor - 1.0))
    return dataclasses.replace(s, name=f"{name} {pct:+d}%", mu=s.mu * factor)


def paper_cells(tyre_models=TYRE_MODELS, surfaces=SURFACES, manoeuvres=MANOEUVRES) -> list[Cell]:
    return [
        Cell(f"{t}/{s}/{m}", {"tyre_model": t, "surface": s, "manoeuvre": m})
        for t in tyre_models
        for s in surfaces
        for m in manoeuvres
    ]


def robust_cells(tyre_models=TYRE_MODELS, surfaces=SURFACES, manoeuvres=MANOEUVRES) -> list[Cell]:
    out = []
    for t in tyre_models:
        for s in surfaces:
            for m in manoeuvres:
                for road in ROBUST_ROADS:
                    for f in ROBUST_MU_FACTORS:
                        surf = _scaled_surface(s, f)
                        out.append(
                            Cell(
                                f"{t}/{surf.name} road {road}/{m}",
                                {
                                    "tyre_model": t,
                                    "surface": surf,
                                    "manoeuvre": m,
                                    "road": road,
                                    "sensor": "tone_ring",
                                },
                            )
                        )
        for run in ROBUST_R13H_RUNS:
            out.append(
                Cell(
                    f"{t}/{run}",
                    {"tyre_model": t, "manoeuvre": run, "sensor": "tone_ring"},
                )
            )
    return out


def r13h_cells(tyre_models=TYRE_MODELS) -> list[Cell]:
    from abs_gym.sim.r13h import env_episodes

    runs = tuple(env_episodes())
    return [Cell(f"{t}/{r}", {"tyre_model": t, "manoeuvre": r}) for t in tyre_models for r in runs]


def suite_cells(name: str, tyre_models=TYRE_MODELS, **kw: Any) -> list[Cell]:
    """The cells of suite ``name`` (``paper``, ``robust``, ``r13h``), optionally for some tyre
    models only (and, for ``paper`` / ``robust``, some ``surfaces`` / ``manoeuvres``)."""
    if name not in SUITE_NAMES:
        guess = closest(str(name), SUITE_NAMES)
        hint = f" (did you mean {guess!r}?)" if guess else ""
        raise ConfigError(f"unknown suite {name!r}{hint}; valid: {', '.join(SUITE_NAMES)}")
    for t in tyre_models:
        if t not in TYRE_MODELS:
            raise ConfigError(f"unknown tyre model {t!r}; valid: {', '.join(TYRE_MODELS)}")
    for key, valid in (("surfaces", SURFACES), ("manoeuvres", MANOEUVRES)):
        for v in kw.get(key, ()):
            if v not in valid:
                raise ConfigError(f"unknown {key[:-1]} {v!r}; valid: {', '.join(valid)}")
    if name == "paper":
        return paper_cells(tyre_models, **kw)
    if name == "robust":
        return robust_cells(tyre_models, **kw)
    if kw:
        raise ConfigError(f"the r13h suite takes no {', '.join(kw)} (its runs fix them)")
    return r13h_cells(tyre_models)
