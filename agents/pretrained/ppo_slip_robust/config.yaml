algo: ppo
total_timesteps: 400000
n_envs: 64
seed: 3
normalize_obs: true
normalize_reward: true
checkpoint_freq: 25000
env:
  action_mode: slip_target
  tyre_model: random
  surface:
  - 0.2
  - 0.95
  manoeuvre: random
  speed_range_kmh:
  - 40
  - 90
  extra:
    decision_period: 0.01
    parallel: false
    radius_adaptation: true
    sensor_monitor: true
    free_wheel_reference: true
    road:
    - flat
    - flat
    - A
    - B
    shaping: 1.0
    shaping_gamma: 1.0
    slip_target_mid: 0.1
    reward_weights:
      lateral: 0.0
      yaw: 2.0
      yaw_time: 6.0
  plants:
  - {}
  - sensor: tone_ring
  - tyre: tyre/pac2002_185_65R15.tir
  - tyre: tyre/pac2002_215_60R16.tir
    sensor: tone_ring
  - tyre: tyre/pac2002_225_45R17.tir
  - vehicle: vehicle/bmw320i_laden.yaml
    sensor: tone_ring
  - vehicle: vehicle/bmw320i_laden.yaml
    tyre: tyre/pac2002_185_65R15.tir
  - vehicle: vehicle/bmw320i_laden.yaml
    tyre: tyre/pac2002_225_45R17.tir
    sensor: tone_ring
eval:
  freq: 25000
  episodes: 3
  seed: 10000
  surfaces:
  - dry
  - wet
  - snow
  manoeuvres:
  - straight
  - turn
  speed_kmh:
  - 60
  - 80
  criterion: episode_goals
  lateral_goal: 1.05
  background: true
  plants: train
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
  lateral_excess: 0.0
  lateral_hinge: 0.9
  lateral_reference: null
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
    n_steps: 64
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
