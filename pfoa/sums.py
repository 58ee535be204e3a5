"""Sums of a few Python floats with the bits numpy's sum of the same float64 array gives.

For a handful of values, building an array to sum it costs more than the sum: these give
``np.add.reduce`` of the values' array, in Python floats.
"""

from __future__ import annotations

import numpy as np

__all__ = ["array_sum", "pairwise_sum"]


def pairwise_sum(a: list[float]) -> float:
    """numpy's sum of a float64 array of fewer than 16 elements (``np.add.reduce``: its
    pairwise summation, which below 8 elements adds them in order from −0.0, and from 8 to
    128 keeps eight partial sums and adds the remainder in order), from the identity 0.0."""
    n = len(a)
    if n < 8:
        res = -0.0
        for v in a:
            res += v
        return 0.0 + res
    r0, r1, r2, r3, r4, r5, r6, r7 = a[:8]  # n < 16: one block of eight, then the rest
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for v in a[8:]:
        res += v
    return 0.0 + res


def array_sum(a: list[float]) -> float:
    """``float(np.add.reduce(np.array(a)))``: :func:`pairwise_sum` below 16 values, numpy's
    own sum from 16 on."""
    if len(a) < 16:
        return pairwise_sum(a)
    return float(np.add.reduce(np.array(a, dtype=np.float64)))
