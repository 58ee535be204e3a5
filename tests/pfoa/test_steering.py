"""Minimum-histogram steering: free sectors, valley choice, stall (local minimum) detection."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pfoa.steering import (
    StallDetector,
    ValleyFinder,
    choose_valley,
    circular_distance,
    free_sectors,
    is_clear,
    keep_margin,
)


def _blocked(n: int, sectors: list[int], value: float = 1.0) -> np.ndarray:
    h = np.zeros(n)
    h[np.asarray(sectors) % n] = value
    return h


def test_free_sectors_need_room_on_both_sides() -> None:
    h = _blocked(72, [10])
    free = free_sectors(h, 0.25, 3)
    assert not free[7:14].any()
    assert free[6] and free[14]
    assert free.sum() == 72 - 7


def test_free_sectors_wrap_around() -> None:
    free = free_sectors(_blocked(72, [0]), 0.25, 2)
    assert not free[[70, 71, 0, 1, 2]].any()
    assert free[69] and free[3]


def test_is_clear() -> None:
    h = _blocked(72, [5])
    assert not is_clear(h, 1, 0.25, 4)
    assert is_clear(h, 0, 0.25, 4)
    assert is_clear(h, 10, 0.25, 4)


def test_valley_is_the_free_sector_nearest_the_goal() -> None:
    h = _blocked(72, list(range(-6, 9)))  # sectors 66..8 blocked around the goal at 0
    k, side, ok = choose_valley(h, 0, 0.25, 2, side=0)
    assert ok
    assert k == 63  # first free clockwise: 61..65 are all free
    assert side == -1
    assert circular_distance([k], 0, 72)[0] == 9


def test_valley_ties_go_counter_clockwise() -> None:
    h = _blocked(72, list(range(-5, 6)))  # symmetric block
    k, side, _ = choose_valley(h, 0, 0.25, 2, side=0)
    assert (k, side) == (8, 1)


def test_committed_side_scans_in_its_sense() -> None:
    h = _blocked(72, list(range(-6, 9)))
    k_ccw, side, ok = choose_valley(h, 0, 0.25, 2, side=1)
    assert ok and side == 1 and k_ccw == 11  # nearer clockwise, but the scan goes ccw
    k_cw, side, _ = choose_valley(h, 0, 0.25, 2, side=-1)
    assert side == -1 and k_cw == 63


def test_nothing_free_takes_the_minimum_of_the_histogram() -> None:
    h = np.ones(72)
    h[40] = 0.5
    k, side, ok = choose_valley(h, 0, 0.25, 2, side=1)
    assert (k, side, ok) == (40, 1, False)


def test_stall_detector() -> None:
    s = StallDetector(window_s=2.0, progress_m=0.1)
    assert not s.update(0.0, 5.0)
    assert not s.update(1.9, 4.95)  # 5 cm: not progress
    assert s.update(2.05, 4.95)  # no 10 cm progress for > 2 s → stalled
    assert not s.update(2.1, 4.85)  # progress resets the window
    assert not s.update(4.0, 4.85)
    assert s.update(4.2, 4.85)
    s.reset(10.0, 3.0)
    assert not s.update(11.0, 3.0)


@pytest.mark.parametrize(("a", "b", "d"), [(0, 71, 1), (10, 50, 32), (36, 0, 36), (5, 5, 0)])
def test_circular_distance(a: int, b: int, d: int) -> None:
    assert circular_distance([a], b, 72)[0] == d


def _opening(n: int, lo: int, hi: int) -> np.ndarray:
    """Occupied everywhere but sectors lo..hi (mod n)."""
    occ = np.ones(n, dtype=bool)
    occ[np.arange(lo, hi + 1 if hi >= lo else hi + 1 + n) % n] = False
    return occ


def test_keep_margin_by_hand() -> None:
    """Paper-notes V11 (VFH's valley rule): ≥ margin sectors from both edges of the opening."""
    wide = _opening(72, 10, 40)  # 31 unoccupied sectors
    # goal outside the opening (sector 5): the nearest direction 8 sectors inside its edge
    assert keep_margin(wide, 13, 5, 8) == 18
    assert keep_margin(wide, 37, 50, 8) == 32  # the other edge
    assert keep_margin(wide, 25, 25, 8) == 25  # goal well inside: the goal itself
    assert keep_margin(_opening(72, 10, 20), 13, 5, 8) == 15  # too narrow: its centre
    assert keep_margin(_opening(72, 66, 12), 1, 60, 8) == 2  # an opening across sector 0
    assert keep_margin(np.zeros(72, dtype=bool), 7, 0, 8) == 7  # no edges at all
    # goal inside the opening but within the margin of an edge: 8 sectors in from that edge
    assert keep_margin(wide, 37, 12, 8) == 18


def test_keep_margin_measures_the_goal_the_short_way_round_from_the_scanned_sector() -> None:
    """The goal (sector 12) inside an opening, near its clockwise edge (10), and a clockwise
    scan that found the far edge's sector (hi − 3).  While the opening is narrower than half the
    ring the goal is nearer going back, and the margin pulls the direction to 18; once it is
    wider (10..60: 45 sectors back, 27 forward round the ring) the committed scan's side wins
    and the direction keeps the margin from the far edge (52)."""
    for hi in (40, 44):
        assert keep_margin(_opening(72, 10, hi), hi - 3, 12, 8) == 18
    assert keep_margin(_opening(72, 10, 60), 57, 12, 8) == 52
    h = np.where(_opening(72, 10, 60), 1.0, 0.0)
    assert choose_valley(h, 12, 0.25, 3, side=-1, margin=8) == (52, -1, True)
    assert ValleyFinder(72, 3, 4).choose(h, 12, 0.25, -1, margin=8) == (52, -1, True)
    # without a committed side the nearest free sector (13) is moved to 18
    assert choose_valley(h, 12, 0.25, 3, side=0, margin=8) == (18, 1, True)


def test_valley_keeps_its_margin_from_the_opening_edge() -> None:
    """Without the margin the valley hugs the edge (half_width = 3 sectors from it)."""
    h = np.where(_opening(72, 10, 40), 1.0, 0.0)
    assert choose_valley(h, 0, 0.25, 3, side=1) == (13, 1, True)
    assert choose_valley(h, 0, 0.25, 3, side=1, margin=8) == (18, 1, True)
    assert ValleyFinder(72, 3, 4).choose(h, 0, 0.25, 1, margin=8) == (18, 1, True)


@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.sampled_from([0.0, 0.1, 0.3, 1.0]), min_size=72, max_size=72),
    st.integers(0, 71),
    st.sampled_from([-1, 0, 1]),
    st.sampled_from([0, 8]),
)
def test_valley_finder_matches_the_reference(
    values: list[float], goal: int, side: int, margin: int
) -> None:
    """The planner's table-driven fast path gives the reference functions' answers."""
    h = np.asarray(values)
    vf = ValleyFinder(72, 3, 4)
    assert (vf.free(h, 0.25) == free_sectors(h, 0.25, 3)).all()
    assert vf.is_clear(h, goal, 0.25) == is_clear(h, goal, 0.25, 4)
    assert vf.choose(h, goal, 0.25, side, margin) == choose_valley(h, goal, 0.25, 3, side, margin)


def _opening_by_stepping(occ: list[bool], sector: int) -> tuple[int, int]:
    n, lo, hi = len(occ), 0, 0
    while not occ[(sector - lo - 1) % n]:
        lo += 1
    while not occ[(sector + hi + 1) % n]:
        hi += 1
    return lo, hi


@settings(max_examples=200, deadline=None)
@given(st.lists(st.booleans(), min_size=8, max_size=72), st.integers(0, 71), st.integers(0, 71))
def test_keep_margin_finds_the_opening_as_a_sector_by_sector_scan(
    occ: list[bool], sector: int, goal: int
) -> None:
    """keep_margin's opening (one list scan each way) is the one a sector-by-sector walk finds."""
    n = len(occ)
    sector, goal = sector % n, goal % n
    occ[sector] = False
    if not any(occ):
        return
    lo, hi = _opening_by_stepping(occ, sector)
    a, b = sector - lo, sector + hi
    for margin in (1, 3, 8):
        if b - a < 2 * margin:
            want = ((a + b) // 2) % n
        else:
            g = sector + round(math.remainder(goal - sector, n))
            want = min(max(g, a + margin), b - margin) % n
        assert keep_margin(np.array(occ), sector, goal, margin) == want
