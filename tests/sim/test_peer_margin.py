"""The velocity layer's peer margin in the closed loop: soccer-movers seed 1, its first 18.7 s
(b1 arrives at 18.9 s: the test is of robots under way).

At t ≈ 18.4 s b3 and y1 pass each other at 0.6 m/s each.  The layer holds the contact distance
R = r + r + ``OrcaParams.margin_m`` between the robots' pose *estimates*; with the old margin of
0.10 m the estimated surface gap stayed at 0.10 m while the true one fell to 0.063 m (each
Kalman estimate a few centimetres off).  With 0.15 m every pass of two navigated robots keeps
0.10 m between the true surfaces (not the default: it adds contacts with scripted movers in the
dynamic benchmark).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from pfoa.registry import make_planner
from sim.runner import run_inproc
from sim.scenarios import load_scenario


def _closest_navigated_pair_m(margin_m: float) -> float:
    """The smallest true surface gap between two navigated robots in the first 18.7 s."""
    sc = dataclasses.replace(load_scenario("soccer-movers"), duration_s=18.7)
    over: dict[str, Any] = {"peers.orca.margin_m": margin_m}

    def factory(name, spec, scenario, world_map):  # type: ignore[no-untyped-def]
        return make_planner(name, robot=scenario.robot, world_map=world_map, **over)

    res = run_inproc(sc, seed=1, planner_factory=factory)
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
