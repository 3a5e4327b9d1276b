# Default run of `python train.py`: PPO FROM SCRATCH (no oracle, no demonstrations, no
# privileged observation), 15-60 s on 2 CPU cores including the final evaluation.
# The env options are the task of the main id abs_gym/AbsBraking-v3 (abs_gym.envs.TASK_V3):
# the action is a target slip per wheel (env action_mode "slip_target"), held for the decision
# period (10 ms) while the env's inner wheel-slip loop tracks it every ECU period (2 ms) on the
# ECU's own slip estimate (accelerometer + wheel-speed speed estimate). The env adds the
# potential-based shaping term F = shaping_gamma Phi(s') - Phi(s), Phi = -(remaining ideal
# stopping distance)/(ideal distance), with shaping_gamma = 1, not the algorithm's gamma 0.95:
# so it is NOT Ng et al.'s invariant form for this learner; what holds is that the shaping
# terms of a stop sum to exactly the weight (the score's ranking of policies is unchanged) and
# that distance term + F is a local signal per decision (docs/training.md). Why these choices:
# docs/results.md, "Learnable from scratch"; the sizes (64 envs x 64 steps): docs/training.md,
# "Training time".
# Hyperparameters in the RL Zoo's style (one block per algorithm; the block of `algo` is
# used; keys checked against the SB3 constructor).
algo: ppo
total_timesteps: 200000     # decisions (10 ms each), summed over the envs: 18 of 18 cells
                            # on seeds 0-5 (300k before; docs/training.md, "Training time")
n_envs: 64                  # one numba call steps 64 envs: a quarter of the Python steps of 16
seed: 0
normalize_obs: true
normalize_reward: true
checkpoint_freq: 50000
env:
  action_mode: slip_target
  tyre_model: random
  surface: random
  manoeuvre: random
  speed_range_kmh: [50, 90]
  extra:
    decision_period: 0.01   # [s] action held for 5 ECU periods
    parallel: true          # env rows under prange on both cores (bit-identical to serial)
    shaping: 1.0            # potential-based shaping weight
    shaping_gamma: 1.0      # F = Phi(s') - Phi(s): sums to `shaping` per stop (not gamma-invariant)
    slip_target_mid: 0.1    # log-scale target slip: a = -1, 0, 1 -> 0.04, 0.1, 0.25
    reward_weights: {lateral: 0.0, yaw: 0.0}   # distance + shaping + lock (docs/results.md)
eval:
  freq: 50000
  episodes: 1
  seed: 10000
  surfaces: [dry, wet, snow]
  manoeuvres: [straight, turn]
  speed_kmh: [55, 85]      # validation episodes, not the 70 km/h test episodes
  background: true         # evaluations in a second process beside the training (same rows)
learner:
  slip_features: false      # the env's observation already has the ECU slip estimates
  speed_observer: false     # ... and the ECU speed estimate
  action: rate              # identity: the network's output is the env's action
  reward_shaping: 0.0       # (the older learner-side shaping; the env shapes now)
pretrain:
  method: none
hyperparams:
  ppo:
    policy: MlpPolicy
    n_steps: 64             # x 64 envs = 4096 decisions per update (as 256 x 16 before)
    batch_size: 512
    n_epochs: 10
    gamma: 0.95             # per 10 ms decision: horizon ~0.2 s, the wheel-slip dynamics
    gae_lambda: 0.95
    learning_rate: 3.0e-4
    clip_range: 0.2
    ent_coef: 0.0
    policy_kwargs:
      net_arch: [64, 64]
      activation_fn: tanh
      log_std_init: -1.0
  recurrent_ppo:            # sb3-contrib's RecurrentPPO (extra "contrib"): PPO's settings, an
    policy: MlpLstmPolicy   # LSTM of 64 units before the 64-64 heads (the history-based policy)
    n_steps: 64
    batch_size: 512
    n_epochs: 10
    gamma: 0.95
    gae_lambda: 0.95
    learning_rate: 3.0e-4
    clip_range: 0.2
    ent_coef: 0.0
    policy_kwargs:
      net_arch: [64, 64]
      activation_fn: tanh
      log_std_init: -1.0
      lstm_hidden_size: 64
  sac:
    policy: MlpPolicy
    learning_rate: 3.0e-4
    buffer_size: 200000
    batch_size: 256
    learning_starts: 2000
    gamma: 0.95
    tau: 0.01
    train_freq: 1           # x 64 envs: 4 gradient steps per 64 decisions, one per 16 as
    gradient_steps: 4       # with the 16 envs of before (train_freq 4 then)
    policy_kwargs:
      net_arch: [64, 64]
  td3:
    policy: MlpPolicy
    learning_rate: 1.0e-3
    buffer_size: 200000
    batch_size: 256
    learning_starts: 2000
    gamma: 0.95
    train_freq: 1           # as SAC's
    gradient_steps: 4
    noise_std: 0.2
    policy_kwargs:
      net_arch: [64, 64]
