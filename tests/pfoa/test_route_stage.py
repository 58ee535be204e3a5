"""The route stage in the planner: the navigator (``pfoa-route``) has it, the paper's method not."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pfoa import PFOAParams, Planner, make_planner
from pfoa.context import StepContext
from pfoa.geometry import StaticMap
from pfoa.planner import _pass_through
from pfoa.route import RouteLayer
from pfoa.sandbox import KinematicWorld, run_episode

INF = math.inf


def test_the_navigator_has_the_route_stage_and_the_papers_method_not() -> None:
    nav = Planner(PFOAParams.navigator())
    assert isinstance(nav.route, RouteLayer)
    assert not nav.params.steering.valley
    assert Planner(PFOAParams()).route is None
    assert Planner(PFOAParams.paper_mode()).route is None
    assert make_planner("pfoa-paper").params == PFOAParams()


def test_the_route_stage_sets_the_attraction_target_round_a_wall() -> None:
    """A 3 m wall across the straight line: the attraction points along the route round it,
    with eq. 7's saturated magnitude toward the goal."""
    wall = StaticMap.build([(2.0, -1.5, 2.0, 1.5)])
    pl = Planner(PFOAParams.navigator())
    sim = KinematicWorld(wall, pl.robot, (0.0, 0.0, 0.0))
    goal = (4.0, 0.0)
    off_line = []
    for _ in range(60):  # 3 s: the wall is seen and a route round it adopted
        cmd = pl.step(sim.ranges(), sim.pose, goal, 0.05)
        ctx = pl._ctx
        assert ctx.goal == goal
        off_line.append(abs(ctx.target[1]))
        # eq. 7's magnitude: k_att·ρ saturated at k_att·1 m, ρ the distance to the goal
        assert cmd.diagnostics is not None
        assert cmd.diagnostics.f_att == pytest.approx(min(ctx.goal_dist_m, 1.0))
        sim.step(cmd.wheel_speeds, 0.05)
    assert pl.route is not None and pl.route.route is not None
    cells = pl.route.route_cells
    assert cells is not None
    # round the part of the wall seen so far: the route's cells where the wall is keep the
    # inflation (R + margin) from every seen wall cell (x = 2.0 m, |y| ≤ 1.5 m)
    near = cells[np.abs(cells[:, 0] - 2.0) < 0.3]
    assert near.size and np.abs(near[:, 1]).min() > 0.5
    assert max(off_line) > 0.3  # the target left the straight line
    tx, ty = pl._ctx.target
    # the target lies on the route, lookahead_m ahead of the robot at most
    assert math.hypot(tx - sim.pose[0], ty - sim.pose[1]) <= pl.params.route.lookahead_m + 0.15


def test_the_paper_method_pulls_at_the_goal() -> None:
    pl = Planner(PFOAParams())
    pl.step([INF] * 9, (0.0, 0.0, 0.0), (4.0, 1.0), 0.05)
    assert pl._ctx.target == (4.0, 1.0)


def test_the_body_turns_toward_the_look_ahead_point() -> None:
    """Heading (eqs. 3-5) toward the target: e_θ is the error to it, not to the goal."""
    pl = Planner(PFOAParams.navigator())
    wall = StaticMap.build([(1.2, -0.3, 1.2, 2.0)])  # blocks the way up, open below
    sim = KinematicWorld(wall, pl.robot, (0.0, 0.0, 0.0))
    for _ in range(40):
        cmd = pl.step(sim.ranges(), sim.pose, (3.0, 0.0), 0.05)
        sim.step(cmd.wheel_speeds, 0.05)
    ctx = pl._ctx
    bearing = math.atan2(ctx.target[1] - ctx.y_m, ctx.target[0] - ctx.x_m)
    assert ctx.e_theta_rad == pytest.approx(math.remainder(bearing - ctx.yaw_rad, math.tau))
    off = Planner(PFOAParams.navigator({"route.head_to_target": False}))
    off.step([INF] * 9, (0.0, 0.0, 0.0), (3.0, 1.0), 0.05)
    assert off._ctx.e_theta_rad == pytest.approx(math.atan2(1.0, 3.0))


def _ctx(ranges: list[float], target: tuple[float, float]) -> StepContext:
    ctx = StepContext()
    ctx.x_m = ctx.y_m = 0.0
    ctx.target = target
    ctx.ranges_m = np.asarray(ranges, dtype=np.float64)
    ang = np.radians(np.arange(9) * 40.0)
    ctx.ray_x, ctx.ray_y = np.cos(ang).tolist(), np.sin(ang).tolist()
    return ctx


def test_pass_through_drops_only_the_push_back_along_the_way() -> None:
    """Target along +x, F'_rep = (0.5, 0.3): the part along +x goes, the side part stays
    (by hand: (0.5, 0.3) − 0.5·(1, 0) = (0, 0.3)), and t̂ = (1, 0) is returned with it."""
    free = _ctx([INF] * 9, (1.0, 0.0))
    fx, fy, cut = _pass_through(0.5, 0.3, free, 0.2, 0.25, 1.5)
    assert (fx, fy) == pytest.approx((0.0, 0.3)) and cut == pytest.approx((1.0, 0.0))
    # repulsion that already pushes forward (from behind) is kept as it is
    assert _pass_through(-0.5, 0.3, free, 0.2, 0.25, 1.5) == (-0.5, 0.3, None)
    # a jamb seen 40° off the way, 0.5 m away: (0.2 + 0.5)·sin 40° = 0.45 m > 0.25 m aside
    jamb = _ctx([INF, 0.5] + [INF] * 7, (1.0, 0.0))
    assert _pass_through(0.5, 0.3, jamb, 0.2, 0.25, 1.5)[:2] == pytest.approx((0.0, 0.3))
    # something on the way (ray 0, 0.3 m ahead): the push back is kept whole
    ahead = _ctx([0.3] + [INF] * 8, (1.0, 0.0))
    assert _pass_through(0.5, 0.3, ahead, 0.2, 0.25, 1.5) == (0.5, 0.3, None)
    # ... unless it lies beyond d₀ along the way
    far = _ctx([1.4] + [INF] * 8, (1.0, 0.0))
    assert _pass_through(0.5, 0.3, far, 0.2, 0.25, 1.5)[:2] == pytest.approx((0.0, 0.3))


def test_the_navigator_passes_a_door_to_the_side() -> None:
    """A wall across the way with one 1.0 m door 2.5 m to the side of the straight line."""
    box = StaticMap.box(-1.0, -4.0, 7.0, 4.0)
    wall = StaticMap.build([(3.0, -4.0, 3.0, 2.0), (3.0, 3.0, 3.0, 4.0), *box])
    start, goal = (0.5, -0.5, 0.0), (5.5, -0.5)
    nav = run_episode(Planner(PFOAParams.navigator()), wall, start, goal, time_limit_s=40.0)
    assert nav.reached and nav.contacts == 0
    assert nav.min_clearance_m > 0.1
