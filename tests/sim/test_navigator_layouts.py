"""The navigator (``pfoa``) on generated layouts of each family, noise off and on.

Not the generalization bench (``pfoa-soccer bench generalize``): two layouts per family, to
catch a regression in seconds.  Each run is the bench's episode (the layout's own time limit of
2 T* + 8 s, the pymunk world, the metrics of ``sim.recorder``).  Layout 4 with noise includes
the trap whose 0.9 m way round held the navigator with the velocity lag (P8) on.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from pfoa.command import Command
from pfoa.geometry import StaticMap
from pfoa.interface import PlannerProtocol
from pfoa.registry import make_planner
from pfoa.robot import RobotParams
from sim.layouts import FAMILIES, generate_layout_and_graph
from sim.loop import Frame, StopRule
from sim.runner import default_planner_factory, run_inproc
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


class _Routes:
    """A planner that keeps every route its route stage adopts (the corners, field frame)."""

    def __init__(self, inner: PlannerProtocol) -> None:
        self.inner = inner
        self.routes: list[np.ndarray] = []
        self._count = 0

    @property
    def robot(self) -> RobotParams:
        return self.inner.robot

    def reset(self) -> None:
        self.inner.reset()

    def step(self, ranges_m: Any, pose: Any, goal: Any, dt: float, **kw: Any) -> Command:
        cmd = self.inner.step(ranges_m, pose, goal, dt, **kw)
        layer = self.inner.route  # type: ignore[attr-defined]
        if layer.route_count != self._count and layer.route is not None:
            self._count = layer.route_count
            self.routes.append(layer.route.copy())
        return cmd


class _Until(StopRule):
    def __init__(self, t_s: float) -> None:
        self.t_s, self.now = t_s, 0.0

    def on_frame(self, frame: Frame) -> None:
        self.now = frame.time_s

    def should_stop(self) -> bool:
        return self.now >= self.t_s


@pytest.mark.parametrize("outline", [True, False])
def test_with_the_field_outline_no_route_leaves_the_field(outline: bool) -> None:
    """Rooms 30, noise off, the first 12 s: the robot explores the closed lower-right room,
    whose wall meets the arena wall in a corner it has not seen.  Without the field's outline
    the routes go round that corner outside the field (x up to 7.9 m on a 7 m field); with it
    (the simulator's default: the scenario's field) every route stays inside."""
    sc, graph = generate_layout_and_graph("rooms", 30, seed=0, noise=False)
    f = sc.field
    taps: list[_Routes] = []

    def factory(name: str, spec: RobotSpec, s: Scenario, world_map: StaticMap) -> PlannerProtocol:
        inner = (
            default_planner_factory(name, spec, s, world_map)
            if outline
            else make_planner("pfoa", robot=s.robot, world_map=world_map)
        )
        taps.append(_Routes(inner))
        return taps[0]

    run_inproc(sc, seed=30, graph=graph, planner_factory=factory, stop=_Until(12.0))
    routes = np.concatenate(taps[0].routes)
    inside = (
        (routes[:, 0] >= f.x_min_m)
        & (routes[:, 0] <= f.x_max_m)
        & (routes[:, 1] >= f.y_min_m)
        & (routes[:, 1] <= f.y_max_m)
    )
    assert inside.all() == outline
