"""Closed-loop runs through the kinematic sandbox (ray casting against segments, no pymunk)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from pfoa import PFOAParams, Planner, PotentialFieldPlanner, SteeringMode
from pfoa.geometry import StaticMap, point_clearance
from pfoa.sandbox import KinematicWorld, run_episode

ARENA = StaticMap.box(-0.3, -0.3, 10.3, 10.3)  # the paper arenas' walls at −0.3 and 10.3
START = (0.0, 0.0, math.pi / 4)
GOAL = (9.5, 9.8)


def u_trap(cx: float, cy: float, depth: float, width: float) -> list[tuple[float, ...]]:
    """A U whose back wall is at x = cx and whose opening faces −x (toward the start)."""
    h = width / 2.0
    return [
        (cx, cy - h, cx, cy + h),
        (cx - depth, cy + h, cx, cy + h),
        (cx - depth, cy - h, cx, cy - h),
    ]


@pytest.mark.parametrize(("depth", "width"), [(1.5, 2.4), (2.0, 3.0), (2.5, 2.4)])
def test_potential_field_is_trapped_where_pfoa_escapes(depth: float, width: float) -> None:
    world = StaticMap.build(u_trap(4.5, 5.0, depth, width) + ARENA)
    start, goal = (0.5, 5.0, 0.0), (8.0, 5.0)

    apf = run_episode(PotentialFieldPlanner(), world, start, goal, time_limit_s=45.0)
    assert not apf.reached
    x, y, _ = apf.path[-1]
    assert 4.5 - depth < x < 4.5 and abs(y - 5.0) < width / 2.0  # stuck inside the U

    pfoa = run_episode(Planner(), world, start, goal, time_limit_s=45.0)
    assert pfoa.reached
    assert pfoa.contacts == 0


def test_u_trap_escape_uses_valley_steering_without_chatter() -> None:
    world = StaticMap.build(u_trap(4.5, 5.0, 1.5, 2.4) + ARENA)
    pl = Planner()
    sim = KinematicWorld(world, pl.robot, (0.5, 5.0, 0.0))
    modes = []
    for _ in range(900):
        if math.hypot(sim.pose[0] - 8.0, sim.pose[1] - 5.0) <= 0.15:
            break
        cmd = pl.step(sim.ranges(), sim.pose, (8.0, 5.0), 0.05)
        modes.append(cmd.diagnostics.mode)
        sim.step(cmd.wheel_speeds, 0.05)
    assert SteeringMode.VALLEY in modes
    switches = sum(1 for a, b in itertools.pairwise(modes) if a is not b)
    assert switches <= 8  # hysteresis: a few clean episodes, not chatter


MULTI_WALL = [
    (2.0, 1.5, 5.0, 1.5),
    (6.0, 3.0, 6.0, 6.5),
    (1.5, 4.0, 4.0, 5.5),
    (7.0, 7.5, 9.0, 7.5),
    (3.0, 8.0, 5.5, 8.0),
    (8.0, 1.0, 8.0, 4.0),
]


def test_no_contact_on_a_multi_wall_arena() -> None:
    world = StaticMap.build(MULTI_WALL + ARENA)
    res = run_episode(Planner(), world, START, GOAL, time_limit_s=60.0)
    assert res.reached
    assert res.contacts == 0
    inner = StaticMap.build(MULTI_WALL)
    clearance = min(point_clearance(p[:2], inner) for p in res.path) - 0.2
    assert clearance > 0.05


def test_no_contact_around_long_barriers() -> None:
    """Two long walls from opposite sides: a zigzag the plain potential field cannot solve."""
    walls = [(3.0, -0.3, 3.0, 5.0), (6.5, 10.3, 6.5, 5.0)]
    world = StaticMap.build(walls + ARENA)
    res = run_episode(Planner(), world, START, GOAL, time_limit_s=75.0)
    assert res.reached
    assert res.contacts == 0


@pytest.mark.parametrize("paper", [False, True], ids=["default", "paper"])
def test_a_valley_loop_flips_the_side(paper: bool) -> None:
    """Paper-notes V10: between the long barriers the robot meets the second wall early (its
    straight path is blocked), commits to the side over its top — a dead end at the arena wall
    — and circles there in VALLEY; 20 s without a new closest approach to the goal flips the
    side (also for later VALLEY episodes), and it goes round the wall's free end."""
    walls = [(3.0, -0.3, 3.0, 5.0), (6.5, 10.3, 6.5, 5.0)]
    world = StaticMap.build(walls + ARENA)
    make = PFOAParams.paper_mode if paper else PFOAParams
    res = run_episode(Planner(make()), world, START, GOAL, time_limit_s=75.0)
    assert res.reached and res.contacts == 0
    looping = run_episode(
        Planner(make().replace(**{"steering.valley_loop_window_s": 0.0})),
        world,
        START,
        GOAL,
        time_limit_s=75.0,
    )
    assert not looping.reached
    x, y, _ = looping.path[-1]
    assert x < 6.5 and y > 7.0  # still circling left of the second wall, below the arena wall


def kb_gap_blocks() -> list[tuple[float, ...]]:
    """Koren–Borenstein's gap (sim/scenarios/kb-gap.toml): two 3.4 × 0.4 m blocks, 1.2 m apart."""
    out: list[tuple[float, ...]] = []
    for x0, x1 in ((1.0, 4.4), (5.6, 9.0)):
        out += [(x0, 4.8, x1, 4.8), (x1, 4.8, x1, 5.2), (x1, 5.2, x0, 5.2), (x0, 5.2, x0, 4.8)]
    return out


@pytest.mark.parametrize("paper", [False, True], ids=["default", "paper"])
def test_pfoa_passes_a_1_2_m_gap(paper: bool) -> None:
    """The gap's corners, remembered by the grid (paper mode: forever) and repelling through the
    gap-filling term, no longer stop the robot at the gap's mouth: eq. 14's boost starts only
    above CV_risk = 0.8 (paper-notes P5).  The two corners share that term (P10), so the robot
    crosses on the gap's centre line: 0.40 m from the blocks (P9's single held cell: 0.30 m)."""
    world = StaticMap.build(kb_gap_blocks() + ARENA)
    make = PFOAParams.paper_mode if paper else PFOAParams
    res = run_episode(
        Planner(make()), world, (5.0, 1.0, math.pi / 2), (5.0, 9.0), time_limit_s=30.0
    )
    assert res.reached and res.contacts == 0
    inner = StaticMap.build(kb_gap_blocks())
    assert min(point_clearance(p[:2], inner) for p in res.path) - 0.2 > 0.35


@pytest.mark.parametrize(
    "params", [PFOAParams(), PFOAParams.paper_mode()], ids=["default", "paper"]
)
def test_arrival_in_the_paper_arena(params: PFOAParams) -> None:
    world = StaticMap.build(ARENA)
    res = run_episode(Planner(params), world, (0.0, 0.0, 0.0), GOAL, time_limit_s=40.0)
    assert res.reached
    assert res.contacts == 0
    straight = math.hypot(*GOAL)
    assert res.time_s < 1.4 * straight / 0.6  # close to the straight line at full speed
    assert np.hypot(*(res.path[-1][:2] - np.array(GOAL))) <= 0.15


def test_body_turns_to_face_the_goal_in_closed_loop() -> None:
    """Eq. 5's sign in our counter-clockwise frame: the heading converges on the goal bearing."""
    world = StaticMap.build(ARENA)
    res = run_episode(Planner(), world, (1.0, 1.0, -2.5), (8.0, 8.0), time_limit_s=6.0)
    x, y, yaw = res.path[-1]
    bearing = math.atan2(8.0 - y, 8.0 - x)
    assert abs(math.atan2(math.sin(bearing - yaw), math.cos(bearing - yaw))) < math.radians(5)
