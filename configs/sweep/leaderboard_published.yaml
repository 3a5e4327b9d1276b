# The leaderboard's trainings of the published recipe (configs/train/published.yaml: the shipped
# policy's config: 500k decisions, a small lateral term, a decaying learning rate) with each
# algorithm's block of that file, training seeds 0-4 (fixed in advance), one trial per core:
#   python -m agents.sweep --config configs/sweep/leaderboard_published.yaml --out runs/sweeps
# About 2.5 h of one core on the reference machine (RecurrentPPO ~20 min per seed, SAC ~3,
# TD3 ~2, PPO ~1.5).
name: leaderboard_published
train_config: train/published.yaml
overrides:
  env.extra.parallel: false
seeds: [0, 1, 2, 3, 4]
grid:
  algo: [ppo, sac, td3, recurrent_ppo]   # recurrent_ppo: pip install -e ".[contrib]"
resources_per_trial: {cpu: 1}
