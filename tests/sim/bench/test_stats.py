"""sim.bench.stats: mean ± sample sd, the Wilson interval."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.bench.stats import stat, wilson_interval

# ----------------------------------------------------------------------------- statistics


def test_stat_is_mean_and_sample_sd_of_the_finite_values() -> None:
    s = stat([1.0, 2.0, 3.0, None, math.nan, 4.0])
    assert s.n == 4
    assert s.mean == pytest.approx(2.5)
    assert s.sd == pytest.approx(np.std([1, 2, 3, 4], ddof=1))
    assert s.fmt(1) == "2.5 ± 1.3"
    one = stat([True])
    assert (one.mean, one.sd, one.n, one.fmt(2)) == (1.0, 0.0, 1, "1.00")
    empty = stat([None])
    assert empty.n == 0 and math.isnan(empty.mean) and empty.fmt() == "—"
    assert empty.to_dict() == {"mean": None, "sd": None, "n": 0}


def test_wilson_interval_known_values() -> None:
    lo, hi = wilson_interval(50, 100)
    assert lo == pytest.approx(0.4038, abs=1e-4) and hi == pytest.approx(0.5962, abs=1e-4)
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = wilson_interval(100, 100)
    assert hi == 1.0 and lo == pytest.approx(0.9630, abs=1e-4)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))
