"""The vehicle step compiled in a second process during a cold start.

numba compiles on one thread, and the first env step (or ``simulate()``) of a fresh install
waits for one long chain of compiles, about half of it the vehicle step (``integrate.step_ws``
with the tyres, brakes, sensors and the Bosch ABS under it; docs/performance.md, "The cold
start"). On a machine with more than one CPU, the first env (or
:class:`~abs_gym.sim.simulator.Simulator`) of a process whose cache has no step yet starts
``python -m abs_gym._background``, which compiles ``step_ws`` as a whole while this process
compiles the rest (the surface's friction factors, the env kernel's task helpers,
``init_state``); when this process reaches the step, it waits for the child and loads the
step from the cache (a helper's entry holds its optimised IR, :mod:`abs_gym.physics.jit`): the
same IR, so the same machine code and the same results bit for bit (tests).

Only the step as a whole crosses, and the child loads nothing from the cache (else its step
would depend on what this process had saved meanwhile). NOT BIT FOR BIT: the order in which
numba compiles the helpers of a process changes how the step is optimised and rounded (the
step compiled first in a fresh process, as here, gives other last bits than the step compiled
after the surface's Magic Formula kernels and ``init_state``, as in a single process; so did
the scalar tyre step compiled before the lanes), so the env's results differ from a
single-process compile in the last bits (docs/performance.md, "The cold start (ninth
session)"). Tried and reverted for that reason.

* Only when the step is not in the cache (for this package's sources), caching is on, there
  is more than one CPU, and ``ABS_GYM_BACKGROUND_COMPILE`` is not ``0``; never inside the child
  itself.
* One child per cache directory: a lock file there (``abs_gym-background.lock``, the child's
  pid) makes other processes starting cold at the same time (vectorised envs in subprocesses,
  Ray workers, pytest-xdist) wait for the same child instead of starting their own.
* If the child fails, is killed, or has not saved the step after :data:`WAIT_S` seconds, this
  process compiles the step itself (a child over its time limit kills itself,
  :data:`CHILD_LIMIT_S`); the child holds no resources but the lock file, which it removes,
  and a lock of a dead process counts as absent.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

#: ``0`` turns the background compile off
ENV_VAR = "ABS_GYM_BACKGROUND_COMPILE"
#: set in the child's environment
CHILD_VAR = "ABS_GYM_BACKGROUND_CHILD"
#: a file the child appends its compiles to (diagnostics), if set
LOG_VAR = "ABS_GYM_BACKGROUND_LOG"
LOCK_NAME = "abs_gym-background.lock"
#: [s] how long a process waits for the child before it compiles the step itself
WAIT_S = 300.0
#: [s] the child's own time limit
CHILD_LIMIT_S = 600.0

#: the step the child compiles: (module, function, argument kinds: ``v`` a float64 vector,
#: ``f`` float64, ``i`` int64, ``b`` bool), as every kernel calls it (the env kernels'
#: ``step_row``, ``run_one``, ``step_one``)
STEP = ("abs_gym.physics.integrate", "step_ws", "vvvvvvvvvvfffbv")
#: the env kernel (``V`` a float64 matrix, ``B`` a bool matrix, ``I`` an int64 vector): its
#: first compile waits for the child, like the step's
ENV_STEP = ("abs_gym.envs.kernel", "env_step_serial", "VVVvvvvvVVVVVVVVfivVVBI")
#: compiled by an env's process after its plant's parameter-time kernels, while the child
#: compiles the step: the env kernel's helpers other than the step (none of them under it)
FOREGROUND_ENV = (
    ("abs_gym.envs.kernel", "ecu_commands", "vvvvvv"),
    ("abs_gym.envs.kernel", "ecu_update", "vvvvvvfv"),
    ("abs_gym.envs.kernel", "_observe_row", "vvvvv"),
    ("abs_gym.envs.kernel", "potential", "vvv"),
)

_state = {"checked": False, "child": None, "lock": None, "started": False, "done": False}
_mutex = threading.Lock()


def signature(kinds: str) -> tuple:
    """numba argument types of a kinds string (:data:`STEP`, :data:`ENV_STEP`)."""
    from numba import types

    of = {
        "v": types.Array(types.float64, 1, "C"),
        "V": types.Array(types.float64, 2, "C"),
        "B": types.Array(types.boolean, 2, "C"),
        "I": types.Array(types.int64, 1, "C"),
        "f": types.float64,
        "i": types.int64,
        "b": types.boolean,
    }
    return tuple(of[k] for k in kinds)


def dispatcher(module: str, name: str):
    import importlib

    return getattr(importlib.import_module(module), name)


def _step():
    return dispatcher(STEP[0], STEP[1])


def _cached(disp) -> bool:
    """Whether ``disp`` has a cache entry for the current package sources."""
    from abs_gym.physics import jit

    cache = disp._cache
    if not isinstance(cache, jit._PackageCache):
        return False
    try:
        index = cache._cache_file._load_index()
    except Exception:
        return False
    return any(k[-1] == jit.package_hash() for k in index)


def _enabled() -> bool:
    from numba.core import config

    from abs_gym.physics import jit

    if os.environ.get(ENV_VAR, "1").strip().lower() in ("0", "false", "no", "off"):
        return False
    if os.environ.get(CHILD_VAR):
        return False
    if config.DISABLE_JIT:
        return False
    try:
        n_cpu = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        n_cpu = os.cpu_count() or 1
    if n_cpu < 2:
        return False
    return isinstance(_step()._cache, jit._PackageCache)


def _lock_path() -> Path:
    return Path(_step()._cache.cache_path) / LOCK_NAME


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _lock_owner(lock: Path) -> int | None:
    """The pid of the live child holding ``lock`` (-1: a lock just created, its pid not yet
    written), else None (no lock, or a dead process's)."""
    try:
        text = lock.read_text().strip()
        age = time.time() - lock.stat().st_mtime
    except OSError:
        return None
    if not text:
        return -1 if age < 5.0 else None
    try:
        pid = int(text)
    except ValueError:
        return None
    return pid if pid > 0 and _alive(pid) else None


def start(env: bool = False) -> bool:
    """Start the background compile of the step if this process starts cold (module
    docstring); once per process (``env``: from an env's construction, which then calls
    :func:`compile_here`). True if a child (this process's or another's) compiles it now."""
    with _mutex:
        if _state["checked"]:
            return _state["started"]
        _state["checked"] = True
        try:
            if not _enabled():
                return False
            step = _step()
            kern = dispatcher(ENV_STEP[0], ENV_STEP[1])
            if step.overloads or kern.overloads or _cached(step) or _cached(kern):
                return False
            lock = _lock_path()
            lock.parent.mkdir(parents=True, exist_ok=True)
            if _lock_owner(lock) is not None:  # another process's child compiles it
                _state["lock"] = lock
            else:
                lock.unlink(missing_ok=True)
                fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
                child_env = dict(os.environ, **{CHILD_VAR: "1", "ABS_GYM_QUIET_COMPILE": "1"})
                child = subprocess.Popen(
                    [sys.executable, "-m", "abs_gym._background", str(lock)],
                    env=child_env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL, close_fds=True,
                )  # fmt: skip
                os.write(fd, str(child.pid).encode())
                os.close(fd)
                _state["child"] = child
                _state["lock"] = lock
        except Exception:  # any trouble: this process compiles the step itself
            return False
        _state["started"] = True
        from abs_gym.physics import jit

        # the first compile of either waits for the child (then loads the step it saved)
        jit.await_before_compile(step, wait)
        jit.await_before_compile(kern, wait)
        return True


def started() -> bool:
    """Whether this process started (or joined) a background compile."""
    return _state["started"]


def compile_here() -> None:
    """In an env's process with a background compile: compile :data:`FOREGROUND_ENV` now
    (while the child compiles the step), once."""
    if not _state["started"] or _state["done"]:
        return
    _state["done"] = True
    for module, name, kinds in FOREGROUND_ENV:
        try:
            dispatcher(module, name).compile(signature(kinds))
        except Exception:  # compiled again where the env kernel needs it
            pass


def wait(timeout: float = WAIT_S) -> bool:
    """Block until the child has saved the step or is gone (at most ``timeout``: then it is
    killed); True if the step is in the cache. The step's compile then loads it, or compiles
    it here."""
    child = _state["child"]
    lock = _state["lock"]
    step = _step()
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if _cached(step):
            return True
        if child is not None and child.poll() is not None:
            break
        if child is None and (lock is None or _lock_owner(lock) is None):
            break
        time.sleep(0.02)
    else:
        if child is not None:
            child.kill()
            child.wait()
    return _cached(step)


def _log_compiles(path: str) -> None:
    """Append one line per compiled specialisation to ``path``: start and end (process CPU
    s since the child started) and module.function (diagnostics of the benchmark)."""
    from numba.core import event

    t0 = time.process_time()
    out = open(path, "a")  # noqa: SIM115 (open for the life of the child)
    opened = {}

    class _Log(event.Listener):
        def on_start(self, ev):
            opened[id(ev.data["dispatcher"]), str(ev.data.get("args"))] = time.process_time() - t0

        def on_end(self, ev):
            d = ev.data["dispatcher"]
            t1 = opened.pop((id(d), str(ev.data.get("args"))), float("nan"))
            f = d.py_func
            out.write(f"{t1:.2f} {time.process_time() - t0:.2f} {f.__module__}.{f.__qualname__}\n")
            out.flush()

    event.register("numba:compile", _Log())


def _child(lock: str) -> int:
    """The child: compile the step (its cache entry is saved as it finishes), then remove the
    lock file."""
    timer = threading.Timer(CHILD_LIMIT_S, lambda: os._exit(3))
    timer.daemon = True
    timer.start()
    log = os.environ.get(LOG_VAR)
    if log:
        _log_compiles(log)
    from abs_gym.physics import jit

    # the step's whole tree compiled here, in numba's order (module docstring): nothing loaded
    # from the cache, whatever the parent has saved meanwhile
    jit._PackageCache.load_overload = lambda self, sig, target_context: None
    try:
        _step().compile(signature(STEP[2]))
        return 0
    finally:
        try:
            if Path(lock).read_text().strip() == str(os.getpid()):
                Path(lock).unlink()
        except OSError:
            pass


if __name__ == "__main__":
    sys.exit(_child(sys.argv[1]))
