"""benchmarks/clearance_ceiling.py: the best min clearance of any path, by hand."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from sim.layouts import LayoutParams
from sim.scenario import ObstacleSpec, RobotSpec, Scenario

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import clearance_ceiling as cc  # benchmarks/ is not a package: on the path above


def _scene(segments: tuple[tuple[float, float, float, float], ...]) -> Scenario:
    return Scenario(
        name="door",
        description="a wall across the arena with one door",
        field=LayoutParams().field,
        obstacles=ObstacleSpec(segments=segments),
        robots=(RobotSpec(id="r1", start=(1.0, 2.5, 0.0), goal=(6.0, 2.5), planner="pfoa"),),
        arrival_tolerance_m=0.15,
    )


def test_a_door_limits_the_ceiling_to_its_half_width_less_the_radius() -> None:
    # a wall at x = 3.5 (0.05 m thick, round ends) with a gap between its ends at y = 2.0 and
    # 3.0: the door's middle is 0.5 − 0.025 m from both ends' surfaces, so the best any path
    # keeps is 0.475 − 0.2 (radius) = 0.275 m (the grid: within half a 0.01 m cell's diagonal)
    sc = _scene(((3.5, 0.0, 3.5, 2.0), (3.5, 3.0, 3.5, 4.5)))
    c = cc.ceiling(sc)
    assert c.clearance_m == pytest.approx(0.275, abs=0.008)
    # the start (1, 2.5): 1 m from the arena wall x = 0, 2 m from the others → 0.8 m
    assert c.start_m == pytest.approx(0.8, abs=0.008)
    # the straight line through the door is the shortest path at every clearance up to the
    # door's: 5 m less the arrival disc (0.15 m), within the 16-connected grid's 2.7 %; none
    # keeps 0.30 m or more; within 1.1 × the shortest the best step kept is 0.25 m
    assert c.shortest_m == pytest.approx(4.85, rel=0.03)
    steps = dict(zip(cc.CeilingParams().length_steps_m, c.lengths_m, strict=True))
    assert steps[0.25] == pytest.approx(c.shortest_m, abs=0.03)
    assert steps[0.30] == float("inf")
    assert c.bounded_m == 0.25


def test_a_wider_door_raises_the_ceiling_and_the_start_caps_it() -> None:
    # a 2.5 m gap (ends at y = 1.25 and 3.75): its middle keeps 1.25 − 0.025 − 0.2 = 1.025 m,
    # more than the start's own 0.8 m: the start caps every path
    sc = _scene(((3.5, 0.0, 3.5, 1.25), (3.5, 3.75, 3.5, 4.5)))
    c = cc.ceiling(sc)
    assert c.clearance_m == pytest.approx(c.start_m, abs=1e-9)
    assert c.start_m == pytest.approx(0.8, abs=0.008)
