"""Training across plants: one SB3 VecEnv over several plants (tyre file, vehicle, sensors).

A :class:`~abs_gym.envs.core.BrakingCore` simulates one plant (its vehicle, tyre file, brakes
and ECU sensors are constructor options; the tyre model, surface, manoeuvre, speed, road and
faults are drawn per episode). :class:`PlantMixtureVecEnv` puts several cores side by side, one
per plant, each with its share of the rows, and presents them to Stable-Baselines3 as one
``VecEnv`` of ``num_envs`` rows (rows ``0 .. n_0 - 1`` the first plant's, and so on): domain
randomisation over a fixed set of plants, every plant in every rollout. Each core steps its
rows in one numba call, so a step costs one call per plant.

The plants share everything but what a plant entry names (:data:`PLANT_KEYS`); they must agree
on what the action and the observation mean (:meth:`BrakingCore.action_semantics`), or the
constructor raises ConfigError naming the difference. :attr:`PlantMixtureVecEnv.core` is a view
of the cores with the part of the core interface a training wrapper reads (``batch.speed()``,
``batch.slips()``, ``batch.lateral_deviation()``, ``batch.mu_peak()``,
``batch.path_curvature()``, ``kappa_peak``, ``control_period``, ``action_semantics()``, ``r_nominal``):
``agents.learner_env`` wraps a mixture as it wraps one core.

    venv = PlantMixtureVecEnv(16, [{}, {"tyre": "configs/tyre/pac2002_185_65R15.tir"},
                                   {"vehicle": "configs/vehicle/bmw320i_laden.yaml",
                                    "sensor": "tone_ring"}], seed=0, action_mode="slip_target")
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from abs_gym.envs.config import CoreConfig
from abs_gym.envs.core import BrakingCore, semantics_differences
from abs_gym.envs.sb3 import AbsBrakingSB3VecEnv
from abs_gym.errors import ConfigError
from abs_gym.params.loading import unknown_key_message

#: the constructor options a plant entry may set (the rest are common to all plants)
PLANT_KEYS = ("tyre", "vehicle", "transient", "brakes", "sensor")


def split_rows(num_envs: int, n_plants: int) -> list[int]:
    """Rows per plant: ``num_envs`` shared as evenly as possible, the first plants taking the
    remainder (``split_rows(16, 6)`` = ``[3, 3, 3, 3, 2, 2]``)."""
    if n_plants < 1:
        raise ConfigError("a plant mixture needs at least one plant")
    if num_envs < n_plants:
        raise ConfigError(f"{num_envs} envs cannot hold {n_plants} plants (at least one row each)")
    q, r = divmod(int(num_envs), int(n_plants))
    return [q + (1 if i < r else 0) for i in range(n_plants)]


def _config_file(value: Any) -> Any:
    """A file option as given, or, for a relative path that does not exist from the working
    directory, the package's config file of that name (``"tyre/pac2002_185_65R15.tir"``,
    ``"configs/vehicle/bmw320i_laden.yaml"``): plant lists that work from any directory."""
    if not isinstance(value, (str, Path)) or not str(value).endswith((".tir", ".yaml", ".yml")):
        return value
    p = Path(value)
    if p.is_absolute() or p.exists():
        return value
    from abs_gym._paths import config_dir

    parts = p.parts[1:] if p.parts and p.parts[0] == "configs" else p.parts
    q = config_dir().joinpath(*parts)
    if not q.exists():
        raise ConfigError(f"plant file {value!r} not found (nor as {'/'.join(parts)} in configs/)")
    return str(q)


def check_plants(plants: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The plant entries as dicts, each key checked against :data:`PLANT_KEYS`, file names
    resolved (a path relative to the package's ``configs/`` works from any directory)."""
    if isinstance(plants, Mapping) or not isinstance(plants, Sequence) or not plants:
        raise ConfigError(f"plants must be a non-empty list of mappings, got {plants!r}")
    out = []
    for i, p in enumerate(plants):
        if not isinstance(p, Mapping):
            raise ConfigError(f"plants[{i}] must be a mapping of {PLANT_KEYS}, got {p!r}")
        for k in p:
            if k not in PLANT_KEYS:
                raise ConfigError(unknown_key_message(k, PLANT_KEYS, f"plants[{i}]"))
        out.append({k: _config_file(v) for k, v in p.items()})
    return out


class _Batches:
    """The cores' batches as one: the signals a training wrapper reads, concatenated."""

    def __init__(self, cores: Sequence[BrakingCore]):
        self._cores = cores

    def speed(self) -> np.ndarray:
        return np.concatenate([c.batch.speed() for c in self._cores])

    def slips(self) -> np.ndarray:
        return np.concatenate([c.batch.slips() for c in self._cores])

    def lateral_deviation(self) -> np.ndarray:
        return np.concatenate([c.batch.lateral_deviation() for c in self._cores])

    def mu_peak(self) -> np.ndarray:
        return np.concatenate([c.batch.mu_peak() for c in self._cores])

    def path_curvature(self) -> np.ndarray:
        return np.concatenate([c.batch.path_curvature() for c in self._cores])


class MixtureCoreView:
    """What a training wrapper reads from a core, over all plants' rows (module docstring)."""

    def __init__(self, cores: Sequence[BrakingCore]):
        self.cores = tuple(cores)
        self.n = sum(c.n for c in self.cores)
        self.batch = _Batches(self.cores)
        first = self.cores[0]
        self.control_period = first.control_period
        self.decision_period = first.decision_period
        #: the first plant's ECU rolling radius (each plant's own: ``radii``)
        self.r_nominal = first.r_nominal
        self.radii = tuple(c.r_nominal for c in self.cores)

    @property
    def kappa_peak(self) -> np.ndarray:
        return np.concatenate([c.kappa_peak for c in self.cores])

    def action_semantics(self) -> dict[str, Any]:
        return self.cores[0].action_semantics()


class PlantMixtureVecEnv(VecEnv):
    """SB3 VecEnv of ``num_envs`` rows over the ``plants`` (module docstring).

    ``plants``: a list of mappings of :data:`PLANT_KEYS` (``{}``: the common options' plant);
    ``seed``: row ``i`` of the mixture gets ``seed + i`` as :class:`AbsBrakingSB3VecEnv` does;
    ``common``: the env options of every plant (as ``AbsBrakingEnv``)."""

    def __init__(
        self,
        num_envs: int,
        plants: Sequence[Mapping[str, Any]],
        seed: int | None = None,
        **common: Any,
    ):
        plants = check_plants(plants)
        clash = sorted(k for p in plants for k in p if k in common)
        if clash:
            raise ConfigError(f"plant options also given as common env options: {clash}")
        base = CoreConfig.of(**common)  # the common options once; each plant changes its own
        rows = split_rows(num_envs, len(plants))
        self.plants = plants
        self.rows = rows
        self.envs: list[AbsBrakingSB3VecEnv] = []
        start = 0
        for p, n in zip(plants, rows, strict=True):
            s = None if seed is None else int(seed) + start
            self.envs.append(AbsBrakingSB3VecEnv(n, seed=s, config=base.replace(**p)))
            start += n
        ref = self.envs[0].core.action_semantics()
        for i, e in enumerate(self.envs[1:], start=1):
            diff = semantics_differences(ref, e.core.action_semantics())
            if diff:
                raise ConfigError(
                    f"plants[{i}] changes what the action or observation means: " + "; ".join(diff)
                )
        self.core = MixtureCoreView([e.core for e in self.envs])
        self._bounds = np.cumsum([0, *rows])
        e0 = self.envs[0]
        super().__init__(int(num_envs), e0.observation_space, e0.action_space)
        self.render_mode = None

    def _parts(self, x):
        b = self._bounds
        return [x[b[k] : b[k + 1]] for k in range(len(self.envs))]

    # ---- VecEnv API ----
    def seed(self, seed: int | None = None):
        if seed is None:
            return [None] * self.num_envs
        out = []
        for e, lo in zip(self.envs, self._bounds[:-1], strict=True):
            out += e.seed(int(seed) + int(lo))
        return out

    def reset(self):
        obs = np.concatenate([e.reset() for e in self.envs])
        self.reset_infos = [d for e in self.envs for d in e.reset_infos]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        for e, a in zip(self.envs, self._parts(actions), strict=True):
            e.step_async(a)

    def step_wait(self):
        parts = [e.step_wait() for e in self.envs]
        obs = np.concatenate([p[0] for p in parts])
        rewards = np.concatenate([p[1] for p in parts])
        dones = np.concatenate([p[2] for p in parts])
        infos = [d for p in parts for d in p[3]]
        return obs, rewards, dones, infos

    def close(self) -> None:
        for e in self.envs:
            e.close()

    def _owners(self, indices):
        for i in self._get_indices(indices):
            k = int(np.searchsorted(self._bounds, i, side="right")) - 1
            yield self.envs[k], i - int(self._bounds[k])

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [e.get_attr(attr_name, [j])[0] for e, j in self._owners(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        for e, j in self._owners(indices):
            e.set_attr(attr_name, value, [j])

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        return [
            e.env_method(method_name, *method_args, indices=[j], **method_kwargs)[0]
            for e, j in self._owners(indices)
        ]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        return [None for _ in range(self.num_envs)]
