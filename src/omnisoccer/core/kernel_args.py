"""Arrays handed to compiled (numba) kernels.

Numba compiles a kernel once per argument type, and an array's type includes its layout and
whether it is read-only. Decoded network messages carry read-only arrays (frozen messages), so a
kernel fed both decoded and locally built arrays is compiled twice, the second time at a robot's
first frames in play (in every robot process at once). Wrappers pass their arrays through
:func:`kernel_array` so that each kernel has one variant.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def kernel_array(a: ArrayLike, dtype: type = np.float64) -> NDArray:
    """``a`` as a C-contiguous, writable array of ``dtype``; copied only if it is not one."""
    arr = np.asarray(a, dtype=dtype)
    if arr.flags.writeable and arr.flags.c_contiguous:
        return arr
    return np.array(arr, dtype=dtype, order="C")
