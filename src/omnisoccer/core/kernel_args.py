"""Arrays handed to compiled (numba) kernels.

Numba compiles a kernel once per argument type, and an array's type includes its layout and
whether it is read-only. Decoded network messages carry read-only arrays (frozen messages), so a
kernel fed both decoded and locally built arrays is compiled twice, the second time at a robot's
first frames in play (in every robot process at once). Wrappers pass their arrays through
:func:`kernel_array` so that each kernel has one variant, and :func:`kernel_variants` counts
the variants a process holds, so a service can tell whether it compiled any in play.
"""

from __future__ import annotations

import sys

import numpy as np
from numpy.typing import ArrayLike, NDArray


def kernel_array(a: ArrayLike, dtype: type = np.float64) -> NDArray:
    """``a`` as a C-contiguous, writable array of ``dtype``; copied only if it is not one."""
    arr = np.asarray(a, dtype=dtype)
    if arr.flags.writeable and arr.flags.c_contiguous:
        return arr
    return np.array(arr, dtype=dtype, order="C")


def kernel_variants(prefix: str = "omnisoccer.") -> dict[str, int]:
    """Compiled variants (one per argument-type signature) of each numba kernel this process
    has loaded from the modules under ``prefix``, by ``module.name``: a count grows when its
    kernel is compiled, or loaded from the cache, for a new signature. Empty if numba was
    never imported."""
    if "numba" not in sys.modules:
        return {}
    from numba.core.registry import CPUDispatcher

    out: dict[str, int] = {}
    for name, module in list(sys.modules.items()):
        if not name.startswith(prefix) or module is None:
            continue
        for value in list(vars(module).values()):
            if isinstance(value, CPUDispatcher):
                key = f"{value.py_func.__module__}.{value.py_func.__name__}"
                out[key] = len(value.signatures)
    return out


def new_variants(before: dict[str, int], after: dict[str, int]) -> dict[str, int]:
    """The kernels of ``after`` (see :func:`kernel_variants`) with more variants than in
    ``before``, and how many more."""
    return {k: n - before.get(k, 0) for k, n in sorted(after.items()) if n > before.get(k, 0)}
