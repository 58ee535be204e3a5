"""The planner's peer stage: off and empty change nothing; a peer is kept out of the grid, its
rays do not repel, the velocity layer turns the robot right; paper mode takes no peers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pfoa import Peer, PeerParams, Planner, make_planner
from pfoa.params import PFOAParams
from pfoa.peers import planner_peer_params

FREE = [math.inf] * 9


def _run(planner: Planner, peers: tuple[Peer, ...], n: int = 40) -> list[tuple[float, ...]]:
    """n steps toward (5, 0) from (0, 0) along x, with ray 0 reading 0.8 m (something ahead)."""
    out = []
    x = 0.0
    for _ in range(n):
        ranges = [0.8, *FREE[1:]]
        cmd = planner.step(ranges, (x, 0.0, 0.0), (5.0, 0.0), 0.05, peers=peers)
        out.append(tuple(cmd.wheel_speeds))
        x += 0.02
    return out


def _on() -> Planner:
    return Planner(PFOAParams())  # fleet awareness is on by default (outside paper mode)


def _off() -> Planner:
    return Planner(PFOAParams().replace(**{"peers.enabled": False}))


def test_no_peers_and_fleet_off_are_the_planner_without_the_stage() -> None:
    base = _run(_off(), ())
    assert _off().peer_params is None
    assert _on().peer_params == PeerParams()
    assert _run(_on(), ()) == base  # on, but nobody handed
    ahead = (Peer(1.5, 0.0, -0.5, 0.0, 0.2, 0.0, "y1"),)
    assert _run(_off(), ahead) == base  # off: peers ignored
    assert _run(_on(), ahead) != base  # on: they count


def test_paper_mode_and_baselines_take_no_peers() -> None:
    assert planner_peer_params(make_planner("pfoa", paper_mode=True)) is None
    assert planner_peer_params(make_planner("apf")) is None
    assert planner_peer_params(make_planner("pfoa")) == PeerParams()  # on by default
    assert planner_peer_params(make_planner("pfoa-route")) == PeerParams()
    assert planner_peer_params(make_planner("pfoa-route", paper_mode=True)) is None
    assert planner_peer_params(make_planner("pfoa", **{"peers.enabled": False})) is None
    assert planner_peer_params(make_planner("pfoa", paper_mode=True, **{"peers.enabled": True}))


def test_a_peer_is_kept_out_of_the_grid() -> None:
    """Ray 0 reads 0.8 m: the hit (1.0, 0) lies on a peer at (1.1, 0) → no certainty there; the
    same reading without the peer leaves a certain cell."""
    peer = (Peer(1.1, 0.0, 0.0, 0.0, 0.2, 0.0, "y1"),)
    with_peer, without = _on(), _on()
    for _ in range(5):
        with_peer.step([0.8, *FREE[1:]], (0.0, 0.0, 0.0), (5.0, 0.0), 0.05, peers=peer)
        without.step([0.8, *FREE[1:]], (0.0, 0.0, 0.0), (5.0, 0.0), 0.05)
    assert without.grid.value_at(1.0, 0.0) > 0.0
    assert with_peer.grid.value_at(1.0, 0.0) == 0.0
    # a stale peer (0.6 s > max_age_s) is an IR obstacle again
    stale = (Peer(1.1, 0.0, 0.0, 0.0, 0.2, 0.6, "y1"),)
    again = _on()
    for _ in range(5):
        again.step([0.8, *FREE[1:]], (0.0, 0.0, 0.0), (5.0, 0.0), 0.05, peers=stale)
    assert again.grid.value_at(1.0, 0.0) == pytest.approx(without.grid.value_at(1.0, 0.0))


def test_an_oncoming_peer_turns_the_robot_right() -> None:
    """Free rays, goal straight ahead, a peer 2.5 m ahead driving at the robot: after the robot
    is under way it is pushed to its right (−y) and slowed compared with the same run alone."""
    p_alone, p_peer = _on(), _on()
    va = vp = (0.0, 0.0)
    for k in range(30):
        oncoming = (Peer(2.5 - 0.5 * 0.05 * k, 0.0, -0.5, 0.0, 0.2, 0.0, "y1"),)
        a = p_alone.step(FREE, (0.0, 0.0, 0.0), (5.0, 0.0), 0.05)
        b = p_peer.step(FREE, (0.0, 0.0, 0.0), (5.0, 0.0), 0.05, peers=oncoming)
        va, vp = (a.vx, a.vy), (b.vx, b.vy)
    assert va[1] == pytest.approx(0.0, abs=1e-9)
    assert vp[1] < -0.05  # keeps right
    assert np.hypot(*vp) <= np.hypot(*va) + 1e-9


def test_the_rays_that_end_on_a_peer_do_not_repel() -> None:
    """Ray 0 reads 0.8 m: without a peer it repels (eq. 8); with a standing peer at (1.1, 0),
    whose body the hit (1.0, 0) lies on, the repulsion is the same as with ray 0 free: the
    velocity layer deals with the peer, eq. 8 with what is not a peer."""
    peer = (Peer(1.1, 0.0, 0.0, 0.0, 0.2, 0.0, "y1"),)
    seen = _on().step([0.8, *FREE[1:]], (0.0, 0.0, 0.0), (5.0, 0.0), 0.05, peers=peer)
    free = _on().step(FREE, (0.0, 0.0, 0.0), (5.0, 0.0), 0.05, peers=peer)
    wall = _on().step([0.8, *FREE[1:]], (0.0, 0.0, 0.0), (5.0, 0.0), 0.05)
    assert seen.diagnostics.f_rep == pytest.approx(free.diagnostics.f_rep)
    assert wall.diagnostics.f_rep > seen.diagnostics.f_rep
