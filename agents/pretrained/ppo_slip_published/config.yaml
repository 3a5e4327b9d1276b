algo: ppo
total_timesteps: 500000
n_envs: 16
seed: 2
normalize_obs: true
normalize_reward: true
checkpoint_freq: 50000
env:
  action_mode: slip_target
  tyre_model: random
  surface: random
  manoeuvre: random
  speed_range_kmh:
  - 50
  - 75
  extra:
    decision_period: 0.01
    parallel: true
    shaping: 1.0
    shaping_gamma: 1.0
    slip_target_mid: 0.1
    reward_weights:
      lateral: 0.003
      yaw: 0.0
eval:
  freq: 50000
  episodes: 1
  seed: 10000
  surfaces:
  - dry
  - wet
  - snow
  manoeuvres:
  - straight
  - turn
  speed_kmh:
  - 55
  - 85
  criterion: total
learner:
  slip_features: false
  action: rate
  reward_shaping: 0.0
  rate_gain: 1.0
  rate_offset: 0.0
  p_mid_bar: 12.0
  speed_observer: false
  slip_tracking: 0.0
  slip_scale: 0.05
pretrain:
  method: none
  steps: 0
  iterations: 4
  beta: 0.5
  epochs: 4
  batch_size: 2048
  learning_rate: 0.001
  log_std: -1.6
hyperparams:
  ppo:
    policy: MlpPolicy
    n_steps: 256
    batch_size: 512
    n_epochs: 10
    gamma: 0.95
    gae_lambda: 0.95
    learning_rate: lin_3e-4
    clip_range: 0.2
    ent_coef: 0.0
    policy_kwargs:
      net_arch:
      - 64
      - 64
      activation_fn: tanh
      log_std_init: -1.0
