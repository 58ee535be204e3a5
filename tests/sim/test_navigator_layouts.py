"""The navigator (``pfoa``) on generated layouts of each family, noise off and on.

Not the generalization bench (``pfoa-soccer bench generalize``): two layouts per family, to
catch a regression in seconds.  Each run is the bench's episode (the layout's own time limit of
2 T* + 8 s, the pymunk world, the metrics of ``sim.recorder``).  Layout 4 with noise includes
the trap whose 0.9 m way round held the navigator with the velocity lag (P8) on.
"""

from __future__ import annotations

import dataclasses

import pytest

from pfoa.geometry import StaticMap
from pfoa.interface import PlannerProtocol
from pfoa.registry import make_planner
from sim.layouts import FAMILIES, generate_layout_and_graph
from sim.runner import run_inproc
from sim.scenario import RobotSpec, Scenario


@pytest.mark.parametrize(("index", "noise"), [(0, False), (4, True)])
@pytest.mark.parametrize("family", FAMILIES)
def test_the_navigator_reaches_the_goal_without_contact(
    family: str, index: int, noise: bool
) -> None:
    sc, graph = generate_layout_and_graph(family, index, seed=0, noise=noise)
    result = run_inproc(sc, seed=index, planner="pfoa", graph=graph)
    r = result.navigated[0]
    assert r.reached, f"{family} {index}: stopped {r.final_distance_m:.2f} m from the goal"
    assert r.collisions == 0
    assert r.min_clearance_m is None or r.min_clearance_m > 0.05


def test_without_the_velocity_lag_the_navigator_passes_the_trap_the_lag_holds() -> None:
    """Trap 4, noise off: the 0.9 m way between the trap and the arena wall.  With the lag (P8,
    whose immediate back-off drives the robot from one side to the other) it does not arrive."""
    sc, graph = generate_layout_and_graph("trap", 4, seed=0, noise=False)

    def with_lag(name: str, spec: RobotSpec, s: Scenario, world_map: StaticMap) -> PlannerProtocol:
        return make_planner(
            "pfoa",
            robot=s.robot,
            world_map=world_map,
            # as measured when the lag left the navigator: without the moving-obstacle tracker
            # and with the explicit translation law (the stopping cap, P14, lets even the
            # lagged navigator through)
            **{
                "motion.velocity_smoothing_s": 0.3,
                "peers.movers.enabled": False,
                "motion.stopping_cap": False,
            },
        )

    lag = run_inproc(sc, seed=4, graph=graph, planner_factory=with_lag)
    assert not lag.navigated[0].reached
    assert run_inproc(sc, seed=4, planner="pfoa", graph=graph).navigated[0].reached


def test_the_ir_sweep_sees_the_trap_arm_the_body_runs_into() -> None:
    """Trap 24, noise off, the first 3 s: the end of the U's lower arm lies 0.06 m beside the
    straight line, head-on, between the rays fixed to the body (at 0° the arm's side is 0.03 m
    under the ray, at 320° the ray meets its line inside the body).  The navigator (no IR
    sweep) drives into it at full speed; with the sweep of paper-notes H5 at ±10° / 2 s the
    forward ray turns across the lane, the arm is seen, and the robot passes it.  (The sweep
    stays off: on the whole families it costs time and moves the contacts elsewhere,
    docs/results.md §9.18.)"""
    sc, graph = generate_layout_and_graph("trap", 24, seed=0, noise=False)
    sc = dataclasses.replace(sc, duration_s=3.0)

    def swept(name: str, spec: RobotSpec, s: Scenario, world_map: StaticMap) -> PlannerProtocol:
        sweep = {"motion.ir_sweep_amplitude_deg": 10.0, "motion.ir_sweep_period_s": 2.0}
        return make_planner("pfoa", robot=s.robot, world_map=world_map, **sweep)

    without = run_inproc(sc, seed=24, planner="pfoa", graph=graph).navigated[0]
    assert without.collisions >= 1
    with_sweep = run_inproc(sc, seed=24, graph=graph, planner_factory=swept).navigated[0]
    assert with_sweep.collisions == 0
    assert with_sweep.min_clearance_m is not None and with_sweep.min_clearance_m > 0.2
