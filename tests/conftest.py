"""Suite-wide test settings."""

from __future__ import annotations

from hypothesis import settings

# No per-example deadline (Hypothesis's default is 200 ms): a property test checks what a
# function computes, not how fast; on a loaded or slower machine a deadline fails a correct
# example ("DeadlineExceeded", or "Flaky" when the replay is quicker).  Speed targets live in
# benchmarks/, as ratios against a baseline in the same run.
settings.register_profile("suite", deadline=None)
settings.load_profile("suite")
