# The leaderboard's trainings of the published recipe (configs/train/published.yaml, PPO, the
# shipped policy's config), training seeds 0-4:
#   python -m agents.sweep --config configs/sweep/leaderboard_published.yaml --out runs/sweeps
name: leaderboard_published
train_config: train/published.yaml
overrides:
  env.extra.parallel: false
seeds: [0, 1, 2, 3, 4]
resources_per_trial: {cpu: 1}
