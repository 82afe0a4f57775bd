"""The compiled finiteness check agrees with its NumPy twin."""

import numpy as np
import pytest

from omnisoccer.localization.validation import all_finite
from omnisoccer.localization.validation_reference import all_finite_reference


@pytest.mark.parametrize(
    "bad", [None, np.nan, np.inf, -np.inf], ids=["finite", "nan", "inf", "-inf"]
)
@pytest.mark.parametrize("shape", [(0,), (3,), (4, 2), (2, 3, 2)], ids=str)
def test_all_finite_equals_its_twin(bad, shape):
    a = np.random.default_rng(72).normal(size=shape)
    if bad is not None and a.size:
        a.flat[a.size // 2] = bad
    assert all_finite(a) == all_finite_reference(a)
    if a.ndim == 2:
        assert all_finite(a.T) == all_finite_reference(a.T)  # a strided view
