"""With sensor noise and the Kalman pose, PFOA drives the 1.25 m corridor without zigzagging.

A constant-velocity Kalman pose lags the robot's sideways reversals by up to ≈ 0.2 m; the grid's
wall cells, laid down with an earlier lag, then sit 0.1-0.3 m nearer than the rays read the
wall, and the gap-filling grid term pushes the robot across the corridor at full speed, where
the same happens from the other wall.  The filter's control input (the commanded velocity
through the drive model, ``estimation``) removes the lag and with it the loop (paper-notes P11:
the planner-side pose blend that was made for this is no longer needed and left the code).
"""

from __future__ import annotations

import pytest

from estimation import PoseFilterParams
from pfoa import make_planner
from pfoa.geometry import StaticMap
from pfoa.interface import PlannerProtocol
from sim.bench.paper import paper_scenario
from sim.runner import run_inproc
from sim.scenario import RobotSpec, Scenario


@pytest.mark.parametrize("seed", [1, 2])
def test_pfoa_does_not_zigzag_in_the_noisy_corridor(seed: int) -> None:
    """The default filter: T/T* < 1.7 and 0.30 m clearance; the same seed with the
    constant-velocity filter (commands ignored) is slower."""
    sc = paper_scenario("kb-corridor", noise=True)
    r = run_inproc(sc, seed=seed, planner="pfoa").navigated[0]
    assert r.reached
    assert r.collisions == 0
    assert r.t_over_tstar is not None and r.t_over_tstar < 1.7
    assert r.min_clearance_m >= 0.30
    # the filter's effect, both runs without the moving-obstacle tracker (pfoa.movers): a
    # lagging pose makes the walls' hits slide, which the tracker reacts to
    cv = PoseFilterParams(use_command=False)
    base = run_inproc(sc, seed=seed, planner_factory=_no_tracker).navigated[0]
    lagged = run_inproc(sc, seed=seed, planner_factory=_no_tracker, filter_params=cv).navigated[0]
    assert base.t_over_tstar is not None
    assert lagged.t_over_tstar is None or lagged.t_over_tstar > base.t_over_tstar + 0.2


def _no_tracker(name: str, spec: RobotSpec, s: Scenario, world_map: StaticMap) -> PlannerProtocol:
    return make_planner(name, robot=s.robot, world_map=world_map, **{"peers.movers.enabled": False})
