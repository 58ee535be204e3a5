"""A robot standing on its goal in a corridor lets another pass (closed loop, in process).

The corridor is the whole field, 1.5 m wide between its walls; a arrives at its goal in the
middle (at 3 s) and b comes down the corridor from −4 m to 4 m.  Two 0.4 m robots side by
side fit only when a leaves the middle line.  Held after arrival (the default), a keeps its
planner: its velocity layer moves it out of b's way and its forces bring it back to its goal.
Not held, a stands where it stopped and b never gets past.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sim.runner import run_inproc
from sim.scenario import Scenario
from sim.scenarios import parse_scenario

GIVE_WAY_CORRIDOR = """
name = "give-way-corridor"
description = "a stands on its goal in a 1.5 m corridor; b comes down it"
duration_s = 30.0
[field]
x_min_m = -6.0
y_min_m = -0.75
x_max_m = 6.0
y_max_m = 0.75
[sensors.ir]
enabled = true
[[robots]]
id = "a"
start = [1.5, 0.0]
goal = [0.0, 0.0]
[[robots]]
id = "b"
start = [-4.0, 0.0]
goal = [4.0, 0.0]
"""


def give_way_corridor() -> Scenario:
    return parse_scenario(GIVE_WAY_CORRIDOR)


def test_the_scene_holds_by_default_and_never_in_paper_mode() -> None:
    sc = give_way_corridor()
    assert sc.hold_after_arrival and sc.holds_after_arrival
    assert not dataclasses.replace(sc, paper_mode=True).holds_after_arrival


def test_a_robot_held_on_its_goal_lets_another_pass() -> None:
    sc = give_way_corridor()
    res = run_inproc(sc, seed=0, progress=False)
    a, b = res.robot("a"), res.robot("b")
    assert a.reached and b.reached and a.time_s is not None and b.time_s is not None
    assert a.time_s < 4.0 < b.time_s - 5.0  # a stands on its goal long before b comes by
    assert a.robot_contacts == b.robot_contacts == 0 and a.collisions == b.collisions == 0
    assert a.min_robot_clearance_m is not None and a.min_robot_clearance_m > 0.05
    traj = res.trajectory
    assert traj is not None
    i = sc.robot_ids.index("a")
    # held, a's safety metrics cover the whole run, not only the way to its goal: its nearest
    # approach to b (when b passes, long after a arrived) is the trajectory's whole-run minimum
    gap = np.hypot(*(traj.state[:, i, 0:2] - traj.state[:, 1 - i, 0:2]).T) - 2 * sc.robot.radius_m
    arrived_at = int(np.searchsorted(traj.t_s, a.time_s)) + 1
    assert a.min_robot_clearance_m == pytest.approx(gap.min(), abs=1e-9)
    assert gap.min() < gap[:arrived_at].min() - 1.0  # the window matters here
    after = traj.t_s >= a.time_s
    off_goal = np.hypot(traj.state[after, i, 0], traj.state[after, i, 1])
    assert off_goal.max() > 0.3  # out of b's way, well beyond the arrival tolerance ...
    assert off_goal[-1] < sc.arrival_tolerance_m  # ... and back on its goal at the end
    # not held: a stands where it stopped, with the same (latched) arrival, and b is stuck
    still = run_inproc(dataclasses.replace(sc, hold_after_arrival=False), seed=0, progress=False)
    assert still.robot("a").time_s == a.time_s
    assert not still.robot("b").reached


ALONE = """
name = "alone"
description = "one robot, no peers: nothing to hold for"
duration_s = 10.0
[field]
x_min_m = -3.0
y_min_m = -2.0
x_max_m = 3.0
y_max_m = 2.0
[[robots]]
id = "a"
start = [-1.5, 0.5]
goal = [1.5, -0.5]
"""


def test_a_single_robot_run_is_the_same_held_or_not() -> None:
    # the final tick (every navigated robot arrived) asks nobody for a command, held or not:
    # the arriving robot's never-applied command must not reach the trajectory or mean_cv
    sc = parse_scenario(ALONE)
    assert sc.holds_after_arrival
    held = run_inproc(sc, seed=0, progress=False)
    still = run_inproc(dataclasses.replace(sc, hold_after_arrival=False), seed=0, progress=False)
    assert held.all_arrived
    assert held.to_dict() == still.to_dict()
    assert held.trajectory is not None and still.trajectory is not None
    for name, arr in held.trajectory.arrays().items():
        np.testing.assert_array_equal(arr, still.trajectory.arrays()[name], err_msg=name)
