"""LLVM function attributes for the SoA kernel's stages: 512-bit vectors, and inlining at LLVM's level.

On AVX-512 CPUs whose LLVM tuning prefers 256-bit vectors (Skylake-X to Rocket Lake, the machine these numbers
come from), the loop and SLP vectorisers stop at ymm registers. The lane loops of the SoA stages are bound by
µop throughput, so zmm registers (half the µops) cut their CPU time by about 1.15x here. NUMBA_CPU_FEATURES
could lift the preference, but for every function of the process (the user's own included) and only when set
before the first compilation. LLVM also reads the preference per function: the string attribute
``"prefer-vector-width"="512"`` (X86TargetMachine::getSubtargetImpl) overrides the CPU's tuning for that function
alone. :func:`prefer_wide_vectors` adds it to the function that calls it; on a CPU without AVX-512 it changes
nothing (the vectorisers never exceed the hardware's width).

Why this keeps every contract:
- IEEE code (no fastmath) gives the same bits at any vector width: a lane loop without reassociation or
  contraction computes each lane with the same scalar operations, in a vector of 4 or of 8.
- The cache: Numba keys a cache entry by the CPU name and its feature string, and the attribute depends on
  nothing else (the CPU and whether the user set NUMBA_CPU_FEATURES), so a cached stage always matches the
  process that loads it.
- The attribute is added always, never by a runtime choice: Numba's cache key cannot tell "NUMBA_CPU_FEATURES
  unset" from "set to the host's features", so a switch would let one process load the other's code.
"""

from __future__ import annotations

from numba import types
from numba.extending import intrinsic

ATTRIBUTE = '"prefer-vector-width"="512"'


@intrinsic
def prefer_wide_vectors(typingctx):
    """Let LLVM vectorise the calling function with 512-bit vectors where the CPU has them (a no-op value)."""

    def codegen(context, builder, signature, args):
        # llvmlite's AttributeSet.add() accepts only keyword attributes; a string attribute is written the same
        # way in the function's attribute group, so the underlying set's add is used.
        set.add(builder.function.attributes, ATTRIBUTE)
        return context.get_dummy_value()

    return types.none(), codegen


@intrinsic
def inline_into_callers(typingctx):
    """Mark the calling function ``alwaysinline`` (a no-op value): LLVM inlines it into each compiled caller, where
    constant arguments specialise it (a flag that selects loads or stores folds away). This is the cheap way to
    write one lane loop out several times: Numba's own inline="always" copies the IR once per call site, and
    compile time grows fast with the copies (the stage-angle trig, with its sincos fix-up, written out three times
    in rk4_L, takes seconds more to compile).
    The bits do not change: inlining moves no IEEE operation."""

    def codegen(context, builder, signature, args):
        builder.function.attributes.add("alwaysinline")
        return context.get_dummy_value()

    return types.none(), codegen
