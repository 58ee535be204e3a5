"""Statistics of bench rows: mean ± sample sd, and the Wilson interval of a success rate.

- ``stat(values) -> Stat``: mean and sample standard deviation (ddof 1; 0 for one value) of the
  finite values (``None`` and nan are left out); ``Stat.fmt(digits)`` is its table cell
  ("—" for no value), ``Stat.to_dict()`` its JSON (nan as null).
- ``wilson_interval(successes, n, z=1.96…) -> (lo, hi)``: the Wilson score interval of a binomial
  proportion, 95 % by default; (nan, nan) for n = 0.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Stat", "stat", "wilson_interval"]


@dataclass(frozen=True)
class Stat:
    """Mean ± sample sd over ``n`` values (``n`` = 0: no value; mean and sd are nan)."""

    mean: float
    sd: float
    n: int

    def to_dict(self) -> dict[str, Any]:
        return {
            "mean": self.mean if math.isfinite(self.mean) else None,
            "sd": self.sd if math.isfinite(self.sd) else None,
            "n": self.n,
        }

    def fmt(self, digits: int = 2) -> str:
        if self.n == 0:
            return "—"
        if self.n == 1 or self.sd == 0.0:
            return f"{self.mean:.{digits}f}"
        return f"{self.mean:.{digits}f} ± {self.sd:.{digits}f}"


def stat(values: Iterable[float | int | bool | None]) -> Stat:
    """Mean and sample sd of the finite values (``None`` and nan are left out)."""
    xs = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    if not xs:
        return Stat(math.nan, math.nan, 0)
    a = np.asarray(xs)
    sd = float(np.std(a, ddof=1)) if a.size > 1 else 0.0
    return Stat(float(np.mean(a)), sd, int(a.size))


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % by default); (nan, nan) for n = 0."""
    if n <= 0:
        return math.nan, math.nan
    p = successes / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)
