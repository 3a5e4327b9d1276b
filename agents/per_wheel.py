"""A per-wheel policy for SB3: one small network shared by the four wheels, as an ABS ECU runs
one control law per wheel channel.

``PerWheelPolicy`` (an :class:`~stable_baselines3.common.policies.ActorCriticPolicy`; config
``policy: PerWheelPolicy``, PPO / A2C) computes each wheel's action from that wheel's own
signals, its axle partner's, the car's and the driver's:

* the wheel: speed, angular acceleration, caliper pressure, previous action, ECU slip estimate
  (observation indices 0-11, 18-21, 23-26 of the wheel);
* its axle partner (FL-FR, RL-RR): speed and ECU slip estimate;
* the car: master-cylinder pressure, longitudinal acceleration, the two speed estimates
  (12, 13, 17, 22);
* the lateral signals (lateral acceleration, yaw rate, hand-wheel angle: 14, 15, 16) times
  the wheel's side (+1 left, -1 right), so that a right wheel sees the mirror image of what a
  left wheel sees in the mirrored manoeuvre;
* the wheel's axle (+1 front, -1 rear): the front and rear laws may differ.

The same weights serve the four wheels (one output each), so the policy is left-right mirror
equivariant by construction (``tests/test_per_wheel.py``): swapping the left and right wheels'
signals and negating the lateral ones swaps the actions. What a wheel learns on its own signals
holds when another wheel behaves as it never did in training (a valve fault, split mu, a sensor
replaced by its partner's): the other wheels' laws do not read that wheel's pressure or
acceleration. The value function is an ordinary MLP on the whole observation.

Input: the env's observation as the learner sees it (27 entries, after VecNormalize; the
slip-target and rate modes with four channels, ``learner.slip_features`` off).
"""

from __future__ import annotations

import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from torch import nn

from abs_gym.envs import observation as ob
from abs_gym.errors import ConfigError

#: per wheel FL, FR, RL, RR: its side (+1 left), its axle (+1 front), its axle partner
SIDE = (1.0, -1.0, 1.0, -1.0)
AXLE = (1.0, 1.0, -1.0, -1.0)
PARTNER = (1, 0, 3, 2)
#: observation indices of the per-wheel signals (index + wheel), the car's and the lateral ones
OWN = (ob.O_OMEGA, ob.O_ALPHA, ob.O_P, ob.O_PREV, ob.O_KHAT)
FROM_PARTNER = (ob.O_OMEGA, ob.O_KHAT)
CAR = (ob.O_PM, ob.O_AX, ob.O_VEST, ob.O_VHAT)
LATERAL = (ob.O_AY, ob.O_YAW, ob.O_STEER)
N_FEATURES = len(OWN) + len(FROM_PARTNER) + len(CAR) + len(LATERAL) + 1


def _mlp(n_in: int, arch: list[int], act) -> nn.Sequential:
    layers: list[nn.Module] = []
    for n in arch:
        layers += [nn.Linear(n_in, n), act()]
        n_in = n
    return nn.Sequential(*layers)


class PerWheelExtractor(nn.Module):
    """SB3's ``mlp_extractor``: the shared per-wheel network (actor latent: four wheels x
    ``arch[-1]``, concatenated) and the whole-observation MLP (critic latent)."""

    def __init__(self, n_obs: int, arch: list[int], act):
        super().__init__()
        if n_obs != ob.N_OBS:
            raise ConfigError(
                f"PerWheelPolicy needs the env's {ob.N_OBS}-entry observation, got {n_obs} "
                "(no privileged observation, learner.slip_features off)"
            )
        idx = []
        for w in range(4):
            idx.append(
                [i + w for i in OWN]
                + [i + PARTNER[w] for i in FROM_PARTNER]
                + list(CAR)
                + list(LATERAL)
            )
        self.register_buffer("index", torch.tensor(idx, dtype=torch.long))  # [4, F - 1]
        sign = [
            [1.0] * (N_FEATURES - 1 - len(LATERAL)) + [SIDE[w]] * len(LATERAL) for w in range(4)
        ]
        self.register_buffer("sign", torch.tensor(sign))
        self.register_buffer("axle", torch.tensor(AXLE)[:, None])
        self.pi = _mlp(N_FEATURES, arch, act)
        self.vf = _mlp(n_obs, arch, act)
        self.hidden = arch[-1]
        self.latent_dim_pi = 4 * arch[-1]
        self.latent_dim_vf = arch[-1]

    def wheel_features(self, obs: torch.Tensor) -> torch.Tensor:
        """``[batch, 4, N_FEATURES]``: each wheel's inputs (module docstring)."""
        x = obs[:, self.index] * self.sign
        return torch.cat([x, self.axle.expand(obs.shape[0], 4, 1).to(x.dtype)], dim=2)

    def forward_actor(self, obs: torch.Tensor) -> torch.Tensor:
        return self.pi(self.wheel_features(obs)).reshape(obs.shape[0], self.latent_dim_pi)

    def forward_critic(self, obs: torch.Tensor) -> torch.Tensor:
        return self.vf(obs)

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.forward_actor(obs), self.forward_critic(obs)


class PerWheelHead(nn.Module):
    """The action mean: one linear output per wheel, the same weights for the four."""

    def __init__(self, hidden: int):
        super().__init__()
        self.hidden = hidden
        self.out = nn.Linear(hidden, 1)

    def forward(self, latent: torch.Tensor) -> torch.Tensor:
        return self.out(latent.reshape(latent.shape[0], 4, self.hidden)).squeeze(2)


class PerWheelPolicy(ActorCriticPolicy):
    """The per-wheel actor (module docstring) and an MLP critic; ``net_arch`` a list of layer
    sizes (the same for the per-wheel network and the critic), default ``[64, 64]``."""

    def __init__(self, observation_space, action_space, lr_schedule, net_arch=None, **kwargs):
        if action_space.shape != (4,):
            raise ConfigError(
                f"PerWheelPolicy needs one action per wheel (4 channels), got {action_space}"
            )
        if net_arch is not None and not (
            isinstance(net_arch, list) and net_arch and all(isinstance(n, int) for n in net_arch)
        ):
            raise ConfigError(f"PerWheelPolicy: net_arch must be a list of sizes, got {net_arch!r}")
        self._arch = list(net_arch or [64, 64])
        super().__init__(observation_space, action_space, lr_schedule, net_arch=None, **kwargs)

    def _build_mlp_extractor(self) -> None:
        n_obs = int(self.features_dim)
        self.mlp_extractor = PerWheelExtractor(n_obs, self._arch, self.activation_fn)

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)
        self.action_net = PerWheelHead(self._arch[-1])
        if self.ortho_init:  # as SB3 initialises its action net
            self.action_net.apply(lambda m: self.init_weights(m, gain=0.01))
        self.optimizer = self.optimizer_class(
            self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
        )

    def _get_constructor_parameters(self) -> dict:
        data = super()._get_constructor_parameters()
        data["net_arch"] = self._arch
        return data


#: the custom policies a config may name (``hyperparams.<algo>.policy``)
CUSTOM_POLICIES = {"PerWheelPolicy": PerWheelPolicy}
