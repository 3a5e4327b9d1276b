"""The benchmark's splits: named cells with fixed seeds, and what recipes may train on.

A :class:`BenchCell` is one episode: the env's constructor options (plant: tyre file, vehicle,
sensors, ...) on top of a policy's own saved env options, the ``reset(options=...)`` of the
episode and its seed. Every cell is built from :data:`abs_gym.envs.PLANT_ID` (the current
plant with no task defaults), as :func:`agents.evaluate.make_eval_env` builds its envs.

* ``train``: what training recipes may sample, :data:`TRAIN` (a :class:`TrainDistribution`:
  the default tyre file and three more sizes of it (185/65R15, 215/60R16, 225/45R17,
  configs/tyre/, scripts/derive_tyre_sizes.py), the default car and its laden variant
  (configs/vehicle/bmw320i_laden.yaml, scripts/derive_vehicle_variants.py), the three
  transient tyre models, friction mu in [0.2, 0.95] -- the paper's snow, wet and dry and
  anything between --, 40-100 km/h, the straight stop and the 20 deg turn, flat roads and
  ISO 8608 classes A and B, ideal and tone-ring wheel-speed sensors, no faults), and its fixed
  ``validation`` cells drawn from it (:func:`validation_cells`, seeds 2000 + i): choose a
  checkpoint or a shipped policy by these, never by the test cells.
* ``test_in``: the paper's 18 cells (3 tyre models x dry / wet / snow x straight / turn,
  70 km/h, flat road, ideal sensors), seed 1000 (the final table of ``python train.py``).
* ``test_out``: held-out conditions no recipe may train on (:func:`test_out_cells`, 34 cells,
  seeds 3000 + i), one kind each: ``tyre_size`` (the 205/60R15 and 255/40R18 size variants of
  the default tyre, configs/tyre/, scripts/derive_tyre_sizes.py; the ECU calibrated as the
  package calibrates it for the fitted tyre, and two cells with the ECU kept at the default
  tyre's 0.334 m), ``vehicle`` (the Ford Escort,
  configs/vehicle/ford_escort.yaml), ``mu_speed`` (ice mu 0.15, mu 1.1, 30, 110 and 120 km/h),
  ``rough_road`` (ISO 8608 class C and D roads with the tone-ring wheel-speed sensors),
  ``mu_jump`` and ``split_mu`` (the UN R13-H runs), ``fault`` (sensor, valve and pump faults).
  :func:`held_out_reasons` names, per cell, what puts it outside :data:`TRAIN`;
  ``tests/test_benchmark_splits.py`` checks that every ``test_out`` cell has a reason and that
  the train distribution and the validation cells share none of test_out's tyre files,
  vehicles, kinds, mu or speed values.

The rule: a recipe samples from :data:`TRAIN` only (its env options inside
:meth:`TrainDistribution.check_env_options`), and chooses by the validation cells; the
``test_in`` and ``test_out`` cells only score the result.
"""

from __future__ import annotations

from abs_gym.errors import ConfigError
from agents.benchmark.cell import (  # noqa: F401  (re-exported)
    DEFAULT_TYRE_FILE,
    DEFAULT_VEHICLE_FILE,
    PAPER_SPEED_KMH,
    SPLITS,
    TEST_IN_SEED,
    BenchCell,
    cell_conditions,
)
from agents.benchmark.held_out import (  # noqa: F401  (re-exported)
    TEST_OUT_KINDS,
    TEST_OUT_SEED,
    TEST_OUT_TYRE_FILES,
    TEST_OUT_VEHICLE_FILES,
    UNCALIBRATED_R_NOMINAL,
    test_out_cells,
)
from agents.benchmark.train_split import (  # noqa: F401  (re-exported)
    N_VALIDATION,
    TRAIN,
    TRAIN_TYRE_FILES,
    TRAIN_VEHICLE_FILES,
    VALIDATION_DRAW_SEED,
    VALIDATION_SEED,
    TrainDistribution,
    held_out_reasons,
    validation_cells,
)
from agents.cases import MANOEUVRES, SURFACES, TYRE_MODELS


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


test_in_cells.__test__ = False  # not a pytest test (its name starts with "test")


def split_cells(name: str) -> list[BenchCell]:
    """The cells of split ``name`` (``train``: its validation cells)."""
    if name == "test_in":
        return test_in_cells()
    if name == "test_out":
        return test_out_cells()
    if name == "train":
        return validation_cells()
    raise ConfigError(f"unknown split {name!r}; valid: {', '.join(SPLITS)}")


def parse_splits(value: str | list[str]) -> list[str]:
    """``"test_in,test_out"`` (or a list) -> split names, checked."""
    names = [v.strip() for v in value.split(",")] if isinstance(value, str) else list(value)
    names = [n for n in names if n]
    if not names:
        raise ConfigError(f"no split given; valid: {', '.join(SPLITS)}")
    for n in names:
        if n not in SPLITS:
            raise ConfigError(f"unknown split {n!r}; valid: {', '.join(SPLITS)}")
    return names
