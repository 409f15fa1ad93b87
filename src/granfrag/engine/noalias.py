"""numba's compiler with the array arguments marked ``noalias``, as numba marks the body of a
parallel loop that it finds free of aliases (numba/parfors/parfor_lowering.py).

A kernel that a parallel loop calls, compiled on its own (engine/bond_pass.py),
would otherwise be compiled as any function is: LLVM must then assume that a store into one of
its arrays (the lane item's blocks) may change any other (the state's), reload them and keep
them out of vector registers.  With ``noalias`` it may assume what holds for every caller here:
no two array arguments share memory.  Only for kernels whose callers pass distinct arrays."""
from __future__ import annotations

from numba.core.compiler import Compiler


class NoAliasCompiler(Compiler):
    """The default pipeline, with ``flags.noalias`` set for this compile only."""

    def define_pipelines(self):
        flags = self.state.flags.copy()
        flags.noalias = True
        self.state.flags = flags
        return super().define_pipelines()
