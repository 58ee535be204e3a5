"""sim.layouts: seeded, every layout solvable with the clearance, families distinct."""

from __future__ import annotations

import dataclasses as dc
import itertools
import math

import numpy as np
import pytest

from sim import metrics as m
from sim.layouts import (
    FAMILIES,
    LayoutParams,
    check_layout,
    generate_family,
    generate_layout,
    layout_family,
    with_noise,
)
from sim.scenario import FieldSpec, ObstacleSpec, RobotSpec, Scenario

N_PER_FAMILY = 2
W, H = LayoutParams().arena_width_m, LayoutParams().arena_height_m


@pytest.fixture(scope="module")
def layouts() -> dict[str, tuple[Scenario, ...]]:
    return {fam: generate_family(fam, N_PER_FAMILY, seed=3) for fam in FAMILIES}


def test_same_seed_same_layouts_other_seed_other_layouts(
    layouts: dict[str, tuple[Scenario, ...]],
) -> None:
    for fam in ("disc-forest", "corridor", "mixture"):
        again = generate_layout(fam, 1, seed=3)
        assert again == layouts[fam][1]
        other = generate_layout(fam, 1, seed=4)
        assert other.obstacles != again.obstacles
        assert generate_layout(fam, 0, seed=3).obstacles != again.obstacles


def test_noise_changes_the_sensors_only() -> None:
    quiet = generate_layout("rooms", 0, noise=False)
    noisy = generate_layout("rooms", 0, noise=True)
    assert noisy.obstacles == quiet.obstacles and noisy.robots == quiet.robots
    assert noisy.duration_s == quiet.duration_s
    assert noisy.sensors.ir.enabled and noisy.sensors.use_kalman_pose
    assert not quiet.sensors.ir.enabled and not quiet.sensors.gps.enabled
    assert not quiet.sensors.use_kalman_pose
    assert not quiet.paper_mode and not noisy.paper_mode
    assert with_noise(quiet, True) == noisy


def test_every_layout_is_solvable_with_the_clearance(
    layouts: dict[str, tuple[Scenario, ...]],
) -> None:
    p = LayoutParams()
    vmax = m.max_speed_mps(layouts["rooms"][0].robot)
    for fam, scs in layouts.items():
        for sc in scs:
            assert layout_family(sc) == fam
            chk = check_layout(sc, p.clearance_m, p.check_tolerance_m)
            assert chk.solvable, (sc.name, chk)
            assert chk.endpoint_clearance_m >= 0.25
            assert chk.path_clearance_m >= 0.25 - 0.005 - 1e-9
            # the time limit is 2 T* + 8 s, T* from the same graph as every benchmark's L*
            l_star, _ = m.VisibilityGraph.build(
                sc.obstacles, sc.field, sc.robot.radius_m + m.INFLATION_MARGIN_M
            ).shortest_path(sc.robots[0].start[:2], sc.robots[0].goal or (0.0, 0.0))
            assert l_star <= chk.path_length_m + 1e-9  # less clearance: never a longer way
            assert sc.duration_s == pytest.approx(2.0 * l_star / vmax + 8.0, abs=0.051)


def _one_robot(obstacles: ObstacleSpec, start: tuple[float, float], goal: tuple[float, float]):
    return Scenario(
        name="t",
        field=FieldSpec(x_min_m=0.0, y_min_m=0.0, x_max_m=6.0, y_max_m=4.0),
        obstacles=obstacles,
        robots=(RobotSpec(id="r1", start=(*start, 0.0), goal=goal),),
    )


@pytest.mark.parametrize(("door_m", "solvable"), [(0.88, False), (0.9, True), (1.0, True)])
def test_check_needs_the_clearance_through_a_door(door_m: float, solvable: bool) -> None:
    # a wall across x = 3 with one door of free width door_m (end caps of 0.025 m) at y = 2:
    # a 0.2 m robot keeps 0.25 m from both sides only through a door of at least 0.9 m
    half = door_m / 2 + 0.025
    ob = ObstacleSpec(segments=((3.0, 0.0, 3.0, 2.0 - half), (3.0, 2.0 + half, 3.0, 4.0)))
    chk = check_layout(_one_robot(ob, (1.0, 1.0), (5.0, 3.0)))
    assert chk.solvable is solvable
    if solvable:
        assert chk.path_clearance_m >= 0.245


def test_check_rejects_a_closed_wall_and_a_start_too_close() -> None:
    closed = ObstacleSpec(segments=((3.0, 0.0, 3.0, 4.0),))
    chk = check_layout(_one_robot(closed, (1.0, 1.0), (5.0, 3.0)))
    assert not chk.solvable and math.isinf(chk.path_length_m)
    near = ObstacleSpec(circles=((1.5, 1.0, 0.2),))  # surface 0.3 m from the start's centre
    chk = check_layout(_one_robot(near, (1.0, 1.0), (5.0, 3.0)))
    assert not chk.solvable and chk.endpoint_clearance_m == pytest.approx(0.1)


def _gap(a: ObstacleSpec, b: ObstacleSpec) -> float:
    pts = [np.asarray([c[:2]]) for c in a.circles] + [np.asarray(p) for p in a.polygons]
    rad = [c[2] for c in a.circles] + [0.0] * len(a.polygons)
    return min(
        float(np.min(m.obstacle_clearance_m(q, b))) - r for q, r in zip(pts, rad, strict=True)
    )


def _shapes(ob: ObstacleSpec) -> list[ObstacleSpec]:
    return [ObstacleSpec(circles=(c,)) for c in ob.circles] + [
        ObstacleSpec(polygons=(p,)) for p in ob.polygons
    ]


def test_forests_keep_the_minimum_gap(layouts: dict[str, tuple[Scenario, ...]]) -> None:
    for fam, kind in (("disc-forest", "circles"), ("box-forest", "polygons")):
        for sc in layouts[fam]:
            ob = sc.obstacles
            assert not ob.segments
            assert (len(ob.circles) > 0, len(ob.polygons) > 0) == (
                kind == "circles",
                kind == "polygons",
            )
            shapes = _shapes(ob)
            assert len(shapes) >= 3
            for a, b in itertools.combinations(shapes, 2):
                assert min(_gap(a, b), _gap(b, a)) >= 0.9 - 1e-9
            assert all(len(p) == 4 for p in ob.polygons)


def _vertical(seg: tuple[float, float, float, float]) -> bool:
    return math.isclose(seg[0], seg[2])


def test_families_are_distinct(layouts: dict[str, tuple[Scenario, ...]]) -> None:
    t = 0.05
    for sc in layouts["wall-doors"]:  # vertical walls from arena wall to arena wall, doors
        segs = sc.obstacles.segments
        assert segs and all(_vertical(s) for s in segs)
        assert not sc.obstacles.circles and not sc.obstacles.polygons
        for x in {s[0] for s in segs}:
            ys = sorted((min(s[1], s[3]), max(s[1], s[3])) for s in segs if s[0] == x)
            # free widths: between end caps (t/2 each), or between a cap and the arena wall
            doors = [b[0] - a[1] - t for a, b in itertools.pairwise(ys)]
            doors += [ys[0][0] - t / 2] if ys[0][0] > 0.0 else []
            doors += [H - ys[-1][1] - t / 2] if ys[-1][1] < H else []
            assert 1 <= len(doors) <= 2
            assert all(0.9 - 1e-9 <= d <= 1.4 + 1e-9 for d in doors), doors
    for sc in layouts["rooms"]:  # a cross of walls, start and goal in opposite rooms
        segs = sc.obstacles.segments
        assert any(_vertical(s) for s in segs) and any(not _vertical(s) for s in segs)
        xm = next(s[0] for s in segs if _vertical(s))
        ym = next(s[1] for s in segs if not _vertical(s))
        (sx, sy, _), (gx, gy) = sc.robots[0].start, sc.robots[0].goal or (0.0, 0.0)
        assert sx < xm < gx and sy < ym < gy
    for sc in layouts["corridor"]:  # two side walls of ≥ 3 legs each and two end caps
        segs = sc.obstacles.segments
        assert len(segs) >= 8 and len(segs) % 2 == 0
        assert not sc.obstacles.circles and not sc.obstacles.polygons
    for sc in layouts["slalom"]:  # stubs from alternate arena walls
        segs = sorted(sc.obstacles.segments)
        assert len(segs) >= 2 and all(_vertical(s) for s in segs)
        from_bottom = [min(s[1], s[3]) == 0.0 for s in segs]
        assert all(a != b for a, b in itertools.pairwise(from_bottom))
    for sc in layouts["trap"]:  # a U of three walls open toward the start (−x)
        segs = sc.obstacles.segments
        assert len(segs) == 3
        back = [s for s in segs if _vertical(s)]
        assert len(back) == 1
        assert all(max(s[0], s[2]) <= back[0][0] + 1e-9 for s in segs)
        assert sc.robots[0].start[0] < min(min(s[0], s[2]) for s in segs)
    for sc in layouts["passage"]:  # two boxes, one from each arena wall
        polys = sc.obstacles.polygons
        assert len(polys) == 2 and not sc.obstacles.segments
        assert sorted(min(y for _, y in p) == 0.0 for p in polys) == [False, True]
        assert sorted(max(y for _, y in p) == H for p in polys) == [False, True]
    for sc in layouts["mixture"]:
        a, b = sc.description.split("(", 1)[1].split(")")[0].split(" then ")
        assert a != b and a in FAMILIES and b in FAMILIES
    # no two families share a layout
    every = [sc.obstacles for scs in layouts.values() for sc in scs]
    assert len({repr(o) for o in every}) == len(every)


def test_unknown_family_is_rejected() -> None:
    with pytest.raises(ValueError, match="unknown family"):
        generate_layout("maze", 0)
    with pytest.raises(ValueError, match="not a generated layout"):
        layout_family(dc.replace(generate_layout("trap", 0), name="kb-u-trap"))
