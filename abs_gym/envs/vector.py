"""``AbsBrakingVectorEnv``: N braking episodes stepped by one numba call.

A :class:`gymnasium.vector.VectorEnv` over :class:`~abs_gym.envs.core.BrakingCore` (the same
core as the single env: no second copy of physics or reward). Each row has its own random
generator; ``reset(seed=s)`` seeds row ``i`` with ``s + i``, so row ``i`` runs exactly the
episodes of ``AbsBrakingEnv`` reset with seed ``s + i`` (tested step for step).

Autoreset: Gymnasium 1.x ``NEXT_STEP`` (the default mode): the step after a row's episode ended
resets that row (its action is ignored) and returns the first observation of the new episode
with reward 0 and ``terminated = truncated = False``. ``autoreset_mode=AutoresetMode.SAME_STEP``
resets in the same step and puts the last observation in ``info["final_obs"]`` and the last
info in ``info["final_info"]``.

``info`` is a dict of arrays (Gymnasium's vector convention, with ``_key`` masks): the
per-episode choice (``tyre_model``, ``surface``, ``manoeuvre``, ``road``, ``cell``, ``sensor`` as object
arrays of plain strings, ``mu``, ``faults`` as lists of dicts), the reward terms, and at an episode's end its score
(``braking_distance_m`` ...; see ``AbsBrakingEnv``) masked to the rows that ended.

A bad row does not stop the batch. A step that fails numerically ends that row's episode:
``terminated``, ``info["numerical_failure"]`` True and ``info["error"]`` (which row, which
state or bound, the time) masked to it; the other rows step on unchanged, and the row starts a
new episode at its autoreset. A reset (or autoreset) whose lead-in fails numerically is re-drawn
from the row's own generator (its next draw: new road seed, tyre, surface, speed ...) until it
is healthy; ``info["reset_redraws"]`` (how many draws failed) and ``info["reset_errors"]`` (why,
each naming the row and its draw) report it, masked to the rows re-drawn, and
``core.reset_redraws`` / ``core.step_failures`` count them per row since construction. Row
``i`` then no longer runs exactly the episodes of the single env seeded ``s + i``, whose
``reset`` raises SimulationError instead. A row whose draws fail 17 times in a row
(``abs_gym.envs.core.MAX_REDRAWS`` + 1) raises SimulationError: its options cannot make a
healthy episode.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from abs_gym.envs import kernel as K
from abs_gym.envs.config import CoreConfig
from abs_gym.envs.core import FINAL_FLAGS, LEGACY_METRICS, SCORE_METRICS, BrakingCore
from abs_gym.envs.options import override

FINAL_KEYS = (*SCORE_METRICS, *LEGACY_METRICS, "episode_return", *FINAL_FLAGS)
CHOICE_KEYS = ("tyre_model", "surface", "manoeuvre", "mu", "road", "cell", "sensor", "faults")


class AbsBrakingVectorEnv(VectorEnv):
    """Batched ``AbsBrakingEnv`` (module docstring); takes the same keyword arguments."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        *,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode=None,
        **kwargs: Any,
    ):
        if (
            isinstance(num_envs, bool)
            or not isinstance(num_envs, (int, np.integer))
            or num_envs < 1
        ):
            raise ValueError(f"num_envs must be a positive int, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError(
                "AbsBrakingVectorEnv has no render mode (render one AbsBrakingEnv instead)"
            )
        mode = AutoresetMode(autoreset_mode)
        if mode == AutoresetMode.DISABLED:
            raise ValueError("autoreset_mode DISABLED is not supported; use NEXT_STEP or SAME_STEP")
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        self.num_envs = int(num_envs)
        self.core = BrakingCore(self.num_envs, CoreConfig.of(**kwargs))
        self.single_observation_space = self.core.single_observation_space()
        self.single_action_space = self.core.single_action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator] = [
            np.random.default_rng(None) for _ in range(self.num_envs)
        ]
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._options = self.core.options
        self.render_mode = None
        # _choice_info's per-row arrays and the choice each row was last filled from
        self._ci_cols = {
            k: np.zeros(self.num_envs) if k == "mu" else np.empty(self.num_envs, dtype=object)
            for k in CHOICE_KEYS
        }
        self._ci_src: list = [None] * self.num_envs

    @property
    def control_period(self) -> float:
        return self.core.control_period

    @property
    def decision_period(self) -> float:
        return self.core.decision_period

    def _rng_for(self, seed: int | None) -> np.random.Generator:
        # the same construction as gymnasium.utils.seeding.np_random (used by Env.reset)
        from gymnasium.utils import seeding

        return seeding.np_random(seed)[0]

    def reset(self, *, seed: int | list | None = None, options: dict | None = None):
        if seed is not None:
            seeds = (
                [int(seed) + i for i in range(self.num_envs)]
                if isinstance(seed, (int, np.integer))
                else list(seed)
            )
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed list must have {self.num_envs} entries, got {len(seeds)}")
            for i, s in enumerate(seeds):
                if s is not None:
                    self._rngs[i] = self._rng_for(s)
        self._options = override(self.core.options, options)
        if options:
            self.core.check_roads(self._options)
        rows = list(range(self.num_envs))
        redrawn = self.core.reset_drawn(rows, self._options, self._rngs)
        self._autoreset[:] = False
        info = self._choice_info(np.ones(self.num_envs, dtype=bool))
        self._redraw_info(info, redrawn)
        return self.core.OBS.copy(), info

    def _redraw_info(self, info: dict[str, Any], redrawn: dict[int, list[str]]) -> None:
        """``info["reset_redraws"]`` (failed draws before the row's new episode) and
        ``info["reset_errors"]`` (why each failed), masked to the rows re-drawn now."""
        if not redrawn:
            return
        n = np.zeros(self.num_envs, dtype=np.int64)
        errs = np.empty(self.num_envs, dtype=object)
        mask = np.zeros(self.num_envs, dtype=bool)
        for i, whys in redrawn.items():
            n[i] = len(whys)
            errs[i] = list(whys)
            mask[i] = True
        info["reset_redraws"] = n
        info["_reset_redraws"] = mask
        info["reset_errors"] = errs
        info["_reset_errors"] = mask.copy()

    def _choice_info(self, mask: np.ndarray) -> dict[str, Any]:
        """The episode choices of every row (per-row arrays) for ``info``, from
        ``BrakingCore.choice_info``. The arrays are kept and a row is refreshed only when its
        choice object changed (a reset): the per-row Python loop over the choices cost ~1 us per
        row and step (docs/performance.md)."""
        core = self.core
        cols = self._ci_cols
        src = self._ci_src
        choices = core.choices
        for i in range(self.num_envs):
            ch = choices[i]
            if ch is src[i]:
                continue
            src[i] = ch
            c = core.choice_info(i)
            for k in CHOICE_KEYS:
                cols[k][i] = c[k]
        info: dict[str, Any] = {}
        for k in CHOICE_KEYS:
            info[k] = cols[k].copy()
            info["_" + k] = mask.copy()
        return info

    def step(self, actions):
        core = self.core
        cmd = core.commands(actions)
        resetting = self._autoreset.copy()
        core.step(cmd)
        obs = core.OBS
        rewards = core.TERMS.sum(axis=1)
        terminated = core.FLAGS[:, 0].copy()
        truncated = core.FLAGS[:, 1].copy()
        ended = terminated | truncated
        stepped = ~resetting
        info = self._choice_info(np.ones(self.num_envs, dtype=bool))
        for k, name in enumerate(K.TERM_NAMES):
            info["reward_" + name] = core.TERMS[:, k].copy()
            info["_reward_" + name] = stepped.copy()
        fin = ended & stepped
        if fin.any():
            finals = {i: core.final_info(i) for i in np.nonzero(fin)[0]}
            for key in FINAL_KEYS:
                arr = np.zeros(
                    self.num_envs, dtype=bool if key in ("stopped", "numerical_failure") else float
                )
                for i, d in finals.items():
                    arr[i] = d[key]
                info[key] = arr
                info["_" + key] = fin.copy()
            errs = {i: d["error"] for i, d in finals.items() if "error" in d}
            if errs:
                e = np.empty(self.num_envs, dtype=object)
                for i, msg in errs.items():
                    e[i] = msg
                info["error"] = e
                info["_error"] = np.array([i in errs for i in range(self.num_envs)])
        mode = self.metadata["autoreset_mode"]
        if mode == AutoresetMode.NEXT_STEP:
            obs = obs.copy()
            if resetting.any():
                rows = list(np.nonzero(resetting)[0])
                redrawn = core.reset_drawn(rows, self._options, self._rngs)
                self._redraw_info(info, redrawn)
                obs[resetting] = core.OBS[resetting]
                rewards[resetting] = 0.0
                terminated[resetting] = False
                truncated[resetting] = False
                reset_info = self._choice_info(resetting)
                for k in CHOICE_KEYS:
                    info[k][resetting] = reset_info[k][resetting]
            self._autoreset = ended & stepped
        else:  # SAME_STEP
            if fin.any():
                final_obs = np.empty(self.num_envs, dtype=object)
                for i in np.nonzero(fin)[0]:
                    final_obs[i] = obs[i].copy()
                info["final_obs"] = final_obs
                info["_final_obs"] = fin.copy()
                info["final_info"] = {k: info[k].copy() for k in FINAL_KEYS if k in info}
                info["_final_info"] = fin.copy()
                rows = list(np.nonzero(fin)[0])
                self._redraw_info(info, core.reset_drawn(rows, self._options, self._rngs))
            obs = core.OBS.copy()
        return obs, rewards, terminated, truncated, info

    def truth(self, i: int) -> dict[str, Any]:
        return self.core.truth(i)

    def close_extras(self, **kwargs):
        pass
