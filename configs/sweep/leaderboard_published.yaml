# The leaderboard's trainings of the published recipe (configs/train/published.yaml: PPO, the
# shipped policy's config: 500k decisions, a small lateral term, a decaying learning rate),
# training seeds 0-4:
#   python -m agents.sweep --config configs/sweep/leaderboard_published.yaml --out runs/sweeps
# (SAC, TD3 and RecurrentPPO with that file's blocks: add `grid: {algo: [sac, td3,
# recurrent_ppo]}`; about 2 h of one core on the reference machine, not run for the leaderboard.)
name: leaderboard_published
train_config: train/published.yaml
overrides:
  env.extra.parallel: false
seeds: [0, 1, 2, 3, 4]
resources_per_trial: {cpu: 1}
