"""pfoa.sums: numpy's sum of a float64 array, in Python floats, to the bit."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pfoa.sums import array_sum, pairwise_sum

_FLOATS = st.floats(-1e6, 1e6, allow_nan=False) | st.sampled_from([0.0, -0.0, 1e-300, -1e-300])


@settings(max_examples=300, deadline=None)
@given(st.lists(_FLOATS, min_size=0, max_size=15))
def test_pairwise_sum_is_numpys_sum_below_16_values(a: list[float]) -> None:
    want = np.add.reduce(np.array(a, dtype=np.float64))
    got = pairwise_sum(a)
    assert np.float64(got).tobytes() == want.tobytes()


@settings(max_examples=200, deadline=None)
@given(st.lists(_FLOATS, min_size=0, max_size=60))
def test_array_sum_is_numpys_sum(a: list[float]) -> None:
    want = np.array(a, dtype=np.float64).sum()
    assert np.float64(array_sum(a)).tobytes() == want.tobytes()


def test_sums_by_hand() -> None:
    assert pairwise_sum([]) == 0.0
    assert pairwise_sum([1.0, 2.0, 3.0]) == 6.0
    # eight or more: eight partial sums paired, then the rest in order.  1e16 + 1.0 and
    # -1e16 + 1.0 round (ties to even, the ulp at 1e16 being 2) to ±1e16, so the pairs give
    # 0.0, the zeros 0.0, and the ninth value 1.0; in order it would be 2.0
    a = [1e16, 1.0, -1e16, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    assert pairwise_sum(a) == 1.0 == float(np.array(a).sum())
