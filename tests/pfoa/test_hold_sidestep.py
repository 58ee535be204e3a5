"""A robot holding station at its goal steps aside, to the keep-right side, for a peer whose
predicted closest approach (the held robot standing) comes within the contact distance."""

from __future__ import annotations

import math

from pfoa.orca import OrcaParams, encounter_side, hold_sidestep, orca_velocity

R = 0.3  # contact distance: two 0.10 m robots and the 0.10 m margin


def test_peer_passing_left_of_centre_the_robot_steps_right() -> None:
    """Peer at p = (0.8, 0.1) moving (−0.5, 0): w = −v_q = (0.5, 0), t* = 0.8/0.5 = 1.6 s,
    miss |det(p, ŵ)| = 0.1 < R; det(p, w)/|w| = −0.1 (not beyond the band on the left):
    keep right, side +1; ŝ = (ŵ_y, −ŵ_x) = (0, −1), weight 1 − 0.1/0.3 = 2/3."""
    side = encounter_side(0.8, 0.1, 0.5, 0.0, 0.5, 0.0, R, 1.0, 0.10)
    assert side == 1
    sx, sy = hold_sidestep(-0.5, 0.0, 0.8, 0.1, R, side, 2.0)
    assert math.isclose(sx, 0.0, abs_tol=1e-12)
    assert math.isclose(sy, -2.0 / 3.0, rel_tol=1e-12)


def test_peer_well_right_of_centre_the_robot_steps_left() -> None:
    """p = (0.8, −0.15): det(p, w)/|w| = 0.15 > band 0.10: side −1, ŝ = (0, +1), weight ½."""
    side = encounter_side(0.8, -0.15, 0.5, 0.0, 0.5, 0.0, R, 1.0, 0.10)
    assert side == -1
    sx, sy = hold_sidestep(-0.5, 0.0, 0.8, -0.15, R, side, 2.0)
    assert math.isclose(sx, 0.0, abs_tol=1e-12) and math.isclose(sy, 0.5, rel_tol=1e-12)


def test_no_sidestep_beyond_the_horizon_for_a_miss_or_a_receding_peer() -> None:
    assert hold_sidestep(-0.5, 0.0, 2.0, 0.0, R, 1, 2.0) == (0.0, 0.0)  # t* = 4 s
    assert hold_sidestep(-0.5, 0.0, 0.8, 0.35, R, 1, 2.0) == (0.0, 0.0)  # miss 0.35 m
    assert hold_sidestep(0.5, 0.0, 0.8, 0.0, R, 1, 2.0) == (0.0, 0.0)  # moving away
    assert hold_sidestep(-0.5, 0.0, 0.8, 0.0, R, 0, 2.0) == (0.0, 0.0)  # no side


def test_held_robot_in_the_layer_moves_right_plain_one_only_backs_off() -> None:
    """Held at the origin, at rest, a 0.10 m peer at (0.6, 0.0) comes at 0.5 m/s along −x:
    the plain layer (v_pref = 0) backs off along −x only; held, it also steps to its right
    (−y), and the peer's own keep-right (to its right, +y) opens the gap from both ends."""
    params = OrcaParams()
    peer = ((0.6, 0.0, -0.5, 0.0, 0.1),)
    args = (0.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0, peer, params, 0.6, 0.05)
    vx, vy, _, sides = orca_velocity(*args)
    assert sides == (1,) and vx < 0.0 and vy == 0.0
    vx, vy, _, sides = orca_velocity(*args, held=1.0)
    assert sides == (1,) and vy < 0.0
