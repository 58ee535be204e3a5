"""benchmarks/rooms_dead_end.py: the corner test by hand, and one failing rooms run read."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import rooms_dead_end as rd  # benchmarks/ is not a package: on the path above


def test_the_corner_is_seen_only_with_both_points_within_range_by_hand() -> None:
    ym = 1.89
    # (5.0, 1.3): hypot(1.5, 0.59) = 1.612 m to (6.5, 1.89), hypot(2.0, 0.09) = 2.002 m to (7, 1.39)
    assert not rd.sees_the_corner(5.0, 1.3, ym)
    # (5.1, 1.3): hypot(1.4, 0.59) = 1.519 m and hypot(1.9, 0.09) = 1.902 m
    assert rd.sees_the_corner(5.1, 1.3, ym)
    # (6.9, 0.0): hypot(0.4, 1.89) = 1.932 m and hypot(0.1, 1.39) = 1.394 m
    assert rd.sees_the_corner(6.9, 0.0, ym)
    assert not rd.sees_the_corner(6.9, -0.2, ym)  # hypot(0.4, 2.09) = 2.128 m


def test_rooms_37_enters_the_dead_end_and_turns_back_after_the_corner_could_be_seen() -> None:
    """The bench's rooms 37, noise off (out of time on main): the order of the events, and the
    earliest arrival inside the layout's limit (docs/results.md §9.46)."""
    r = rd.dead_end(37, False, {})
    assert r["success"] is False and r["limit_s"] == pytest.approx(21.1)
    assert r["enter_s"] < r["seen_best_s"] <= r["seen_s"] < r["back_s"] < r["limit_s"]
    assert r["back_length_m"] > 8.0  # the way back west, through the top-left room
    assert r["seen_best_s"] < r["bound_s"] < r["limit_s"]
