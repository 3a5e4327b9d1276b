# The third robust recipe (the tenth session's robust.yaml; docs/robust.md), kept for its
# results; the current recipe is robust.yaml.
# The robust recipe: default.yaml's PPO from scratch (the main id's task: slip targets every
# 10 ms, the env's potential-based shaping), trained across the benchmark's train split
# (agents.benchmark.splits.TRAIN; docs/benchmark.md) instead of one plant:
# * eight plants side by side, 8 of the 64 envs each (abs_gym.envs.mixture): the default
#   235/60R16 and three more sizes of it (185/65R15, 215/60R16, 225/45R17), the default car
#   and its laden variant (+225 kg), ideal and tone-ring wheel-speed sensors. The held-out
#   sizes (205/60R15, 255/40R18) and car (Ford Escort) of test_out are never used;
# * per episode: a tyre model, a friction coefficient drawn uniformly in [0.2, 0.95], an
#   initial speed in [40, 90] km/h, the straight stop or the 20 deg turn, and a road: flat
#   (half of the episodes) or an ISO 8608 class A or B profile (a new one each episode);
# * the ECU calibrated to its tyre (the package's default) and adapting its rolling radius in
#   each episode's free-rolling lead-in (radius_adaptation: production ECUs' tyre tolerance
#   compensation; docs/sensors.md, "ECU calibration");
# * the ECU's sensor monitor (sensor_monitor: a lost or stuck wheel-speed signal replaced by
#   the axle partner's; docs/sensors.md);
# * the env's yaw-rate term (reward_weights yaw 2.0, yaw_time 6 s: -2 (6 s / t_ideal) dt
#   ((r - U c)/0.5 rad/s)^2 per ECU period, r the yaw rate, U c the path's, t_ideal = v0/(mu g)
#   the stop's ideal time): a local signal that keeps the turn on its line (without it the snow
#   turns ended 1.1-1.9 x the Bosch ABS's lateral deviation); scaled by 6 s / t_ideal, a 2 s dry
#   stop weighs its yaw errors as a 6 s snow stop does (unscaled, the dry and wet turns drifted
#   wide of Bosch's line as training went on: docs/robust.md, "The third recipe");
# * PPO's learning rate decaying linearly to 0 (lin_3e-4).
# The kept checkpoint is chosen on validation episodes, never on the test cells: 3 a cell at
# 60-80 km/h, seed 10000, spread over the eight plants and the roads above (eval.plants: train,
# agents.validation), Bosch on the very same episodes; kept is the checkpoint that misses the
# fewest validation goals (criterion episode_goals: each validation episode longer than Bosch;
# a turn cell beyond 1.05 x Bosch's lateral deviation, a margin below the benchmark's 1.1, as
# its three episodes), the shortest (summed distance / Bosch) among equals. Results per
# training seed: docs/robust.md. The previous recipe: robust_v2.yaml.
algo: ppo
total_timesteps: 400000     # decisions (10 ms each), summed over the envs
n_envs: 64                  # 8 per plant
seed: 0
normalize_obs: true
normalize_reward: true
checkpoint_freq: 25000   # a checkpoint beside every evaluation (studies/rechoose.py re-chooses among them)
env:
  action_mode: slip_target
  tyre_model: random
  surface: [0.2, 0.95]      # friction coefficient drawn uniformly per episode
  manoeuvre: random
  speed_range_kmh: [40, 90]
  plants:                   # abs_gym.envs.mixture: tyre / vehicle / sensor per plant (configs/)
    - {}
    - {sensor: tone_ring}
    - {tyre: tyre/pac2002_185_65R15.tir}
    - {tyre: tyre/pac2002_215_60R16.tir, sensor: tone_ring}
    - {tyre: tyre/pac2002_225_45R17.tir}
    - {vehicle: vehicle/bmw320i_laden.yaml, sensor: tone_ring}
    - {vehicle: vehicle/bmw320i_laden.yaml, tyre: tyre/pac2002_185_65R15.tir}
    - {vehicle: vehicle/bmw320i_laden.yaml, tyre: tyre/pac2002_225_45R17.tir, sensor: tone_ring}
  extra:
    decision_period: 0.01   # [s] action held for 5 ECU periods
    parallel: false         # 8 rows per plant: serial (prange pays from 64 rows)
    radius_adaptation: true # the ECU learns its rolling radius in the lead-in
    sensor_monitor: true    # the ECU replaces a lost or stuck wheel-speed signal
    road: [flat, flat, A, B]
    shaping: 1.0            # potential-based shaping weight
    shaping_gamma: 1.0      # F = Phi(s') - Phi(s): sums to `shaping` per stop (not gamma-invariant)
    slip_target_mid: 0.1    # log-scale target slip: a = -1, 0, 1 -> 0.04, 0.1, 0.25
    reward_weights: {lateral: 0.0, yaw: 2.0, yaw_time: 6.0}   # + the yaw-rate term (docs/robust.md)
eval:
  freq: 25000
  episodes: 3              # per cell (criterion "total": the summed distance / Bosch)
  seed: 10000
  surfaces: [dry, wet, snow]
  manoeuvres: [straight, turn]
  speed_kmh: [60, 80]      # validation episodes (3 speeds a cell), not the 70 km/h test ones
  background: true         # evaluations in a second process beside the training (same rows)
  plants: train            # validation on env.plants x env.extra.road (agents.validation)
  criterion: episode_goals  # keep the checkpoint missing the fewest validation goals (each episode one), then the shortest
  lateral_goal: 1.05       # a validation turn misses its goal beyond 1.05 x Bosch's deviation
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
    learning_rate: lin_3e-4  # decaying linearly to 0 (SB3 LinearSchedule)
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
