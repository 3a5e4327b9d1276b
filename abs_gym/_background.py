"""The vehicle step compiled in a second process during a cold start.

numba compiles on one thread, and the first env step (or ``simulate()``) of a fresh install
waits for one long chain of compiles, more than half of it the vehicle step
(``integrate.step_ws`` with the tyres, brakes, sensors and the Bosch ABS under it;
docs/performance.md, "The cold start"). When a core is free, the first env (or
:class:`~abs_gym.sim.simulator.Simulator`) of a process whose cache has no step yet starts
a second Python process on this package (:data:`_CHILD_CODE`), which compiles ``step_ws``
while this process compiles the rest (first the parts of the step that the child reaches last,
:data:`STEP_SHARE`, then the env's ECU and task helpers, the surface's friction factors,
``init_state``). For an env's process
the child compiles the env's serial kernel with the step under it (:data:`ENV_STEP`), whose
machine code this process then loads; for a simulator's, the step alone. When this process
reaches the step (or the env kernel) it waits for the child and loads it from the cache: a
helper's cache entry holds its optimised LLVM IR (:class:`abs_gym.physics.jit._HelperCache`),
and since every helper's flags are its own or part of its key (the fast-math pin, the inherited
flags), the code is the code this process would have compiled, so the results are the same bit
for bit (tests; docs/performance.md). Both processes load what the other has saved.

* Only when the step is not in the cache (for this package's sources), caching is on, a core
  besides this process's is idle (:func:`free_cpus`, sampled over 0.1 s: on a machine whose
  cores are busy a second process only competes with this one), and
  ``ABS_GYM_BACKGROUND_COMPILE`` is not ``0`` (``1`` skips the idle check); never inside the
  child itself.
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

#: ``0`` turns the background compile off; ``1`` starts it without the idle-core check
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
#: idle CPUs needed to start the child (this process's own, idle while it samples, and one more)
MIN_FREE = 1.5

#: the step the child compiles (module, function)
STEP = ("abs_gym.physics.integrate", "step_ws")
#: what the child compiles for an env's process: the env's serial kernel as a whole (the step
#: under it; ``V`` a float64 matrix, ``B`` a bool matrix, ``I`` an int64 vector), so that this
#: process loads its machine code instead of linking and compiling it after the wait
ENV_STEP = ("abs_gym.envs.kernel", "env_step_serial", "VVVvvvvvVVVVVVVVfivVVBI")
#: compiled first by the process that started the child, as the step calls them (argument
#: kinds: ``v`` a float64 vector, ``f`` float64, ``i`` int64): parts of the step that the
#: child reaches last (the scalar tyre path, the sensors' output), so that it loads them from
#: the cache instead (the work split between the two processes)
STEP_SHARE = (
    ("abs_gym.physics.transient", "tyre_step_slips", "ivfffffffvvf"),
    ("abs_gym.physics.integrate", "sensors_output", "vvf"),
    ("abs_gym.physics.integrate", "health_check", "v"),
)
#: compiled by an env's process after :data:`STEP_SHARE` and before its plant's parameter-time
#: kernels, while the child compiles the step: env kernel helpers that are not under the step
#: (the child's env kernel reaches them after the step; compiled later here, the child compiled
#: some of them too). The ECU's ``ecu_commands`` (~0.4 CPU s) is left to the child: with the
#: step's compile work cut (docs/performance.md, "The cold start (eleventh session)") this
#: process had 1-3 CPU s more to do than the child; both ECU helpers in the child made it ~1 s
#: the larger half
FOREGROUND_ENV = (
    ("abs_gym.envs.kernel", "ecu_update", "vvvvvvfv"),
    ("abs_gym.envs.kernel", "_observe_row", "vvvvv"),
    ("abs_gym.envs.kernel", "potential", "vvv"),
)

_state = {
    "checked": False, "child": None, "lock": None, "started": False, "done": False, "shared": False
}  # fmt: skip
_mutex = threading.Lock()


def step_signature() -> tuple:
    """The argument types of ``step_ws`` as every kernel calls it (the env kernels'
    ``step_row``, ``run_one``, ``step_one``)."""
    import numpy as np
    from numba import typeof, types

    from abs_gym.physics.integrate import Plant

    v = typeof(np.zeros(1))
    plant = typeof(Plant(*[np.zeros(1)] * len(Plant._fields)))
    f = types.float64
    return (v, plant, v, f, f, f, types.boolean, v)


def kinds_signature(kinds: str) -> tuple:
    """numba argument types of a kinds string (:data:`FOREGROUND_ENV`)."""
    from numba import types

    of = {
        "v": types.Array(types.float64, 1, "C"),
        "V": types.Array(types.float64, 2, "C"),
        "B": types.Array(types.boolean, 2, "C"),
        "I": types.Array(types.int64, 1, "C"),
        "f": types.float64,
        "i": types.int64,
    }
    return tuple(of[k] for k in kinds)


def dispatcher(module: str, name: str):
    import importlib

    return getattr(importlib.import_module(module), name)


def _step():
    return dispatcher(*STEP)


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
    h = jit.package_hash()
    return any(h in key for key in index)


def _cpu_times() -> tuple[float, float] | None:
    try:
        with open("/proc/stat") as f:
            fields = [float(v) for v in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0.0)  # idle + iowait
    return idle, sum(fields[:8])


def _n_cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def free_cpus(window: float = 0.1) -> float:
    """Idle CPUs of the machine, measured over ``window`` seconds (``/proc/stat``; elsewhere
    the CPU count less the 1-minute load average). This process sleeps meanwhile, so its own
    CPU counts as idle."""
    n = _n_cpus()
    a = _cpu_times()
    if a is None:
        try:
            return n - os.getloadavg()[0]
        except (AttributeError, OSError):
            return 0.0
    time.sleep(window)
    b = _cpu_times()
    total = b[1] - a[1]
    if total <= 0:
        return 0.0
    n_all = os.cpu_count() or n
    return min(n, n_all * (b[0] - a[0]) / total)


def _enabled() -> bool:
    from numba.core import config

    from abs_gym.physics import jit

    mode = os.environ.get(ENV_VAR, "").strip().lower()
    if mode in ("0", "false", "no", "off"):
        return False
    if os.environ.get(CHILD_VAR) or config.DISABLE_JIT:
        return False
    if not isinstance(_step()._cache, jit._PackageCache) or _n_cpus() < 2:
        return False
    return mode in ("1", "true", "yes", "on") or free_cpus() >= MIN_FREE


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


#: the folder this process's ``abs_gym`` is imported from
_ROOT = str(Path(__file__).resolve().parents[1])
#: the child's command: this process's package first on ``sys.path``, ahead of the working
#: directory, which ``python -m`` would put first (a run from another checkout's folder then
#: compiled that checkout's code, which this process cannot load, and it waited for nothing)
_CHILD_PATH = "import sys; sys.path.insert(0, sys.argv[1]); del sys.argv[1]; "
_CHILD_CODE = (
    _CHILD_PATH + "from abs_gym._background import _child; sys.exit(_child(*sys.argv[1:3]))"
)


def _child_env() -> dict:
    from numba.core import config

    env = dict(os.environ, **{CHILD_VAR: "1", "ABS_GYM_QUIET_COMPILE": "1"})
    if config.CACHE_DIR:
        env["NUMBA_CACHE_DIR"] = str(config.CACHE_DIR)
    return env


def start(env: bool = False) -> bool:
    """Start the background compile of the step if this process starts cold (module
    docstring); once per process (``env``: from an env's construction, which then calls
    :func:`compile_here`). True if a child (this process's or another's) compiles it now."""
    with _mutex:
        if _state["checked"]:
            return _state["started"]
        _state["checked"] = True
        try:
            step = _step()
            if step.overloads or _cached(step) or not _enabled():
                return False
            lock = _lock_path()
            lock.parent.mkdir(parents=True, exist_ok=True)
            if _lock_owner(lock) is not None:  # another process's child compiles it
                _state["lock"] = lock
            else:
                lock.unlink(missing_ok=True)
                fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
                child = subprocess.Popen(
                    [sys.executable, "-c", _CHILD_CODE, _ROOT, str(lock), "env" if env else "step"],
                    env=_child_env(), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL, close_fds=True,
                )  # fmt: skip
                os.write(fd, str(child.pid).encode())
                os.close(fd)
                _state["child"] = child
                _state["lock"] = lock
        except Exception:  # any trouble: this process compiles the step itself
            return False
        _state["started"] = True
        from abs_gym import _compile_notice
        from abs_gym.physics import jit

        _compile_notice.set_split(True)  # the compile line says two processes

        # the first compile of the step (and of the env kernel) waits for the child, then loads
        # what it saved
        jit.await_before_compile(step, wait)
        if env:
            kern = dispatcher(*ENV_STEP[:2])
            jit.await_before_compile(kern, lambda: wait(target=kern))
        return True


def started() -> bool:
    """Whether this process started (or joined) a background compile."""
    return _state["started"]


def _compile_all(kernels) -> None:
    for module, name, kinds in kernels:
        try:
            dispatcher(module, name).compile(kinds_signature(kinds))
        except Exception:  # compiled again where a kernel needs it
            pass


def compile_share() -> None:
    """In the process that started the child: compile :data:`STEP_SHARE` now, once."""
    if _state["child"] is None or _state["shared"]:
        return
    _state["shared"] = True
    _compile_all(STEP_SHARE)


def compile_here() -> None:
    """In an env's process with a background compile: compile :data:`FOREGROUND_ENV` now
    (while the child compiles the step), once."""
    if not _state["started"] or _state["done"]:
        return
    _state["done"] = True
    _compile_all(FOREGROUND_ENV)


def wait(timeout: float = WAIT_S, target=None) -> bool:
    """Block until the child has saved the step (or ``target``, a dispatcher) or is gone (at
    most ``timeout``: then it is killed); True if it is in the cache. The compile then loads
    it, or compiles it here."""
    child = _state["child"]
    lock = _state["lock"]
    step = _step() if target is None else target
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


def _child(lock: str, what: str = "step") -> int:
    """The child: compile the step (``what`` "step") or the env kernel with the step under it
    ("env"; each cache entry is saved as its compile ends), then remove the lock file."""
    timer = threading.Timer(CHILD_LIMIT_S, lambda: os._exit(3))
    timer.daemon = True
    timer.start()
    log = os.environ.get(LOG_VAR)
    if log:
        _log_compiles(log)
    try:
        if what == "env":
            dispatcher(*ENV_STEP[:2]).compile(kinds_signature(ENV_STEP[2]))
        else:
            _step().compile(step_signature())
        return 0
    finally:
        try:
            if Path(lock).read_text().strip() == str(os.getpid()):
                Path(lock).unlink()
        except OSError:
            pass
