"""A block of float64 parameters passed by value as one LLVM aggregate (``[n x double]``).

The SIMD tyre lanes (:mod:`abs_gym.physics.tyre_lanes`, :mod:`abs_gym.physics.mf_lanes`) read
the packed tyre through constant indices ``p[I_*]``. As a numba ``UniTuple(float64, 189)`` the
block was correct and fast at run time, but numba's calling convention flattens a tuple into one
argument per element: every call of a lane helper passed 189 scalars (189 ``extractvalue`` at the
call, 189 ``insertvalue`` in the callee), and each helper's Python wrapper unboxed 189 floats.
That made the lane kernels the largest part of the cold-start compile (docs/performance.md,
"Compile time").

:class:`PackedBlock` has the same values and the same run-time semantics (SSA values, never
loads that might alias the lanes' stores, which is what lets LLVM vectorise the lane loops) but
is one LLVM value: one argument per call. Reads are ``p[k]`` with a compile-time constant ``k``
(numba rewrites ``p[L.I_X]`` to a static getitem): an ``extractvalue``. Built inside kernels by
:func:`block_loader` (one aggregate load from an array); not boxed to Python (the Python-facing
``mf_lanes.packed_tuple`` keeps returning a tuple, for which the lane helpers compile as well).
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.core.datamodel import models
from numba.core.typing.templates import AbstractTemplate, infer
from numba.extending import intrinsic, lower_builtin, register_model

__all__ = ["PackedBlock", "block_loader"]


class PackedBlock(types.Type):
    """``n`` float64 values held as one ``[n x double]`` LLVM value."""

    def __init__(self, n: int):
        self.n = int(n)
        super().__init__(name=f"PackedBlock({self.n})")


@register_model(PackedBlock)
class _PackedBlockModel(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, ir.ArrayType(ir.DoubleType(), fe_type.n))


@infer
class _StaticGetItemBlock(AbstractTemplate):
    """``p[k]`` for a constant ``k``: float64 (an index out of range is a typing error)."""

    key = "static_getitem"

    def generic(self, args, kws):
        blk, idx = args
        if not isinstance(blk, PackedBlock):
            return None
        if isinstance(idx, types.IntegerLiteral):
            idx = idx.literal_value
        if not isinstance(idx, int) or not 0 <= idx < blk.n:
            return None
        return types.float64(blk, types.literal(idx))


@lower_builtin("static_getitem", PackedBlock, types.IntegerLiteral)
def _lower_static_getitem(context, builder, sig, args):
    blk, idx = args
    if not isinstance(idx, int):  # numba passes the constant itself
        idx = sig.args[1].literal_value
    return builder.extract_value(blk, idx)


def block_loader(offset: int, n: int):
    """An intrinsic ``load(arr)``: the ``n`` values of the 1-d float64 array ``arr`` from
    ``offset`` as a :class:`PackedBlock`, by one aggregate load. No bounds check: the callers
    use it on arrays of their own layout (e.g. ``tyre_lanes.work_array``). With ``offset`` 0
    a :class:`PackedBlock` of ``n`` values is taken as it is, so that a kernel can accept
    either (``magic_formula.as_block``)."""
    offset = int(offset)
    blk = PackedBlock(n)

    @intrinsic
    def load(typingctx, arr):
        if isinstance(arr, PackedBlock) and arr.n == blk.n and offset == 0:
            # already the block (a kernel that takes either): itself
            return blk(arr), lambda context, builder, signature, args: args[0]
        if not (isinstance(arr, types.Array) and arr.dtype == types.float64 and arr.ndim == 1):
            return None

        def codegen(context, builder, signature, args):
            ary = context.make_array(signature.args[0])(context, builder, args[0])
            first = cgutils.gep(builder, ary.data, offset)
            ptr = builder.bitcast(first, ir.ArrayType(ir.DoubleType(), blk.n).as_pointer())
            return builder.load(ptr)

        return blk(arr), codegen

    return load
