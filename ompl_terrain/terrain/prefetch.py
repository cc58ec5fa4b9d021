"""A cache prefetch hint for the compiled search: ``prefetch(array, index)``.

Why: the search's largest costs that are not arithmetic are cache misses at random places in
hundreds of megabytes: a child's slot in the state table, the open node that holds it, the
heap's next level on a pop. Each is a load whose value decides a branch, so the CPU cannot
run ahead of it. Asking for the line early (LLVM's ``llvm.prefetch``, a hint that never
faults and changes no value) lets several of those misses overlap, or overlap with the
previous child's simulation. Numba has no prefetch of its own, so this is a small
``@intrinsic``: it compiles to one instruction inside the caller and has no signature of its
own to compile.
"""

from __future__ import annotations

from llvmlite import ir
from llvmlite.binding import llvm_version_info
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

_PREFETCH = "llvm.prefetch.p0" if llvm_version_info[0] >= 17 else "llvm.prefetch.p0i8"
"""The intrinsic's name, which carries its pointer type: opaque ``ptr`` from LLVM 17 (numba's
llvmlite builds since 0.45), ``i8*`` before."""
_READ = 0
_LOCALITY = 3  # keep in all cache levels: the line is read within the same expansion
_DATA_CACHE = 1


@intrinsic
def prefetch(typingctx: object, array: types.Array, index: types.Integer) -> object:
    """Hint that ``array.flat[index]`` (a C-contiguous array of any shape and dtype; the
    flat index) will be read soon.

    An index outside the array is harmless: a prefetch never faults and is not a read.
    """
    if not isinstance(array, types.Array) or not isinstance(index, types.Integer):
        return None
    signature = types.void(array, index)

    def codegen(context, builder, sig, args):  # noqa: ANN001, ANN202 (numba's codegen hook)
        data = context.make_array(sig.args[0])(context, builder, args[0]).data
        address = builder.gep(data, [args[1]])
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, _PREFETCH)
        builder.call(fn, [builder.bitcast(address, i8p), i32(_READ), i32(_LOCALITY),
                          i32(_DATA_CACHE)])
        return context.get_dummy_value()

    return signature, codegen
