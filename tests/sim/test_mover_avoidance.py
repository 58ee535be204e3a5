"""The navigator against scripted movers (IR-only): the diagnosed soccer-movers contact.

In ``soccer-movers`` seed 0, the random walker m4 drives into y1 at 0.3 m/s at t ≈ 12 s; the
potential field alone backs y1 off at ≈ 0.15 m/s and they touch.  With the moving-obstacle
estimate (:mod:`pfoa.movers`, with the peer stage's lag as by default) y1 gets out of the
way.  The first 13 s of the match, in process.
"""

from __future__ import annotations

import dataclasses

from pfoa.geometry import StaticMap
from pfoa.interface import PlannerProtocol
from pfoa.planner import Planner
from sim.runner import default_planner_factory, run_inproc
from sim.scenario import RobotSpec, Scenario
from sim.scenarios import load_scenario


def _contacts(changes: dict[str, object]) -> dict[str, int]:
    sc = dataclasses.replace(load_scenario("soccer-movers"), duration_s=13.0)

    def factory(name: str, spec: RobotSpec, scenario: Scenario, m: StaticMap) -> PlannerProtocol:
        p = default_planner_factory(name, spec, scenario, m)
        assert isinstance(p, Planner)
        return Planner(p.params.replace(**changes))

    res = run_inproc(sc, seed=0, planner_factory=factory)
    return {r.id: r.robot_contacts for r in res.navigated}


def test_the_seed_0_mover_contact_is_avoided() -> None:
    # the navigator without the tracker, the stage's lag, the rays' fix of the peers' discs and
    # the cruise:
    # the case as diagnosed (with the velocity layer's peer margin of then, 0.10 m)
    before = _contacts(
        {
            "peers.movers.enabled": False,
            "peers.smoothing_s": 0.0,
            "peers.orca.margin_m": 0.10,
            "peers.ir_fix_range_m": 0.0,
            "motion.cruise": False,  # at 0.6 m/s, as every planner drove then
        }
    )
    assert before["y1"] == 1
    assert sum(_contacts({}).values()) == 0  # the defaults
