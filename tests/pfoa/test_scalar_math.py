"""Python scalars that give numpy's float64 bits: what the step's few-element code relies on.

``np.hypot`` and ``np.arctan2`` call the C library's ``hypot`` and ``atan2`` on this build (no
SIMD form of either without AVX-512); CPython's ``abs`` of a complex number is that ``hypot``
and ``math.atan2`` that ``atan2``.  ``math.hypot`` is CPython's own, and differs.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

_FLOATS = st.floats(-1e6, 1e6, allow_nan=False) | st.sampled_from(
    [0.0, -0.0, 1e-300, -1e-300, 0.1, -0.1, 0.7000000000000001, 1.2000000000000002]
)


def _bits(v: float) -> bytes:
    return np.float64(v).tobytes()


@settings(max_examples=400, deadline=None)
@given(_FLOATS, _FLOATS)
def test_abs_of_a_complex_is_np_hypot(x: float, y: float) -> None:
    assert _bits(abs(complex(x, y))) == _bits(float(np.hypot(np.array([x]), np.array([y]))[0]))


@settings(max_examples=400, deadline=None)
@given(_FLOATS, _FLOATS)
def test_math_atan2_is_np_arctan2(y: float, x: float) -> None:
    assert _bits(math.atan2(y, x)) == _bits(float(np.arctan2(np.array([y]), np.array([x]))[0]))


def test_many_random_values_at_the_steps_scales() -> None:
    """200 000 random offsets of a few metres and 200 000 cell-like ones (multiples of the
    0.1 m cell plus a fraction): the arrays' bits and the scalars' equal."""
    rng = np.random.default_rng(7)
    x = np.concatenate((rng.normal(0.0, 1.5, 200_000), rng.integers(-15, 16, 200_000) * 0.1))
    y = np.concatenate((rng.normal(0.0, 1.5, 200_000), rng.integers(-15, 16, 200_000) * 0.1))
    x += rng.uniform(-0.05, 0.05, x.shape[0])
    xs, ys = x.tolist(), y.tolist()
    hyp = np.array([abs(complex(a, b)) for a, b in zip(xs, ys, strict=True)])
    ang = np.array([math.atan2(b, a) for a, b in zip(xs, ys, strict=True)])
    assert hyp.tobytes() == np.hypot(x, y).tobytes()
    assert ang.tobytes() == np.arctan2(y, x).tobytes()


def test_math_hypot_is_not_np_hypot() -> None:
    """Why the step's code takes ``abs(complex(x, y))``: at 0.7 / 1.2 m (cell offsets) CPython's
    ``math.hypot`` rounds the other way."""
    x, y = 0.7000000000000001, 1.2000000000000002
    want = float(np.hypot(np.array([x]), np.array([y]))[0])
    assert math.hypot(x, y) != want
    assert abs(complex(x, y)) == want
