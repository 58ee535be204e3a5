"""A robot parked on its goal, on another robot's straight line (closed loop, in process).

The loop gives an arrived robot zero wheel speeds, so it stands on its goal for the rest of the
run.  Its published speed is 0: after ``PeerParams.parked_s`` (1 s) it is *parked* for the
others — its hits stay in their certainty grids, so the route goes round it like round any
standing obstacle.  Without the rule (``parked_s`` 0) the grid forgets it, the route runs
straight through it and only the velocity layer's contact distance (0.55 m between centres)
keeps the passer off it: the passer scrapes by at the layer's margin.
"""

from __future__ import annotations

from typing import Any

from pfoa.registry import make_planner
from sim.runner import run_inproc
from sim.scenarios import parse_scenario

PARKED_ON_THE_WAY = """
name = "parked-on-the-way"
description = "a parks on its goal (1, 0) at 3.6 s; b drives along y = 0 from x = -5 to 4"
duration_s = 40.0
[field]
x_min_m = -6.0
y_min_m = -4.5
x_max_m = 6.0
y_max_m = 4.5
[sensors.ir]
enabled = true
[[robots]]
id = "a"
start = [-1.0, 0.0]
goal = [1.0, 0.0]
[[robots]]
id = "b"
start = [-5.0, 0.0]
goal = [4.0, 0.0]
"""


def _run(parked_s: float) -> tuple[float, float]:
    """b's clearance to a (surface to surface) and its T/T*."""
    sc = parse_scenario(PARKED_ON_THE_WAY)

    over: dict[str, Any] = {"peers.parked_s": parked_s}

    def factory(name, spec, scenario, world_map):  # type: ignore[no-untyped-def]
        return make_planner(name, robot=scenario.robot, world_map=world_map, **over)

    res = run_inproc(sc, seed=0, planner_factory=factory)
    a, b = res.robot("a"), res.robot("b")
    assert a.reached and b.reached and a.time_s is not None and b.time_s is not None
    assert a.time_s < 5.0 < b.time_s - 5.0  # a is parked well before b comes by
    assert b.robot_contacts == 0
    assert b.min_robot_clearance_m is not None and b.t_over_tstar is not None
    return b.min_robot_clearance_m, b.t_over_tstar


def test_the_route_goes_round_a_parked_robot() -> None:
    parked_clear, parked_t = _run(1.0)  # the default
    forgotten_clear, forgotten_t = _run(0.0)
    assert parked_clear > 0.3  # round it, as round a standing obstacle
    assert forgotten_clear < 0.2  # through it: held off at the layer's margin (0.15 m) only
    assert parked_t < 1.45 and forgotten_t < 1.45  # neither gets stuck here
