"""Work handed out at run time: a parallel loop's threads take its work items one by one.

numba's parallel loops (``prange``) split their iterations evenly and in order among the threads
before the loop starts, so a thread whose share ends later (it started late, its items cost
more, its core was lent elsewhere) keeps its partner waiting at the loop's end (docs/speed.md,
"Work shared at run time").  A :func:`take` counter lets the threads share the items instead: the
loop runs over :data:`WORKERS` workers, each taking the next untaken item until none is left,
so a thread that is free takes more.  With T threads the first worker of each thread takes items
for as long as any remain, and the others find none.  The kernel does not depend on T, so it
stays in the cache.  :data:`WORKERS` is 64, or numba's thread pool where that is larger
(:func:`granfrag.kernel_cache.shared_workers`; such a process compiles into a kernel folder of its
own), so that each thread has a worker: with a fixed 64, the threads beyond it sat such a loop out.

Which thread computes an item changes no bit: every item writes its own rows only, and what the
items add up to (a count of broken bonds, a largest displacement) does not depend on the order.

numba sees only direct stores (``a[i] = ...``) as a parallel loop's writes; what a loop writes
through a call (``take``, or a kernel it calls) it does not see.  Its fusion pass
(``maximize_fusion``) moves a statement that follows the loop above it where the two share no
write it sees.  So a kernel must not read, right after such a loop, an array the loop writes only
through calls: a ``counter[0]`` read there gives the zero it was made with
(tests/unit/test_work_queue.py reads the counter through :func:`take`).  Give each loop a fresh
counter, or reset it with a direct store.
"""
from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from ..kernel_cache import shared_workers

#: Workers of a shared parallel loop: at least one for each thread numba may run it on
#: (module docstring), frozen into the kernels' machine code when they compile.
WORKERS = shared_workers()


@intrinsic
def take(typingctx, counter):
    """The next item of the loop that ``counter`` (a one-element int64 array, zero before the
    loop) counts: counter[0] += 1 atomically, returning its value before the addition.  Relaxed
    ("monotonic") order suffices: the items are independent, and the loop's end is a barrier.
    Read the counter through this function only (module docstring).
    """
    if not (isinstance(counter, types.Array) and counter.ndim == 1
            and counter.dtype == types.int64 and counter.mutable):
        return None

    def codegen(context, builder, signature, args):
        array = context.make_array(signature.args[0])(context, builder, args[0])
        first = cgutils.get_item_pointer(context, builder, signature.args[0], array,
                                         [context.get_constant(types.intp, 0)])
        return builder.atomic_rmw("add", first, context.get_constant(types.int64, 1),
                                  "monotonic")

    return types.int64(counter), codegen


__all__ = ["WORKERS", "take"]
