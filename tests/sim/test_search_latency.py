"""benchmarks/search_latency.py: the route searches of one generated layout, counted."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import search_latency as sl  # benchmarks/ is not a package: on the path above


def test_each_search_takes_the_advances_its_expansions_need_at_60_a_step() -> None:
    done, started = sl.episode_searches("rooms", 0)
    assert done and len(done) <= started <= len(done) + 1  # one may be under way at the end
    for n, expansions, found in done:
        assert found
        # n − 1 full advances of 60, then the goal popped within the n-th
        assert 60 * (n - 1) <= expansions <= 60 * n


def test_searches_finished_at_once_take_one_advance_each() -> None:
    done, started = sl.episode_searches(
        "rooms", 0, overrides={"route.expansions_per_step": 100_000}
    )
    assert done and len(done) <= started <= len(done) + 1
    assert {n for n, _, _ in done} == {1}
