"""The named episode suites (abs_gym.envs.suites) in the env and in agents.evaluate."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import abs_gym  # noqa: F401  (registers the env ids)
from abs_gym.envs.suites import ROBUST_R13H_RUNS, suite_cells
from abs_gym.errors import ConfigError
from abs_gym.sim.r13h import env_episodes
from agents.cases import benchmark_suite, suite_cases
from agents.evaluate import evaluate_policy, main

ENV = "abs_gym/AbsBraking-v2"


def test_suite_sizes_and_labels():
    assert len(suite_cells("paper")) == 18
    robust = suite_cells("robust")
    assert len(robust) == 18 * 4 + 3 * len(ROBUST_R13H_RUNS)
    assert len({c.label for c in robust}) == len(robust)
    assert len(suite_cells("r13h")) == 3 * len(env_episodes())
    rough = [c for c in robust if "road" in c.options]
    assert {c.options["road"] for c in rough} == {"B", "C"}
    assert all(c.options["sensor"] == "tone_ring" for c in robust)
    mus = sorted({round(c.options["surface"].mu, 3) for c in rough})
    assert mus == [0.2, 0.3, 0.4, 0.6, 0.68, 1.02]  # snow, wet, dry x 0.8 / 1.2
    with pytest.raises(ConfigError, match="did you mean 'robust'"):
        suite_cells("robus")
    with pytest.raises(ConfigError, match="unknown surface"):
        suite_cells("robust", surfaces=("ice",))


def test_paper_suite_cases_are_the_benchmark():
    a = benchmark_suite(2)
    b = suite_cases("paper", 2)
    assert a == b  # same cells, same seeds (the options do not take part in equality)
    assert b[0].reset_options() == {
        "tyre_model": "stretched_string",
        "surface": "dry",
        "manoeuvre": "straight",
    }


def test_env_draws_episodes_from_a_suite_reproducibly():
    def labels(seed):
        env = gym.make(ENV, suite="robust")
        out = []
        for k in range(6):
            _, info = env.reset(seed=seed + k)
            out.append((info["cell"], info["road"], info["sensor"]))
        return out

    a = labels(3)
    assert a == labels(3)
    assert len({x[0] for x in a}) > 1
    assert all(s == "tone_ring" for _, _, s in a)
    # reset options apply in every cell (the cell is still drawn)
    env = gym.make(ENV, suite="paper")
    _, info = env.reset(seed=0, options={"faults": {"kind": "sensor_stuck", "wheel": "RR"}})
    assert info["faults"][0]["wheel"] == "RR" and info["cell"]
    with pytest.raises(ConfigError, match="unknown suite"):
        gym.make(ENV, suite="papers")


def test_robust_cases_through_evaluate():
    cases = suite_cases("robust", 2, tyre_models=["contact_mass"], surfaces=["wet"],
                        manoeuvres=["straight"])  # fmt: skip
    assert len(cases) == 2 * (4 + 3)
    rows = evaluate_policy("bosch", cases[:4])
    assert rows[0]["surface"] == "wet -20% road B, tone ring" and rows[0]["seed"] == 1000
    # two seeds of a rough-road cell: two road profiles and sensor noises, two distances
    assert rows[0]["braking_distance_m"] != rows[1]["braking_distance_m"]
    assert all(np.isfinite(r["braking_distance_m"]) and not r["numerical_failure"] for r in rows)


def test_cli_suite(capsys):
    main(["--suite", "robust", "--policy", "no_abs", "--episodes", "1", "--tyre-models",
          "contact_mass", "--surfaces", "snow", "--manoeuvres", "turn"])  # fmt: skip
    out = capsys.readouterr().out
    assert "snow +20% road C, tone ring" in out and "split_mu" in out


def test_r13h_criteria_of_a_policy_through_the_env():
    """The Bosch policy driving the env through the R13-H runs gets the simulator's Bosch
    verdicts, criterion by criterion (valve mode, 2 ms, the same kernel), and the split-mu
    driver steers the env's car. The values agree to the closed loop's sensitivity: in the
    simulator the driver also steers the lead-in (-0.25 deg at the brake application), the env's
    lead-in follows the scenario's programme (0 deg), and the ABS cycles then part within
    0.2 s: z_MALS within 1 % (0.4002 / 0.4017), the hand wheel within 1 deg (39.0 / 39.3), the
    peak yaw within 0.1 deg (2.27 / 2.28; the runner's traces are cut at the stop speed),
    lane and boundary margins within 0.05 m."""
    from abs_gym.sim import r13h as R
    from agents.evaluate import make_eval_env, resolve_policy
    from agents.r13h_policy import env_runner

    pol = resolve_policy("bosch")
    runner = env_runner(pol, "contact_mass", lambda: make_eval_env(pol, default_mode=True))
    tol = {"z_MALS": (0.01, 0.0), "z_MALS_vs_k_L": (0.01, 0.0), "steer_first_2s_deg": (0, 1.0),
           "steer_total_deg": (0, 1.0), "yaw_deg": (0, 0.1), "lane_margin_m": (0, 0.05),
           "boundary_crossing_m": (0, 0.05)}  # fmt: skip
    for name in ("no_lock_high_speed", "split_mu"):
        e = R.run_r13h(name, "contact_mass", runner=runner)
        ref = R.run_r13h(name, "contact_mass", controller="bosch")
        assert e.passed == ref.passed and e.controller == "bosch"
        for c, cr in zip(e.criteria, ref.criteria, strict=True):
            assert c.name == cr.name and c.passed == cr.passed, c.name
            rel, ab = tol.get(c.name, (1e-9, 1e-9))
            assert c.value == pytest.approx(cr.value, rel=rel, abs=ab), c.name
