"""Scenario loading: the built-ins, user files, and bad files rejected with file, field, reason."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from sim.metrics import INFLATION_MARGIN_M, VisibilityGraph, obstacle_clearance_m
from sim.scenario import Scenario
from sim.scenarios import (
    ScenarioError,
    builtin_descriptions,
    builtin_names,
    load_scenario,
    parse_scenario,
)

PAPER = ("paper-arena-1", "paper-arena-2", "paper-arena-3")
KB = ("kb-u-trap", "kb-gap", "kb-corridor", "kb-long-wall")
SOCCER = ("soccer-2", "soccer-swap-6", "soccer-swap-8", "soccer-movers", "soccer-22")

MINIMAL = """
name = "mini"
[[robots]]
id = "r1"
start = [0.0, 0.0]
goal = [5.0, 5.0]
"""


def test_builtin_names_are_the_designed_set() -> None:
    assert set(builtin_names()) == set(PAPER + KB + SOCCER)
    descriptions = dict(builtin_descriptions())
    assert all(descriptions[n] for n in builtin_names())


@pytest.mark.parametrize("name", PAPER + KB + SOCCER)
def test_each_builtin_loads_and_every_goal_is_reachable(name: str) -> None:
    sc = load_scenario(name)
    assert isinstance(sc, Scenario)
    assert sc.name == name
    assert sc.navigated, "every built-in navigates at least one robot"
    r = sc.robot.radius_m
    graph = VisibilityGraph.build(sc.obstacles, sc.field, r + INFLATION_MARGIN_M)
    for rb in sc.navigated:
        assert rb.goal is not None
        ends = np.array([rb.start[:2], rb.goal])
        assert np.all(obstacle_clearance_m(ends, sc.obstacles) >= r)
        length, path = graph.shortest_path(rb.start[:2], rb.goal)
        assert math.isfinite(length), f"{name}: no path for {rb.id}"
        assert length >= math.dist(rb.start[:2], rb.goal) - 1e-9
        assert path.shape[0] >= 2


@pytest.mark.parametrize("name", PAPER)
def test_paper_arenas_follow_the_paper(name: str) -> None:
    sc = load_scenario(name)
    f = sc.field
    assert (f.x_min_m, f.y_min_m, f.x_max_m, f.y_max_m) == (-0.3, -0.3, 10.3, 10.3)
    assert f.walls
    assert sc.paper_mode
    assert not sc.sensors.ir.enabled
    (rb,) = sc.robots
    assert rb.start[:2] == (0.0, 0.0)
    assert rb.goal == (9.5, 9.8)
    assert rb.start[2] == pytest.approx(math.atan2(9.8, 9.5))  # facing the goal
    assert sc.obstacles.segments and not sc.obstacles.circles  # the paper's red lines
    # every pair of red lines leaves at least a 0.5 m gap (surface to surface)
    segs = np.array(sc.obstacles.segments)
    for a, b in itertools.combinations(segs, 2):
        pts = np.linspace(a[:2], a[2:], 300)
        from sim.metrics import _segment_distance

        gap = _segment_distance(pts, b[None]).min() - sc.obstacles.segment_thickness_m
        assert gap >= 0.5


def test_paper_arenas_differ_in_density() -> None:
    counts = [len(load_scenario(n).obstacles.segments) for n in PAPER]
    assert counts[2] > counts[0]


def test_soccer_scenes() -> None:
    for name in SOCCER:
        f = load_scenario(name).field
        assert (f.x_max_m - f.x_min_m, f.y_max_m - f.y_min_m) == (12.0, 9.0)
    s22 = load_scenario("soccer-22")
    assert set(s22.robot_ids) == {f"b{i}" for i in range(1, 12)} | {f"y{i}" for i in range(1, 12)}
    assert all(r.team == ("blue" if r.id[0] == "b" else "yellow") for r in s22.robots)
    assert len(s22.navigated) == 22
    movers = load_scenario("soccer-movers")
    assert len(movers.navigated) == 6
    kinds = {r.mover.kind for r in movers.robots if r.mover is not None}
    assert kinds == {"waypoints", "bounce", "random_walk"}
    assert len(load_scenario("soccer-swap-6").navigated) == 6
    assert len(load_scenario("soccer-2").navigated) == 2


def test_user_file_by_path(tmp_path: Path) -> None:
    p = tmp_path / "mine.toml"
    p.write_text(
        """
description = "a user scene"
duration_s = 12
[robot]
radius_m = 0.15
wheel_angles_deg = [90.0, 210.0, 330.0]
[sensors.ir]
cone_half_angle_deg = 5.0
enabled = true
[obstacles]
circles = [[3.0, 3.0, 0.5]]
polygons = [[[6.0, 1.0], [7.0, 1.0], [7.0, 2.0]]]
[[robots]]
id = "r1"
start = [0.0, 0.0]
start_yaw_deg = 90.0
goal = [5.0, 5.0]
planner = "apf"
[[robots]]
id = "m1"
start = [8.0, 8.0]
[robots.mover]
kind = "bounce"
heading_deg = 180.0
speed_mps = 0.3
"""
    )
    sc = load_scenario(p)
    assert sc.name == "mine"  # the file's stem
    assert sc.duration_s == 12.0 and isinstance(sc.duration_s, float)
    assert sc.robot.radius_m == 0.15
    assert sc.robot.wheel_angles_rad == pytest.approx(tuple(map(math.radians, (90, 210, 330))))
    assert sc.sensors.ir.cone_half_angle_rad == pytest.approx(math.radians(5.0))
    assert sc.sensors.ir.enabled
    r1, m1 = sc.robots
    assert r1.start == pytest.approx((0.0, 0.0, math.pi / 2))
    assert r1.planner == "apf" and r1.navigated
    assert m1.mover is not None and m1.mover.heading_rad == pytest.approx(math.pi)
    assert m1.planner is None and not m1.navigated
    assert m1.start[2] == pytest.approx(math.pi)  # a bouncer faces its heading
    assert load_scenario(str(p)).robots == sc.robots


def test_unknown_name_lists_builtins() -> None:
    with pytest.raises(ScenarioError) as e:
        load_scenario("no-such-scene")
    assert "paper-arena-1" in e.value.reason


BAD = [
    # (TOML, field, words in the reason)
    ('duration_s = "long"\n' + MINIMAL, "duration_s", "expected a number"),
    (MINIMAL.replace('id = "r1"', "id = 7"), "robots[0].id", "expected a string"),
    (MINIMAL.replace("goal = [5.0, 5.0]", 'goal = [5.0, "x"]'), "robots[0].goal[1]", "number"),
    (MINIMAL.replace("goal = [5.0, 5.0]", "goal = [5.0]"), "robots[0].goal", "2 items"),
    ("colour = 3\n" + MINIMAL, "colour", "unknown key"),
    (MINIMAL + "speed = 3\n", "robots[0].speed", "unknown key"),
    (MINIMAL + "[obstacles]\nsegs = []\n", "obstacles.segs", "unknown key"),
    (MINIMAL + "[sensors.ir]\nsigma = 0.1\n", "sensors.ir.sigma", "unknown key"),
    (MINIMAL + "[robot]\nradius_m = -0.2\n", "robot.radius_m", "> 0"),
    (MINIMAL + "[robot]\nmax_wheel_accel_radps2 = 0.0\n", "robot.max_wheel_accel_radps2", "> 0"),
    (MINIMAL + "[robot]\nn_ir = 0\n", "robot.n_ir", ">= 1"),
    (MINIMAL + "[obstacles]\ncircles = [[3.0, 3.0, -1.0]]\n", "obstacles.circles[0]", "> 0"),
    (MINIMAL + "[obstacles]\ncircles = [[0.1, 0.0, 0.5]]\n", "robots[0].start", "obstacle"),
    (MINIMAL + "[obstacles]\nsegments = [[-1.0, 0.1, 1.0, 0.1]]\n", "robots[0].start", "obstacle"),
    (
        MINIMAL + "[obstacles]\npolygons = [[[4.0, 4.0], [6.0, 4.0], [6.0, 6.0], [4.0, 6.0]]]\n",
        "robots[0].goal",
        "obstacle",
    ),
    (MINIMAL.replace("start = [0.0, 0.0]", "start = [-0.2, 0.0]"), "robots[0].start", "field"),
    (MINIMAL + '[[robots]]\nid = "r1"\nstart = [3.0, 0.0]\n', "robots[1].id", "duplicate"),
    (MINIMAL + '[[robots]]\nid = "r2"\nstart = [0.3, 0.0]\n', "robots[1].start", "overlaps"),
    (MINIMAL.replace('id = "r1"', 'id = "R 1"'), "robots[0].id", "[a-z0-9_-]+"),
    (MINIMAL + 'planner = "teleport"\n', "robots[0].planner", "unknown planner"),
    (MINIMAL + '[robots.mover]\nkind = "bounce"\n', "robots[0].goal", "mover"),
    (
        'name = "x"\n[[robots]]\nid = "m"\nstart = [1.0, 1.0]\n[robots.mover]\nkind = "fly"\n',
        "robots[0].mover.kind",
        "one of",
    ),
    (
        'name = "x"\n[[robots]]\nid = "m"\nstart = [1.0, 1.0]\n'
        '[robots.mover]\nkind = "waypoints"\n',
        "robots[0].mover.waypoints",
        "at least one",
    ),
    ('name = "x"\n[[robots]]\nid = "r1"\n', "robots[0].start", "missing"),
    ('name = "x"\n', "robots", "at least one robot"),
    ("physics_dt_s = 0.03\n" + MINIMAL, "physics_dt_s", "whole number"),
    ("paper_mode = 1\n" + MINIMAL, "paper_mode", "true or false"),
    ('timing = "fast"\n' + MINIMAL, "timing", "one of"),
    (MINIMAL + "[sensors.ir]\ndropout_prob = 1.5\n", "sensors.ir.dropout_prob", "[0, 1]"),
    (MINIMAL + "[robot]\nradius_m = 0.2\nradius = 0.3\n", "robot.radius", "unknown key"),
    ("field = 3\n" + MINIMAL, "field", "expected a table"),
    ("name = [\n", "", "not valid TOML"),
]


@pytest.mark.parametrize(("text", "field", "reason"), BAD)
def test_bad_file_names_file_field_and_reason(
    tmp_path: Path, text: str, field: str, reason: str
) -> None:
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ScenarioError) as e:
        load_scenario(p)
    err = e.value
    assert err.file == str(p)
    assert err.field == field
    assert reason in err.reason
    assert str(p) in str(err) and reason in str(err)


def test_minimal_is_valid() -> None:
    # the base of the bad cases is itself good, so each bad case fails for its own reason
    sc = parse_scenario(MINIMAL)
    assert sc.robots[0].start == pytest.approx((0.0, 0.0, math.pi / 4))
    assert sc.robots[0].planner == "pfoa"


DOC = Path(__file__).resolve().parents[2] / "docs" / "scenarios.md"


def _documented_keys() -> set[str]:
    import re

    # `key`, and the tables as `[sensors.ir]`, `[[robots]]`
    found = re.findall(r"`\[*([a-z_0-9.]+)\]*`", DOC.read_text(encoding="utf-8"))
    return {part for token in found for part in token.split(".")}


def _person_key(name: str) -> str:
    return name[: -len("_rad")] + "_deg" if name.endswith("_rad") else name


def _format_keys(cls: type, out: set[str]) -> set[str]:
    """Every init field of ``cls`` and of the dataclasses its fields hold, as a file spells it."""
    import dataclasses as dc
    import typing

    hints = typing.get_type_hints(cls)
    for f in dc.fields(cls):
        if f.init:
            out.add(_person_key(f.name))
            stack = [hints[f.name]]
            while stack:
                h = stack.pop()
                if isinstance(h, type) and dc.is_dataclass(h):
                    _format_keys(h, out)
                stack.extend(typing.get_args(h))
    return out


def test_docs_list_every_scenario_key() -> None:
    # docs/scenarios.md is the format's reference: a key the loader accepts must be in it
    keys = _format_keys(Scenario, {"start_yaw_deg"})
    assert {"cone_rays", "wheel_angles_deg", "turn_interval_s"} <= keys  # the walk reaches down
    missing = sorted(keys - _documented_keys())
    assert not missing, f"docs/scenarios.md does not describe {missing}"


def test_docs_example_loads() -> None:
    import re

    block = re.search(r"```toml\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)
    assert block is not None
    sc = parse_scenario(block.group(1))
    assert sc.name == "wall-and-shuttle"
    assert [r.id for r in sc.navigated] == ["b1"]
    assert sc.robots[1].mover is not None


def test_a_robot_parameters_file_describes_another_robot(tmp_path: Path) -> None:
    import math

    from sim.scenarios import load_robot_params

    f = tmp_path / "bigbot.toml"
    f.write_text(
        "[robot]\nradius_m = 0.3\nwheel_base_m = 0.25\nmax_wheel_speed_radps = 8.0\n"
        "wheel_angles_deg = [0.0, 120.0, 240.0]\n"
    )
    rp = load_robot_params(f)
    assert (rp.radius_m, rp.wheel_base_m, rp.max_wheel_speed_radps) == (0.3, 0.25, 8.0)
    assert rp.wheel_angles_rad == pytest.approx((0.0, math.radians(120), math.radians(240)))
    f.write_text("[robot]\nradius_mm = 300\n")
    with pytest.raises(ScenarioError, match="radius_mm"):
        load_robot_params(f)
    f.write_text("[field]\nx_min_m = 0\n")
    with pytest.raises(ScenarioError, match="one \\[robot\\] table"):
        load_robot_params(f)
