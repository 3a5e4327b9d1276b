# The leaderboard's trainings of the published recipe (configs/train/published.yaml, the
# shipped policy's config: 500k decisions, a small lateral term, a decaying learning rate) with
# each algorithm's block of that file, training seeds 0-4:
#   python -m agents.sweep --config configs/sweep/leaderboard_published.yaml --out runs/sweeps
name: leaderboard_published
train_config: train/published.yaml
overrides:
  env.extra.parallel: false
seeds: [0, 1, 2, 3, 4]
grid:
  algo: [ppo, sac, td3, recurrent_ppo]   # recurrent_ppo: pip install -e ".[contrib]"
resources_per_trial: {cpu: 1}
