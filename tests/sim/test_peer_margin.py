"""The velocity layer's peer margin in the closed loop: soccer-movers seed 4, its first 18 s
(the first robot arrives at 18.2 s with the margin 0.15 m, 21.65 s with 0.10 m: the test is of
robots under way).

At t ≈ 13.9 s two navigated robots pass each other.  The layer holds the contact distance
R = r + r + ``OrcaParams.margin_m`` between the robots' pose *estimates*; with the default
margin of 0.10 m the estimated surface gap stays at 0.10 m while the true one falls to 0.068 m
(each Kalman estimate a few centimetres off).  With 0.15 m every pass of two navigated robots
keeps 0.10 m between the true surfaces (0.118 m here; not the default: it adds contacts with
scripted movers in the dynamic benchmark).  The scene was seed 1's first 18.7 s until the
reciprocal rule's yield (docs/fleet.md) changed its encounters: its closest pass with 0.10 m
is now 0.092 m.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from pfoa.registry import make_planner
from sim.runner import run_inproc
from sim.scenarios import load_scenario


def _closest_navigated_pair_m(margin_m: float) -> float:
    """The smallest true surface gap between two navigated robots in the first 18 s."""
    sc = dataclasses.replace(load_scenario("soccer-movers"), duration_s=18.0)
    over: dict[str, Any] = {"peers.orca.margin_m": margin_m}

    def factory(name, spec, scenario, world_map):  # type: ignore[no-untyped-def]
        return make_planner(name, robot=scenario.robot, world_map=world_map, **over)

    res = run_inproc(sc, seed=4, planner_factory=factory)
    assert not any(r.reached for r in res.navigated)  # all under way throughout
    traj = res.trajectory
    assert traj is not None
    nav = [traj.robot_ids.index(r.id) for r in res.navigated]
    xy = traj.state[:, nav, 0:2]
    gap = np.hypot(*(xy[:, :, None, :] - xy[:, None, :, :]).transpose(3, 0, 1, 2))
    gap = gap - 2.0 * sc.robot.radius_m
    gap[:, np.arange(len(nav)), np.arange(len(nav))] = np.inf
    return float(gap.min())


def test_the_margin_keeps_a_tenth_between_the_true_surfaces() -> None:
    assert _closest_navigated_pair_m(0.15) >= 0.10
    assert _closest_navigated_pair_m(0.10) < 0.08  # the default: the estimates' error eats it
