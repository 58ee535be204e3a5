"""Peers in the in-process runner: what the Zenoh sim publishes as ``pose``, handed directly.

Over Zenoh a nav builds its robot's peers from the other robots' ``robot/{id}/pose`` messages
of the same tick (``services.peers``); here the same numbers — each navigated robot's pose
estimate of this tick, stamped with this tick's time — go through the same function,
:func:`pfoa.peers.peers_from_estimates`, so a lockstep match over Zenoh and an in-process run
plan on identical peers.  Scripted movers are not peers (they stay IR obstacles).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

from pfoa.interface import PlannerProtocol
from pfoa.peers import Estimate, Peer, PeerParams, peers_from_estimates, planner_peer_params
from sim.scenario import Scenario

if TYPE_CHECKING:
    from sim.world import Observation

__all__ = ["fleet_peers"]


def fleet_peers(
    scenario: Scenario,
    obs: Mapping[str, Observation],
    time_s: float,
    planners: Mapping[str, PlannerProtocol],
) -> dict[str, tuple[Peer, ...]]:
    """Per navigated robot whose planner takes peers: its peers at ``time_s`` from ``obs``
    (the world's observations of this tick)."""
    wanting = {rid: planner_peer_params(p) for rid, p in planners.items()}
    if not any(v is not None for v in wanting.values()):
        return {}
    if len(scenario.navigated) < 2:  # a robot's peers are the other navigated robots: none
        return {rid: () for rid, params in wanting.items() if params is not None}
    estimates: dict[str, Estimate] = {}
    for r in scenario.navigated:
        p = obs[r.id].pose
        estimates[r.id] = (p.x_m, p.y_m, p.vx_mps, p.vy_mps, p.cov_list(), time_s)
    radius = scenario.robot.radius_m
    # every robot's peer, built once per set of parameters (the same function and order as a
    # nav over Zenoh uses; a robot's peers are all of them but itself)
    built: dict[PeerParams, tuple[Peer, ...]] = {}
    out: dict[str, tuple[Peer, ...]] = {}
    for rid, params in wanting.items():
        if params is None:
            continue
        if params not in built:
            built[params] = peers_from_estimates("", estimates, time_s, radius, params)
        out[rid] = tuple(p for p in built[params] if p.id != rid)
    return out
