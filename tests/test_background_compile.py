"""The vehicle step compiled in a second process at a cold start (abs_gym._background): when it
starts (an off switch, the idle-core check, once per cache directory), that a child which fails
or is killed leaves this process to compile the step itself, and (slow) that the step compiled
in the child gives the env's and the simulator's results bit for bit."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from abs_gym import _background as bg


@pytest.fixture
def fresh_state(monkeypatch):
    monkeypatch.setattr(
        bg, "_state", {k: (False if k not in ("child", "lock") else None) for k in bg._state}
    )
    monkeypatch.delenv(bg.CHILD_VAR, raising=False)


def test_off_switch_and_idle_check(fresh_state, monkeypatch):
    """``ABS_GYM_BACKGROUND_COMPILE=0`` turns it off; unset, it starts only with a free core
    besides this process's (``free_cpus``); ``1`` skips that check; never inside the child."""
    monkeypatch.setattr(bg, "_n_cpus", lambda: 2)
    monkeypatch.setattr(bg, "free_cpus", lambda window=0.1: 2.0)
    monkeypatch.setenv(bg.ENV_VAR, "0")
    assert not bg._enabled()
    monkeypatch.delenv(bg.ENV_VAR)
    assert bg._enabled()
    monkeypatch.setattr(bg, "free_cpus", lambda window=0.1: 1.0)  # the other core is busy
    assert not bg._enabled()
    monkeypatch.setenv(bg.ENV_VAR, "1")
    assert bg._enabled()
    monkeypatch.setenv(bg.CHILD_VAR, "1")
    assert not bg._enabled()
    monkeypatch.delenv(bg.CHILD_VAR)
    monkeypatch.setattr(bg, "_n_cpus", lambda: 1)
    assert not bg._enabled()


def test_free_cpus_is_a_count_of_cpus():
    n = bg._n_cpus()
    assert 0.0 <= bg.free_cpus(0.05) <= n


def test_start_is_off_when_the_step_is_compiled_or_switched_off(fresh_state, monkeypatch):
    monkeypatch.setenv(bg.ENV_VAR, "0")
    assert bg.start() is False and not bg.started()
    assert bg.start() is False  # checked once per process
    bg.compile_share()  # nothing to do, nothing raised
    bg.compile_here()


def test_a_lock_of_a_dead_process_counts_as_absent(tmp_path):
    lock = tmp_path / bg.LOCK_NAME
    assert bg._lock_owner(lock) is None
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    lock.write_text(str(dead.pid))
    assert bg._lock_owner(lock) is None
    lock.write_text(str(os.getpid()))
    assert bg._lock_owner(lock) == os.getpid()
    lock.write_text("")
    assert bg._lock_owner(lock) == -1  # being created


def test_a_failed_or_killed_child_ends_the_wait(fresh_state, monkeypatch):
    """``wait`` returns (False: this process compiles the step itself) as soon as the child is
    gone, whether it failed or was killed; a child that outlives the wait is killed."""
    monkeypatch.setattr(bg, "_cached", lambda disp: False)  # the child saved nothing
    for code in ("import sys; sys.exit(3)", "import time; time.sleep(60)"):
        child = subprocess.Popen([sys.executable, "-c", code])
        bg._state["child"] = child
        if "sleep" in code:
            child.kill()
        t0 = time.monotonic()
        assert bg.wait(timeout=30.0) is False
        assert time.monotonic() - t0 < 10.0
        assert child.poll() is not None
    slow = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    bg._state["child"] = slow
    assert bg.wait(timeout=0.2) is False
    assert slow.poll() is not None  # killed at the end of the wait


def test_the_signatures_are_the_step_callers():
    """The child compiles ``step_ws`` with the argument types its callers use (else the
    foreground would not find the entry and compile the step again)."""
    import numpy as np
    from numba import typeof

    from abs_gym.physics import integrate as I

    v = np.zeros(3)
    plant = I.Plant(*[v] * len(I.Plant._fields))
    args = (v, plant, v, 1.0, 2.0, 0.001, True, v)
    assert bg.step_signature() == tuple(typeof(a) for a in args)
    assert bg.kinds_signature("ivf") == (typeof(1), typeof(v), typeof(1.0))


def test_the_env_kernel_signature_is_the_envs():
    """The child's env kernel (``ENV_STEP``) has the argument types an env's reset and step
    call it with (else this process would compile it again after the wait)."""
    import gymnasium as gym

    from abs_gym.envs import kernel as K

    env = gym.make("abs_gym/AbsBraking-v3")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    assert bg.kinds_signature(bg.ENV_STEP[2]) in K.env_step_serial.signatures
    assert bg.dispatcher(*bg.ENV_STEP[:2]) is K.env_step_serial


_HASHES = r"""
import hashlib, json, sys
import gymnasium as gym
import numpy as np
import abs_gym
from abs_gym import _background as bg

if sys.argv[1] == "kill":  # the child killed as soon as it has started
    bg.start(env=True)
    assert bg._state["child"] is not None
    bg._state["child"].kill()
env = gym.make("abs_gym/AbsBraking-v3")
obs, _ = env.reset(seed=1)
h = hashlib.sha256(obs.tobytes())
rng = np.random.default_rng(0)
for _ in range(400):
    obs, r, te, tr, _ = env.step(rng.uniform(-1, 1, 4).astype(np.float32))
    h.update(obs.tobytes()); h.update(np.float64(r).tobytes())
    if te or tr:
        obs, _ = env.reset()
res = abs_gym.simulate("straight", "modified_string", "wet", controller="bosch")
for k in sorted(res.traces):
    h.update(np.ascontiguousarray(res.traces[k]).tobytes())
print("OUT " + json.dumps({"hash": h.hexdigest(), "started": bg.started(),
                           "child": bg._state["child"] is not None}))
"""


def test_the_child_imports_this_package_not_the_working_directorys(tmp_path):
    """The child's command puts this process's package first on ``sys.path``: run from a folder
    holding another ``abs_gym`` it still imports this one (``python -m`` imported the folder's,
    compiled code this process could not load, and the foreground waited for nothing)."""
    decoy = tmp_path / "abs_gym"
    decoy.mkdir()
    (decoy / "__init__.py").write_text("DECOY = True\n")
    show = "import abs_gym; print(abs_gym.__file__)"
    env = dict(os.environ, PYTHONPATH="")
    ours = subprocess.run(
        [sys.executable, "-c", bg._CHILD_PATH + show, bg._ROOT], cwd=tmp_path, env=env,
        capture_output=True, text=True, check=True,
    ).stdout.strip()  # fmt: skip
    assert Path(ours) == Path(bg._ROOT) / "abs_gym" / "__init__.py"
    plain = subprocess.run(
        [sys.executable, "-c", show], cwd=tmp_path, env=env, capture_output=True, text=True,
        check=True,
    ).stdout.strip()  # fmt: skip
    assert Path(plain).resolve() == (decoy / "__init__.py").resolve()  # what -m / -c alone do


def _run(tmp_path, name, mode, switch):
    env = dict(
        os.environ,
        NUMBA_CACHE_DIR=str(tmp_path / name),
        ABS_GYM_QUIET_COMPILE="1",
        **{bg.ENV_VAR: switch},
    )
    r = subprocess.run(
        [sys.executable, "-c", _HASHES, mode], env=env, capture_output=True, text=True, check=True
    )
    (line,) = [s for s in r.stdout.splitlines() if s.startswith("OUT ")]
    return json.loads(line[4:])


@pytest.mark.slow
def test_the_step_compiled_in_the_child_gives_the_same_bits(tmp_path):
    """Three cold processes (~35 CPU s each): without the background compile, with it (the
    child's step loaded by the env and the simulator), and with the child killed at once (this
    process compiles the step itself); the env's and the simulator's results are the same."""
    if bg._n_cpus() < 2:
        pytest.skip("one CPU: the background compile never starts")
    plain = _run(tmp_path, "plain", "run", "0")
    child = _run(tmp_path, "child", "run", "1")
    killed = _run(tmp_path, "killed", "kill", "1")
    assert not plain["started"] and child["started"] and child["child"] and killed["started"]
    assert child["hash"] == plain["hash"] == killed["hash"]
