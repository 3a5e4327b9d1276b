"""The test runs of each R13-H scenario (:func:`run_specs`) and the same runs as env episodes."""

from __future__ import annotations

import functools

from abs_gym.errors import ConfigError
from abs_gym.params.road import FrictionMap
from abs_gym.sim.r13h.config import R13H_SCENARIOS, T_BRAKE, R13HConfig
from abs_gym.sim.scenarios import Scenario
from abs_gym.units import KMH, G


@functools.cache
def _default_front_axle() -> float:
    """The default car's distance from its reference point to the front axle [m]."""
    from abs_gym.params.vehicle import default_vehicle

    return default_vehicle().a


def _scenario(name: str, v0: float, p: float, cfg: R13HConfig, v_stop: float, t_max=None):
    """Straight, cruise at v0 until T_BRAKE, then the master pressure ramps to p in t_apply."""
    return Scenario(
        name=name,
        v0=v0,
        t_brake=T_BRAKE,
        steer=((0.0, 0.0),),
        pressure=((0.0, 0.0), (T_BRAKE, 0.0), (T_BRAKE + cfg.t_apply, p)),
        t_max=T_BRAKE + (30.0 if t_max is None else t_max),
        v_stop=v_stop,
    )


def _jump_x0(cfg, v_cross, decel):
    """The jump position: the ABS cycles ``t_cycle`` on the first surface, braking from
    ``v0 = v_cross + decel t_cycle``; returns (v0, X of the jump for the front axle)."""
    v0 = v_cross + decel * cfg.t_cycle
    x_brake = v0 * T_BRAKE  # cruise
    x = x_brake + v0 * cfg.t_cycle - 0.5 * decel * cfg.t_cycle**2
    return v0, x


def run_specs(name: str, cfg: R13HConfig | None = None, front_axle: float | None = None):
    """The test runs of scenario ``name``: {label: (Scenario, FrictionMap)}, the same for
    :func:`run_r13h` and the env (``manoeuvre="split_mu"`` etc.). ``front_axle``: distance
    from the car's reference point to the front axle [m] (VehicleParams.a; places the mu
    jumps). A mu jump lies where the front axle arrives after ``t_cycle`` of braking at
    0.85 mu g (the ABS cycling on the first surface); the speed at the jump is measured.
    ``front_axle`` None: the default car's (``default_vehicle().a``)."""
    cfg = R13HConfig() if cfg is None else cfg
    front_axle = _default_front_axle() if front_axle is None else front_axle
    hi, lo = cfg.mu_high, cfg.mu_low
    out = {}
    if name == "adhesion_utilisation":
        for lab, mu in (("high", hi), ("low", lo)):
            out[f"z_AL_{lab}"] = (
                _scenario(f"z_AL_{lab}", 55.0 * KMH, cfg.p_full, cfg, 14.0 * KMH),
                FrictionMap.uniform(mu),
            )
    elif name == "mu_jump_high_low":
        for lab, v_cross in (("40kmh", 40.0 * KMH), ("high_speed", cfg.v_high_speed)):
            v0, x0 = _jump_x0(cfg, v_cross, 0.85 * hi * G)
            out[f"jump_hl_{lab}"] = (
                _scenario(f"jump_hl_{lab}", v0, cfg.p_full, cfg, 3.0 * KMH),
                FrictionMap.jump(hi, lo, x0 + front_axle),
            )
    elif name == "mu_jump_low_high":
        v0, x0 = _jump_x0(cfg, 50.0 * KMH, 0.85 * lo * G)
        out["jump_lh"] = (
            _scenario("jump_lh", v0, cfg.p_full, cfg, 3.0 * KMH),
            FrictionMap.jump(lo, hi, x0 + front_axle),
        )
    elif name == "split_mu":
        out["split_mu"] = (
            _scenario("split_mu", 50.0 * KMH, cfg.p_full, cfg, 3.0 * KMH),
            FrictionMap.split(hi, lo, 0.0),  # high on the left
        )
    elif name == "no_lock_high_speed":
        for sp, v0 in (("high_speed", cfg.v_high_speed), ("40kmh", 40.0 * KMH)):
            for lab, mu in (("high", hi), ("low", lo)):
                out[f"{sp}_{lab}"] = (
                    _scenario(f"no_lock_{sp}_{lab}", v0, cfg.p_full, cfg, 3.0 * KMH),
                    FrictionMap.uniform(mu),
                )
    else:
        raise ConfigError(f"unknown R13-H scenario {name!r}; valid: {', '.join(R13H_SCENARIOS)}")
    return out


def env_episodes(front_axle: float | None = None, cfg: R13HConfig | None = None) -> dict:
    """Every R13-H test run as an env episode: {"<scenario>/<run>": (Scenario, FrictionMap)}
    (one key "split_mu" for the one-run scenario)."""
    out = {}
    for name in R13H_SCENARIOS:
        specs = run_specs(name, cfg, front_axle)
        for lab, spec in specs.items():
            out[name if len(specs) == 1 else f"{name}/{lab}"] = spec
    return out


def env_label(name: str, label: str) -> str:
    """The env ``manoeuvre`` of run ``label`` of scenario ``name`` (:func:`env_episodes`)."""
    return name if len(run_specs(name)) == 1 else f"{name}/{label}"


def env_episode_labels() -> dict[str, tuple[str, ...]]:
    """{scenario: its env episode labels} (:func:`env_episodes`)."""
    keys = tuple(env_episodes())
    return {n: tuple(k for k in keys if k == n or k.startswith(n + "/")) for n in R13H_SCENARIOS}
