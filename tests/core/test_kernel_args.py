"""Arrays for compiled kernels: decoded (read-only) and strided arrays become plain ones, so a
kernel is compiled once; arrays that already are plain are not copied."""

import numpy as np

from omnisoccer.core.kernel_args import kernel_array


def test_read_only_and_strided_arrays_are_copied_plain_ones_passed_through():
    decoded = np.frombuffer(np.arange(6.0).tobytes())  # as the codec decodes: read-only
    out = kernel_array(decoded)
    assert out.flags.writeable and out is not decoded and np.array_equal(out, decoded)
    strided = np.arange(12.0).reshape(3, 4)[:, ::2]
    out = kernel_array(strided)
    assert out.flags.c_contiguous and np.array_equal(out, strided)
    plain = np.zeros((2, 3))
    assert kernel_array(plain) is plain
    assert kernel_array([1, 2]).dtype == np.float64


def test_a_kernel_called_with_a_new_argument_type_counts_as_a_new_variant():
    """What robots report as ``kernels_compiled_in_play``: the same kernel called with another
    array layout is a second signature, and only that kernel is listed."""
    from omnisoccer.core.kernel_args import kernel_variants, new_variants
    from omnisoccer.worldmodel import tracks

    tracks._predict(np.zeros((2, 2)), np.zeros((2, 2)), np.zeros((2, 2, 2)), 0, 0.1, 1.0)
    before = kernel_variants()
    assert before["omnisoccer.worldmodel.tracks._predict"] >= 1
    fortran = np.asfortranarray(np.zeros((2, 2)))
    tracks._predict(fortran, np.zeros((2, 2)), np.zeros((2, 2, 2)), 0, 0.1, 1.0)
    grown = new_variants(before, kernel_variants())
    assert grown == {"omnisoccer.worldmodel.tracks._predict": 1}
    assert new_variants(grown, grown) == {}
