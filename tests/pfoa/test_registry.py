"""Planners by name: the registry the simulator, the services and the command line use."""

from __future__ import annotations

import math

import pytest

from pfoa import (
    PFOAParams,
    Planner,
    PotentialFieldPlanner,
    RobotParams,
    make_planner,
    planner_names,
)
from pfoa.interface import PlannerProtocol


def test_every_name_builds_a_planner_with_the_shared_interface() -> None:
    assert planner_names() == (
        "pfoa",
        "pfoa-paper",
        "pfoa-route",
        "apf",
        "bug",
        "hybrid-astar",
        "hybrid-astar-sensed",
    )
    for name in planner_names():
        planner = make_planner(name)
        assert isinstance(planner, PlannerProtocol)
        cmd = planner.step([math.inf] * 9, (0.0, 0.0, 0.0), (3.0, 0.0), 0.05)
        assert len(cmd.wheel_speeds) == 3


def test_robot_and_overrides_reach_the_params() -> None:
    robot = RobotParams(max_wheel_speed_radps=20.0)
    p = make_planner("pfoa", robot=robot, **{"forces.k_att": 2.0})
    assert isinstance(p, Planner)
    assert p.params.robot is robot
    assert p.params.forces.k_att == 2.0


def test_pfoa_and_pfoa_route_are_the_navigator_pfoa_paper_the_papers_method() -> None:
    paper = make_planner("pfoa-paper")  # the paper's method: no route stage, VALLEY on
    assert isinstance(paper, Planner)
    assert paper.params == PFOAParams()
    assert paper.route is None and paper.params.steering.valley
    assert not paper.params.motion.stopping_cap  # the explicit translation law (P8)
    assert not paper.params.motion.goal_braking  # P8's proportional slowdown at the goal
    assert paper.params.motion.ir_sweep_amplitude_deg == 0.0  # no IR sweep (H5)
    for name in ("pfoa", "pfoa-route"):  # the default, and its second name
        nav = make_planner(name)
        assert isinstance(nav, Planner)
        assert nav.params == PFOAParams.navigator()
        assert nav.route is not None and not nav.params.steering.valley
        assert nav.params.motion.velocity_smoothing_s == 0.0  # no velocity lag (P8)
        assert nav.params.motion.stopping_cap  # the stopping cap (P14)
        assert nav.params.motion.goal_braking  # braking for the goal (P15)
        assert nav.params.motion.ir_sweep_amplitude_deg == 0.0  # no IR sweep (H5, §9.18)
        # in paper mode it keeps its stages, on the paper's grid and pose
        nav_pm = make_planner(name, paper_mode=True)
        assert isinstance(nav_pm, Planner)
        assert nav_pm.params == PFOAParams.navigator(paper_grid=True)
        assert nav_pm.route is not None and not nav_pm.params.grid.ray_clearing


def test_paper_mode_turns_forgetting_off_for_pfoa_only() -> None:
    p = make_planner("pfoa-paper", paper_mode=True)
    assert isinstance(p, Planner)
    assert p.params == PFOAParams.paper_mode()
    assert not p.params.grid.ray_clearing
    assert not p.params.grid.time_decay
    for name in ("pfoa", "pfoa-paper"):
        default = make_planner(name)
        assert isinstance(default, Planner)
        assert default.params.grid.ray_clearing
        assert default.params.grid.time_decay
    # a planner without a paper mode is built as usual
    assert isinstance(make_planner("apf", paper_mode=True), PotentialFieldPlanner)


def test_unknown_names_and_parameters_are_rejected() -> None:
    with pytest.raises(ValueError, match="unknown planner 'vfh'"):
        make_planner("vfh")
    with pytest.raises(ValueError, match="planner 'pfoa': PFOAParams has no parameter gain"):
        make_planner("pfoa", gain=1.0)
    with pytest.raises(ValueError, match="planner 'apf': PotentialFieldParams has no parameter"):
        make_planner("apf", **{"forces.k_att": 1.0})


def test_sensed_hybrid_astar_ignores_the_known_map() -> None:
    from pfoa.baselines.hybrid_astar import HybridAStarPlanner
    from pfoa.geometry import StaticMap

    wall = StaticMap.build(segments=[(1.0, -1.0, 1.0, 1.0)])
    known = make_planner("hybrid-astar", world_map=wall)
    sensed = make_planner("hybrid-astar-sensed", world_map=wall)
    assert isinstance(known, HybridAStarPlanner) and isinstance(sensed, HybridAStarPlanner)
    assert known.map_source == "known"
    assert sensed.map_source == "sensed"
