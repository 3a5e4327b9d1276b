# The robust recipe's training seeds (configs/train/robust.yaml; docs/robust.md), seeds 0-4
# fixed in advance, one trial per core:
#   python -m agents.sweep --config configs/sweep/robust.yaml --out runs/sweeps
# then score every trial's kept model (best/, chosen on the validation episodes) on the
# benchmark's splits:
#   python -m agents.benchmark --policy robust=runs/sweeps/robust --checkpoint best \
#       --split test_in,test_out --out out/robust
# About 3 min of one core per seed on the reference machine.
name: robust
train_config: train/robust.yaml
seeds: [0, 1, 2, 3, 4]
resources_per_trial: {cpu: 1}
