"""Metric functions on hand-made trajectories."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pfoa.robot import RobotParams
from sim import metrics as m
from sim.scenario import FieldSpec, ObstacleSpec

DT = 0.05


def polyline(points: list[tuple[float, float]], speed: float, dt: float = DT) -> np.ndarray:
    """Positions sampled every ``dt`` along a polyline at constant ``speed``."""
    pts = np.asarray(points, dtype=float)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.arange(0.0, cum[-1] + 1e-9, speed * dt)
    x = np.interp(s, cum, pts[:, 0])
    y = np.interp(s, cum, pts[:, 1])
    return np.stack([x, y], axis=1)


def forward_velocities(xy: np.ndarray, dt: float = DT) -> tuple[np.ndarray, np.ndarray]:
    """Times and per-sample velocities (the step to the next sample; the last repeats)."""
    v = np.diff(xy, axis=0) / dt
    v = np.vstack([v, v[-1:]])
    return np.arange(xy.shape[0]) * dt, v


# ---------------------------------------------------------------------------------- motion


def test_path_length_and_mean_speed_of_a_straight_run() -> None:
    t = np.arange(0.0, 10.0 + 1e-9, DT)
    v = np.tile([0.3, 0.4], (t.size, 1))  # 0.5 m/s
    assert m.path_length_m(t, v) == pytest.approx(5.0)
    xy = np.cumsum(v * DT, axis=0)
    assert m.polyline_length_m(xy) == pytest.approx(0.5 * DT * (t.size - 1))
    assert m.sharp_turns(t, v) == 0
    assert m.angle_over_length(t, v) == pytest.approx(0.0)


def test_one_right_angle_corner_is_one_sharp_turn() -> None:
    xy = polyline([(0, 0), (5, 0), (5, 5)], 0.5)
    t, v = forward_velocities(xy)
    assert m.sharp_turns(t, v) == 1
    length = m.path_length_m(t, v)
    assert length == pytest.approx(10.0, abs=0.03)
    assert m.angle_over_length(t, v, length) == pytest.approx((math.pi / 2) / length, rel=1e-6)


def test_zigzag_counts_every_corner() -> None:
    # 4 corners of ±90° each, 1 m legs (2 s apart at 0.5 m/s)
    xy = polyline([(0, 0), (1, 1), (2, 0), (3, 1), (4, 0), (5, 1)], 0.5)
    t, v = forward_velocities(xy)
    assert m.sharp_turns(t, v) == 4
    assert m.total_turn_rad(t, v) == pytest.approx(4 * math.pi / 2, rel=1e-6)


def test_gentle_arc_is_no_sharp_turn_but_a_tight_one_is() -> None:
    t = np.arange(0.0, 4.0 + 1e-9, DT)
    # 90° spread over 4 s: 11.25° per 0.5 s
    psi = (math.pi / 2) * t / 4.0
    v = 0.5 * np.stack([np.cos(psi), np.sin(psi)], axis=1)
    assert m.sharp_turns(t, v) == 0
    assert m.total_turn_rad(t, v) == pytest.approx(math.pi / 2)
    # 90° over 0.4 s: one event, however finely sampled
    t2 = np.arange(0.0, 2.0 + 1e-9, 0.01)
    psi2 = np.clip((t2 - 0.8) / 0.4, 0.0, 1.0) * (math.pi / 2)
    v2 = 0.5 * np.stack([np.cos(psi2), np.sin(psi2)], axis=1)
    assert m.sharp_turns(t2, v2) == 1
    # two tight turns 1 s apart are two events; 0.3 s of straight between them is not enough
    # to separate them (the window still spans the first)
    for gap_s, events in ((1.0, 2), (0.3, 1)):
        t3 = np.arange(0.0, 3.0 + 1e-9, 0.01)
        first = np.clip((t3 - 0.5) / 0.2, 0.0, 1.0)
        second = np.clip((t3 - 0.7 - gap_s) / 0.2, 0.0, 1.0)
        psi3 = (first + second) * (math.pi / 2)
        v3 = 0.5 * np.stack([np.cos(psi3), np.sin(psi3)], axis=1)
        assert m.sharp_turns(t3, v3) == events, gap_s


def test_direction_is_ignored_while_nearly_stopped() -> None:
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 5.0, DT)
    # creeping at 0.02 m/s in random directions: below 0.05 m/s, no sharp turns
    ang = rng.uniform(-math.pi, math.pi, t.size)
    v = 0.02 * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    assert m.sharp_turns(t, v) == 0
    assert m.total_turn_rad(t, v) == 0.0


def test_reversal_after_a_short_stop_is_a_sharp_turn() -> None:
    t = np.arange(0.0, 4.0, DT)
    v = np.zeros((t.size, 2))
    v[t < 2.0, 0] = 0.4
    v[t >= 2.3, 0] = -0.4  # stop 0.3 s, then back
    assert m.sharp_turns(t, v) == 1
    # the same reversal after a 1 s stop is outside the 0.5 s window
    v2 = np.zeros((t.size, 2))
    v2[t < 2.0, 0] = 0.4
    v2[t >= 3.0, 0] = -0.4
    assert m.sharp_turns(t, v2) == 0


def test_velocities_from_positions() -> None:
    t = np.arange(0.0, 2.0, DT)
    xy = np.stack([0.5 * t, -0.25 * t], axis=1)
    v = m.velocities_from_positions(t, xy)
    assert np.allclose(v, [0.5, -0.25])


def test_max_speed_of_the_default_kiwi() -> None:
    # best direction: between two wheels, 0.6 m/s rim / cos 30°
    assert m.max_speed_mps(RobotParams()) == pytest.approx(0.6 / math.cos(math.radians(30)))


# ------------------------------------------------------------------------------- clearance


def test_obstacle_clearance_to_each_shape() -> None:
    ob = ObstacleSpec(
        segments=((0.0, 0.0, 4.0, 0.0),),
        circles=((10.0, 0.0, 1.0),),
        polygons=(((20.0, 0.0), (22.0, 0.0), (22.0, 2.0), (20.0, 2.0)),),
        segment_thickness_m=0.1,
    )
    pts = [
        (2.0, 1.0),  # above the segment: 1 − 0.05
        (-3.0, 4.0),  # beyond its end: 5 − 0.05
        (10.0, 3.0),  # circle: 3 − 1
        (21.0, 1.5),  # inside the polygon: −0.5
        (23.0, 1.0),  # right of the polygon: 1
    ]
    d = m.obstacle_clearance_m(pts, ob)
    assert d[0] == pytest.approx(0.95)
    assert d[1] == pytest.approx(4.95)
    assert d[2] == pytest.approx(2.0)
    assert d[3] == pytest.approx(-0.5)
    assert d[4] == pytest.approx(1.0)
    assert np.all(np.isinf(m.obstacle_clearance_m(pts, ObstacleSpec())))


def test_wall_and_robot_clearance() -> None:
    f = FieldSpec(x_min_m=-1.0, y_min_m=-1.0, x_max_m=1.0, y_max_m=3.0)
    assert m.wall_clearance_m([(0.0, 0.0), (0.9, 2.0), (0.0, 2.5)], f) == pytest.approx(
        [1.0, 0.1, 0.5]
    )
    xy = np.array([[[0.0, 0.0], [1.0, 0.0], [5.0, 0.0]], [[0.0, 0.0], [0.5, 0.0], [5.0, 3.0]]])
    rc = m.robot_clearance_m(xy, 0.2)
    assert rc[0] == pytest.approx([0.6, 0.6, 3.6])
    assert rc[1] == pytest.approx([0.1, 0.1, math.hypot(4.5, 3.0) - 0.4])


# -------------------------------------------------------------------------------- contacts


def _begin(a: str, b: str, rel: float, va: tuple[float, float], vb: tuple[float, float]) -> dict:
    return {
        "seq": 0,
        "kind": "begin",
        "a": a,
        "b": b,
        "tick": 1,
        "time_s": 0.05,
        "rel_speed_mps": rel,
        "impulse_ns": 0.1,
        "va_mps": list(va),
        "vb_mps": list(vb),
    }


def test_crash_fouls_follow_the_ssl_rule() -> None:
    ids = ("a", "b", "c")
    events = [
        _begin("a", "b", 1.6, (1.6, 0.0), (0.0, 0.0)),  # a much faster → a
        _begin("b", "c", 1.8, (0.9, 0.0), (-0.9, 0.0)),  # same speed → both
        _begin("a", "c", 1.0, (1.0, 0.0), (0.0, 0.0)),  # slow → no foul
        _begin("a", "wall", 2.0, (2.0, 0.0), (0.0, 0.0)),  # static → not a crash foul
        {**_begin("a", "b", 1.9, (1.9, 0.0), (0.0, 0.0)), "kind": "end"},  # an end counts not
    ]
    assert m.crash_fouls(events, ids) == {"a": 1, "b": 1, "c": 1}


# ---------------------------------------------------------------------------------- T*, length*


def _graph(ob: ObstacleSpec, inflate: float = 0.25, fld: FieldSpec | None = None):
    fld = fld or FieldSpec(x_min_m=-5.0, y_min_m=-10.0, x_max_m=15.0, y_max_m=10.0)
    return m.VisibilityGraph.build(ob, fld, inflate)


def test_lstar_without_obstacles_is_the_straight_line() -> None:
    length, path = _graph(ObstacleSpec()).shortest_path((0.0, 0.0), (3.0, 4.0))
    assert length == pytest.approx(5.0)
    assert path.tolist() == [[0.0, 0.0], [3.0, 4.0]]


def test_lstar_around_a_circle_matches_the_hand_computed_path() -> None:
    # tangent, arc, tangent around a disc of radius R = 1 + 0.25 centred midway
    length, _ = _graph(ObstacleSpec(circles=((5.0, 0.0, 1.0),))).shortest_path((0, 0), (10, 0))
    R, d = 1.25, 5.0
    exact = 2 * math.sqrt(d * d - R * R) + R * (math.pi - 2 * math.acos(R / d))
    assert exact <= length <= exact * 1.005


def _around_end(s, g, c, R) -> float:
    """Shortest path from s to g wrapping the disc (c, R) on the far side of the segment."""
    s, g, c = (np.asarray(p, dtype=float) for p in (s, g, c))
    ds, dg = np.linalg.norm(s - c), np.linalg.norm(g - c)
    ang = math.acos(np.dot(s - c, g - c) / (ds * dg))  # angle at c through the wall side
    wrap = (2 * math.pi - ang) - math.acos(R / ds) - math.acos(R / dg)
    return math.sqrt(ds**2 - R**2) + math.sqrt(dg**2 - R**2) + R * wrap


def test_lstar_round_the_end_of_a_wall() -> None:
    # a wall x = 5 from y = −3 to y = 1; the way over its upper end is the short one
    ob = ObstacleSpec(segments=((5.0, -3.0, 5.0, 1.0),), segment_thickness_m=0.05)
    length, path = _graph(ob).shortest_path((0.0, 0.0), (10.0, 0.0))
    exact = _around_end((0, 0), (10, 0), (5, 1), 0.25 + 0.025)
    assert exact == pytest.approx(10.32, abs=0.01)
    assert exact <= length <= exact * 1.005
    assert np.all(path[1:-1, 1] > 1.0)  # went over the top


def test_lstar_takes_the_long_way_when_the_short_gap_is_too_narrow() -> None:
    # the upper end of the wall is 0.4 m from the field edge: too narrow for a 0.25 m inflation
    fld = FieldSpec(x_min_m=-1.0, y_min_m=-10.0, x_max_m=11.0, y_max_m=1.4)
    ob = ObstacleSpec(segments=((5.0, -3.0, 5.0, 1.0),), segment_thickness_m=0.05)
    length, path = _graph(ob, fld=fld).shortest_path((0.0, 0.0), (10.0, 0.0))
    exact = _around_end((0, 0), (10, 0), (5, -3), 0.275)
    assert exact <= length <= exact * 1.005
    assert np.all(path[1:-1, 1] < -3.0)


def test_lstar_is_infinite_when_the_goal_is_walled_in() -> None:
    box = ((4.0, 4.0), (6.0, 4.0), (6.0, 6.0), (4.0, 6.0))
    segs = tuple((a[0], a[1], b[0], b[1]) for a, b in zip(box, box[1:] + box[:1], strict=True))
    length, path = _graph(ObstacleSpec(segments=segs)).shortest_path((0.0, 0.0), (5.0, 5.0))
    assert math.isinf(length) and path.shape[0] == 0


def test_lstar_through_a_gap_wider_than_the_inflated_robot() -> None:
    # two solid blocks with a 1.2 m gap: the straight line through it is free (1.2 > 2·0.25)
    ob = ObstacleSpec(
        polygons=(
            ((1.0, 4.8), (4.4, 4.8), (4.4, 5.2), (1.0, 5.2)),
            ((5.6, 4.8), (9.0, 4.8), (9.0, 5.2), (5.6, 5.2)),
        )
    )
    length, _ = _graph(ob).shortest_path((5.0, 1.0), (5.0, 9.0))
    assert length == pytest.approx(8.0)
    # a 0.4 m gap is closed for the inflated robot: the path goes round a block
    ob2 = ObstacleSpec(
        polygons=(
            ((1.0, 4.8), (4.8, 4.8), (4.8, 5.2), (1.0, 5.2)),
            ((5.2, 4.8), (9.0, 4.8), (9.0, 5.2), (5.2, 5.2)),
        )
    )
    length2, _ = _graph(ob2).shortest_path((5.0, 1.0), (5.0, 9.0))
    assert length2 > 2 * math.hypot(4.0 + 0.25, 3.8)


def test_kb_u_trap_target_is_out_of_reach_of_the_rays() -> None:
    """docs/results.md §5: the rays (R + d_max = 2.2 m from the centre) first reach the U's
    bottom (y = 6.5) from y = 4.3, 0.8 m inside its mouth; before that the U is a corridor
    toward the goal.  The shortest way on from there that keeps the 0.30 m clearance target,
    driven at the 0.6 m/s cap with instant turns, already scores T/T* ≈ 1.57 > 1.5; grazing the
    walls (0.05 m) it would score ≈ 1.47."""
    from pfoa.params import PFOAParams
    from sim.scenarios import load_scenario

    sc = load_scenario("kb-u-trap")
    spec = sc.robots[0]
    start, goal = spec.start[:2], spec.goal
    r = sc.robot.radius_m
    graph = m.VisibilityGraph.build(sc.obstacles, sc.field, r + m.INFLATION_MARGIN_M)
    t_star = graph.shortest_path(start, goal)[0] / m.max_speed_mps(sc.robot)
    bottom_y = max(max(s[1], s[3]) for s in sc.obstacles.segments)
    seen_from = (start[0], bottom_y - (r + sc.robot.ir_max_range_m))
    cap = PFOAParams().motion.max_speed_mps

    def best_ratio(clearance_m: float) -> float:
        g = m.VisibilityGraph.build(sc.obstacles, sc.field, r + clearance_m)
        rest = g.shortest_path(seen_from, goal)[0]
        return (seen_from[1] - start[1] + rest) / cap / t_star

    assert best_ratio(0.30) == pytest.approx(1.57, abs=0.01)
    assert best_ratio(0.30) > 1.5
    assert best_ratio(m.INFLATION_MARGIN_M) == pytest.approx(1.47, abs=0.01)


def test_lstar_round_a_box_is_tangent_arc_edge_arc_tangent() -> None:
    # a solid 2 x 2 box grown by 0.25 m (one hull for a convex polygon): over its top edge
    box = ((4.0, -1.0), (6.0, -1.0), (6.0, 1.0), (4.0, 1.0))
    length, path = _graph(ObstacleSpec(polygons=(box,))).shortest_path((0.0, 0.0), (10.0, 0.0))
    R, d = 0.25, math.hypot(4.0, 1.0)
    alpha = math.atan2(1.0, 4.0) + math.asin(R / d)  # the tangent's climb, turned back on the arc
    exact = 2 * (math.sqrt(d * d - R * R) + R * alpha) + 2.0
    assert exact <= length <= exact * 1.005
    assert np.all(path[1:-1, 1] > 1.0) or np.all(path[1:-1, 1] < -1.0)


def test_time_stuck_counts_parking_and_jitter_not_slow_progress() -> None:
    t = np.round(np.arange(0.0, 10.0 + 1e-9, 0.05), 10)
    # 0.3 m/s for 4 s, then parked at 1.2 m: stuck once 1.2 − 0.3 (t − 2) < 0.10, i.e. from
    # t > 5.667 s: samples 5.70 .. 9.95, 86 intervals of 0.05 s
    x = np.where(t < 4.0, 0.3 * t, 1.2)
    xy = np.stack([x, np.zeros_like(x)], axis=1)
    assert m.stuck_time_s(t, xy) == pytest.approx(86 * 0.05)
    # jittering ±0.02 m in place for the whole run: stuck from t = 2 s on
    jitter = np.stack([0.02 * np.sin(40.0 * t), np.zeros_like(t)], axis=1)
    assert m.stuck_time_s(t, jitter) == pytest.approx(8.0)
    # 0.06 m/s steady: 0.12 m in 2 s, never stuck; 0.04 m/s: always after 2 s
    slow = np.stack([0.06 * t, np.zeros_like(t)], axis=1)
    assert m.stuck_time_s(t, slow) == 0.0
    assert m.stuck_time_s(t, 2 / 3 * slow) == pytest.approx(8.0)
    assert m.stuck_time_s(t[:1], xy[:1]) == 0.0
