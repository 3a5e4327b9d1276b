"""One line on stderr when this process starts compiling the package's numba kernels.

A fresh install (or a changed kernel) compiles the simulator before the first env step or
simulation; numba caches the machine code on disk, so later processes load it in about a second.
A numba compile event listener prints the line at the first compile of an ``abs_gym`` kernel
(cache hits raise no event), so a user waiting on the first ``reset()`` knows why.
``ABS_GYM_QUIET_COMPILE=1`` silences it.
"""

from __future__ import annotations

import os
import sys

from numba.core import event

#: what the line says about the duration: the cold start of ``python -m abs_gym.bench startup``
#: on the reference 2-core machine (docs/performance.md, "The cold start"): in one process
#: ~30 s idle, longer with other jobs on the machine; with the vehicle step compiled in a
#: second process on the free core (:mod:`abs_gym._background`) ~12-15 s
EXPECTED = "about half a minute, longer when the machine is busy"
EXPECTED_SPLIT = "about 12-15 s, in two processes"

_state = {"split": False}


def set_split(split: bool = True) -> None:
    """The compile runs in two processes (:mod:`abs_gym._background`): the line says so."""
    _state["split"] = bool(split)


def message() -> str:
    """The line (its expected duration as :func:`set_split` last said)."""
    expected = EXPECTED_SPLIT if _state["split"] else EXPECTED
    return (
        "abs_gym: compiling the simulator's numba kernels (first run after an install or an "
        f"update: {expected}; cached on disk afterwards) ..."
    )


class _FirstCompile(event.Listener):
    def __init__(self):
        self.done = False

    def on_start(self, ev) -> None:
        if self.done:
            return
        disp = ev.data.get("dispatcher") if isinstance(ev.data, dict) else None
        mod = getattr(getattr(disp, "py_func", None), "__module__", "") or ""
        if not mod.startswith("abs_gym"):
            return
        self.done = True
        if os.environ.get("ABS_GYM_QUIET_COMPILE", "") not in ("", "0"):
            return
        print(message(), file=sys.stderr, flush=True)

    def on_end(self, ev) -> None:
        pass


_listener = _FirstCompile()


def install() -> None:
    """Register the listener (idempotent)."""
    if not getattr(install, "_done", False):
        event.register("numba:compile", _listener)
        install._done = True
