"""The training VecEnv: the batched SB3 env wrapped with :class:`~agents.policy_io.PolicyIO`
and the training-only reward shaping (:class:`LearnerVecEnv`), then VecNormalize."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnvWrapper, VecMonitor, VecNormalize

from abs_gym.envs import observation as ob
from abs_gym.envs.core import BrakingCore
from abs_gym.envs.mixture import PlantMixtureVecEnv
from abs_gym.envs.sb3 import make_sb3_vec_env
from agents.config import TrainConfig
from agents.policy_io import PolicyIO


def base_core(venv) -> BrakingCore:
    """The :class:`~abs_gym.envs.core.BrakingCore` at the bottom of a VecEnv chain."""
    v = venv
    while not hasattr(v, "core"):
        if not hasattr(v, "venv"):
            raise TypeError("the VecEnv chain does not contain the abs_gym batched env")
        v = v.venv
    return v.core


def find_learner(venv) -> LearnerVecEnv:
    """The :class:`LearnerVecEnv` in a VecEnv chain (e.g. under VecNormalize)."""
    v = venv
    while not isinstance(v, LearnerVecEnv):
        if not hasattr(v, "venv"):
            raise TypeError("the VecEnv chain does not contain a LearnerVecEnv")
        v = v.venv
    return v


class LearnerVecEnv(VecEnvWrapper):
    """Wrap the batched SB3 VecEnv with :class:`PolicyIO` and the speed-potential shaping.

    Reward shaping (training only; the evaluation reports the env's own reward): with
    ``Phi = -(v/v0)^2`` (``v`` the true speed, ``v0`` the speed at brake application), each
    step gets ``shaping * (Phi(s') - Phi(s))`` added. Over an episode that ends at rest this adds
    the constant ``shaping`` (the distance terms then sum to ``1 - distance/ideal distance``,
    zero for ideal braking), so the ranking of episodes is unchanged; per step, the distance
    term plus shaping is ``2 v dt (a - mu g)/v0^2`` to first order: zero when the car decelerates
    at the surface's peak friction and negative otherwise. Without it, the benefit of braking
    harder now shows up only in later steps' distance, far beyond a 2 ms discount horizon.

    ``slip_tracking`` (training only, privileged like the oracle): each step also gets
    ``-slip_tracking dt_c mean_i min(|kappa_i - kappa_peak_i| / slip_scale, 4)`` while the car
    is faster than 3 m/s, with ``kappa`` the true slip and ``kappa_peak`` the Magic Formula's
    peak-braking-force slip (``BrakingCore.kappa_peak``): a dense signal of what the distance
    reward asks for, available within a few control periods of the action instead of over the
    whole stop. The policy itself never sees it.

    ``lateral_excess`` (training only): in the turn (a curved intended path) each step also gets
    ``-lateral_excess dt max(0, |e_lat| / ref - lateral_hinge)^2``, ``e_lat`` the lateral
    deviation from the path, ``ref`` the Bosch ABS's maximum deviation at the episode's friction
    and initial speed (``lateral_reference``, :class:`agents.lateral_reference.LateralReference`):
    zero while the car stays within the hinge's share of what the baseline does, so it asks for
    no trade of distance where the line is held, on dry roads and on snow alike.
    """

    def __init__(
        self,
        venv,
        io: PolicyIO,
        shaping: float = 1.0,
        slip_tracking: float = 0.0,
        slip_scale: float = 0.05,
        lateral_excess: float = 0.0,
        lateral_hinge: float = 0.9,
        lateral_reference=None,
    ):
        if lateral_excess > 0 and lateral_reference is None:
            raise ValueError("lateral_excess needs a lateral_reference")
        n = io.n_obs(venv.observation_space.shape[0])
        bound = max(ob.OBS_BOUND, 2.0)
        obs_space = spaces.Box(-bound, bound, (n,), np.float64)
        super().__init__(venv, observation_space=obs_space, action_space=venv.action_space)
        self.core = base_core(venv)
        # the record of what the action and the observation mean, saved with the model; the
        # features turn wheel speeds into speeds with the training env ECU's rolling radius
        self.io = dataclasses.replace(
            io, semantics=self.core.action_semantics(), r_nominal=self.core.r_nominal
        )
        self.shaping = float(shaping)
        self.slip_tracking = float(slip_tracking)
        self.slip_scale = float(slip_scale)
        self._continuous = isinstance(venv.action_space, spaces.Box)
        self._raw = None
        self._v0 = np.ones(venv.num_envs)
        self._v = np.ones(venv.num_envs)
        self._vhat = None
        self.lateral_excess = float(lateral_excess)
        self.lateral_hinge = float(lateral_hinge)
        self.lateral_reference = lateral_reference
        self._lat_ref = np.full(venv.num_envs, np.inf)

    def _set_lateral_refs(self, rows) -> None:
        """The reference deviation of the episodes starting in ``rows`` (inf: a straight stop)."""
        if self.lateral_excess <= 0:
            return
        b = self.core.batch
        ref = self.lateral_reference(b.mu_peak()[rows], self._v0[rows])
        self._lat_ref[rows] = np.where(b.path_curvature()[rows] != 0.0, ref, np.inf)

    def _lateral_penalty(self) -> np.ndarray:
        z = np.abs(self.core.batch.lateral_deviation()) / self._lat_ref - self.lateral_hinge
        return self.lateral_excess * self.core.decision_period * np.maximum(z, 0.0) ** 2

    @property
    def raw_obs(self):
        """The env's own (not yet PolicyIO-transformed) observations of the last step/reset."""
        return self._raw

    def reset(self):
        io = self.io
        self._raw = self.venv.reset()
        self._v0 = np.maximum(self.core.batch.speed(), 0.1)
        self._v = self._v0.copy()
        self._set_lateral_refs(np.arange(self.num_envs))
        self._vhat = io.observer_init(self._raw)
        return io.observe(self._raw, self._vhat)

    def step_async(self, actions):
        if self._continuous:
            actions = self.io.act(actions, self._raw)
        self.venv.step_async(actions)  # valve mode: the discrete actions pass through

    def _end_speeds(self, v_now, dones, infos) -> np.ndarray:
        """Speed credited at the end of each finished episode (and its terminal observation
        turned into the network's input)."""
        io = self.io
        v_end = v_now.copy()
        for i in np.nonzero(dones)[0]:
            info = infos[i]
            if info.get("numerical_failure", False):
                v_end[i] = self._v0[i]  # no shaping credit for a failure
            elif info.get("TimeLimit.truncated", False):
                v_end[i] = info["terminal_observation"][ob.O_VEST] / ob.S_SPEED
            else:
                v_end[i] = 0.0
            term = info["terminal_observation"]
            vh = io.observer_step(self._vhat[i : i + 1], term)
            info["terminal_observation"] = io.observe(term, vh)
        return v_end

    def _slip_penalty(self, v_now, dones) -> np.ndarray:
        core = self.core
        err = np.abs(core.batch.slips() - core.kappa_peak)
        pen = np.minimum(err / self.slip_scale, 4.0).mean(axis=1)
        pen[(v_now < 3.0) | dones] = 0.0
        return self.slip_tracking * core.control_period * pen

    def step_wait(self):
        io = self.io
        obs, rew, dones, infos = self.venv.step_wait()
        v_now = self.core.batch.speed()
        v_end = self._end_speeds(v_now, dones, infos)
        shaped = rew + self.shaping * (self._v**2 - v_end**2) / self._v0**2
        if self.slip_tracking > 0:
            shaped = shaped - self._slip_penalty(v_now, dones)
        if self.lateral_excess > 0:
            shaped = shaped - self._lateral_penalty()
        self._v = v_now
        if dones.any():
            self._v0[dones] = np.maximum(v_now[dones], 0.1)
            self._set_lateral_refs(np.nonzero(dones)[0])
        self._raw = obs
        self._vhat = io.observer_step(self._vhat, obs)
        if dones.any():
            self._vhat[dones] = io.observer_init(obs[dones])
        return io.observe(obs, self._vhat), shaped.astype(np.float32), dones, infos


def make_learner_vec_env(
    venv,
    io: PolicyIO,
    shaping: float = 1.0,
    slip_tracking: float = 0.0,
    slip_scale: float = 0.05,
    **lateral,
) -> LearnerVecEnv:
    """``venv`` wrapped in a :class:`LearnerVecEnv` (see there; ``lateral``: its
    ``lateral_excess``, ``lateral_hinge``, ``lateral_reference``)."""
    return LearnerVecEnv(
        venv, io, shaping, slip_tracking=slip_tracking, slip_scale=slip_scale, **lateral
    )


def make_train_env(
    cfg: TrainConfig, run_dir: Path | None = None, vecnormalize_path: Path | None = None
):
    """The SB3 VecEnv (batched numba env, no subprocesses; with ``env.plants`` one core per
    plant, :class:`~abs_gym.envs.mixture.PlantMixtureVecEnv`) wrapped in VecNormalize."""
    if cfg.env.plants:
        venv = PlantMixtureVecEnv(cfg.n_envs, cfg.env.plants, seed=cfg.seed, **cfg.env_kwargs())
    else:
        venv = make_sb3_vec_env(cfg.n_envs, seed=cfg.seed, **cfg.env_kwargs())
    venv = VecMonitor(venv)  # episode statistics of the env's own reward
    lc = cfg.learner
    venv = make_learner_vec_env(
        venv, cfg.io, lc.reward_shaping, slip_tracking=lc.slip_tracking, slip_scale=lc.slip_scale,
        lateral_excess=lc.lateral_excess, lateral_hinge=lc.lateral_hinge,
        lateral_reference=lc.reference(),
    )  # fmt: skip
    if vecnormalize_path is not None:
        venv = VecNormalize.load(str(vecnormalize_path), venv)
        venv.training = True
    elif cfg.normalize_obs or cfg.normalize_reward:
        gamma = float(cfg.hyperparams.get("gamma", 0.99))
        venv = VecNormalize(
            venv, norm_obs=cfg.normalize_obs, norm_reward=cfg.normalize_reward, gamma=gamma
        )
    return venv
