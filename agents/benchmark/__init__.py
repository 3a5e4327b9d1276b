"""The benchmark: splits of named cells, a ceiling per cell, a normalised score, statistics.

* :mod:`agents.benchmark.splits`: the cells of the splits ``train`` (what recipes may sample),
  ``test_in`` (the paper's 18 cells) and ``test_out`` (held-out conditions no recipe may train
  on); :class:`~agents.benchmark.splits.BenchCell`.
"""
