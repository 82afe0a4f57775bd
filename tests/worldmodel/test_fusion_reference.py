"""The compiled teammate look-up agrees with its NumPy twin in worldmodel/fusion_reference.py."""

import numpy as np

from omnisoccer.worldmodel.fusion import _known_at
from omnisoccer.worldmodel.fusion_reference import known_at_reference


def test_known_at_equals_its_twin():
    rng = np.random.default_rng(42)
    for _ in range(50):
        q, m = int(rng.integers(0, 6)), int(rng.integers(1, 5))
        rows = np.column_stack(
            [
                rng.permutation(8)[:q],
                rng.uniform(0, 1, q),
                rng.normal(0, 3, (q, 2)),
                rng.normal(0, 1, (q, 2)),
                rng.uniform(0.01, 0.1, q),
            ]
        ).reshape(-1, 7)
        t = rng.uniform(-0.5, 1.5, m)
        exclude = rng.integers(-1, 8, m).astype(float)
        got = _known_at(rows, t, exclude, -0.3, 0.3)
        want = known_at_reference(rows, t, exclude, -0.3, 0.3)
        for g, w in zip(got, want, strict=True):
            np.testing.assert_array_equal(g, w)
