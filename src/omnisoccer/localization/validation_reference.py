"""Readable twin of the compiled kernel in :mod:`omnisoccer.localization.validation`.

``tests/localization/test_validation_reference.py`` checks that both agree.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def all_finite_reference(a: NDArray[np.floating]) -> bool:
    """Whether every entry of ``a`` (any shape) is finite: ``np.all(np.isfinite(a))``."""
    return bool(np.all(np.isfinite(a)))
