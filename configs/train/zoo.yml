# RL Baselines3 Zoo hyperparameters for the abs_gym env (PPO), in the Zoo's own format:
#   pip install -e ".[zoo]"
#   python -m rl_zoo3.train --algo ppo --env abs_gym/AbsBraking-v3 --gym-packages abs_gym \
#       --conf-file configs/train/zoo.yml
# The same run as configs/train/default.yaml (`python train.py`): PPO from scratch, gamma 0.95
# per 10 ms decision, VecNormalize of observations and rewards. The env options of that run
# (slip-target action every 10 ms, potential-based shaping, random tyre model / surface /
# manoeuvre, 50-90 km/h) are the defaults of the main id abs_gym/AbsBraking-v3
# (abs_gym.envs.TASK_V3), not `env_kwargs` here: the Zoo 2.9 passes a hyperparameter file's
# env_kwargs to its training envs only, so its evaluation env (best model, Optuna objective)
# would not get them. Other options: `--env-kwargs key:value` (the Zoo gives command-line env
# kwargs to both). The Zoo steps 64 single envs in a DummyVecEnv instead of the batched numba
# env, and its periodic evaluation is the mean episode reward, not the Bosch comparison
# (docs/training.md, "RL Baselines3 Zoo").
abs_gym/AbsBraking-v3:
  n_envs: 64
  n_timesteps: !!float 2e5       # decisions (10 ms each), summed over the envs
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': True}"   # the Zoo adds gamma below
  n_steps: 64                    # x 64 envs = 4096 decisions per update
  batch_size: 512
  n_epochs: 10
  gamma: 0.95                    # per 10 ms decision: horizon ~0.2 s, the wheel-slip dynamics
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-1.0)"
