"""The compile-time machinery: the by-value parameter block of the tyre lanes, the kernel
decorators of abs_gym.physics.jit (helpers without a Python wrapper, callable from Python all
the same), the one-line compile notice and the start-up benchmark's bookkeeping."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit as numba_njit
from numba.core.errors import TypingError

from abs_gym import _compile_notice
from abs_gym.bench import startup as su
from abs_gym.physics import jit
from abs_gym.physics.packed_block import PackedBlock, block_loader

_load3 = block_loader(2, 3)


@numba_njit
def _read_block(a):
    b = _load3(a)
    return b[0], b[1], b[2]


@numba_njit
def _read_out_of_range(a):
    b = _load3(a)
    return b[3]


def test_packed_block_reads_the_values_from_its_offset():
    a = np.arange(8.0) * 1.5
    assert _read_block(a) == (3.0, 4.5, 6.0)
    assert str(PackedBlock(3)) == "PackedBlock(3)"


def test_packed_block_index_out_of_range_is_a_typing_error():
    with pytest.raises(TypingError):
        _read_out_of_range(np.zeros(8))


def test_lane_kernels_read_the_tyre_as_one_block():
    """The vehicle step's lanes load the packed tyre of the work array as one PackedBlock of
    all its values (``tyre_lanes._as_tuple``), not as a tuple."""
    import io

    from abs_gym.params.tir import default_tyre
    from abs_gym.physics import tyre_lanes as TL
    from abs_gym.physics import tyre_layout as L

    last = L.N_PACKED - 1  # constant indices only (a free variable is one)

    @numba_njit
    def read(ws):
        p = TL._as_tuple(ws)
        return p[L.I_FNOMIN], p[L.I_UNLOADED_RADIUS], p[last]

    pk = default_tyre().pack()
    ws = TL.work_array(pk)
    assert read(ws) == (pk[L.I_FNOMIN], pk[L.I_UNLOADED_RADIUS], pk[L.N_PACKED - 1])
    buf = io.StringIO()
    read.inspect_types(file=buf)
    assert f"PackedBlock({L.N_PACKED})" in buf.getvalue()
    assert f"UniTuple(float64 x {L.N_PACKED})" not in buf.getvalue()


@jit.njit
def _helper(x, k):
    return x[0] * k


@jit.entry
def _caller(x):
    return _helper(x, 2.0) + 1.0


def test_helper_has_no_python_wrapper_but_python_calls_work():
    x = np.array([3.0, 0.0])
    assert _caller(x) == 7.0  # the kernel calls the wrapper-less helper
    assert _helper.targetoptions.get("no_cpython_wrapper") is True
    assert "no_cpython_wrapper" not in _caller.targetoptions
    assert _helper(x, 5.0) == 15.0  # from Python: the twin with a wrapper
    assert _helper._twin is not None
    assert "no_cpython_wrapper" not in _helper._twin.targetoptions


def test_parallel_helpers_are_entries():
    @jit.njit(parallel=True, cache=False)
    def f(a):
        return a.sum()

    assert not isinstance(f, jit._KernelHelper)
    assert f(np.ones(4)) == 4.0


class _Ev:
    def __init__(self, module):
        class F:
            pass

        fn = F()
        fn.__module__ = module
        self.data = {"dispatcher": type("D", (), {"py_func": fn})()}


def test_compile_notice_once_and_only_for_the_package(capsys, monkeypatch):
    monkeypatch.delenv("ABS_GYM_QUIET_COMPILE", raising=False)
    monkeypatch.setitem(_compile_notice._state, "split", False)  # no background compile
    lis = _compile_notice._FirstCompile()
    lis.on_start(_Ev("numpy.something"))
    assert capsys.readouterr().err == ""
    lis.on_start(_Ev("abs_gym.physics.integrate"))
    err = capsys.readouterr().err
    assert "compiling" in err and err.count("\n") == 1
    assert _compile_notice.EXPECTED in err
    lis.on_start(_Ev("abs_gym.envs.kernel"))
    assert capsys.readouterr().err == ""


def test_compile_notice_says_two_processes_with_the_background_compile(capsys, monkeypatch):
    monkeypatch.delenv("ABS_GYM_QUIET_COMPILE", raising=False)
    monkeypatch.setitem(_compile_notice._state, "split", False)
    _compile_notice.set_split(True)
    lis = _compile_notice._FirstCompile()
    lis.on_start(_Ev("abs_gym.physics.integrate"))
    err = capsys.readouterr().err
    assert _compile_notice.EXPECTED_SPLIT in err and "two processes" in err


def test_compile_notice_can_be_silenced(capsys, monkeypatch):
    monkeypatch.setenv("ABS_GYM_QUIET_COMPILE", "1")
    lis = _compile_notice._FirstCompile()
    lis.on_start(_Ev("abs_gym.physics.integrate"))
    assert capsys.readouterr().err == ""


def test_startup_table_and_totals():
    run = {p: [1.0, 0.5] for p in su.PHASES}
    assert su.to_first_step(run) == 4.0
    assert su.to_first_step(run, cpu=True) == 2.0
    r = {"cold": run, "warm": {p: [0.1, 0.1] for p in su.PHASES}}
    table = su.startup_table({"current": r})
    assert "**4.0** (2.0)" in table and "| current | warm |" in table
    slow = {"cold": {p: [2.0, 1.0] for p in su.PHASES}, "warm": r["warm"]}
    assert su.best_of([slow, r]) is r
    run["kernels"] = [["a.outer", "reset", 3.0], ["a.inner", "reset", 2.0], ["a.x", "make", 0.5]]
    kt = su.kernel_table(run, top=2)
    assert kt.startswith("3 specialisations compiled; the 2 longest")
    assert "| 3.00 | reset | `a.outer` |" in kt and "a.x" not in kt


@pytest.mark.slow
def test_startup_benchmark_runs_cold_and_warm(monkeypatch):
    # one process: with a free core the step compiles in the background child, which the
    # benchmark's compile list (the foreground's) does not show
    monkeypatch.setenv("ABS_GYM_BACKGROUND_COMPILE", "0")
    out = su.startup()
    assert set(out) == {"cold", "warm"}
    for kind in ("cold", "warm"):
        assert set(su.PHASES) <= set(out[kind])
    # a fresh cache compiles; the second process loads: the warm start is much shorter
    assert su.to_first_step(out["warm"]) < 0.5 * su.to_first_step(out["cold"])
    # the cold run lists its compiles (the step kernel among them), the warm run none of
    # abs_gym's (all from the cache)
    cold = {name for name, _, _ in out["cold"]["kernels"]}
    assert "abs_gym.physics.integrate.step_ws" in cold
    assert not [k for k in out["warm"]["kernels"] if k[0].startswith("abs_gym.")]


def test_helpers_are_compiled_to_ir_only_and_their_callers_run():
    """A helper (``jit.njit``) gets a link-only library (no machine code of its own); its caller
    links its IR and runs; a Python call of the helper goes to its twin."""

    @jit.njit
    def _twice(x):
        return 2.0 * x

    @jit.entry(cache=False)
    def _call(x):
        return _twice(x) + 1.0

    assert _call(3.0) == 7.0
    (cres,) = _twice.overloads.values()
    assert isinstance(cres.library, jit._LinkOnlyLibrary)
    assert not cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name)
    assert _twice(2.0) == 4.0


def test_nonliteral_keeps_one_specialisation():
    """The constants True and False through ``jit.nonliteral``: one compiled callee, not one per
    literal value (as numba compiles them otherwise)."""

    @jit.njit
    def _flag(b):
        return 1.0 if b else 0.0

    @jit.entry(cache=False)
    def _both():
        return _flag(jit.nonliteral(True)) + 2.0 * _flag(jit.nonliteral(False))

    assert _both() == 1.0
    assert len(_flag.overloads) == 1

    @jit.njit
    def _flag2(b):
        return 1.0 if b else 0.0

    @jit.entry(cache=False)
    def _plain():
        return _flag2(True) + 2.0 * _flag2(False)

    assert _plain() == 1.0
    assert len(_flag2.overloads) == 1  # a helper is typed on plain types by default

    @jit.njit(literal_args=True)
    def _flag3(b):
        return 1.0 if b else 0.0

    @jit.entry(cache=False)
    def _literal():
        return _flag3(True) + 2.0 * _flag3(False)

    assert _literal() == 1.0
    assert len(_flag3.overloads) == 2  # numba's own behaviour: one per literal value
    with pytest.raises(TypeError):
        jit.entry(literal_args=True)(lambda x: x)


def test_env_lead_in_runs_through_the_env_kernel_bit_for_bit():
    """The env's lead-ins go through its step kernel with an empty task
    (``lead_in.LeadIn``: one compiled vehicle step for the reset and the step); the state at
    brake application is the one of ``step_batch_serial``."""
    from abs_gym.envs.braking import AbsBrakingEnv
    from abs_gym.envs.lead_in import LeadIn
    from abs_gym.physics.integrate import step_batch_serial

    env = AbsBrakingEnv(tyre_model="modified_string", surface="wet", manoeuvre="turn")
    env.reset(seed=3)
    b = env.core.batch
    assert isinstance(b.lead_in_kernel, LeadIn)
    x1, _ = b._lead_in(0, b.scenario(0))
    b.lead_in_kernel = step_batch_serial
    x2, _ = b._lead_in(0, b.scenario(0))
    np.testing.assert_array_equal(x1, x2)
    with pytest.raises(ValueError):
        LeadIn(env.core.n_obs)(*([None] * 14), np.zeros(1), 0.001, 1, None)


def test_source_hash_changes_with_any_module_of_the_tree(tmp_path):
    """The cache key's source hash (``jit.source_hash``): a change in a helper's module (not the
    kernel's own file) gives a new key; the same sources the same key wherever they lie."""
    for root in (tmp_path / "a", tmp_path / "b"):
        (root / "physics").mkdir(parents=True)
        (root / "kernel.py").write_text("def k(x):\n    return h(x)\n")
        (root / "physics" / "helper.py").write_text("def h(x):\n    return 2 * x\n")
    h0 = jit.source_hash(tmp_path / "a")
    assert h0 == jit.source_hash(tmp_path / "b")
    (tmp_path / "a" / "physics" / "helper.py").write_text("def h(x):\n    return 3 * x\n")
    assert jit.source_hash(tmp_path / "a") != h0
    assert jit.package_hash() == jit.source_hash(jit._PACKAGE)


def _cached_twice(x):
    return 2.0 * x


def test_cache_entries_are_keyed_on_the_package_sources(tmp_path, monkeypatch):
    """A kernel's cache entry is loaded only by a process whose package sources hash the same:
    an entry saved under another hash (a stale one, from before an edit of a callee's module)
    is a miss."""
    from numba.core import config

    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path))
    k = jit.entry(_cached_twice)
    assert isinstance(k._cache, jit._PackageCache)
    assert k(2.0) == 4.0
    (sig,) = k.overloads
    assert k._cache.load_overload(sig, k.targetctx) is not None
    monkeypatch.setattr(jit, "package_hash", lambda: "another tree")
    assert k._cache.load_overload(sig, k.targetctx) is None


def _helper_flags(helper) -> str:
    """The numba flags a helper's (only) overload was compiled with (its ABI tag)."""
    from numba.core.compiler import Flags

    (cres,) = helper.overloads.values()
    (tag,) = cres.fndesc.abi_tags
    return Flags.demangle(tag)


def test_a_formula_helpers_flags_do_not_depend_on_its_first_caller():
    """A helper with the tyre formulas' options (``fastmath.FORMULA_INLINE``, no fast-math
    flags of its own) compiled first from a kernel with FMA contraction (as the lanes are)
    rounds as when compiled first from a plain kernel (as ``make``'s are): ``FORMULA_INLINE``
    spells out ``fastmath=False``, else numba lets the helper inherit its first caller's
    ``contract`` and a process's compile order changes the step's last bits."""
    from abs_gym.physics.fastmath import FORMULA_INLINE

    opts = {k: v for k, v in FORMULA_INLINE.items() if k != "cache"}

    def formula(x, y):
        return x * y + 1.0

    first_fast, first_plain = jit.njit(**opts)(formula), jit.njit(**opts)(formula)

    @jit.entry(cache=False, fastmath={"contract"})
    def lanes_like(x, y):
        return first_fast(x, y)

    @jit.entry(cache=False)
    def make_like(x, y):
        return first_plain(x, y)

    assert lanes_like(3.0, 0.5) == make_like(3.0, 0.5) == 2.5
    assert _helper_flags(first_fast) == _helper_flags(first_plain)


_IR_MODULE = """
import hashlib, json, sys
import numpy as np
from abs_gym.physics import jit
from abs_gym.physics.fastmath import sincos_f

@jit.njit
def h(x, k):
    s = 0.0
    for i in range(x.shape[0]):
        a, b = sincos_f(x[i] * k)
        s += a * b + x[i] / (1.0 + a * a)
    return s

@jit.entry
def a(x):
    return h(x, 0.5)

@jit.entry(cache=False)
def b(x):
    return h(x, 1.5) - 1.0

@jit.entry(cache=False, error_model="numpy")
def c(x):
    return h(x, 1.5) - 1.0

x = np.linspace(-3.0, 3.0, 101)
if "stale" in sys.argv:  # as if a package module had changed since the entry was saved
    jit.package_hash = lambda: "another tree"
if sys.argv[1] == "a":
    a(x)
if sys.argv[1] == "c":  # h inherits c's error model: another entry than b's
    b = c
out = {"b": float(b(x)).hex(), "hits": sum(h._cache_hits.values()),
       "asm": hashlib.sha256(b.inspect_asm(b.signatures[0]).encode()).hexdigest(),
       "link_only": type(next(iter(h.overloads.values())).library) is jit._LinkOnlyLibrary}
print("OUT " + json.dumps(out))
"""


def test_helper_ir_cache_round_trip(tmp_path):
    """A helper's cache entry holds its optimised IR: a process that compiles a new caller loads
    it (no typing or lowering of the helper) and the caller's machine code and result are those
    of a process that compiled the helper itself."""
    import json
    import os
    import subprocess
    import sys

    (tmp_path / "irmod.py").write_text(_IR_MODULE)

    def run(cache, *args):
        env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), ABS_GYM_QUIET_COMPILE="1")
        env["PYTHONPATH"] = os.pathsep.join([str(tmp_path), env.get("PYTHONPATH", "")])
        r = subprocess.run(
            [sys.executable, str(tmp_path / "irmod.py"), *args],
            env=env, capture_output=True, text=True, check=True,
        )  # fmt: skip
        (line,) = [s for s in r.stdout.splitlines() if s.startswith("OUT ")]
        return json.loads(line[4:])

    shared = tmp_path / "cache"
    first = run(shared, "a")  # compiles h (and a), saves h's IR
    loaded = run(shared, "b")  # compiles b only: h from the cache
    fresh = run(tmp_path / "fresh", "b")  # h compiled in-process
    assert first["hits"] == 0 and fresh["hits"] == 0
    assert loaded["hits"] == 1 and loaded["link_only"] and fresh["link_only"]
    assert loaded["b"] == fresh["b"]
    assert loaded["asm"] == fresh["asm"]
    # not loaded: an entry of other package sources, or of other flags inherited from the caller
    assert run(shared, "b", "stale")["hits"] == 0
    other = run(shared, "c")
    assert other["hits"] == 0 and other["b"] == fresh["b"]


def test_helper_cache_key_holds_the_inherited_flags():
    """The flags a helper takes from the kernel compiling it are part of its cache key: its own
    where it sets them, the caller's (the top of numba's ``ConfigStack``) otherwise."""
    from numba.core.compiler import Flags
    from numba.core.targetconfig import ConfigStack

    top = jit.inherited_flags({})
    assert top == jit.inherited_flags({}) and "error_model=python" in top
    own = jit.inherited_flags({"error_model": "numpy", "fastmath": {"contract"}})
    assert "error_model=numpy" in own and "fastmath=FastMathOptions({'contract'})" in own
    flags = Flags()
    flags.error_model = "numpy"
    flags.nrt = True
    with ConfigStack().enter(flags):
        under = jit.inherited_flags({})
        assert jit.inherited_flags({"error_model": "python"}) == top
    assert "error_model=numpy" in under and under != top
    flags.error_model = "python"
    with ConfigStack().enter(flags):  # a caller with numba's defaults: as at the top level
        assert jit.inherited_flags({}) == top


def test_an_entry_not_reoptimised_gives_the_same_bits():
    """``entry(reoptimize=False)`` (the env kernel, ``run_one``): the linked module gets numba's
    cheap module passes only, not the full -O3 pipeline again; the result is the same bit for
    bit as a plain entry's, and the option is refused where it does not apply."""
    from abs_gym.physics.fastmath import sincos_f

    @jit.njit
    def h(x, k):
        s = 0.0
        for i in range(x.shape[0]):
            a, b = sincos_f(x[i] * k)
            s += a * b + x[i] / (1.0 + a * a)
        return s

    def body(x):
        return h(x, 0.7) - h(x, 1.3)

    plain = jit.entry(cache=False)(body)
    linked = jit.entry(cache=False, reoptimize=False)(body)
    x = np.linspace(-4.0, 4.0, 257)
    assert plain(x).hex() == linked(x).hex()
    (cres,) = linked.overloads.values()
    assert type(cres.library) is jit._NoReoptLibrary
    (cres,) = plain.overloads.values()
    assert type(cres.library) is not jit._NoReoptLibrary
    with pytest.raises(TypeError):
        jit.njit(reoptimize=False)(body)
    with pytest.raises(TypeError):
        jit.entry(reoptimize=False, parallel=True)(body)


def test_compile_flags_fast_path_agrees_with_numba():
    """numba's ``TargetConfig.values`` / ``__hash__`` / ``__eq__`` are replaced by cheaper ones
    (the typing caches key on the flags): the same values, hash and equality as numba's own."""
    from numba.core.compiler import Flags
    from numba.core.targetconfig import TargetConfig

    assert TargetConfig.__eq__ is jit._config_eq
    a = Flags()
    b = Flags()
    b.nrt = True
    b.fastmath = {"contract"}
    c = Flags(b)
    c.error_model = "python"  # the default, set: values equal to b's, set values not
    d = Flags(b)
    d.fastmath = False
    for x in (a, b, c, d):
        assert x.values() == jit._tc_values(x)
        assert hash(x) == jit._tc_hash(x)
        for y in (a, b, c, d):
            assert (x == y) == jit._tc_eq(x, y)
    assert b == c and b != d and a != b
    assert {b: 1}[c] == 1


def test_string_step_helpers_have_one_specialisation():
    """``string_step``'s ``kinematic``, ``_solve_slip`` / ``_slip_residual``'s ``lateral`` and the
    lanes' ``_strings4``'s ``modified`` are plain bools: one compile for every caller (the lanes
    pass constants), not one per value."""
    from abs_gym.physics import transient as tr
    from abs_gym.physics import tyre_lanes

    for disp in (tr.string_step, tr._slip_residual, tr._solve_slip, tyre_lanes._strings4):
        assert not disp.literal_args


def test_ir_variables_listed_as_numba_lists_them():
    """``ir.Inst._rec_list_vars`` replaced by a flat walk (``jit._rec_list_vars``): the same
    variables in the same order as numba's recursive helper, on the IR of the vehicle step."""
    import numba

    from abs_gym.physics import integrate

    # replaced for the installed numba (whose helper reads the expected names)
    assert jit.REC_LIST_VARS_REPLACED
    assert numba.core.ir.Inst._rec_list_vars is jit._rec_list_vars
    fir = numba.core.compiler.run_frontend(integrate.step_ws.py_func)
    n = 0
    for block in fir.blocks.values():
        for st in block.body:
            ours = [id(v) for v in st.list_vars()]
            # numba's helper, with numba's own recursion (not ours) at every level
            saved = numba.core.ir.Inst._rec_list_vars
            numba.core.ir.Inst._rec_list_vars = jit._ir_rec_list_vars
            try:
                theirs = [id(v) for v in st.list_vars()]
            finally:
                numba.core.ir.Inst._rec_list_vars = saved
            assert ours == theirs
            n += len(ours)
    assert n > 1000


def test_cache_entries_hold_no_type_annotation():
    """A cache entry holds a short note in place of numba's type annotation (its rendering was
    ~0.3 CPU s of a cold start); the other parts are numba's reduction."""

    @jit.entry(cache=False)
    def f(x):
        return x[0] * 2.0

    assert f(np.ones(1)) == 2.0
    (cres,) = f.overloads.values()
    impl = jit._PackageCacheImpl(f.py_func)
    payload = impl.reduce(cres)
    assert payload[6] == jit.TYPES_NOT_CACHED
    assert payload[3] == cres.signature
    assert jit._PackageCache._impl_class is jit._PackageCacheImpl
