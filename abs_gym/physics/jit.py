"""The compile options of the package's numba kernels, in one place.

Two decorators, neither with a C callback (``cfunc``) wrapper, which nothing here uses:

* :func:`entry` -- a kernel that Python code calls (``init_state``, ``step_batch``, the env
  kernels, ...): :func:`numba.njit` with its Python wrapper, ``cache=True`` by default.
* :func:`njit` -- a helper that other kernels call: compiled **without** the Python (CPython)
  wrapper, and to LLVM IR only (:class:`_LinkOnlyLibrary`): numba links a callee's IR into
  each caller and compiles the caller's whole module to machine code, so a helper's own
  machine code was never executed -- yet generating it (and the wrapper) was a large part of
  the cold start (docs/performance.md, "The cold start"). A helper's cache entry holds its
  optimised IR (with its callees' linked in), no machine code: a warm start loads no helper
  (its callers' entries hold the machine code), and a process that compiles a new caller loads
  the helpers under it instead of typing and lowering them again (the same IR, so the same
  machine code: the helpers are keyed on the flags they inherit, :class:`_HelperCache`). Every
  entry's key holds a hash of the package's sources (:func:`package_hash`). Calling a helper from
  Python still works: the first Python call compiles a twin with the wrapper (not cached on
  disk), so tests and notebooks can call any kernel; only that direct call pays a compile.

A helper is typed on the plain types of its arguments: numba would compile a callee once per
literal value of a constant argument (``f(x, 0)``, ``f(x, 1)`` and ``f(x, i)`` were three
compiles of ``f``, 7 needless specialisations under the env's first step);
``njit(literal_args=True)`` keeps numba's literal specialisation for a helper that needs it
(none of the package's now: the string steps' flags were literal while the helpers inherited
FMA contraction; with it pinned off, plain bools give the same bits and one compile each).
:func:`nonliteral` does the same for one argument of a call (also of an entry kernel).
``entry(reoptimize=False)`` (the env kernel, ``run_one``, ``init_state``): the kernel's linked
module, whose code is nearly all its helpers' (each optimised by its own library already), gets
numba's cheap module passes only, not the full -O3 pipeline once more (:class:`_NoReoptLibrary`);
the same results bit for bit, the same run time, less LLVM time (the env kernel's -27 %,
``run_one``'s -66 %; docs/performance.md, "The cold start (tenth session)").
The numba options keep their meaning (``inline``, ``forceinline``, ``fastmath``,
``error_model``, ``parallel``...); ``cache`` may be turned off. A helper without ``fastmath``
gets ``fastmath=False``, not numba's flags of its first caller (which made the step's last bits
depend on the order a process compiled its kernels in).
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import llvmlite.binding as ll
import numba
from numba import types
from numba.core import ir as numba_ir
from numba.core.caching import CompileResultCacheImpl, FunctionCache
from numba.core.codegen import JITCodeLibrary, JITCPUCodegen, remove_redundant_nrt_refct
from numba.core.compiler import CompilerBase, DefaultPassBuilder, Flags
from numba.core.compiler_machinery import LoweringPass, register_pass
from numba.core.registry import CPUDispatcher
from numba.core.targetconfig import ConfigStack, TargetConfig
from numba.core.typed_passes import AnnotateTypes
from numba.extending import intrinsic

__all__ = ["await_before_compile", "entry", "njit", "nonliteral", "package_hash"]

_ENTRY_DEFAULTS = {"cache": True, "no_cfunc_wrapper": True}

_PACKAGE = Path(__file__).resolve().parents[1]


def source_hash(root: Path) -> str:
    """A hash of every ``.py`` file under ``root``: their paths relative to it and contents."""
    h = hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        h.update(f.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(f.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


@functools.cache
def package_hash() -> str:
    """:func:`source_hash` of the package, computed once per process (~100 files, ~20 ms).
    Part of each kernel's cache key (:class:`_PackageCache`): numba keys an entry on the stamp
    of the kernel's own source file only, so a change in a module of its callees (a helper, a
    constant) left a stale entry."""
    return source_hash(_PACKAGE)


#: what a cache entry holds for numba's type annotation (``inspect_types()`` of a loaded kernel)
TYPES_NOT_CACHED = "(types not cached: inspect_types() of a kernel compiled in this process)"


class _PackageCacheImpl(CompileResultCacheImpl):
    """numba's reduction of a compile result for the disk cache, without the type annotation:
    numba stores ``str(cres.type_annotation)``, every IR statement with its types (only
    ``inspect_types()`` of a kernel loaded from the cache prints it), and rendering it took
    ~0.3 CPU s of a cold start. The code, its environment and signature are numba's own."""

    def reduce(self, cres):
        return cres._replace(type_annotation=TYPES_NOT_CACHED)._reduce()


class _PackageCache(FunctionCache):
    """numba's per-function disk cache with :func:`package_hash` in the index key: an entry
    compiled from other sources of any package module (a callee's, a constant's) is not
    loaded; the entry without the type annotation (:class:`_PackageCacheImpl`)."""

    _impl_class = _PackageCacheImpl

    def _index_key(self, sig, codegen):
        return super()._index_key(sig, codegen) + (package_hash(),)


#: the flags numba gives a helper from the kernel whose compile reaches it first, unless the
#: helper sets them (``CPUTargetOptions.finalize``), with numba's defaults at the top level
_INHERITED = (("fastmath", None), ("error_model", "python"), ("forceinline", None), ("nrt", True))


class _HelperCache(_PackageCache):
    """A helper's cache (its optimised IR, :class:`_LinkOnlyLibrary`), keyed also on the flags
    it inherits from the kernel compiling it (:data:`_INHERITED`): an entry compiled under a
    caller with other flags is not loaded. numba computes the key in ``Dispatcher.compile``,
    inside the calling kernel's compile, where its flags are the top of the ``ConfigStack``."""

    def __init__(self, py_func, targetoptions):
        super().__init__(py_func)
        self._own = dict(targetoptions)

    def _index_key(self, sig, codegen):
        return super()._index_key(sig, codegen) + (inherited_flags(self._own),)


def inherited_flags(own: dict) -> tuple:
    """The values of :data:`_INHERITED` a helper with the options ``own`` is compiled with now
    (its own, else those of the kernel being compiled, else numba's defaults), as strings: the
    same whether it is compiled at the top level or under a caller with the same flags."""
    stack = ConfigStack()
    top = stack.top() if stack else None
    flags = Flags()
    for name, default in _INHERITED:
        key = "_nrt" if name == "nrt" else name
        if key in own:
            setattr(flags, name, own[key])
        elif top is not None:
            setattr(flags, name, getattr(top, name))
        elif default is not None:
            setattr(flags, name, default)
    return tuple(f"{name}={getattr(flags, name)!s}" for name, _ in _INHERITED)


class _LinkOnlyLibrary(JITCodeLibrary):
    """The code library of a helper: optimised LLVM IR that its callers link in, never machine
    code of its own. Numba machine-compiles every library it finalizes, but a helper's code runs
    only as part of its callers' modules (each caller links the IR of its callees and compiles
    all of it), so the helper's own machine code was generated and never executed; for the
    step and the tyre kernels that was a large part of the cold start. Cached as its IR
    (:meth:`serialize_using_object_code`, :func:`_unserialize_link_only`)."""

    def _finalize_final_module(self):
        self._finalize_dynamic_globals()
        self._verify_declare_only_symbols()
        self._finalized = True

    def serialize_using_object_code(self):
        """The cached form (numba's ``CompileResult._reduce`` calls this): the optimised IR
        that callers link (its callees' IR linked in), as bitcode; no object code."""
        self._ensure_finalized()
        return (self.name, _LINK_ONLY_KIND, self._get_module_for_linking().as_bitcode())


_LINK_ONLY_KIND = "abs_gym-link-only"
_unserialize_library = JITCPUCodegen.unserialize_library


def _unserialize_link_only(self, serialized):
    """numba's ``unserialize_library``, which also rebuilds a helper's cached IR as a finalized
    :class:`_LinkOnlyLibrary`: its callers link the same IR as from an in-process compile (the
    bitcode of the same module), so their machine code is the same."""
    name, kind, data = serialized
    if kind != _LINK_ONLY_KIND:
        return _unserialize_library(self, serialized)
    lib = self.create_library(name)
    lib.__class__ = _LinkOnlyLibrary
    mod = ll.parse_bitcode(data)
    lib._final_module = mod
    lib._shared_module = mod
    lib._finalize_final_module()
    return lib


JITCPUCodegen.unserialize_library = _unserialize_link_only


_set_env = JITCPUCodegen.set_env


def _set_env_if_loaded(self, env_name, env):
    """numba's ``set_env`` (the address of a function's environment object into its global),
    skipped for a link-only library, whose globals are not in the execution engine (numba
    would write to address 0). A nopython helper without a Python wrapper never reads its
    environment."""
    if self._engine.get_global_value_address(env_name):
        _set_env(self, env_name, env)


JITCPUCodegen.set_env = _set_env_if_loaded


# ---- numba's compile flags as dictionary keys, cheaper (the same values, hashes and equality) ----
# numba's typing caches each ``@overload`` implementation under a key that holds the compile
# flags (``templates._OverloadFunctionTemplate._get_impl``), and ``TargetConfig.__hash__`` /
# ``__eq__`` build the dict of all 22 options through their properties every time: ~270,000
# such dicts in a cold env start, ~2 CPU s (docs/performance.md, "The cold start (eleventh
# session)"). The same results, computed without the properties: the hash is that of the sorted
# option names (numba's ``hash(tuple(sorted(self.values())))`` iterates the dict's keys), so
# once per class; two configs of one class are compared on the options set in either, without
# building either dict.
_tc_values = TargetConfig.values
_tc_hash = TargetConfig.__hash__
_tc_eq = TargetConfig.__eq__


def _config_values(self):
    """``TargetConfig.values``: every option's value (set, else its default), in order."""
    vals = self._values
    return {k: vals.get(k, opt._default) for k, opt in self.options.items()}


@functools.cache
def _config_class_hash(cls) -> int:
    return hash(tuple(sorted(cls.options)))


def _config_hash(self):
    """``TargetConfig.__hash__``: the hash of the sorted option names (numba's, once per class)."""
    return _config_class_hash(type(self))


def _config_eq(self, other):
    """``TargetConfig.__eq__``: equal values (set, else the default) of every option; for two
    configs of one class only the options set in either are compared (the others are both at
    their defaults), as a dict comparison does (identity, else ``==``)."""
    if isinstance(other, TargetConfig):
        if self is other:
            return True
        if type(self) is type(other):
            a = self._values
            b = other._values
            opts = self.options
            for k in a.keys() | b.keys():
                d = opts[k]._default
                x = a.get(k, d)
                y = b.get(k, d)
                if not (x is y or x == y):
                    return False
            return True
        return _config_values(self) == _config_values(other)
    return NotImplemented


def _config_fast_path_agrees() -> bool:
    """Whether the three agree with numba's own on sample flags (else numba's are kept)."""
    try:
        a = Flags()
        b = Flags()
        b.nrt = True
        b.fastmath = {"contract"}
        c = Flags(b)
        c.error_model = "python"  # numba's default, set: equal to ``b``, other set values
        for x, y in ((a, b), (b, c), (a, a), (b, Flags(b))):
            if _config_values(x) != _tc_values(x) or _config_hash(x) != _tc_hash(x):
                return False
            if _config_eq(x, y) != _tc_eq(x, y):
                return False
        return True
    except Exception:
        return False


if _config_fast_path_agrees():
    TargetConfig.values = _config_values
    TargetConfig.__hash__ = _config_hash
    TargetConfig.__eq__ = _config_eq


# ---- numba's variables of an IR statement, listed without the recursion's lists ----
# ``ir.Inst._rec_list_vars`` (``list_vars`` of every statement, which numba's analyses call
# over and over: ~2.5 million calls in a cold env start) walks the statement's attributes
# recursively with four ``isinstance`` checks per value and a new list per level. The same
# variables in the same order, with one check per type (cached) and one list.
_ir_rec_list_vars = numba_ir.Inst._rec_list_vars
#: per type: 0 nothing, 1 a variable, 2 an instruction (its own ``list_vars``), 3 a list or
#: tuple, 4 a dict (its values), in the order numba's helper tests them
_ir_kinds: dict[type, int] = {}


def _ir_kind(t: type) -> int:
    if issubclass(t, numba_ir.Var):
        k = 1
    elif issubclass(t, numba_ir.Inst):
        k = 2
    elif issubclass(t, (list, tuple)):
        k = 3
    elif issubclass(t, dict):
        k = 4
    else:
        k = 0
    _ir_kinds[t] = k
    return k


def _collect_vars(val, out: list) -> None:
    t = type(val)
    k = _ir_kinds.get(t)
    if k is None:
        k = _ir_kind(t)
    if k == 1:
        out.append(val)
    elif k == 2:
        out.extend(val.list_vars())
    elif k == 3:
        for v in val:
            _collect_vars(v, out)
    elif k == 4:
        for v in val.values():
            _collect_vars(v, out)


def _rec_list_vars(self, val):
    """``ir.Inst._rec_list_vars``: the variables in ``val`` (recursively), in numba's order."""
    out = []
    _collect_vars(val, out)
    return out


#: the names numba's own helper uses (numba 0.59-0.68): the walk replaces it only while its code
#: reads the same names, i.e. tests the same four kinds (a numba that changed the helper keeps
#: its own)
_REC_LIST_VARS_NAMES = frozenset(
    ("isinstance", "Var", "Inst", "list_vars", "list", "tuple", "extend", "_rec_list_vars",
     "dict", "values")
)  # fmt: skip
REC_LIST_VARS_REPLACED = frozenset(_ir_rec_list_vars.__code__.co_names) == _REC_LIST_VARS_NAMES
if REC_LIST_VARS_REPLACED:
    numba_ir.Inst._rec_list_vars = _rec_list_vars


class _LibraryPass(LoweringPass):
    """Gives the function being compiled a code library of class ``library`` (before the
    lowering pass, which would otherwise create an ordinary one); with ``object_code`` the
    library caches its object code, as numba's lowering sets up an entry's."""

    library: type | None = None
    object_code = False

    def __init__(self):
        LoweringPass.__init__(self)

    def run_pass(self, state):
        if state.library is None:
            lib = state.targetctx.codegen().create_library(state.func_id.func_qualname)
            lib.__class__ = self.library
            if self.object_code:
                lib.enable_object_caching()
            state.library = lib
        return False


@register_pass(mutates_CFG=False, analysis_only=False)
class _LinkOnly(_LibraryPass):
    """Gives the function being compiled a :class:`_LinkOnlyLibrary`."""

    _name = "abs_gym_link_only_library"
    library = _LinkOnlyLibrary


class _NoReoptLibrary(JITCodeLibrary):
    """The code library of an entry kernel whose code is its callees' (``entry(reoptimize=
    False)``): its final module, the kernel's own IR with the optimised IR of every helper
    linked in, gets numba's cheap module passes (LLVM's inliner at -O0 and the reference-count
    pruning) but not the full -O3 module pipeline again, which would optimise once more each
    helper that its own library has optimised already and inline the whole step into each of
    its call sites (the env kernel has two), doubling its machine code. For a kernel whose
    time goes into its helpers, not one whose own loops need optimising."""

    def _optimize_final_module(self):
        mpm, mpb = self._codegen._module_pass_manager(
            loop_vectorize=self._codegen._loopvect,
            slp_vectorize=False,
            opt=self._codegen._opt_level,
            cost="cheap",
        )
        with self._recorded_timings.record("Module passes (cheap only)", mpb):
            mpm.run(self._final_module, mpb)
        if not numba.core.config.LLVM_REFPRUNE_PASS:
            self._final_module = remove_redundant_nrt_refct(self._final_module)


@register_pass(mutates_CFG=False, analysis_only=False)
class _NoReopt(_LibraryPass):
    """Gives the entry kernel being compiled a :class:`_NoReoptLibrary`."""

    _name = "abs_gym_no_reopt_library"
    library = _NoReoptLibrary
    object_code = True


class _PassCompiler(CompilerBase):
    """numba's nopython pipeline with ``lowering_pass`` (a :class:`_LibraryPass`) before the
    lowering."""

    lowering_pass: type | None = None

    def define_pipelines(self):
        pm = DefaultPassBuilder.define_nopython_pipeline(self.state)
        pm.add_pass_after(self.lowering_pass, AnnotateTypes)
        pm.finalize()
        return [pm]


class _NoReoptCompiler(_PassCompiler):
    """numba's nopython pipeline with :class:`_NoReopt` before the lowering."""

    lowering_pass = _NoReopt


class _HelperCompiler(_PassCompiler):
    """numba's nopython pipeline with :class:`_LinkOnly` before the lowering."""

    lowering_pass = _LinkOnly


class _KernelHelper(CPUDispatcher):
    """A dispatcher compiled without its CPython wrapper; a call from Python goes to a twin
    compiled with it (the C fast path of the dispatcher would jump to the missing wrapper)."""

    _twin = None
    #: numba specialises a callee on the literal value of every constant argument (a call
    #: ``f(x, 0)`` and one ``f(x, i)`` are two compiles of ``f``); a helper is typed on the
    #: plain types unless it asks for literals (``njit(literal_args=True)``)
    literal_args = False

    def get_call_template(self, args, kws):
        if not self.literal_args:
            args = tuple(types.unliteral(a) for a in args)
            kws = {k: types.unliteral(v) for k, v in kws.items()}
        return super().get_call_template(args, kws)

    def __call__(self, *args, **kwargs):
        twin = self._twin
        if twin is None:
            opts = {k: v for k, v in self.targetoptions.items() if k not in _HELPER_ONLY}
            twin = numba.njit(**opts)(self.py_func)
            self._twin = twin
        return twin(*args, **kwargs)


_HELPER_ONLY = ("no_cpython_wrapper", "no_cfunc_wrapper", "nopython")


def await_before_compile(disp, hook) -> None:
    """Run ``hook()`` once, before the first ``Dispatcher.compile`` of the kernel or helper
    ``disp`` (any signature; numba calls it for a cache load too, so the hook runs before the
    first of either): the background compile (:mod:`abs_gym._background`) waits there for the
    child that compiles ``disp``, whose cache entry the compile then loads."""
    method = type(disp).compile

    def compile(sig):
        if "compile" in vars(disp):
            del disp.compile  # numba's own method from now on
            hook()
        return method(disp, sig)

    disp.compile = compile


def _decorate(fn, options, helper: bool):
    opts = dict(_ENTRY_DEFAULTS)
    opts.update(options)
    cache = opts.pop("cache")
    if not helper and "literal_args" in opts:
        raise TypeError("literal_args is an option of helpers (jit.njit)")
    if not opts.pop("reoptimize", True):
        if helper or opts.get("parallel"):
            raise TypeError("reoptimize is an option of serial entry kernels (jit.entry)")
        opts["pipeline_class"] = _NoReoptCompiler
    if not helper or opts.get("parallel"):
        disp = numba.njit(**opts)(fn)
        if cache:
            disp._cache = _PackageCache(fn)
        return disp
    literal_args = opts.pop("literal_args", False)
    # a helper's fast-math flags are its own: numba would give a helper that sets none the flags
    # of the first kernel that compiles it, so the compile order would change its rounding
    opts.setdefault("fastmath", False)
    opts["no_cpython_wrapper"] = True
    opts["nopython"] = True
    # no machine code of its own (_LinkOnlyLibrary); its cache entry holds its optimised IR,
    # which a process compiling a new caller loads instead of typing and lowering it again
    disp = _KernelHelper(py_func=fn, locals={}, targetoptions=opts, pipeline_class=_HelperCompiler)
    if literal_args:
        disp.literal_args = True
    if cache:
        disp._cache = _HelperCache(fn, opts)
    return disp


def njit(fn=None, **options):
    """A kernel helper (module docstring): ``@njit``, ``@njit(inline="always")``, ..."""
    if fn is not None and callable(fn) and not options:
        return _decorate(fn, {}, helper=True)
    return lambda f: _decorate(f, options, helper=True)


def entry(fn=None, **options):
    """A kernel called from Python (module docstring)."""
    if fn is not None and callable(fn) and not options:
        return _decorate(fn, {}, helper=False)
    return lambda f: _decorate(f, options, helper=False)


@intrinsic
def nonliteral(typingctx, x):
    """``x`` typed as its plain type, not as a literal: a kernel called with the constant
    ``True`` in one caller and ``False`` in another is otherwise compiled twice (numba
    specialises a callee on literal bool and int arguments), e.g. the step in ``run_one`` and
    in ``step_row``; through ``nonliteral`` both calls use one compiled step."""
    plain = types.unliteral(x)

    def codegen(context, builder, signature, args):
        return context.cast(builder, args[0], signature.args[0], signature.return_type)

    return plain(x), codegen
