"""The in-process runner's peers (``sim.peers.fleet_peers``)."""

from __future__ import annotations

import dataclasses as dc

from pfoa.peers import peers_from_estimates, planner_peer_params
from sim.runner import make_planners
from sim.scenarios import load_scenario
from sim.world import World


def test_a_lone_navigated_robot_gets_no_peers_as_the_general_rule_gives() -> None:
    """With one navigated robot (movers beside it are IR obstacles, not peers) the short cut
    gives what the general rule gives: an empty tuple for a planner that takes peers."""
    from sim.peers import fleet_peers

    full = load_scenario("soccer-movers")
    movers = tuple(r for r in full.robots if r.mover is not None)
    sc = dc.replace(full, robots=(full.navigated[0], *movers))
    world = World(sc, seed=0)
    planners = make_planners(sc, world)
    params = {rid: planner_peer_params(p) for rid, p in planners.items()}
    assert all(v is not None for v in params.values())  # fleet awareness is on here
    obs = world.observe()
    for _ in range(3):
        got = fleet_peers(sc, obs, world.time_s, planners)
        estimates = {}
        for r in sc.navigated:
            p = obs[r.id].pose
            estimates[r.id] = (p.x_m, p.y_m, p.vx_mps, p.vy_mps, p.cov_list(), world.time_s)
        want = {
            rid: tuple(
                q
                for q in peers_from_estimates("", estimates, world.time_s, sc.robot.radius_m, pp)
                if q.id != rid
            )
            for rid, pp in params.items()
            if pp is not None
        }
        assert got == want == {sc.navigated[0].id: ()}
        obs = world.step({})
