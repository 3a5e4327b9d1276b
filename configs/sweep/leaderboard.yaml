# The leaderboard's trainings (docs/benchmark.md): the default config with each algorithm,
# training seeds 0-4 (fixed in advance), one trial per core:
#   python -m agents.sweep --config configs/sweep/leaderboard.yaml --out runs/sweeps
# then score every trial's kept model on the benchmark's splits with `python -m agents.benchmark`.
# The periodic evaluation that keeps best/ runs on validation episodes (eval.seed 10000,
# 55-85 km/h), never on the benchmark's test cells.
name: leaderboard
train_config: train/default.yaml
overrides:
  env.extra.parallel: false   # one core per trial: the env batch serial (bit-identical to prange)
seeds: [0, 1, 2, 3, 4]
grid:
  algo: [ppo, sac, td3, recurrent_ppo]   # recurrent_ppo: pip install -e ".[contrib]"
resources_per_trial: {cpu: 1}
