"""The ``test_out`` split: held-out conditions no recipe may train on, one kind each
(:data:`TEST_OUT_KINDS`; :func:`test_out_cells`, seeds ``TEST_OUT_SEED + i``; the kinds are
described in :mod:`agents.benchmark.splits`)."""

from __future__ import annotations

from abs_gym.params.surface import Surface
from agents.benchmark.cell import BenchCell

#: the test_out cells' reset seeds: TEST_OUT_SEED + i (i: the cell's index in the split)
TEST_OUT_SEED = 3000
#: held-out tyre files (configs/tyre/, scripts/derive_tyre_sizes.py) and vehicles
TEST_OUT_TYRE_FILES = ("pac2002_205_60R15.tir", "pac2002_255_40R18.tir")
TEST_OUT_VEHICLE_FILES = ("ford_escort.yaml",)
#: the kinds of condition of the test_out split (docs/benchmark.md)
TEST_OUT_KINDS = ("tyre_size", "vehicle", "mu_speed", "rough_road", "mu_jump", "split_mu", "fault")
#: the ECU rolling radius [m] of the default tyre, kept in the "tyre change" cells
UNCALIBRATED_R_NOMINAL = 0.334

CM, MS, SS = "contact_mass", "modified_string", "stretched_string"


def _tyre_path(name: str) -> str:
    from abs_gym._paths import config_path

    return str(config_path("tyre", name))


def _vehicle_path(name: str) -> str:
    from abs_gym._paths import config_path

    return str(config_path("vehicle", name))


#: a test_out cell's (kind, label, reset options, env kwargs)
Spec = tuple[str, str, dict, dict]


def _tyre_size_specs() -> list[Spec]:
    specs: list[Spec] = []
    # tyre_size: the size variants of the default tyre (ECU calibration unchanged: the
    # package's own, as for every cell)
    for tir, size in zip(TEST_OUT_TYRE_FILES, ("205/60R15", "255/40R18"), strict=True):
        for t, s, m in ((CM, "dry", "straight"), (CM, "wet", "straight"),
                        (SS, "snow", "straight"), (MS, "dry", "turn")):  # fmt: skip
            specs.append(
                (
                    "tyre_size",
                    f"tyre {size}/{t}/{s}/{m}",
                    {"tyre_model": t, "surface": s, "manoeuvre": m},
                    {"tyre": _tyre_path(tir)},
                )
            )
    return specs


def _vehicle_specs() -> list[Spec]:
    specs: list[Spec] = []
    # vehicle: the Ford Escort (CommonRoad vehicle1) with the default tyre
    for t, s, m in ((CM, "dry", "straight"), (MS, "wet", "straight"),
                    (SS, "snow", "straight"), (CM, "wet", "turn")):  # fmt: skip
        specs.append(
            (
                "vehicle",
                f"ford escort/{t}/{s}/{m}",
                {"tyre_model": t, "surface": s, "manoeuvre": m},
                {"vehicle": _vehicle_path(TEST_OUT_VEHICLE_FILES[0])},
            )
        )
    return specs


def _mu_speed_specs() -> list[Spec]:
    specs: list[Spec] = []
    # mu_speed: friction and initial speeds outside the train ranges
    ice = Surface.custom(0.15, name="ice mu 0.15")
    high = Surface.custom(1.1, name="mu 1.1")
    for t, surf, m, kmh in ((CM, ice, "straight", 50.0), (MS, ice, "turn", 50.0),
                            (CM, high, "straight", 120.0), (SS, high, "turn", 120.0),
                            (CM, "dry", "straight", 30.0), (MS, "wet", "straight", 110.0)):  # fmt: skip
        name = surf if isinstance(surf, str) else surf.name
        specs.append(
            (
                "mu_speed",
                f"{t}/{name}/{m}/{kmh:g} km/h",
                {"tyre_model": t, "surface": surf, "manoeuvre": m, "speed": kmh / 3.6},
                {},
            )
        )
    return specs


def _rough_road_specs() -> list[Spec]:
    specs: list[Spec] = []
    # rough_road: ISO 8608 roads (a new profile per seed; the seed is fixed) with tone rings
    for t, s, m, road in ((CM, "dry", "straight", "C"), (MS, "wet", "turn", "C"),
                          (SS, "snow", "straight", "C"), (CM, "dry", "straight", "D")):  # fmt: skip
        specs.append(
            (
                "rough_road",
                f"{t}/{s} road {road}, tone ring/{m}",
                {"tyre_model": t, "surface": s, "manoeuvre": m, "road": road,
                 "sensor": "tone_ring"},
                {},
            )
        )  # fmt: skip
    return specs


def _r13h_specs() -> list[Spec]:
    specs: list[Spec] = []
    # mu_jump, split_mu: the UN R13-H runs (their own friction maps and speeds)
    for t, run in ((CM, "mu_jump_high_low/jump_hl_40kmh"), (SS, "mu_jump_high_low/jump_hl_high_speed"),
                   (CM, "mu_jump_low_high")):  # fmt: skip
        specs.append(("mu_jump", f"{t}/{run}", {"tyre_model": t, "manoeuvre": run}, {}))
    for t in (CM, MS):
        specs.append(("split_mu", f"{t}/split_mu", {"tyre_model": t, "manoeuvre": "split_mu"}, {}))
    return specs


def _fault_specs() -> list[Spec]:
    specs: list[Spec] = []
    # fault: sensor, valve and pump faults (docs/sensors.md)
    for t, s, fault in (
        (CM, "dry", {"kind": "sensor_dropout", "wheel": "FL", "t_start": 0.3}),
        (CM, "wet", {"kind": "sensor_stuck", "wheel": "RR", "t_start": 0.5}),
        (MS, "dry", {"kind": "inlet_stuck", "wheel": "FR", "position": "closed"}),
        (SS, "wet", {"kind": "outlet_stuck", "wheel": "RL", "position": "closed"}),
        (CM, "snow", {"kind": "pump_weak", "wheel": "FL", "factor": 0.3}),
    ):
        specs.append(
            (
                "fault",
                f"{t}/{s}/straight/{fault['kind']} {fault['wheel']}",
                {"tyre_model": t, "surface": s, "manoeuvre": "straight", "faults": [fault]},
                {},
            )
        )
    return specs


def _ecu_radius_specs() -> list[Spec]:
    specs: list[Spec] = []
    # tyre_size, continued (appended, so the seeds above stay): the 205/60R15 with the ECU kept
    # at the default tyre's rolling radius (0.334 m), a tyre change the ECU was not told about,
    # whatever calibration the package applies to the fitted tyre
    from abs_gym.params.sensors import SensorParams

    for s in ("dry", "wet"):
        specs.append(
            (
                "tyre_size",
                f"tyre 205/60R15, ECU 0.334 m/{CM}/{s}/straight",
                {"tyre_model": CM, "surface": s, "manoeuvre": "straight"},
                {"tyre": _tyre_path(TEST_OUT_TYRE_FILES[0]),
                 "sensor": SensorParams(kind="ideal", r_nominal=UNCALIBRATED_R_NOMINAL)},
            )
        )  # fmt: skip
    return specs


def _test_out_specs() -> list[Spec]:
    """(kind, label, reset options, env kwargs) of the test_out cells, in order (their index
    is their seed's offset: a new cell is appended)."""
    return [
        *_tyre_size_specs(), *_vehicle_specs(), *_mu_speed_specs(), *_rough_road_specs(),
        *_r13h_specs(), *_fault_specs(), *_ecu_radius_specs(),
    ]  # fmt: skip


def test_out_cells() -> list[BenchCell]:
    """The held-out cells (module docstring), seeds ``TEST_OUT_SEED + i``."""
    return [
        BenchCell("test_out", label, kind, opts, kw, TEST_OUT_SEED + i)
        for i, (kind, label, opts, kw) in enumerate(_test_out_specs())
    ]


test_out_cells.__test__ = False
