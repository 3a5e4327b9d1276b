"""Benchmarks of the simulator and the env: ``python -m abs_gym.bench [MODE] [options]``.

Modes (and the public functions behind them):

* ``kernels`` (the default): x real time and physics steps/s of one vehicle on one thread per
  tyre model and of batches N = 1 ... 256, serial and under ``prange``
  (:func:`batch_throughput`, :func:`time_batch`); with ``--baseline REF`` the items of
  :mod:`abs_gym.bench.items` for the git revision REF and the current tree, interleaved in one
  run (:func:`compare`, :func:`export_ref`);
* ``vehicle``: one vehicle on one thread per tyre model, x real time (:func:`vehicle_realtime`);
* ``env``: env steps/s of the single env and the VectorEnv beside the raw kernel doing the same
  physics (:func:`single_env_rate`, :func:`vector_env_rate`);
* ``tyre``: ``tyre_step`` x 4 per vehicle step, per model (:func:`tyre_step_time`);
* ``profile``: one physics step per part, us of CPU time (:func:`profile`); with
  ``--baseline REF`` REF's and the current kernels alternating (:func:`compare_profiles`).
* ``lanes``: the scalar Magic Formula against the vectorised lane kernel, ns per tyre
  (:mod:`abs_gym.bench.lanes`, the SIMD-lanes spike of docs/performance.md).
* ``startup``: cold start (a fresh process with an empty numba cache) and warm start, per
  phase: import, make, reset, first step, first ``simulate()``; ``--baseline REF`` alternates
  with REF's tree (:mod:`abs_gym.bench.startup`).
* ``lfdm``: our step outside the tyre forces against the LFDM 24-DOF vehicle's whole step, run
  alternately (``--lfdm PATH`` to its ``timingTest``, built outside the repository;
  :mod:`abs_gym.bench.peer_lfdm`).

Method and the figures measured with them: docs/performance.md. The training throughput (PPO
on the batched env, torch threads) is a command of the training layer,
``python -m agents.throughput``.
"""

from __future__ import annotations

from abs_gym.bench.compare import (
    ITEMS,
    baseline_table,
    compare,
    compare_profiles,
    export_ref,
    items_of_kinds,
    repo_root,
)
from abs_gym.bench.env_rate import env_rate_table, single_env_rate, vector_env_rate
from abs_gym.bench.kernels import (
    BATCHES,
    DT_BENCH,
    N_SUB,
    batch_throughput,
    throughput_table,
    time_batch,
    vehicle_realtime,
)
from abs_gym.bench.step_profile import profile, profile_table
from abs_gym.bench.tyre_step import tyre_step_time

__all__ = [
    "BATCHES",
    "DT_BENCH",
    "ITEMS",
    "N_SUB",
    "batch_throughput",
    "compare",
    "compare_profiles",
    "baseline_table",
    "env_rate_table",
    "export_ref",
    "items_of_kinds",
    "profile",
    "profile_table",
    "repo_root",
    "single_env_rate",
    "throughput_table",
    "time_batch",
    "tyre_step_time",
    "vector_env_rate",
    "vehicle_realtime",
]
