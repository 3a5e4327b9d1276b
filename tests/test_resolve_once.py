"""The surface, road and tyre model are resolved once, at the entry, into one RunSpec that
travels down (abs_gym.sim.spec; docs/architecture.md, "Resolve once"): counted here by
wrapping the three resolvers wherever a module holds them."""

from __future__ import annotations

import sys
from collections import Counter

import numpy as np
import pytest

from abs_gym.params.enums import TyreModel
from abs_gym.params.road import FrictionMap, RoadProfile
from abs_gym.sim import spec as spec_mod
from abs_gym.sim.api import simulate
from abs_gym.sim.batch import VehicleBatch
from abs_gym.sim.scenarios import get_scenario
from abs_gym.sim.simulator import Simulator
from abs_gym.sim.spec import RunSpec


@pytest.fixture
def calls(monkeypatch):
    """Counter of the calls of TyreModel.parse, resolve_surface and road_profile."""
    n: Counter = Counter()
    parse = TyreModel.parse.__func__

    def counted_parse(cls, value):
        n["TyreModel.parse"] += 1
        return parse(cls, value)

    monkeypatch.setattr(TyreModel, "parse", classmethod(counted_parse))
    for name in ("resolve_surface", "road_profile"):
        orig = getattr(spec_mod, name)

        def counted(*a, _orig=orig, _name=name, **k):
            n[_name] += 1
            return _orig(*a, **k)

        for mod in list(sys.modules.values()):  # every module that imported it by name
            if getattr(mod, name, None) is orig:
                monkeypatch.setattr(mod, name, counted)
    return n


ONCE = {"TyreModel.parse": 1, "resolve_surface": 1, "road_profile": 1}


@pytest.mark.parametrize(
    "surface, road",
    [("dry", None), (FrictionMap.split(0.8, 0.3), None), ("wet", "A")],
)
def test_simulate_resolves_once(calls, surface, road):
    res = simulate("straight", "contact_mass", surface, controller="bosch", road=road, v0=12.0)
    assert res.metrics["stopped"]
    assert dict(calls) == ONCE


def test_an_r13h_test_parses_its_tyre_model_once(calls):
    """An R13-H test fixes its own surfaces (each run resolves its friction map); the tyre
    model is parsed once for all its runs and adhesion sweeps."""
    from abs_gym.sim.r13h import clear_cache

    clear_cache()  # the Appendix 2 sweeps run again
    res = simulate("split_mu", "contact_mass", controller="bosch")
    assert res.metrics["k_H"] > 0
    assert calls["TyreModel.parse"] == 1 and calls["road_profile"] == 0


def test_simulator_run_and_batch_configure_resolve_once(calls):
    sim = Simulator()
    sim.run(get_scenario("straight", v0=8.0), "modified_string", "snow")
    assert dict(calls) == ONCE
    b = VehicleBatch(2)
    calls.clear()
    b.configure(1, "turn", 2, FrictionMap.split(0.8, 0.3), road=RoadProfile("B", seed=3))
    assert dict(calls) == ONCE


def test_env_reset_resolves_once_per_row(calls):
    import gymnasium as gym

    import abs_gym  # noqa: F401  (registers the ids)

    env = gym.make_vec("abs_gym/AbsBraking-v3", num_envs=3)
    calls.clear()
    env.reset(seed=0)
    assert dict(calls) == {k: 3 for k in ONCE}  # the env's reset: one RunSpec per row


def test_a_run_spec_holds_resolved_values_only():
    s = RunSpec.of("contact_mass", FrictionMap.uniform(0.4), "C")
    assert s.tyre_model is TyreModel.CONTACT_MASS and s.surface.mu == 0.4
    assert s.road == RoadProfile("C")
    for bad in (
        ("contact_mass", s.surface),
        (TyreModel.CONTACT_MASS, "dry"),
        (TyreModel.CONTACT_MASS, FrictionMap.uniform(0.4)),
        (TyreModel.CONTACT_MASS, s.surface, "C"),
    ):
        with pytest.raises(TypeError, match="RunSpec"):
            RunSpec(*bad)
    # the inner path gives what the entry gives
    sim = Simulator()
    a = sim.run(get_scenario("straight", v0=10.0), "contact_mass", "wet")
    b = sim.run_spec(a.scenario, RunSpec.of("contact_mass", "wet"))
    np.testing.assert_array_equal(a.traces["speed"], b.traces["speed"])
