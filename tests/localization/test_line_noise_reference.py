"""The compiled line-point weights agree with their NumPy twin."""

import numpy as np

from omnisoccer.localization.line_noise import _SIGMA_REF, _line_weights
from omnisoccer.localization.line_noise_reference import line_weights_reference


def test_line_weights_equal_their_twin():
    p = np.random.default_rng(91).uniform(-6, 6, (500, 2))
    np.testing.assert_allclose(
        _line_weights(p, _SIGMA_REF), line_weights_reference(p, _SIGMA_REF), rtol=1e-15
    )
