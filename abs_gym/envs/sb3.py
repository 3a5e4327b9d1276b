"""Stable-Baselines3 adapter: the batched braking env as an SB3 ``VecEnv`` (no subprocesses).

SB3 expects same-step autoreset with the last observation in ``infos[i]["terminal_observation"]``
and ``infos[i]["TimeLimit.truncated"]`` on truncation; this adapter drives the same
:class:`~abs_gym.envs.core.BrakingCore` as the Gymnasium envs (one numba call per step for all
envs) and provides exactly that. Bad rows as in the Gymnasium vector env: a step failure ends
that episode (``numerical_failure``, ``error``), a failed lead-in at a reset is re-drawn and
reported in that row's info (``reset_redraws``, ``reset_errors``; ``reset_infos`` after
``reset()``).

SB3 (2.x) takes only its own ``VecEnv`` class or a single ``gymnasium.Env``: given a Gymnasium
``VectorEnv`` it raises ``ValueError`` ("... not a Gymnasium environment", SB3 2.9.2).
:func:`to_sb3` turns the env of ``gymnasium.make_vec(id, num_envs=N)`` (the id's defaults and
the kwargs) into this adapter; :func:`make_sb3_vec_env` builds one from kwargs (the env
class's defaults).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from abs_gym.envs.config import CoreConfig
from abs_gym.envs.core import BrakingCore


class AbsBrakingSB3VecEnv(VecEnv):
    """SB3 VecEnv over ``num_envs`` batched braking episodes; kwargs as ``AbsBrakingEnv``."""

    def __init__(
        self,
        num_envs: int,
        seed: int | None = None,
        *,
        core: BrakingCore | None = None,
        config: CoreConfig | None = None,
        **kwargs,
    ):
        if core is not None and (kwargs or config is not None or core.n != int(num_envs)):
            raise TypeError(
                "AbsBrakingSB3VecEnv: give either a core of num_envs rows or options (config, kwargs)"
            )
        if core is None:
            core = BrakingCore(int(num_envs), CoreConfig.of(config, **kwargs))
        self.core = core
        self.render_mode = None
        super().__init__(
            int(num_envs), self.core.single_observation_space(), self.core.single_action_space()
        )
        from gymnasium.utils import seeding

        base = seed
        self._rngs = [
            seeding.np_random(None if base is None else base + i)[0] for i in range(self.num_envs)
        ]
        self._actions = None

    # ---- VecEnv API ----
    def reset(self):
        from gymnasium.utils import seeding

        for i, s in enumerate(self._seeds):  # set by VecEnv.seed(); used at the next reset
            if s is not None:
                self._rngs[i] = seeding.np_random(int(s))[0]
        self._seeds = [None] * self.num_envs
        rows = list(range(self.num_envs))
        redrawn = self.core.reset_drawn(rows, self.core.options, self._rngs)
        self.reset_infos = [self.core.choice_info(i) for i in rows]
        for i, whys in redrawn.items():
            self.reset_infos[i].update(reset_redraws=len(whys), reset_errors=list(whys))
        return self.core.OBS.copy()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        core = self.core
        cmd = core.commands(self._actions)
        core.step(cmd)
        obs = core.OBS.copy()
        rewards = core.TERMS.sum(axis=1).astype(np.float32)
        term = core.FLAGS[:, 0]
        trunc = core.FLAGS[:, 1]
        dones = term | trunc
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if dones.any():
            rows = list(np.nonzero(dones)[0])
            for i in rows:
                d = core.final_info(i)
                d.update(core.choice_info(i))
                d["terminal_observation"] = obs[i].copy()
                d["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
                infos[i] = d
            for i, whys in core.reset_drawn(rows, core.options, self._rngs).items():
                infos[i].update(reset_redraws=len(whys), reset_errors=list(whys))
            obs[dones] = core.OBS[dones]
        return obs, rewards, dones.copy(), infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [
            getattr(self, attr_name, getattr(self.core, attr_name, None))
            for _ in self._get_indices(indices)
        ]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(
        self, method_name: str, *method_args, indices=None, **method_kwargs
    ) -> list[Any]:
        fn = getattr(self.core, method_name)
        return [fn(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        return [None for _ in range(self.num_envs)]


def make_sb3_vec_env(num_envs: int, seed: int | None = 0, **env_kwargs: Any) -> AbsBrakingSB3VecEnv:
    """The batched braking env as an SB3 VecEnv (kwargs as ``AbsBrakingEnv``)."""
    return AbsBrakingSB3VecEnv(num_envs, seed=seed, **env_kwargs)


def to_sb3(venv, seed: int | None = None) -> AbsBrakingSB3VecEnv:
    """The batched env of ``gymnasium.make_vec(id, num_envs=N, **kwargs)`` (the ids' vector entry
    point, :class:`~abs_gym.envs.vector.AbsBrakingVectorEnv`) as an SB3 VecEnv on the same core,
    so with the id's registered defaults::

        venv = to_sb3(gymnasium.make_vec("abs_gym/AbsBraking-v3", num_envs=16))
        model = stable_baselines3.PPO("MlpPolicy", venv, seed=0).learn(300_000)

    The two share the core's state: step only the returned env. ``seed``: the rows' first seeds
    (row ``i`` gets ``seed + i``); SB3's ``seed=`` of the algorithm reseeds them anyway."""
    core = getattr(getattr(venv, "unwrapped", venv), "core", None)
    if not isinstance(core, BrakingCore):
        raise TypeError(
            "to_sb3 needs the batched abs_gym env of gymnasium.make_vec(id, num_envs=N) "
            "(vectorization_mode 'vector_entry_point', the default for the abs_gym ids), "
            f"got {type(venv).__name__}"
        )
    return AbsBrakingSB3VecEnv(core.n, seed=seed, core=core)
