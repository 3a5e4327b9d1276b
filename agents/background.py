"""Evaluations in a second process, beside the training (``eval.background``).

A PPO training on the batched env is one Python thread: rollouts and updates keep one core
busy and leave the second idle but for the env kernel's ``prange`` share. The evaluations of
a run (the periodic validation of a model snapshot, the Bosch and oracle rows of the final
table) do not depend on what the training does next, so :class:`BackgroundEvaluator` runs them
in one worker process (``spawn``: a fresh interpreter, no state shared with the training's
threads) while the training goes on. Each evaluation is :func:`agents.evaluate.evaluate_policy`
on a policy name or a saved model folder, as in the training process: the same episodes and
rows (the snapshot holds the exact weights and normalisation statistics).
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any


def _init_worker() -> None:
    import torch

    torch.set_num_threads(1)  # the worker's share: one core


def _evaluate(policy: str, suite: list, env_kwargs: dict | None) -> list[dict]:
    from agents.evaluate import evaluate_policy

    return evaluate_policy(policy, suite, env_kwargs=env_kwargs)


class BackgroundEvaluator:
    """One worker process for :func:`agents.evaluate.evaluate_policy` calls (see module doc).
    ``submit`` returns a Future of the rows; ``close`` waits for the submitted work (or drops
    it with ``cancel=True``) and ends the worker.

    ``spawn`` imports the main module again in the worker: a script that trains with
    ``eval.background`` must start it under ``if __name__ == "__main__":`` (``train.py``
    does)."""

    def __init__(self):
        self._pool = ProcessPoolExecutor(
            max_workers=1,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_init_worker,
        )
        self._futures: list[Future] = []

    def submit(self, policy: str, suite: list, env_kwargs: dict | None = None) -> Future:
        """``policy``: a built-in policy name (``bosch``, ``ideal_slip``, ...) or the path of a
        saved model folder (``agents.run_files.save_model``)."""
        fut = self._pool.submit(_evaluate, str(policy), list(suite), env_kwargs)
        self._futures.append(fut)
        return fut

    def close(self, cancel: bool = False) -> None:
        if not cancel:
            for fut in self._futures:
                fut.exception()  # wait for the submitted work
        # nothing is left to compute: end the worker now rather than wait for its interpreter
        # to tear down torch and numba (0.4-0.5 s, at the training process's exit, measured)
        for proc in list((getattr(self._pool, "_processes", None) or {}).values()):
            proc.terminate()
        self._pool.shutdown(wait=False, cancel_futures=True)

    def __enter__(self) -> BackgroundEvaluator:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close(cancel=exc[0] is not None)
