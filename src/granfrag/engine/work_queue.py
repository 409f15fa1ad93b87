"""Work handed out at run time: a parallel loop's threads take its work items one by one.

numba's parallel loops (``prange``, OpenMP underneath) split their iterations evenly and in
order among the threads before the loop starts: a thread whose share turns out slower (its items
cost more, or its core is busy with another job on a shared machine) keeps its partner waiting at
the loop's end.  A :func:`take` counter lets the threads share the items instead: the loop runs
over :data:`WORKERS` workers, each taking the next untaken item until none is left, so a thread
that finishes early takes more.  (With T threads the first worker of each thread takes items for
as long as any remain, and the others find none; any T up to :data:`WORKERS` works, and the
kernel does not depend on T, so it stays in the cache.)

Which thread computes an item changes no bit: every item writes its own rows only, and what the
items add up to (a count of broken bonds, a largest displacement) does not depend on the order.
"""
from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

#: Workers of a shared parallel loop: more than any thread count numba is given here.
WORKERS = 64


@intrinsic
def take(typingctx, counter):
    """The next item of the loop that ``counter`` (a one-element int64 array, zero before the
    loop) counts: counter[0] += 1 atomically, returning its value before the addition.  Relaxed
    ("monotonic") order suffices: the items are independent, and the loop's end is a barrier.
    Read the counter through this function only: after a parallel loop that only took from it,
    a plain ``counter[0]`` in the kernel that made it reads the zero it was made with
    (tests/unit/test_work_queue.py)."""
    if not (isinstance(counter, types.Array) and counter.ndim == 1
            and counter.dtype == types.int64):
        return None

    def codegen(context, builder, signature, args):
        array = context.make_array(signature.args[0])(context, builder, args[0])
        first = cgutils.get_item_pointer(context, builder, signature.args[0], array,
                                         [context.get_constant(types.intp, 0)])
        return builder.atomic_rmw("add", first, context.get_constant(types.int64, 1),
                                  "monotonic")

    return types.int64(counter), codegen


__all__ = ["WORKERS", "take"]
