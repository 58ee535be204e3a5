"""With sensor noise and the Kalman pose, the paper's PFOA (``pfoa-paper``) drives the 1.25 m
corridor without zigzagging.

The Kalman pose lags the robot's sideways reversals by up to ≈ 0.2 m; the grid's wall cells,
laid down with an earlier lag, then sit 0.1-0.3 m nearer than the rays read the wall, and the
gap-filling grid term pushes the robot across the corridor at full speed, where the same
happens from the other wall.  Blending the pose with the dead-reckoned command (paper-notes
P11) breaks that loop: before it, seeds 1 and 2 scored T/T* 1.86 and 2.70 with min clearances
0.245-0.27 m.
"""

from __future__ import annotations

from typing import Any

import pytest

from pfoa.interface import PlannerProtocol
from pfoa.registry import make_planner
from sim.evaluation import paper_scenario
from sim.runner import run_inproc


def _blend(tau_s: float) -> Any:
    def factory(name: str, spec: Any, sc: Any, world_map: Any) -> PlannerProtocol:
        return make_planner(
            name,
            robot=sc.robot,
            world_map=world_map,
            paper_mode=sc.paper_mode,
            **{"motion.pose_blend_tau_s": tau_s},
        )

    return factory


@pytest.mark.parametrize("seed", [1, 2])
def test_pfoa_does_not_zigzag_in_the_noisy_corridor(seed: int) -> None:
    """P11 on (τ = 1 s; off by default, see pfoa/params.py): T/T* < 1.7 and 0.30 m clearance;
    the same seed with the given pose (τ = 0) is slower."""
    sc = paper_scenario("kb-corridor", noise=True)
    r = run_inproc(sc, seed=seed, planner="pfoa-paper", planner_factory=_blend(1.0)).navigated[0]
    assert r.reached
    assert r.collisions == 0
    assert r.t_over_tstar is not None and r.t_over_tstar < 1.7
    assert r.min_clearance_m >= 0.30
    given = run_inproc(sc, seed=seed, planner="pfoa-paper", planner_factory=_blend(0.0))
    plain = given.navigated[0]
    assert plain.t_over_tstar is None or plain.t_over_tstar > r.t_over_tstar
