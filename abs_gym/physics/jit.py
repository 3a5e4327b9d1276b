"""The compile options of the package's numba kernels, in one place.

Two decorators, both ``cache=True`` by default and neither with a C callback (``cfunc``)
wrapper, which nothing here uses:

* :func:`entry` -- a kernel that Python code calls (``init_state``, ``step_batch``, the env
  kernels, ...): :func:`numba.njit` with its Python wrapper.
* :func:`njit` -- a helper that other kernels call: compiled **without** the Python (CPython)
  wrapper. Building, optimising and machine-compiling that wrapper was a fifth of the cold-start
  compile time, and a helper called from kernels never uses it (docs/performance.md,
  "Compile time"). Calling such a helper from Python still works: the first Python call
  compiles a twin with the wrapper (not cached on disk), so tests and notebooks can call any
  kernel; only that direct call pays a second compile.

The numba options keep their meaning (``inline``, ``forceinline``, ``fastmath``,
``error_model``, ``parallel``...); ``cache`` may be turned off.
"""

from __future__ import annotations

import numba
from numba import types
from numba.core.registry import CPUDispatcher
from numba.extending import intrinsic

__all__ = ["entry", "njit", "nonliteral"]

_ENTRY_DEFAULTS = {"cache": True, "no_cfunc_wrapper": True}


class _KernelHelper(CPUDispatcher):
    """A dispatcher compiled without its CPython wrapper; a call from Python goes to a twin
    compiled with it (the C fast path of the dispatcher would jump to the missing wrapper)."""

    _twin = None

    def __call__(self, *args, **kwargs):
        twin = self._twin
        if twin is None:
            opts = {k: v for k, v in self.targetoptions.items() if k not in _HELPER_ONLY}
            twin = numba.njit(**opts)(self.py_func)
            self._twin = twin
        return twin(*args, **kwargs)


_HELPER_ONLY = ("no_cpython_wrapper", "no_cfunc_wrapper", "nopython")


def _decorate(fn, options, helper: bool):
    opts = dict(_ENTRY_DEFAULTS)
    opts.update(options)
    cache = opts.pop("cache")
    if not helper or opts.get("parallel"):
        disp = numba.njit(**opts)(fn)
        if cache:
            disp.enable_caching()
        return disp
    opts["no_cpython_wrapper"] = True
    opts["nopython"] = True
    disp = _KernelHelper(py_func=fn, locals={}, targetoptions=opts)
    if cache:
        disp.enable_caching()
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
