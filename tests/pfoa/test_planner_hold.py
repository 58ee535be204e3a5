"""At its goal, a planner with fleet awareness holds station: at rest, but its reciprocal
velocity layer still moves it aside for a peer coming at it; once held it stays ARRIVED until
pushed out of the arrival tolerance (no edge to jitter on at the stop distance)."""

from __future__ import annotations

import itertools
import math

from pfoa import Peer, Planner
from pfoa.command import SteeringMode
from pfoa.params import PFOAParams

FREE = [math.inf] * 9
GOAL = (0.0, 0.0)


def _on() -> Planner:
    return Planner(PFOAParams())  # fleet awareness on by default outside paper mode


def test_at_the_goal_with_nobody_near_it_stands_still() -> None:
    p = _on()
    for _ in range(5):
        cmd = p.step(FREE, (0.03, 0.0, 0.0), GOAL, 0.05, peers=())
        assert cmd.diagnostics.mode is SteeringMode.ARRIVED
        assert cmd.wheel_speeds == (0.0, 0.0, 0.0)
    far = (Peer(2.5, 0.0, 0.0, 0.0, 0.2, 0.0, "b"),)  # standing, 2.1 m between the surfaces
    cmd = p.step(FREE, (0.03, 0.0, 0.0), GOAL, 0.05, peers=far)
    assert (cmd.vx, cmd.vy) == (0.0, 0.0)


def test_at_the_goal_a_peer_coming_head_on_moves_the_robot_out_of_its_way() -> None:
    """The peer comes from −x at 0.6 m/s, 0.5 m between the surfaces (it would touch within
    1 s).  The held robot takes its half of the avoidance: it backs off along +x (straight
    on the line of centres: the keep-right turn shapes a preferred velocity, and a held
    robot's is zero), does not turn (ω = 0) and stays ARRIVED.  Hand-computed first step:
    the cut-off disc's centre p/τ = (−0.9, 0), radius R/τ = 0.5, the relative velocity
    v = (−0.6, 0) is 0.3 from its centre, u = 0.2 along +x, ρ·u = 0.1."""
    p = _on()
    p.step(FREE, (0.0, 0.0, math.pi), GOAL, 0.05, peers=())  # at rest on the goal
    vx = []
    for k in range(6):
        x_peer = -0.9 + 0.03 * k
        coming = (Peer(x_peer, 0.0, 0.6, 0.0, 0.2, 0.0, "b"),)
        cmd = p.step(FREE, (0.0, 0.0, math.pi), GOAL, 0.05, peers=coming)
        assert cmd.diagnostics.mode is SteeringMode.ARRIVED
        assert cmd.omega == 0.0 and cmd.vy == 0.0
        vx.append(cmd.vx)
    assert math.isclose(vx[0], 0.1, abs_tol=1e-9)
    assert all(b > a for a, b in itertools.pairwise(vx))  # backs off faster as it nears


def test_held_stays_at_rest_inside_the_tolerance_fresh_drives_in() -> None:
    """0.12 m from the goal: between the stop distance (0.10 m) and the tolerance (0.15 m).  A
    robot that was held there (a peer handed, standing 2.1 m away) stays at rest; one that
    has not arrived yet still drives in; out at 0.16 m the held one drives back too; with no
    peer at all the stop distance is the edge (the planner alone, as before)."""
    far = (Peer(2.5, 0.0, 0.0, 0.0, 0.2, 0.0, "b"),)
    held = _on()
    held.step(FREE, (0.05, 0.0, 0.0), GOAL, 0.05, peers=far)  # arrived: held
    cmd = held.step(FREE, (0.12, 0.0, 0.0), GOAL, 0.05, peers=far)
    assert cmd.diagnostics.mode is SteeringMode.ARRIVED and cmd.wheel_speeds == (0.0, 0.0, 0.0)
    fresh = _on()
    cmd = fresh.step(FREE, (0.12, 0.0, 0.0), GOAL, 0.05, peers=far)
    assert cmd.diagnostics.mode is not SteeringMode.ARRIVED and cmd.vx < 0.0
    cmd = held.step(FREE, (0.16, 0.0, 0.0), GOAL, 0.05, peers=far)
    assert cmd.diagnostics.mode is not SteeringMode.ARRIVED and cmd.vx < 0.0
    alone = _on()
    alone.step(FREE, (0.05, 0.0, 0.0), GOAL, 0.05, peers=())
    cmd = alone.step(FREE, (0.12, 0.0, 0.0), GOAL, 0.05, peers=())
    assert cmd.diagnostics.mode is not SteeringMode.ARRIVED and cmd.vx < 0.0


def _held_at_0_12_m(far: tuple[Peer, ...]) -> Planner:
    """A planner held 0.12 m from GOAL (latched: arrived at 0.05 m, then left at 0.12 m)."""
    p = _on()
    p.step(FREE, (0.05, 0.0, 0.0), GOAL, 0.05, peers=far)
    cmd = p.step(FREE, (0.12, 0.0, 0.0), GOAL, 0.05, peers=far)
    assert cmd.diagnostics.mode is SteeringMode.ARRIVED and cmd.wheel_speeds == (0.0, 0.0, 0.0)
    return p


def test_the_hold_latch_clears_on_reset() -> None:
    """After ``reset`` the robot held 0.12 m from its goal is a fresh one: it drives in."""
    far = (Peer(2.5, 0.0, 0.0, 0.0, 0.2, 0.0, "b"),)
    p = _held_at_0_12_m(far)
    p.reset()
    cmd = p.step(FREE, (0.12, 0.0, 0.0), GOAL, 0.05, peers=far)
    assert cmd.diagnostics.mode is not SteeringMode.ARRIVED and cmd.vx < 0.0


def test_the_hold_latch_clears_on_a_new_goal() -> None:
    """Held 0.12 m from its goal, given a new goal 0.12 m away on the other side (the same
    distance, inside the tolerance, outside the stop distance): not latched for it, it
    drives there."""
    far = (Peer(2.5, 0.0, 0.0, 0.0, 0.2, 0.0, "b"),)
    p = _held_at_0_12_m(far)
    cmd = p.step(FREE, (0.12, 0.0, 0.0), (0.24, 0.0), 0.05, peers=far)
    assert cmd.diagnostics.mode is not SteeringMode.ARRIVED and cmd.vx > 0.0


def test_without_fleet_awareness_the_stop_distance_is_the_edge() -> None:
    """The planner without the peer stage keeps the paper's rule: ARRIVED within the stop
    distance only."""
    p = Planner(PFOAParams().replace(**{"peers.enabled": False}))
    assert p.step(FREE, (0.05, 0.0, 0.0), GOAL, 0.05).diagnostics.mode is SteeringMode.ARRIVED
    cmd = p.step(FREE, (0.12, 0.0, 0.0), GOAL, 0.05)
    assert cmd.diagnostics.mode is not SteeringMode.ARRIVED
