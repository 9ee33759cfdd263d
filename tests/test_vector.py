"""insectdyn.vector.cross3 against numpy's cross product, to the bit (the dynamics and the
UVLM rely on it giving np.cross's numbers)."""

import numpy as np
import pytest

from insectdyn.vector import cross3


@pytest.mark.parametrize("shape_a, shape_b", [((3,), (3,)), ((3,), (32, 3)), ((32, 3), (3,)),
                                             ((32, 3), (32, 3)), ((4, 5, 3), (5, 3))])
def test_cross3_is_numpys_cross_to_the_bit(shape_a, shape_b):
    rng = np.random.default_rng(7)
    a, b = rng.normal(size=shape_a), rng.normal(size=shape_b)
    got, want = cross3(a, b), np.cross(a, b)
    assert got.shape == want.shape
    assert np.array_equal(got, want)
