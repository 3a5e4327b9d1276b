"""The shipped robust policy (agents/pretrained/ppo_slip_robust, configs/train/robust.yaml seed 3):
its saved ECU settings and held-out cells where the earlier policies failed."""

from __future__ import annotations

from pathlib import Path

import pytest

from agents.benchmark.splits import test_in_cells, test_out_cells
from agents.evaluate import resolve_policy

ROBUST = Path(__file__).resolve().parents[1] / "agents" / "pretrained" / "ppo_slip_robust"


@pytest.fixture(scope="module")
def policy():
    return resolve_policy(str(ROBUST))


def test_the_policy_brings_its_ecu(policy):
    env = next(c for c in test_in_cells()).make_env(policy)
    try:
        task = env.unwrapped.core.task
        assert task.radius_adaptation and task.sensor_monitor and task.free_wheel_reference
    finally:
        env.close()


@pytest.mark.parametrize(
    "label",
    [
        "tyre 205/60R15, ECU 0.334 m/contact_mass/dry/straight",  # a tyre change the ECU was not told
        "contact_mass/wet/straight/sensor_stuck RR",
        "tyre 255/40R18/contact_mass/wet/straight",
        # the car yaws with a dead front-right brake: without the ECU's free-wheel reference
        # its speed estimate ran away and the slip loop released every brake (docs/sensors.md)
        "modified_string/dry/straight/inlet_stuck FR",
    ],
)
def test_held_out_cells_no_longer_than_bosch(policy, label):
    cell = next(c for c in test_out_cells() if c.label == label)
    got = cell.run(policy)["braking_distance_m"]
    bosch = cell.run(resolve_policy("bosch"))["braking_distance_m"]
    assert got <= bosch, (label, got, bosch)
