"""The benchmark: splits of named cells, a ceiling per cell, a normalised score, statistics.

* :mod:`agents.benchmark.splits`: the cells of the splits ``train`` (what recipes may sample),
  ``test_in`` (the paper's 18 cells) and ``test_out`` (held-out conditions no recipe may train
  on); :class:`~agents.benchmark.splits.BenchCell` (``cell``), the train distribution
  (``train_split``), the held-out cells (``held_out``).
* :mod:`agents.benchmark.ceiling`: the ceiling per cell (the shortest stop a CMA-ES search
  with full knowledge finds on the plant), its shipped table ``ceiling_table.json``,
  ``python -m agents.benchmark.ceiling`` (docs/benchmark_ceiling.md); its parts
  ``ceiling_schedule``, ``ceiling_search``, ``ceiling_table``.
* :mod:`agents.benchmark.score`: the normalised score (0 = Bosch, 1 = the ceiling) and the
  ceiling efficiency; the ceilings from ``agents.benchmark.ceiling``.
* :mod:`agents.benchmark.stats`: IQM, mean, probability of improvement with stratified
  bootstrap CIs, performance profiles (rliable).
* :mod:`agents.benchmark.run`: ``python -m agents.benchmark`` (docs/benchmark.md); the
  ``--policy`` groups (``policies``), the report (``report``).
"""
