"""The velocity layer's peer margin in the closed loop: soccer-movers seed 4, its first 18 s
(no robot arrives before 18 s: the test is of robots under way), as diagnosed, at the 0.6 m/s of
every planner before the navigator's cruise (``motion.cruise`` off); with the cruise, the
first 16 s (y2 arrives at 16.55 s).

At t ≈ 13.9 s two navigated robots pass each other.  The layer holds the contact distance
R = r + r + ``OrcaParams.margin_m`` (0.10 m) on the discs it is given; the published poses are
two Kalman estimates, each a centimetre or two off, so on them alone the estimated surface gap
stays at 0.10 m while the true one falls to 0.068 m.  With the rays' fix
(``PeerParams.ir_fix_range_m``: a near peer's disc moved onto what the robot's own rays hit)
the closest pass of two navigated robots is 0.0998 m.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from pfoa.registry import make_planner
from sim.runner import run_inproc
from sim.scenarios import load_scenario


def _closest_navigated_pair_m(over: dict[str, Any], duration_s: float = 18.0) -> float:
    """The smallest true surface gap between two navigated robots in the first ``duration_s``."""
    sc = dataclasses.replace(load_scenario("soccer-movers"), duration_s=duration_s)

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


def test_the_rays_fix_keeps_the_margin_between_the_true_surfaces() -> None:
    diagnosed = {"motion.cruise": False}
    assert _closest_navigated_pair_m(diagnosed) >= 0.095
    # on the two estimates alone the estimates' error eats the margin
    assert _closest_navigated_pair_m({**diagnosed, "peers.ir_fix_range_m": 0.0}) < 0.08


def test_the_rays_fix_keeps_the_margin_with_the_cruise() -> None:
    """The navigator as it ships: 0.1026 m with the fix, 0.0879 m without (the first 16 s)."""
    assert _closest_navigated_pair_m({}, 16.0) >= 0.095
    assert _closest_navigated_pair_m({"peers.ir_fix_range_m": 0.0}, 16.0) < 0.095
