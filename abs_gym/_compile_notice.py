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
#: on the reference 2-core machine, ~32 s idle (measured) and 35-40 s with other jobs on it
#: (docs/performance.md, "The cold start")
EXPECTED = "about half a minute on two cores, longer when they are busy"

_MESSAGE = (
    "abs_gym: compiling the simulator's numba kernels (first run after an install or an "
    f"update: {EXPECTED}; cached on disk afterwards) ..."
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
        print(_MESSAGE, file=sys.stderr, flush=True)

    def on_end(self, ev) -> None:
        pass


_listener = _FirstCompile()


def install() -> None:
    """Register the listener (idempotent)."""
    if not getattr(install, "_done", False):
        event.register("numba:compile", _listener)
        install._done = True
