# The published configuration (docs/results.md; round 4 of "Seed robustness"): default.yaml trained
# longer, three seeds (`--seed 0/1/2`), evaluated every 50k steps on both manoeuvres; the best
# evaluation of each seed (on 55-85 km/h validation episodes) is kept. Changed from the first
# published recipe (published_v1.yaml, seed-fragile: per seed 18, 15, 15 cells <= Bosch) in two
# places: the learning rate decays linearly to 0 (lin_3e-4), and the training initial speeds are
# 50-75 km/h instead of 50-90 (above ~75 km/h the 20 deg snow turn cannot be held, Bosch ends
# 10-16 m off the path, and the squared lateral term of those episodes dominated the return and
# made the training collapse on some seeds). Unlike default.yaml it
# keeps a small lateral-deviation term (weight 0.003: in the 20 deg turn it keeps the lateral
# deviation within Bosch's; larger weights stopped the learning). PPO FROM SCRATCH (no oracle,
# no demonstrations, no privileged observation).
# The action is a target slip per wheel (env action_mode "slip_target"), held for the decision
# period (10 ms) while the env's inner wheel-slip loop tracks it every ECU period (2 ms) on the
# ECU's own slip estimate (accelerometer + wheel-speed speed estimate). The env adds the
# potential-based shaping term gamma Phi(s') - Phi(s), Phi = -(remaining ideal stopping
# distance)/(ideal distance), with the algorithm's gamma (invariant optimal policies; the
# distance terms still sum to -braking distance / ideal distance). Why these choices:
# docs/results.md, "Learnable from scratch".
# Hyperparameters in the RL Zoo's style (one block per algorithm; the block of `algo` is
# used; keys checked against the SB3 constructor).
algo: ppo
total_timesteps: 500000     # decisions (10 ms each), summed over the envs
n_envs: 16
seed: 0
normalize_obs: true
normalize_reward: true
checkpoint_freq: 50000
env:
  action_mode: slip_target
  tyre_model: random
  surface: random
  manoeuvre: random
  speed_range_kmh: [50, 75]   # training initial speeds (see above); validation 55-85, test 70
  extra:
    decision_period: 0.01   # [s] action held for 5 ECU periods
    parallel: true          # env rows under prange on both cores (bit-identical to serial; 1.25x)
    shaping: 1.0            # potential-based shaping weight
    shaping_gamma: 1.0      # F = Phi(s') - Phi(s): invariant for the episode's total distance
    slip_target_mid: 0.1    # log-scale target slip: a = -1, 0, 1 -> 0.04, 0.1, 0.25
    reward_weights: {lateral: 0.003, yaw: 0.0}   # a small lateral term (docs/results.md)
eval:
  freq: 50000
  episodes: 1
  seed: 10000
  surfaces: [dry, wet, snow]
  manoeuvres: [straight, turn]
  speed_kmh: [55, 85]      # validation episodes, not the 70 km/h test episodes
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
    n_steps: 256            # x 16 envs = 4096 decisions per update
    batch_size: 512
    n_epochs: 10
    gamma: 0.95             # per 10 ms decision: horizon ~0.2 s, the wheel-slip dynamics
    gae_lambda: 0.95
    learning_rate: lin_3e-4 # linear decay from 3e-4 to 0 (SB3 LinearSchedule)
    clip_range: 0.2
    ent_coef: 0.0
    policy_kwargs:
      net_arch: [64, 64]
      activation_fn: tanh
      log_std_init: -1.0
  recurrent_ppo:            # sb3-contrib's RecurrentPPO (extra "contrib"): PPO's settings, an
    policy: MlpLstmPolicy   # LSTM of 64 units before the 64-64 heads (the history-based policy)
    n_steps: 256
    batch_size: 512
    n_epochs: 10
    gamma: 0.95
    gae_lambda: 0.95
    learning_rate: lin_3e-4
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
    train_freq: 4           # x 16 envs: one gradient step per 16 decisions
    gradient_steps: 4
    policy_kwargs:
      net_arch: [64, 64]
  td3:
    policy: MlpPolicy
    learning_rate: 1.0e-3
    buffer_size: 200000
    batch_size: 256
    learning_starts: 2000
    gamma: 0.95
    train_freq: 4
    gradient_steps: 4
    noise_std: 0.2
    policy_kwargs:
      net_arch: [64, 64]
