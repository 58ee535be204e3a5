"""Two robots head-on in the swap benchmark's 1.4 m corridor pass at once (closed loop).

Episode 2 of the corridor (world seed 2, sensor noise and the Kalman pose on, fleet awareness
on): 3.5 m apart, where the two first see each other in range, b1's estimates put the wanted
relative motion more than the keep-right band on the left and y1's do not — b1 takes the left,
y1 keeps right, and both step to +y.  With the yield (``OrcaParams.yield_mps``), b1 sees y1
step its way and takes keep right: both arrive within 13 s (the straight line takes 8.7 s).
Without it (a yield speed no robot reaches) they stand face to face and both arrive only after
14 s, three seconds later than with it (before the tracks' Kalman filter neither arrived in
16 s: y1 backed out round the corridor).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from pfoa.geometry import StaticMap
from pfoa.interface import PlannerProtocol
from pfoa.registry import make_planner
from sim.bench.swap import corridor_scenario
from sim.runner import run_inproc
from sim.scenario import RobotSpec, Scenario


def _factory(**overrides: Any) -> Any:
    def factory(
        name: str, spec: RobotSpec, scenario: Scenario, world_map: StaticMap
    ) -> PlannerProtocol:
        kw: dict[str, Any] = {"robot": scenario.robot, "world_map": world_map}
        kw["paper_mode"] = scenario.paper_mode
        return make_planner(name, **kw, **{"peers.enabled": True}, **overrides)

    return factory


def test_the_corridor_pair_that_decided_differently_passes() -> None:
    sc = dataclasses.replace(corridor_scenario(), duration_s=16.0)
    res = run_inproc(sc, seed=2, planner_factory=_factory())
    times = [r.time_s for r in res.navigated]
    assert all(r.reached for r in res.navigated) and max(t or 99.0 for t in times) < 13.0
    assert all(r.robot_contacts == 0 and r.collisions == 0 for r in res.navigated)
    assert min(r.min_robot_clearance_m or 0.0 for r in res.navigated) > 0.05
    never = run_inproc(sc, seed=2, planner_factory=_factory(**{"peers.orca.yield_mps": 1e9}))
    assert min(r.time_s or 99.0 for r in never.navigated) > 13.0
